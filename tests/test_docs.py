"""The repository is self-contained: it cites no notes kept outside it, and every
`docs/<file>.md#<anchor>` that a source cites names an existing file and heading. The README is
a short front page: every docs page is one link from it, and every relative link in the README
and the docs names an existing file (and heading).

Files checked: those git lists (tracked, plus untracked ones that are not ignored, so a new
file is checked before it is committed) ending in .py, .md or .toml.
"""

from __future__ import annotations

import re
import subprocess
from functools import cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
README = "README.md"
SUFFIXES = (".py", ".md", ".toml")
# Notes that live outside the repository and must not be cited from it. Spelled in pieces so
# that this file does not match itself. Case-sensitive: docs/design.md is the project's own.
FORBIDDEN = ("PARAMETERS" + ".md", "DESIGN" + ".md", ".." + "/shared", "/work" + "/shared")
# docs/<file>.md#<anchor> in a source file
CITATION = re.compile(r"docs/([\w./-]+?\.md)#([\w-]+)")
# a Markdown link with an anchor: [text](file.md#anchor) or [text](#anchor)
LINK = re.compile(r"\]\(([^()\s#]*)#([^()\s]+)\)")
HEADING = re.compile(r" {0,3}#{1,6}\s+(.*?)(?:\s+#+)?\s*$")
# README.md#<anchor> in a source file
README_CITATION = re.compile(r"README\.md#([\w-]+)")
# any inline Markdown link or image: [text](target) or ![alt](target), target without spaces
ANY_LINK = re.compile(r"\]\(([^()\s]+)\)")
# The README is the front page (issue 17): what the project is, the two commands, a picture,
# the headline tables, the tour and the docs list, on a few screens; the references and the
# measured tables live under docs/. It was 63 KB and 1064 lines with them.
README_MAX_LINES = 250
README_MAX_BYTES = 15_000


@cache
def repository_files() -> tuple[str, ...]:
    """Paths (relative to the root, posix) of the files to check."""
    try:
        out = subprocess.run(
            ["git", "ls-files", "--cached", "--others", "--exclude-standard", "-z"],
            cwd=ROOT,
            capture_output=True,
            check=True,
            timeout=60,
        ).stdout
    except (OSError, subprocess.CalledProcessError, subprocess.TimeoutExpired):
        pytest.skip("not a git checkout: the files to check are unknown")
    names = {n for n in out.decode("utf-8").split("\0") if n}
    return tuple(sorted(n for n in names if n.endswith(SUFFIXES) and (ROOT / n).is_file()))


def lines(name: str) -> list[str]:
    return (ROOT / name).read_text(encoding="utf-8", errors="replace").splitlines()


def forbidden_mentions(name: str) -> list[str]:
    """'path:line: name' for every mention of a note kept outside the repository."""
    return [
        f"{name}:{i}: {note}"
        for i, line in enumerate(lines(name), 1)
        for note in FORBIDDEN
        if note in line
    ]


def github_anchor(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces to '-'."""
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return text.replace(" ", "-")


@cache
def anchors(path: Path) -> frozenset[str]:
    """The anchors of a Markdown file's headings (outside code fences), with GitHub's -1, -2
    suffixes for repeated headings."""
    result: set[str] = set()
    counts: dict[str, int] = {}
    fence = None
    for line in path.read_text(encoding="utf-8").splitlines():
        stripped = line.lstrip()
        if stripped.startswith(("```", "~~~")):
            marker = stripped[:3]
            fence = marker if fence is None else (None if marker == fence else fence)
            continue
        match = None if fence else HEADING.match(line)
        if match:
            base = github_anchor(match[1])
            n = counts.get(base, 0)
            result.add(base if n == 0 else f"{base}-{n}")
            counts[base] = n + 1
    return frozenset(result)


def test_github_anchor():
    assert github_anchor("Wind and turbulence") == "wind-and-turbulence"
    assert github_anchor("Load estimator (UKF)") == "load-estimator-ukf"
    assert github_anchor("`slung-eval run`: a study") == "slung-eval-run-a-study"
    assert github_anchor("  Units and frames ") == "units-and-frames"


def test_no_file_cites_notes_outside_the_repository():
    files = [n for n in repository_files() if n != README]
    assert any(n.startswith("docs/") for n in files), "no docs found: wrong root?"
    hits = [hit for name in files for hit in forbidden_mentions(name)]
    assert not hits, "notes outside the repository are cited:\n" + "\n".join(hits)


def test_readme_cites_no_notes_outside_the_repository():
    assert README in repository_files()
    hits = forbidden_mentions(README)
    assert not hits, "notes outside the repository are cited:\n" + "\n".join(hits)


def test_docs_citations_in_sources_name_existing_headings():
    problems, cited = [], 0
    for name in repository_files():
        if not name.endswith(".py"):
            continue
        for i, line in enumerate(lines(name), 1):
            for match in CITATION.finditer(line):
                cited += 1
                doc, anchor = DOCS / match[1], match[2]
                if not doc.is_file():
                    problems.append(f"{name}:{i}: docs/{match[1]} does not exist")
                elif anchor not in anchors(doc):
                    problems.append(f"{name}:{i}: docs/{match[1]} has no heading #{anchor}")
    assert cited > 0, "no docs/<file>.md#<anchor> citation found: wrong pattern?"
    assert not problems, "\n".join(problems)


def test_links_between_docs_name_existing_headings():
    problems = []
    for name in repository_files():
        if not (name.startswith("docs/") and name.endswith(".md")):
            continue
        for i, line in enumerate(lines(name), 1):
            for match in LINK.finditer(line):
                target, anchor = match[1], match[2]
                if target and not target.endswith(".md"):
                    continue  # anchors into other kinds of file are not headings
                doc = (ROOT / name).parent / target if target else ROOT / name
                if not doc.is_file():
                    problems.append(f"{name}:{i}: {target} does not exist")
                elif anchor not in anchors(doc.resolve()):
                    problems.append(f"{name}:{i}: {target or name} has no heading #{anchor}")
    assert not problems, "\n".join(problems)


def outside_fences(name: str) -> list[tuple[int, str]]:
    """(line number, line) of a Markdown file, without the lines of its code fences."""
    result, fence = [], None
    for i, line in enumerate(lines(name), 1):
        stripped = line.lstrip()
        if stripped.startswith(("```", "~~~")):
            marker = stripped[:3]
            fence = marker if fence is None else (None if marker == fence else fence)
            continue
        if fence is None:
            result.append((i, line))
    return result


def markdown_pages() -> list[str]:
    """README.md and every Markdown file under docs/."""
    pages = [
        n
        for n in repository_files()
        if n == README or (n.startswith("docs/") and n.endswith(".md"))
    ]
    assert README in pages and any(n.startswith("docs/") for n in pages), "wrong root?"
    return pages


def test_every_docs_page_is_linked_from_the_readme():
    linked = set()
    for _, line in outside_fences(README):
        for match in ANY_LINK.finditer(line):
            target = match[1].split("#", 1)[0]
            if target:
                linked.add((ROOT / target).resolve())
    pages = sorted(DOCS.glob("*.md"))
    assert len(pages) > 4, "too few docs pages: wrong root?"
    unlinked = [p.name for p in pages if p.resolve() not in linked]
    assert not unlinked, "docs pages the README does not link: " + ", ".join(unlinked)


def test_relative_links_in_readme_and_docs_name_existing_files_and_headings():
    problems, checked = [], 0
    for name in markdown_pages():
        for i, line in outside_fences(name):
            for match in ANY_LINK.finditer(line):
                link = match[1]
                if re.match(r"[a-z][a-z0-9+.-]*:", link):
                    continue  # http:, https:, mailto: ...: not a file of the repository
                target, _, anchor = link.partition("#")
                checked += 1
                path = ((ROOT / name).parent / target).resolve() if target else ROOT / name
                if not path.exists():
                    problems.append(f"{name}:{i}: {target} does not exist")
                elif not path.resolve().is_relative_to(ROOT):
                    problems.append(f"{name}:{i}: {target} lies outside the repository")
                elif anchor and path.suffix == ".md" and anchor not in anchors(path.resolve()):
                    problems.append(f"{name}:{i}: {target or name} has no heading #{anchor}")
    assert checked > 20, "too few relative links found: wrong pattern?"
    assert not problems, "\n".join(problems)


def test_readme_citations_in_sources_name_existing_headings():
    readme_anchors = anchors(ROOT / README)
    problems = [
        f"{name}:{i}: README.md has no heading #{match[1]}"
        for name in repository_files()
        if name.endswith(".py")
        for i, line in enumerate(lines(name), 1)
        for match in README_CITATION.finditer(line)
        if match[1] not in readme_anchors
    ]
    assert not problems, "\n".join(problems)


def test_readme_is_a_short_front_page():
    text = (ROOT / README).read_text(encoding="utf-8")
    assert len(text.splitlines()) <= README_MAX_LINES, "move the detail into a page under docs/"
    assert len(text.encode("utf-8")) <= README_MAX_BYTES, "move the detail into a page under docs/"

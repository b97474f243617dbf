"""The repository is self-contained: it cites no notes kept outside it, and every
`docs/<file>.md#<anchor>` that a source cites names an existing file and heading.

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

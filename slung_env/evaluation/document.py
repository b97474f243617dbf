"""The report as a document: a list of parts rendered to Markdown or to HTML.

A part is ("h1" | "h2" | "h3" | "p", text), ("table", Table) or ("img", Image); the renderers
know nothing of studies or metrics.
"""

from __future__ import annotations

import html
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Table:
    """Cells as text: one header per column, rows of as many cells."""

    headers: Sequence[str]
    rows: Sequence[Sequence[str]]


@dataclass(frozen=True)
class Image:
    path: str  # relative to the report
    caption: str


Part = tuple[str, Any]  # ("h1" | "h2" | "h3" | "p", str) | ("table", Table) | ("img", Image)


def to_markdown(doc: Iterable[Part]) -> str:
    """The parts as Markdown (GitHub tables, images with their caption below)."""
    out = []
    for kind, item in doc:
        if kind in ("h1", "h2", "h3"):
            out.append("#" * int(kind[1]) + " " + item)
        elif kind == "p":
            out.append(item)
        elif kind == "table":
            out.append("| " + " | ".join(item.headers) + " |")
            out.append("|" + "|".join("---" for _ in item.headers) + "|")
            out.extend("| " + " | ".join(r) + " |" for r in item.rows)
        elif kind == "img":
            out.append(f"![{item.caption}]({item.path})\n\n*{item.caption}*")
        out.append("")
    return "\n".join(out)


def to_html(doc: Iterable[Part], title: str) -> str:
    """The parts as one self-contained HTML page (inline style) titled `title`."""
    e = html.escape
    body = []
    for kind, item in doc:
        if kind in ("h1", "h2", "h3"):
            body.append(f"<{kind}>{e(item)}</{kind}>")
        elif kind == "p":
            body.append(f"<p>{e(item)}</p>")
        elif kind == "table":
            head = "".join(f"<th>{e(h)}</th>" for h in item.headers)
            rows = "".join(
                "<tr>" + "".join(f"<td>{e(c)}</td>" for c in r) + "</tr>" for r in item.rows
            )
            body.append(f"<table><thead><tr>{head}</tr></thead><tbody>{rows}</tbody></table>")
        elif kind == "img":
            body.append(
                f'<figure><img src="{e(item.path)}" alt="{e(item.caption)}">'
                f"<figcaption>{e(item.caption)}</figcaption></figure>"
            )
    style = (
        "body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em}"
        "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;"
        "padding:3px 8px;text-align:right}th{background:#eee}td:first-child{text-align:left}"
        "img{max-width:100%}figcaption{font-style:italic;color:#444}"
    )
    return (
        f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{e(title)}</title>"
        f"<style>{style}</style></head><body>{''.join(body)}</body></html>"
    )

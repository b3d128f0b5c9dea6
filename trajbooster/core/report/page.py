"""The report as data (sections of paragraphs, tables, figures and videos) and its HTML and Markdown text.

The HTML page is self-contained apart from the figure and video files beside it: inline CSS, no script,
no external assets, so it opens from disk with no network.
"""

from __future__ import annotations

import html
from dataclasses import dataclass, field
from pathlib import Path


@dataclass
class Table:
    """Rows of cells (strings); ``header`` names the columns (None: the first column is the row's name)."""

    rows: list[list[str]]
    header: list[str] | None = None


@dataclass
class Figure:
    """A PNG beside the page, with a title and a caption that says how to read it."""

    path: Path
    title: str
    caption: str


@dataclass
class Video:
    """An mp4 beside the page, its poster frame (shown until played) and a caption."""

    path: Path
    poster: Path | None
    title: str
    caption: str


@dataclass
class Note:
    """A highlighted paragraph (``kind``: ``"info"`` or ``"warn"``)."""

    text: str
    kind: str = "info"


@dataclass
class Details:
    """Blocks folded away under a one-line summary (settings and bookkeeping a reader rarely needs)."""

    summary: str
    blocks: list = field(default_factory=list)


Block = str | Table | Figure | Video | Note | Details


@dataclass
class Section:
    """One heading and its blocks; a ``str`` block is a paragraph."""

    title: str
    blocks: list[Block] = field(default_factory=list)

    @property
    def anchor(self) -> str:
        return "".join(c if c.isalnum() else "-" for c in self.title.lower()).strip("-")


CSS = """
:root{--ink:#1d2330;--muted:#5b6475;--line:#dde2ea;--card:#fff;--bg:#f4f6f9;--accent:#2f6fdd;--warn:#b35900}
*{box-sizing:border-box}
body{margin:0;background:var(--bg);color:var(--ink);font:15px/1.5 system-ui,-apple-system,"Segoe UI",Roboto,
"DejaVu Sans",sans-serif}
main{max-width:1100px;margin:0 auto;padding:24px 20px 60px}
header h1{margin:0 0 4px;font-size:26px}
header p{margin:0;color:var(--muted)}
nav{margin:14px 0 8px;display:flex;flex-wrap:wrap;gap:6px}
nav a{font-size:13px;padding:3px 10px;border:1px solid var(--line);border-radius:14px;background:var(--card);
color:var(--accent);text-decoration:none}
section{background:var(--card);border:1px solid var(--line);border-radius:8px;padding:16px 20px;margin:16px 0}
section h2{margin:0 0 10px;font-size:20px}
h3{font-size:16px;margin:16px 0 6px}
table{border-collapse:collapse;margin:8px 0;font-size:14px}
th,td{border-bottom:1px solid var(--line);padding:4px 12px 4px 0;text-align:left;vertical-align:top}
thead th{color:var(--muted);font-weight:600;border-bottom:2px solid var(--line)}
td.num{font-variant-numeric:tabular-nums;white-space:nowrap}
figure{margin:12px 0}
figure img,figure video{max-width:100%;height:auto;border:1px solid var(--line);border-radius:4px;background:#000}
figure img{background:#fff}
figcaption{color:var(--muted);font-size:13.5px;margin-top:4px;max-width:900px}
figcaption b{color:var(--ink)}
.note{border-left:4px solid var(--accent);background:#eef4ff;padding:8px 12px;margin:10px 0;border-radius:0 4px 4px 0}
.note.warn{border-color:var(--warn);background:#fff4e8}
.glance{display:grid;grid-template-columns:repeat(auto-fit,minmax(200px,1fr));gap:10px;margin:8px 0}
.glance div{border:1px solid var(--line);border-radius:6px;padding:8px 12px}
.glance b{display:block;font-size:20px}
.glance span{color:var(--muted);font-size:13px}
details{margin:8px 0}
summary{cursor:pointer;color:var(--accent)}
"""


def _cells(row: list[str], tag: str) -> str:
    out = []
    for i, c in enumerate(row):
        t = "th" if tag == "td" and i == 0 else tag
        num = " class='num'" if t == "td" and _numeric(c) else ""
        out.append(f"<{t}{num}>{html.escape(c)}</{t}>")
    return "<tr>" + "".join(out) + "</tr>"


def _numeric(cell: str) -> bool:
    return bool(cell) and (cell[0].isdigit() or cell[0] in "-+.")


def _html_block(b: Block) -> str:
    if isinstance(b, str):
        return f"<p>{html.escape(b)}</p>"
    if isinstance(b, Note):
        return f"<div class='note {b.kind}'>{html.escape(b.text)}</div>"
    if isinstance(b, Table):
        head = f"<thead>{_cells(b.header, 'th')}</thead>" if b.header else ""
        return f"<table>{head}<tbody>{''.join(_cells(r, 'td') for r in b.rows)}</tbody></table>"
    if isinstance(b, Figure):
        return (f"<figure><h3>{html.escape(b.title)}</h3><img src='{html.escape(b.path.name)}' "
                f"alt='{html.escape(b.title)}' loading='eager'><figcaption>{html.escape(b.caption)}</figcaption></figure>")
    if isinstance(b, Video):
        poster = f" poster='{html.escape(b.poster.name)}'" if b.poster else ""
        return (f"<figure><h3>{html.escape(b.title)}</h3><video controls loop muted playsinline preload='metadata'"
                f"{poster} src='{html.escape(b.path.name)}'></video>"
                f"<figcaption>{html.escape(b.caption)}</figcaption></figure>")
    if isinstance(b, Details):
        return f"<details><summary>{html.escape(b.summary)}</summary>{''.join(_html_block(x) for x in b.blocks)}</details>"
    raise TypeError(f"unknown report block {type(b).__name__}")


def to_html(title: str, subtitle: str, glance: list[tuple[str, str]], sections: list[Section]) -> str:
    """The whole page: a header with ``glance`` tiles (value, what it is), a contents bar, the sections."""
    tiles = "".join(f"<div><b>{html.escape(v)}</b><span>{html.escape(k)}</span></div>" for v, k in glance)
    nav = "".join(f"<a href='#{s.anchor}'>{html.escape(s.title)}</a>" for s in sections)
    body = "".join(f"<section id='{s.anchor}'><h2>{html.escape(s.title)}</h2>"
                   + "".join(_html_block(b) for b in s.blocks) + "</section>" for s in sections)
    return (f"<!doctype html><html lang='en'><head><meta charset='utf-8'>"
            f"<meta name='viewport' content='width=device-width, initial-scale=1'><title>{html.escape(title)}</title>"
            f"<style>{CSS}</style></head><body><main><header><h1>{html.escape(title)}</h1>"
            f"<p>{html.escape(subtitle)}</p></header><div class='glance'>{tiles}</div><nav>{nav}</nav>{body}"
            "</main></body></html>\n")


def _md_block(b: Block) -> list[str]:
    if isinstance(b, str):
        return [b, ""]
    if isinstance(b, Note):
        return [f"> {b.text}", ""]
    if isinstance(b, Table):
        header = b.header or ["", *([""] * (len(b.rows[0]) - 1) if b.rows else [])]
        lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        return lines + ["| " + " | ".join(c.replace("|", "\\|") for c in r) + " |" for r in b.rows] + [""]
    if isinstance(b, Figure):
        return [f"### {b.title}", "", f"![{b.title}]({b.path.name})", "", f"*{b.caption}*", ""]
    if isinstance(b, Video):
        return [f"### {b.title}", "", f"[video: {b.path.name}]({b.path.name})", "", f"*{b.caption}*", ""]
    if isinstance(b, Details):
        return [f"**{b.summary}**", ""] + [line for x in b.blocks for line in _md_block(x)]
    raise TypeError(f"unknown report block {type(b).__name__}")


def to_markdown(title: str, subtitle: str, glance: list[tuple[str, str]], sections: list[Section]) -> str:
    """The same content as :func:`to_html` as Markdown (``report.md``)."""
    lines = [f"# {title}", "", subtitle, ""] + [f"- **{v}** {k}" for v, k in glance] + [""]
    for s in sections:
        lines += [f"## {s.title}", ""] + [line for b in s.blocks for line in _md_block(b)]
    return "\n".join(lines).rstrip() + "\n"

"""A report as a list of blocks, rendered to Markdown (figures as relative links) and to one
self-contained HTML page (figures embedded as data URIs, inline CSS, no script, nothing fetched).

Blocks: ``Heading``, ``Para`` (inline ``**bold**`` and `` `code` ``), ``Bullets``, ``Table``,
``Figure``. Both renderers write atomically (temporary file, then rename)."""
from __future__ import annotations

import base64
import html
import re
from dataclasses import dataclass, field
from pathlib import Path


@dataclass(frozen=True)
class Heading:
    text: str
    level: int = 2
    anchor: str | None = None


@dataclass(frozen=True)
class Para:
    text: str


@dataclass(frozen=True)
class Bullets:
    items: tuple


@dataclass(frozen=True)
class Table:
    header: tuple
    rows: tuple
    caption: str | None = None


@dataclass(frozen=True)
class Figure:
    path: Path
    caption: str = ""


@dataclass
class Document:
    """An ordered list of blocks with a title."""

    title: str
    blocks: list = field(default_factory=list)

    def add(self, *blocks) -> Document:
        self.blocks.extend(blocks)
        return self


def _md_cell(x) -> str:
    return str(x).replace("|", "\\|").replace("\n", " ")


def to_markdown(doc: Document, base: Path) -> str:
    """Markdown text; figure paths relative to ``base`` (the report's folder)."""
    out = [f"# {doc.title}", ""]
    for b in doc.blocks:
        if isinstance(b, Heading):
            out += [f"{'#' * b.level} {b.text}", ""]
        elif isinstance(b, Para):
            out += [b.text, ""]
        elif isinstance(b, Bullets):
            out += [f"- {it}" for it in b.items] + [""]
        elif isinstance(b, Table):
            if b.caption:
                out += [b.caption, ""]
            out += ["| " + " | ".join(_md_cell(h) for h in b.header) + " |", "|" + "---|" * len(b.header)]
            out += ["| " + " | ".join(_md_cell(c) for c in r) + " |" for r in b.rows] + [""]
        elif isinstance(b, Figure):
            p = Path(b.path)
            rel = p.relative_to(base) if p.is_relative_to(base) else p
            out += [f"![{p.stem}]({rel.as_posix()})", ""]
            if b.caption:
                out += [f"*{b.caption}*", ""]
    return "\n".join(out)


_INLINE = [(re.compile(r"\*\*(.+?)\*\*"), r"<strong>\1</strong>"), (re.compile(r"`(.+?)`"), r"<code>\1</code>"),
           (re.compile(r"(?<![\w*])\*(?!\s)(.+?)(?<!\s)\*(?![\w*])"), r"<em>\1</em>")]


def _inline(text) -> str:
    s = html.escape(str(text), quote=False)
    for rx, rep in _INLINE:
        s = rx.sub(rep, s)
    return s


_MIME = {".png": "image/png", ".svg": "image/svg+xml", ".jpg": "image/jpeg", ".jpeg": "image/jpeg"}

CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;
color:#222;line-height:1.45}
table{border-collapse:collapse;margin:0.6em 0 1.2em;font-size:0.92em}
th,td{border:1px solid #ccc;padding:0.3em 0.55em;vertical-align:top;text-align:left}
th{background:#f0f0f0} tr:nth-child(even) td{background:#fafafa}
figure{margin:1em 0 2em} figure img{max-width:100%;height:auto;border:1px solid #ddd}
figcaption{font-size:0.9em;color:#444} code{background:#f3f3f3;padding:0 0.2em}
.v-yes{color:#1b7837;font-weight:600}.v-no{color:#b2182b;font-weight:700}.v-tie{color:#b8860b;font-weight:600}
.v-missing{color:#666;font-weight:600}
"""


def to_html(doc: Document) -> str:
    """One self-contained HTML page: figures embedded (base64 data URIs), inline CSS."""
    out = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
           '<meta name="viewport" content="width=device-width, initial-scale=1">',
           f"<title>{html.escape(doc.title)}</title><style>{CSS}</style></head><body>",
           f"<h1>{_inline(doc.title)}</h1>"]
    for b in doc.blocks:
        if isinstance(b, Heading):
            aid = f' id="{html.escape(b.anchor)}"' if b.anchor else ""
            out.append(f"<h{b.level}{aid}>{_inline(b.text)}</h{b.level}>")
        elif isinstance(b, Para):
            out.append(f"<p>{_inline(b.text)}</p>")
        elif isinstance(b, Bullets):
            out.append("<ul>" + "".join(f"<li>{_inline(it)}</li>" for it in b.items) + "</ul>")
        elif isinstance(b, Table):
            cap = f"<caption>{_inline(b.caption)}</caption>" if b.caption else ""
            head = "".join(f"<th>{_inline(h)}</th>" for h in b.header)
            body = "".join("<tr>" + "".join(f"<td>{_cell(c)}</td>" for c in r) + "</tr>" for r in b.rows)
            out.append(f"<table>{cap}<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>")
        elif isinstance(b, Figure):
            p = Path(b.path)
            data = base64.b64encode(p.read_bytes()).decode("ascii")
            mime = _MIME.get(p.suffix.lower(), "application/octet-stream")
            alt = html.escape(b.caption or p.stem)
            out.append(f'<figure><img src="data:{mime};base64,{data}" alt="{alt}">'
                       f"<figcaption>{_inline(b.caption or p.stem)}</figcaption></figure>")
    out.append("</body></html>")
    return "\n".join(out)


def _cell(c) -> str:
    s = str(c)
    for outcome in ("yes", "no", "tie", "missing"):
        if s in (outcome, f"**{outcome}**"):
            return f'<span class="v-{outcome}">{outcome}</span>'
    return _inline(s)


def write_atomic(path: Path, text: str) -> Path:
    """Write ``text`` to ``path`` through a temporary file in the same folder, then rename."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(path)
    return path


def write(doc: Document, out_dir: Path, stem: str = "report") -> tuple[Path, Path]:
    """Write ``out_dir/stem.md`` and ``out_dir/stem.html``; returns both paths."""
    out_dir = Path(out_dir)
    md = write_atomic(out_dir / f"{stem}.md", to_markdown(doc, out_dir))
    page = write_atomic(out_dir / f"{stem}.html", to_html(doc))
    return md, page

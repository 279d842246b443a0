"""Text from a model (its ``Documentation(info=...)`` HTML, descriptions, names) written into HTML
or Markdown that people open: never as markup.

The rule is escaping, not sanitising. A model's documentation HTML is reduced to its text (tags
dropped, the content of ``script``/``style`` dropped, block elements kept as paragraph breaks) and
that text is escaped, so whatever the parser makes of hostile input, only escaped text reaches
the page: there is no allowlist to get wrong and no dependency to keep current. The cost is the
formatting of the model's own documentation (bold, links, tables), which the FMU keeps verbatim
in ``documentation/modelica/*.mo``.
"""
from __future__ import annotations

import html
import re
from html.parser import HTMLParser

_BLOCK = {"p", "br", "div", "li", "ul", "ol", "tr", "table", "pre", "blockquote", "hr",
          "h1", "h2", "h3", "h4", "h5", "h6", "dd", "dt", "section", "article", "body", "html"}
_DROPPED = {"script", "style", "template", "noscript", "iframe", "object", "svg", "math"}


class _Text(HTMLParser):
    """The text of an HTML fragment, with a blank line at every block element."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.parts: list[str] = []
        self.skip = 0

    def handle_starttag(self, tag, attrs):
        if tag in _DROPPED:
            self.skip += 1
        elif tag in _BLOCK:
            self.parts.append("\n\n")

    def handle_endtag(self, tag):
        if tag in _DROPPED:
            self.skip = max(0, self.skip - 1)
        elif tag in _BLOCK:
            self.parts.append("\n\n")

    def handle_data(self, data):
        if not self.skip:
            self.parts.append(data)


def html_text(text: str) -> str:
    """``text`` escaped for HTML element content and attribute values."""
    return html.escape(text, quote=True)


def paragraphs_from_html(fragment: str) -> str:
    """The text of an untrusted HTML ``fragment`` as escaped ``<p>`` paragraphs (no other markup)."""
    parser = _Text()
    parser.feed(fragment)
    parser.close()
    blocks = (re.sub(r"\s+", " ", b).strip() for b in "".join(parser.parts).split("\n\n"))
    return "\n".join(f"<p>{html_text(b)}</p>" for b in blocks if b)


_MARKDOWN_SPECIAL = re.compile(r"([\\`*_{}\[\]()#+\-.!|~>])")


def markdown_text(text: str) -> str:
    """``text`` as literal Markdown: HTML escaped (Markdown passes raw HTML through) and every
    Markdown metacharacter backslash-escaped (no links, images, emphasis or headings), on one line."""
    return _MARKDOWN_SPECIAL.sub(r"\\\1", html.escape(" ".join(text.split()), quote=False))

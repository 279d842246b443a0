"""Model text never reaches HTML or Markdown as markup: a hostile .mo (a <script> and event
handlers in its Documentation annotation and its description) gives an FMU (FMI 2.0 and 3.0)
whose documentation/index.html holds only escaped text, and an export ReadMe with no raw HTML,
link or image."""
import re
import shutil
import zipfile
from pathlib import Path

import pytest

from pysweep.toolchain import build_fmu
from pysweep.toolchain.untrusted import markdown_text, paragraphs_from_html

HOSTILE_INFO = ("<html><p>Linear <b>oscillator</b> &amp; friends</p>"
                "<script>alert('doc')</script><img src=x onerror=alert(1)>"
                "<a href=\"javascript:alert(2)\">click</a><iframe src=//evil></iframe>"
                "<p onmouseover='alert(3)'>after<!-- <script>alert(4)</script> --></p>"
                "</p></div><style>body{display:none}</style><svg onload=alert(5)><p>tail</html>")
HOSTILE_DESCRIPTION = "Oscillator <script>alert(6)</script> [x](javascript:alert(7)) ![i](http://e/i.png)"


def _markup_left(page: str) -> list[str]:
    """Tags in the page that the page template itself does not write."""
    ours = {"html", "/html", "head", "/head", "meta", "title", "/title", "body", "/body", "h1", "/h1", "h2", "/h2",
            "p", "/p", "i", "/i", "table", "/table", "tr", "/tr", "th", "/th", "td", "/td", "code", "/code", "!DOCTYPE"}
    return [t for t in re.findall(r"<\s*(/?[!A-Za-z][A-Za-z0-9]*)", page) if t not in ours]


def test_documentation_html_is_reduced_to_escaped_paragraphs():
    out = paragraphs_from_html(HOSTILE_INFO)
    assert out.split("\n") == ["<p>Linear oscillator &amp; friends</p>", "<p>click</p>", "<p>after</p>"]
    assert "alert" not in out and "display:none" not in out  # script, style, svg (unclosed: to the end) dropped
    assert re.findall(r"<[^>]*>", out) == ["<p>", "</p>"] * out.count("<p>")
    assert paragraphs_from_html("a < b & c > d") == "<p>a &lt; b &amp; c &gt; d</p>"
    # what the parser cannot read as a tag comes out as text, escaped
    assert paragraphs_from_html("<p>unclosed <b title='x\"><script>") == "<p>unclosed &lt;b title=&#x27;x&quot;&gt;</p>"


def test_markdown_text_is_literal():
    md = markdown_text(HOSTILE_DESCRIPTION)
    assert "<" not in md and "](" not in md and "![" not in md
    assert markdown_text("# heading *bold* `code`") == r"\# heading \*bold\* \`code\`"


@pytest.fixture(scope="module")
def hostile_mo(tmp_path_factory):
    folder = tmp_path_factory.mktemp("hostile") / "Oracles"
    shutil.copytree(Path(__file__).resolve().parents[2] / "modelica" / "Oracles", folder)
    mo = folder / "LinearOscillator.mo"
    text = mo.read_text()
    info = re.search(r'Documentation\(info = "(.*?)"\)\);', text, re.S)
    escaped_info = HOSTILE_INFO.replace('"', '\\"')
    text = text[:info.start(1)] + escaped_info + text[info.end(1):]
    text = re.sub(r'model LinearOscillator "[^"]*"', f'model LinearOscillator "{HOSTILE_DESCRIPTION}"', text)
    mo.write_text(text)
    return mo


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_hostile_model_text_is_escaped_in_the_fmu_documentation(hostile_mo, tmp_path, fmi_version):
    built = build_fmu("Oracles.LinearOscillator", mo_path=hostile_mo, cache_dir=tmp_path / "cache",
                      fmi_version=fmi_version)
    with zipfile.ZipFile(built.path) as zf:
        page = zf.read("documentation/index.html").decode()
        shipped = zf.read("documentation/modelica/LinearOscillator.mo").decode()
    assert _markup_left(page) == [], _markup_left(page)
    # no attribute but the template's: no event handler, no javascript: URL
    assert re.findall(r"<[A-Za-z]+\s[^>]*>", page) == ['<meta charset="utf-8">', '<table border="1">']
    assert "alert(1)" not in page and "alert('doc')" not in page  # dropped, not even shown
    assert "&lt;script&gt;alert(6)&lt;/script&gt;" in page  # the description, shown as text
    assert "<p>Linear oscillator &amp; friends</p>" in page and "<p>after</p>" in page
    assert "<script>alert('doc')</script>" in shipped  # the source itself travels unchanged


def test_hostile_model_text_is_literal_in_the_export_readme(hostile_mo, tmp_path):
    from pysweep.toolchain.export import export_fmu

    r = export_fmu("Oracles.LinearOscillator", tmp_path / "out", mo_path=hostile_mo, cache_dir=tmp_path / "cache",
                   stop_time=1.0)
    readme = r.readme.read_text()
    assert "<script" not in readme and "](javascript" not in readme and "![" not in readme
    assert r"Oscillator &lt;script&gt;alert\(6\)&lt;/script&gt;" in readme

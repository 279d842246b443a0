"""The report document: the same blocks rendered to Markdown and to one self-contained HTML page;
the explanations of verdicts other than "yes" (with a reference run's verdict); bad --reference."""
import base64
import json

import pytest

from pysweep.app.paper import Check, _explained, _load_reference, _Run
from pysweep.app.report import document as doc
from pysweep.errors import InputError


def _png(path):
    from pysweep.plots.style import pyplot, save_figure

    fig, ax = pyplot().subplots(figsize=(2, 1))
    ax.plot([0, 1], [0, 1])
    return save_figure(fig, path, dpi=50)


def test_markdown_and_html_from_the_same_blocks(tmp_path):
    fig = _png(tmp_path / "f.png")
    d = doc.Document("T & t").add(doc.Heading("A <b>", anchor="a"), doc.Para("**bold** and `code` and a | bar"),
                                  doc.Bullets(("one", "two")),
                                  doc.Table(("h1", "h|2"), (("yes", "**no**"), ("x|y", "tie"))), doc.Figure(fig, "cap"))
    md, page = doc.write(d, tmp_path)
    m = md.read_text()
    assert "| h1 | h\\|2 |" in m and "| x\\|y | tie |" in m and "![f](f.png)" in m and "*cap*" in m
    h = page.read_text()
    assert "<h2 id=\"a\">A &lt;b&gt;</h2>" in h and "<strong>bold</strong>" in h and "<code>code</code>" in h
    assert '<span class="v-no">no</span>' in h and '<span class="v-yes">yes</span>' in h
    data = h.split('src="data:image/png;base64,')[1].split('"')[0]
    assert base64.b64decode(data) == fig.read_bytes()  # the figure itself, embedded
    assert "://" not in h and "<script" not in h and 'src="f.png"' not in h
    assert not list(tmp_path.glob(".*.tmp"))  # atomic writes leave no temporary file


def test_every_non_yes_verdict_is_explained_with_the_reference(tmp_path):
    run = _Run(tmp_path, {}, "png", "quick")
    ref = {"mode": "full", "path": "full/summary.json",
           "checks": [{"figure": "Fig. 8", "statement": "s", "outcome": "yes", "evidence": "205 < 215 < 375"}]}
    tie = _explained(Check("Fig. 8", "s", "tie", "e"), run, ref)
    assert "not a pass" in tie.explanation and "full mode" in tie.explanation and "205 < 215" in tie.explanation
    assert "neither a pass nor a fail" in _explained(Check("Fig. 4", "s", "undecided", "e"), run, None).explanation
    assert "by eye" in _explained(Check("Conclusion", "s", "qualitative", "e"), run, None).explanation
    no = _explained(Check("Fig. 8", "other", "no", "e"), run, None)
    assert "real difference" in no.explanation and "--reference" in no.explanation
    assert _explained(Check("Fig. 8", "s", "missing", "e"), run, ref).explanation.startswith("a value")
    assert _explained(Check("Fig. 2", "s", "yes", "e"), run, ref).explanation == ""


def test_bad_reference_is_one_clear_error(tmp_path):
    with pytest.raises(InputError, match="not a readable summary.json"):
        _load_reference(tmp_path / "nothing.json")
    (tmp_path / "summary.json").write_text(json.dumps({"numbers": {}}))
    with pytest.raises(InputError, match="no list of checks"):
        _load_reference(tmp_path)
    (tmp_path / "summary.json").write_text(json.dumps({"checks": []}))
    assert _load_reference(tmp_path)["path"].endswith("summary.json")

"""pysweep paper: the report is written with the figures and the checked statements (two parts
of the quick mode; the whole quick mode is the README's main job), as Markdown and as HTML; a
re-run says that the Lyapunov chart was loaded from its store; bad input is one clear error."""
import json

import pytest

from pysweep.app.paper import reproduce_paper
from pysweep.errors import InputError


def test_report_with_checked_statements(tmp_path):
    res = reproduce_paper(tmp_path, mode="quick", only=("frf", "phase"), progress=False)
    report = res.report.read_text()
    assert "Fig. 2" in report and "Fig. 6" in report and "differ from the paper" in report
    assert report.splitlines()[2].startswith("**Mode: quick.**")  # the mode is stated at the top
    assert "## Settings" in report and "| setting | quick (this run) | full | meaning |" in report
    assert "How a verdict is decided" in report and "**tie**" in report  # the rules, stated once
    assert res.html.exists() and res.html.read_text().count("<img ") == len(res.figures)
    checks = {c.statement: c for c in res.checks}
    assert checks["F = 300, Ω = 1.6903 (forward sweep) is quasi-periodic"].outcome == "yes"
    assert checks["F = 7900, Ω = 1.6903 (forward sweep) is chaotic"].holds
    assert all(f.exists() and f.stat().st_size > 5000 for f in res.figures)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["numbers"]["fig2"]["max_rel_difference_hbm_vs_time_domain_up"] < 2e-3
    assert summary["numbers"]["fig6"]["7900"]["exponents"][0] > 0.05
    assert summary["numbers"]["fig6"]["7900"]["poincare_points"] >= 1000  # a chaotic cloud, not 200 points
    assert summary["sources"]["fig2"] == "computed in this run"


#: a small Fig. 7 chart (the rule under test does not depend on its size)
SMALL_CHART = dict(chart_Omega=4, chart_F=5, chart_transient=40, chart_periods=8, chart_lyap=60)


def test_rerun_says_the_chart_was_loaded_from_its_store(tmp_path):
    first = reproduce_paper(tmp_path, only=("chart",), progress=False, settings=SMALL_CHART)
    assert first.sources["fig7"].startswith("computed in this run")
    second = reproduce_paper(tmp_path, only=("chart",), progress=False, settings=SMALL_CHART)
    assert second.sources["fig7"].startswith("loaded from the store fig7_chart.zarr")
    assert "loaded from the store" in second.report.read_text()
    assert second.numbers["fig7"] == first.numbers["fig7"]  # the same numbers, loaded not recomputed


def test_bad_mode_and_part_are_clear_errors(tmp_path):
    with pytest.raises(InputError, match="not quick or full"):
        reproduce_paper(tmp_path, mode="fast")
    with pytest.raises(InputError, match="unknown part"):
        reproduce_paper(tmp_path, only=("frf", "fig11"))
    for bad in (-1.0, float("nan"), "1e-9"):
        with pytest.raises(InputError, match="transient_rtol"):
            reproduce_paper(tmp_path / "never", transient_rtol=bad)
    assert not (tmp_path / "never").exists()  # refused before anything is written

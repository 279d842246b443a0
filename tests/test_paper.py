"""pysweep paper: the report is written with the figures and the checked statements (two parts
of the quick mode; the whole quick mode is the README's main job)."""
import json

from pysweep.paper import reproduce_paper


def test_report_with_checked_statements(tmp_path):
    res = reproduce_paper(tmp_path, mode="quick", only=("frf", "phase"), progress=False)
    report = res.report.read_text()
    assert "Fig. 2" in report and "Fig. 6" in report and "differ from the paper" in report
    checks = {c.statement: c.holds for c in res.checks}
    assert checks["F = 300, Ω = 1.6903 (forward sweep) is quasi-periodic"]
    assert checks["F = 7900, Ω = 1.6903 (forward sweep) is chaotic"]
    assert all(f.exists() and f.stat().st_size > 5000 for f in res.figures)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["numbers"]["fig2"]["max_rel_difference_hbm_vs_time_domain_up"] < 2e-3
    assert summary["numbers"]["fig6"]["7900"]["exponents"][0] > 0.05

"""The paper's units and Table 1's physical scales go on no user's model (issue 24): a result of a
model with SI units, or with no recorded model, gets no "(nondimensional)" axis label and no
secondary physical axis; the frequency axis is named by the result's own recorded parameter; the
paper's figures (``physical=True``, ``kind=SCALED``) keep theirs."""
import json
from contextlib import contextmanager
from dataclasses import replace

import numpy as np
import pytest

from pysweep.plots import charts, hbm, style, timedomain


@contextmanager
def _drawn(fig):
    """The figure, closed afterwards whatever the assertions did."""
    try:
        yield fig
    finally:
        style.pyplot().close(fig)


def _axis_labels(fig) -> list[str]:
    """The x and y labels of every axes that is not a colour bar (colour bars of multipliers are
    dimensionless whatever the model)."""
    return [lab for ax in fig.axes if getattr(ax, "_colorbar", None) is None
            for lab in (ax.get_xlabel(), ax.get_ylabel()) if lab]


def _secondary(fig) -> list:
    return [c for ax in fig.axes for c in ax.child_axes]


def _assert_no_paper_units(fig, texts=()) -> None:
    """No secondary physical axis, and "nondimensional" in no axis label (nor in ``texts``)."""
    seen = _axis_labels(fig) + list(texts)
    assert not _secondary(fig) and not any("nondimensional" in t for t in seen), seen


@pytest.fixture(scope="module")
def branches():
    from pysweep.equations.modelfunctions import ModelFunctions
    from pysweep.hbm.frf import frf_analysis

    res = frf_analysis(ModelFunctions.from_name("nondimensional"), F=100.0, omega_grid=np.linspace(1.2, 2.2, 5),
                       n_harmonics=1, compare_h1=False, sweep=False)
    return list(res.branches)


@pytest.fixture(scope="module")
def stability():
    from pysweep.charts.stability_chart import stability_chart

    return stability_chart("nondimensional", F=np.linspace(0, 400, 5), Omega=np.linspace(1.5, 1.9, 4))


def test_an_hbm_branch_of_no_recorded_model_gets_no_paper_units(branches):
    with _drawn(hbm.frf_figure(branches)) as fig:
        _assert_no_paper_units(fig)
        assert fig.axes[0].get_xlabel() == "forcing frequency Omega (units not recorded)"


def test_an_hbm_branch_of_an_si_model_is_named_by_its_own_frequency(branches):
    """A user's model with frequency ``w`` in rad/s: asking for the physical axes does not put
    Table 1's ω_1 = 414 rad/s on it."""
    user = [replace(b, parameter="w") for b in branches]
    with _drawn(hbm.frf_figure(user, kind=style.SI, physical=True)) as fig:
        _assert_no_paper_units(fig)
        assert fig.axes[0].get_xlabel() == "forcing frequency w (SI units)"


def test_the_paper_frf_keeps_its_units_and_physical_axes(branches):
    with _drawn(hbm.frf_figure(branches, kind=style.SCALED, physical=True)) as fig:
        assert fig.axes[0].get_xlabel() == "forcing frequency $\\Omega$ (nondimensional)"
        assert any("rad/s" in c.get_xlabel() for c in _secondary(fig))


def test_a_stability_chart_without_names_or_units_says_so(stability):
    for keywords in ({}, {"kind": style.SI, "physical": True, "forcing_frequency": "w"}):
        with _drawn(hbm.stability_chart_figure(stability, **keywords)) as fig:
            _assert_no_paper_units(fig)
            want = ("forcing frequency w (SI units)" if keywords else "forcing frequency (units not recorded)")
            assert fig.axes[0].get_xlabel() == want
            assert fig.axes[0].get_ylabel().startswith("forcing amplitude (")
    paper = hbm.stability_chart_figure(stability, kind=style.SCALED, physical=True, forcing_frequency="Omega",
                                       forcing_amplitude="F")
    with _drawn(paper) as fig:
        assert fig.axes[0].get_xlabel() == "forcing frequency $\\Omega$ (nondimensional)"
        assert any("rad/s" in c.get_xlabel() for c in _secondary(fig))


def test_a_lyapunov_chart_of_a_user_model_gets_its_names_and_no_physical_axis(small_chart):
    from pysweep.charts.lyapunov_chart import ChartResult

    with _drawn(charts.lyapunov_chart_figure(small_chart)) as fig:  # the scaled model, physical axes not asked for
        assert not _secondary(fig)
        assert fig.axes[0].get_xlabel() == "forcing frequency $\\Omega$ (nondimensional)"  # its declared units
    ds = small_chart.dataset.copy()
    record = json.loads(ds.attrs["settings"])
    ds.attrs = {**ds.attrs, "settings": json.dumps({**record, "omega_name": "w", "parameter": "A"})}
    del ds.attrs["fmu_path"]
    user = ChartResult(ds, None, 1, 0, 0.0)
    for kind, unit in ((None, "units not recorded"), (style.SI, "SI units")):
        for fig in (charts.lyapunov_chart_figure(user, kind=kind, physical=True),
                    charts.study_charts_figure("k", {1.0: user}, kind=kind, physical=True)):
            with _drawn(fig):
                _assert_no_paper_units(fig, [ax.get_title() for ax in fig.axes])
                assert fig.axes[0].get_xlabel() == f"forcing frequency w ({unit})"
                assert fig.axes[0].get_ylabel() == f"forcing amplitude A ({unit})"


def test_time_domain_figures_draw_physical_axes_only_when_asked(bifurcation_results, phase_results):
    res, jumps = bifurcation_results
    for physical in (False, True):
        for fig in (timedomain.bifurcation_figure(res, jumps=jumps, physical=physical),
                    timedomain.phase_figure(phase_results, physical=physical)):
            with _drawn(fig):
                assert bool(_secondary(fig)) == physical
    with _drawn(timedomain.phase_figure(phase_results)) as fig:  # no coordinate given: the result's first state
        first = phase_results[0].state_names[0]
        assert fig.axes[0].get_xlabel() == style.label(first, style.SCALED)

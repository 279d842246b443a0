"""Every figure function: legend entries for every meaningful artist, units on every axis,
nothing clipped (tests/plots/figure_checks.py), on small real results; and the style's shared
choices (class colours, forward before backward, physical scales, density-aware markers)."""
import numpy as np
import pytest

from pysweep.plots import charts, hbm, style, timedomain
from tests.plots.figure_checks import problems


def _close(fig):
    style.pyplot().close(fig)


def test_bifurcation_figure(bifurcation_results):
    res, jumps = bifurcation_results
    fig = timedomain.bifurcation_figure(res, jumps=jumps, title="t")
    try:
        assert problems(fig) == []
        titles = [ax.get_title() for ax in fig.axes if ax.get_title()]
        assert titles[0].startswith("forward") and titles[1].startswith("backward")  # forward first
        labels = {t.get_text() for t in fig.legends[0].get_texts()}
        assert {"λ1", "λ2", "extrema (maxima and minima)"} <= labels
        assert any("jump" in lab for lab in labels), labels
        lyap_axes = [ax for ax in fig.axes if ax.get_yscale() == "symlog"]
        for ax in lyap_axes:  # every exponent inside the axis (none cut off at the bottom)
            lo, hi = ax.get_ylim()
            for ln in ax.lines:
                y = np.asarray(ln.get_ydata(), float)
                y = y[np.isfinite(y)]
                assert y.size == 0 or (y.min() >= lo and y.max() <= hi)
    finally:
        _close(fig)


def test_bifurcation_without_lyapunov_and_poincare(bifurcation_results, fmus):
    from pysweep.fmi.system import FMUSystem
    from pysweep.timedomain.sweep import bifurcation

    with FMUSystem(fmus["nondimensional"]) as system:
        system.set_parameters(Omega=1.6)
        res = bifurcation(system, np.linspace(0, 300, 6), "F", direction="forward", omega=1.6, n_transient=50,
                          n_periods=5)
    fig = timedomain.bifurcation_figure(res, show_poincare=True)
    try:
        assert problems(fig) == []
    finally:
        _close(fig)


def test_phase_figure(phase_results):
    fig = timedomain.phase_figure(phase_results, coordinate="xa", physical=True)  # the paper's figure
    try:
        assert problems(fig) == []
        assert any("(mm)" in c.get_xlabel() for ax in fig.axes for c in ax.child_axes)
    finally:
        _close(fig)


def test_lyapunov_chart_figure(small_chart):
    fig = charts.lyapunov_chart_figure(small_chart, title="t", physical=True)  # the paper's figure
    try:
        assert problems(fig) == []
        assert fig.axes[0].get_title().startswith("forward")
        texts = {t.get_text() for t in fig.legends[0].get_texts()}
        assert {"periodic", "quasi-periodic", "chaotic", "failed"} <= texts
        assert any("onset" in t for t in texts)
        assert any("rad/s" in c.get_xlabel() for c in fig.axes[0].child_axes)
    finally:
        _close(fig)


def test_undecided_cells_have_their_colours_legend_and_area_range(small_chart):
    """Cells undecided at the averaging budget (codes 3-5) get colours and legend entries of their
    own; the title and the study legend give the unsafe area as a range."""
    from pysweep.charts.lyapunov_chart import ChartResult

    ds = small_chart.dataset.copy(deep=True)
    codes = ds["classification"].values
    codes[1, 0, :3] = [3, 4, 5]
    chart = ChartResult(ds, None, 1, 0, 0.0)
    fig = charts.lyapunov_chart_figure(chart, title="t")
    try:
        assert problems(fig) == []
        texts = {t.get_text() for t in fig.legends[0].get_texts()}
        assert set(charts.UNDECIDED_LABELS.values()) <= texts
        lo, hi = chart.unsafe_area_range("backward")
        assert hi > lo and f"{lo:.4g}–{hi:.4g}" in fig.axes[1].get_title()
    finally:
        _close(fig)
    fig = charts.study_charts_figure("krnl2", {1.3e-8: chart})
    try:
        assert problems(fig) == []
        assert any("undecided" in t.get_text() for t in fig.legends[0].get_texts())
    finally:
        _close(fig)
    # a chart with every cell decided shows no undecided entry
    assert charts.undecided_patches(small_chart) == [] or np.isin(small_chart.dataset["classification"].values,
                                                                   (3, 4, 5)).any()


def test_study_charts_figure_draws_cells_not_diamonds(small_chart):
    fig = charts.study_charts_figure("krnl2", {1.3e-8: small_chart, 1.9e-8: small_chart})
    try:
        assert problems(fig) == []
        from matplotlib.collections import LineCollection

        outlines = [c for c in fig.axes[0].collections if isinstance(c, LineCollection)]
        for lc in outlines:  # cell edges only: every segment horizontal or vertical
            for seg in lc.get_segments():
                dx, dy = np.ptp(seg[:, 0]), np.ptp(seg[:, 1])
                assert dx == 0 or dy == 0
    finally:
        _close(fig)


@pytest.fixture(scope="module")
def frf(fmus):
    from pysweep.equations.modelfunctions import ModelFunctions
    from pysweep.hbm.frf import frf_analysis

    return frf_analysis(ModelFunctions.from_name("nondimensional"), F=100.0, omega_grid=np.linspace(1.2, 2.2, 7),
                        n_harmonics=1, compare_h1=False, fmu=fmus["nondimensional"], n_transient=100, n_periods=5)


def test_frf_figure(frf):
    fig = hbm.frf_figure(list(frf.branches), sweeps=frf.sweeps, kind=style.SCALED, physical=True)
    try:
        assert problems(fig) == []
        main = fig.axes[0]
        hbm_z = max(ln.get_zorder() for ln in main.lines if ln.get_label().startswith("HBM"))
        td_z = max(ln.get_zorder() for ln in main.lines if ln.get_label().startswith("time domain"))
        assert hbm_z > td_z  # the HBM line is drawn over the markers
    finally:
        _close(fig)


def test_stability_chart_figure():
    from pysweep.charts.stability_chart import stability_chart

    chart = stability_chart("nondimensional", F=np.linspace(0, 500, 12), Omega=np.linspace(1.4, 2.0, 8))
    fig = hbm.stability_chart_figure(chart, kind=style.SCALED, physical=True, forcing_frequency="Omega", forcing_amplitude="F")
    try:
        assert problems(fig) == []
        cbars = [ax for ax in fig.axes if getattr(ax, "_colorbar", None) is not None]
        left = cbars[0]._colorbar
        finite = chart.dominant[np.isfinite(chart.dominant)]
        assert left.norm.vmin <= finite.min() and left.norm.vmax >= finite.max()  # covers the data
        right = cbars[1]._colorbar
        assert right.norm.boundaries[-1] >= chart.n_solutions.max()  # up to the most coexisting
    finally:
        _close(fig)


def test_dimensional_model_labels_omega_in_rad_per_s(fmus):
    from pysweep.fmi.system import FMUSystem
    from pysweep.timedomain.sweep import sweep

    with FMUSystem(fmus["dimensional"]) as system:
        r = sweep(system, np.linspace(650.0, 750.0, 3), "omega", omega=None, n_transient=20, n_periods=3)
    fig = timedomain.bifurcation_figure({"forward": r})
    try:
        assert problems(fig) == []
        xl = fig.axes[0].get_xlabel()
        assert "\\omega" in xl and "rad/s" in xl and "Omega" not in xl
        assert "(m)" in fig.axes[0].get_ylabel()
    finally:
        _close(fig)


def test_the_units_come_from_the_model_or_the_caller_never_from_the_names(fmus):
    """A result whose model file is unknown is labelled without units and says that its forcing
    frequency is not recorded when it records neither the value nor the parameter's name; the
    caller (the application) may give the kind."""
    from dataclasses import replace

    from pysweep.fmi.system import FMUSystem
    from pysweep.timedomain.sweep import sweep

    with FMUSystem(fmus["nondimensional"]) as system:
        r = sweep(system, np.linspace(0.0, 100.0, 3), "F", n_transient=5, n_periods=3)
    assert style.model_kind(r) == style.SCALED and style.model_kind(r, style.SI) == style.SI
    old = replace(r, fmu_path=None, settings={k: v for k, v in r.settings.items() if k not in ("omega", "omega_name")})
    assert style.model_kind(old) is None
    fig = timedomain.bifurcation_figure({"forward": old})
    try:
        assert fig.axes[0].get_xlabel() == "F (units not recorded)"
        assert fig.axes[0].get_title().endswith("forcing frequency not recorded")
    finally:
        _close(fig)
    fig = timedomain.bifurcation_figure({"forward": old}, kind=style.SCALED)
    try:
        assert fig.axes[0].get_xlabel() == "forcing amplitude F (nondimensional)"
    finally:
        _close(fig)


def test_style_constants_and_markers():
    assert abs(style.OMEGA_1 - 414.16) < 0.05 and abs(style.X_0 - 5.72e-5) < 0.01e-5
    dense, sparse = style.density_marker(251 * 100, 251), style.density_marker(21 * 2, 21)
    assert dense["ms"] < sparse["ms"] and dense["alpha"] < sparse["alpha"]
    assert style.label("Omega", style.SCALED) == "forcing frequency $\\Omega$ (nondimensional)"
    assert style.label("omega", style.SI).endswith("(rad/s)")
    assert style.label("w", None) == "w (units not recorded)"  # no kind given and none known: no guess
    assert style.DIRECTIONS == ("forward", "backward")

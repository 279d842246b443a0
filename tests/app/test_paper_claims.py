"""The comparisons behind the paper's central claims (pysweep.app.paper_claims) and the absorber-free
chart they rest on.

Oracles: the model without the absorber integrated by SciPy from the equations written out by hand
(tests/oracles.py, absorber terms zero), the harmonic balance of that model (a second method), the
absorber model's own chart on the same grid (the test can fail), and small constructed charts whose
verdicts are worked out by hand."""
import math
from types import SimpleNamespace

import numpy as np
import pytest
import xarray as xr
from scipy.integrate import solve_ivp

from pysweep.app.paper_claims import (
    best_design,
    boundaries_agree,
    chart_class_names,
    lowest,
    onset_value,
    span_value,
    stable_means_periodic,
)
from pysweep.app.report.verdict import Value
from pysweep.charts.lyapunov_chart import ChartResult, lyapunov_chart
from pysweep.charts.stability_chart import stability_chart
from pysweep.equations.modelfunctions import ModelFunctions
from tests.oracles import NOMINAL, nvai_rhs

OMEGAS = (1.5, 1.64, 1.8, 1.95)
SMALL = dict(omegas=OMEGAS, F_values=np.linspace(0, 500, 11), n_transient=100, n_periods=20, n_lyapunov=100,
             workers=2)
BARE = dict(NOMINAL, zeta3=0.0, kr2=0.0, krnl2=0.0)  # the absorber's terms removed: yN stays at rest


def scipy_sweep_is_periodic(omega, F_values, n_transient=60, n_check=4):
    """Forward then backward sweep with state hand-off of the hand-written equations, DOP853; True
    per point where the stroboscopic states repeat every period to 1e-6 (relative)."""
    T = 2 * math.pi / omega
    y = np.zeros(6)
    out = []
    for F in list(F_values) + list(F_values[::-1]):
        p = dict(BARE, F=F, Omega=omega)
        sol = solve_ivp(lambda t, x: nvai_rhs(t, x, p), (0, (n_transient + n_check) * T), y, method="DOP853",
                        rtol=1e-9, atol=1e-9, t_eval=T * np.arange(n_transient, n_transient + n_check + 1))
        assert sol.success, sol.message
        pts = sol.y.T
        scale = max(np.abs(pts).max(), 1e-9)
        out.append(bool(np.abs(np.diff(pts, axis=0)).max() <= 1e-6 * scale))
        y = pts[-1]
    return out


@pytest.fixture(scope="module")
def bare_chart(fmus):
    return lyapunov_chart(fmus["no-absorber"], **SMALL)


def test_the_absorber_free_chart_has_no_unsafe_cell_where_independent_sweeps_find_none(fmus, bare_chart):
    assert bare_chart.success, bare_chart.message
    assert bare_chart.unsafe("forward").sum() == 0 and bare_chart.unsafe("backward").sum() == 0
    assert np.all(chart_class_names(bare_chart, "backward") == "periodic")
    # independent time domain: SciPy on the hand-written equations, both directions, at two columns
    # (F = 0 is left out: unforced and damped, the motion decays to rest rather than repeating)
    for omega in (1.64, 1.95):
        assert all(scipy_sweep_is_periodic(omega, np.linspace(100, 500, 5))), omega
    # a second method over the whole region: the harmonic balance (H = 3) of the same model predicts a
    # stable periodic solution on the forward-sweep path everywhere
    hbm = stability_chart(ModelFunctions.from_name("no-absorber"), F=np.linspace(0, 500, 101),
                          Omega=np.linspace(1.4, 2.0, 31), n_harmonics=3)
    assert hbm.success and np.nanmax(hbm.dominant) < 1 and hbm.no_stable_fraction == 0.0
    assert np.all(np.isnan(hbm.sweep_boundary))


def test_the_same_grid_with_the_absorber_has_unsafe_cells(fmus, bare_chart):
    """The test above can fail: with the absorber the same chart has quasi-periodic/chaotic cells."""
    nominal = lyapunov_chart(fmus["nondimensional"], **SMALL)
    assert nominal.unsafe("backward").sum() > 0 and np.nanmin(nominal.onset("backward")) <= 250
    assert bare_chart.unsafe_area("backward") < nominal.unsafe_area("backward")


def _chart(codes_fwd, F, omegas, meanings="failed periodic quasi-periodic chaotic", values="-1 0 1 2"):
    codes = np.array([codes_fwd, codes_fwd], np.int8)  # (direction, Omega, F)
    ds = xr.Dataset({"classification": (("direction", "Omega", "F"), codes,
                                        {"flag_values": values, "flag_meanings": meanings})},
                    coords={"direction": ["forward", "backward"], "Omega": np.asarray(omegas, float),
                            "F": np.asarray(F, float)})
    return ChartResult(ds, None, len(omegas), 0, 0.0)


def test_class_names_are_read_from_the_chart_table_including_an_undecided_class():
    from pysweep.charts.lyapunov_chart import CODES, FLAG_MEANINGS, FLAG_VALUES

    chart = _chart([[0, 1, 3, 4, 5, 2, -1]], [0, 10, 20, 30, 40, 50, 60], [1.5], meanings=FLAG_MEANINGS,
                   values=FLAG_VALUES)
    assert chart_class_names(chart, "forward").tolist() == [[CODES[c] for c in (0, 1, 3, 4, 5, 2, -1)]]
    assert CODES[3] == "undecided (quasi-periodic or chaotic)"
    # a table of other tokens is read as it is
    chart = _chart([[0, 1, 3]], [0, 10, 20], [1.5], meanings="failed periodic quasi-periodic chaotic "
                   "undecided-(quasi-periodic-or-chaotic)", values="-1 0 1 2 3")
    assert chart_class_names(chart, "forward").tolist() == [["periodic", "quasi-periodic",
                                                              "undecided-(quasi-periodic-or-chaotic)"]]


def test_periodic_where_stable_and_quasi_periodic_where_unstable():
    """Cells read against a constructed stability chart: stable below F = 250, unstable above."""
    F_st, om_st = np.linspace(0, 500, 101), np.linspace(1.4, 2.0, 13)
    dominant = np.where(F_st[:, None] < 250, 0.5, 1.5) * np.ones((1, len(om_st)))
    stab = SimpleNamespace(F=F_st, Omega=om_st, dominant=dominant)
    F = [0, 100, 200, 300, 400]
    good = _chart([[0, 0, 0, 1, 1]] * 3, F, [1.5, 1.7, 1.9])
    v, counts = stable_means_periodic(stab, good, tol=2e-3)
    assert v.outcome == "yes" and counts["stable periodic"] == 9 and counts["unstable quasi-periodic"] == 6
    bad = _chart([[0, 0, 0, 2, 1], [0, 0, 0, 1, 1], [0, 1, 0, 1, 1]], F, [1.5, 1.7, 1.9])
    v, counts = stable_means_periodic(stab, bad, tol=2e-3)
    assert v.outcome == "no" and counts["unstable chaotic"] == 1 and counts["stable not periodic"] == 1
    # where the forward-sweep solution is unstable but another coexisting one is stable, the sweep may
    # sit on that one: counted apart, not as a contradiction
    stab2 = SimpleNamespace(F=F_st, Omega=om_st, dominant=dominant, n_stable=(F_st[:, None] > 350) * np.ones((1, 13)))
    v, counts = stable_means_periodic(stab2, _chart([[0, 0, 0, 1, 0]], F, [1.5]), tol=2e-3)
    assert v.outcome == "yes" and counts["another solution stable"] == 1
    # a cell at the boundary (the stability changes within one grid step) is counted apart
    edge = _chart([[0, 0, 1, 1, 1]], [0, 100, 250, 300, 400], [1.5])
    v, counts = stable_means_periodic(stab, edge, tol=2e-3)
    assert v.outcome == "yes" and counts["at the boundary"] == 1


def test_boundaries_agree_within_the_grid_step():
    F, om = np.linspace(0, 500, 201), np.array([1.5, 1.6])
    dom = np.ones((201, 2)) * 0.5
    a = SimpleNamespace(F=F, Omega=om, sweep_boundary=np.array([200.0, np.nan]), dominant=dom)
    b = SimpleNamespace(F=F, Omega=om, sweep_boundary=np.array([201.0, np.nan]), dominant=dom)
    c = SimpleNamespace(F=F, Omega=om, sweep_boundary=np.array([209.0, np.nan]), dominant=dom)
    assert boundaries_agree(a, b, label_low="H = 1", label_high="H = 3")[0].outcome == "yes"
    v, numbers = boundaries_agree(a, c, label_low="H = 1", label_high="H = 3")
    assert v.outcome == "no" and numbers["max_boundary_difference_F"] == 9.0 and numbers["columns_apart"] == 1


def test_best_design_by_onset_then_area():
    on = [Value(298.0, 298.4, "298.4"), Value(185.1, 185.5, "185.5"), Value(195.3, 195.7, "195.7")]
    assert best_design(on, [20, 10, 55], ["a", "b", "c"]).outcome == "yes"  # later onset beats a smaller area
    tied = [Value(200.0, 200.4, "200.4"), Value(200.0, 200.4, "200.4")]
    assert best_design(tied, [5, 10], ["a", "b"]).outcome == "yes"  # onsets tied: the smaller area decides
    assert best_design(tied, [10, 5], ["a", "b"]).outcome == "no"
    assert best_design(tied, [5, 5], ["a", "b"]).outcome == "tie"
    assert best_design([on[1], on[0]], [10, 20], ["b", "a"]).outcome == "no"


def test_onset_and_span_values():
    assert onset_value(None, None, 50.0, 500.0).lo == 500.0  # safe: beyond the range
    t = {"refined": True, "before": 193.75, "after": 194.14, "unsafe_value": 194.14}
    v = onset_value(t, 200.0, 50.0, 500.0)
    assert (v.lo, v.hi) == (193.75, 194.14)
    assert (onset_value({"refined": False}, 200.0, 50.0, 500.0).lo, onset_value(None, 200.0, 50.0, 500.0).hi) == (150.0, 200.0)
    assert lowest([Value(190, 191, "191"), Value(185, 186, "186")]).text == "186"
    chart = _chart([[0, 0, 1, 1, 0], [0, 0, 0, 1, 1]], [0, 100, 200, 300, 400], [1.5, 1.6])
    span = span_value(chart, "forward", Value(150.0, 150.4, "150.4"))
    assert span.lo == 400 - 150.4 and math.isinf(span.hi)  # unsafe at the chart's top: open above


def test_fig5_chaotic_points_are_given_with_their_windows():
    """Fig. 5's "chaotic F range" hid the periodic windows inside it: they are listed."""
    from pysweep.app.paper import _chaotic_text, _windows

    F = np.arange(2400.0, 3401.0, 100.0)
    cls = np.array(["periodic", "periodic", "chaotic", "chaotic", "periodic", "quasi-periodic", "chaotic", "chaotic",
                    "chaotic", "periodic", "periodic"])
    w = _windows(F[::-1], cls[::-1])  # sweep order does not matter
    assert w["range"] == [2600.0, 3200.0] and w["chaotic_points"] == 5 and w["points"] == 7
    assert w["windows"] == [[2800.0, 2900.0, "periodic/quasi-periodic"]]
    assert _chaotic_text(w) == "5 of the 7 points in 2600–3200; not chaotic at 2800–2900 (periodic/quasi-periodic)"
    assert _windows(F, np.full(len(F), "periodic")) is None and _chaotic_text(None) == "none"


def test_a_cell_whose_class_is_undecided_is_counted_apart():
    """A cell undecided between quasi-periodic and chaotic (its λ1 ± U covers +tol after the budget)
    in the unstable region does not refute "quasi-periodic where unstable": it is undecided, and so
    is the verdict when nothing else differs; a decided chaotic cell there is a difference; an
    undecided class that excludes the stated one (quasi-periodic or chaotic where the chart is
    stable: certainly not periodic) is a difference too."""
    from pysweep.charts.lyapunov_chart import FLAG_MEANINGS, FLAG_VALUES

    F_st, om_st = np.linspace(0, 500, 101), np.linspace(1.4, 2.0, 13)
    stab = SimpleNamespace(F=F_st, Omega=om_st, dominant=np.where(F_st[:, None] < 250, 0.5, 1.5) * np.ones((1, 13)))

    def check(codes):
        return stable_means_periodic(stab, _chart([codes], [0, 100, 400], [1.5], meanings=FLAG_MEANINGS,
                                                  values=FLAG_VALUES), tol=2e-3)

    v, counts = check([0, 0, 3])
    assert v.outcome == "undecided" and counts["undecided"] == 1 and counts["stable periodic"] == 2
    assert check([0, 0, 2])[0].outcome == "no"  # decided: chaotic where quasi-periodic is stated
    v, counts = check([0, 4, 1])  # periodic or quasi-periodic where periodic is stated
    assert v.outcome == "undecided" and counts["undecided"] == 1
    assert check([0, 3, 1])[0].outcome == "no"



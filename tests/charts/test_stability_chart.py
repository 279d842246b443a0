"""The vectorised F–Ω chart against per-point computations (the comparison with time-domain
forward sweeps is in test_stability_boundary_timedomain.py)."""
import json

import numpy as np
import pytest

from pysweep.charts.column_analysis import analyse_column
from pysweep.charts.stability_chart import stability_chart
from pysweep.hbm.floquet import floquet_monodromy
from pysweep.hbm.frf import force_response, start_from_rest
from pysweep.hbm.residual import HBMProblem

OMEGAS = np.array([1.45, 1.7, 1.95])


@pytest.fixture(scope="module")
def chart(nvai_functions):
    return stability_chart(nvai_functions, F=np.linspace(0, 500, 201), Omega=OMEGAS, n_harmonics=1)


def test_chart_dominant_equals_per_point_dop853(nvai_functions, chart):
    prob = HBMProblem(nvai_functions, 1)
    err = 0.0
    for j, W in enumerate(OMEGAS):
        for i in (0, 20, 40, 60):
            p = nvai_functions.parameter_vector(dict(F=chart.F[i], Omega=W))
            s = start_from_rest(prob, p)
            ref = abs(floquet_monodromy(prob, s.X.reshape(-1), p, method="dop853").dominant)
            err = max(err, abs(chart.dominant[i, j] - ref))
    print("chart |mu_dom| vs per-point DOP853 monodromy:", err)
    assert err < 5e-4  # measured 1.6e-4 (RK4, 48 steps); 6e-4 when |mu_dom| was interpolated linearly
    assert chart.n_harmonics == 1 and chart.success


def test_chart_boundary_equals_single_branch(nvai_functions, chart):
    """The boundaries of the batched chart = those of a single force-response branch (scalar
    pseudo-arclength continuation with located folds, RK4 n_steps=200, steps 5× smaller): the
    first stability change, and the forward-sweep path's first loss (``analyse_column`` on the
    scalar branch)."""
    for j, W in enumerate(OMEGAS):
        b = force_response(nvai_functions, Omega=W, F_range=(0, 500), n_steps=200, h_max=0.01)
        first = b.bifurcations[0][2] if b.bifurcations else np.nan
        if b.bifurcations and b.bifurcations[0][1] == "fold":
            first = b.folds[0][0]  # located fold (1e-12)
        arc = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(b.X.reshape(len(b.values), -1) / 100,
                                                                    axis=0), axis=1))])
        path = analyse_column(b.values, b.multipliers, arc, chart.F)
        print(f"Omega={W}: boundary chart {chart.boundary[j]:.3f} / scalar {first:.3f}; sweep boundary "
              f"chart {chart.sweep_boundary[j]:.3f} / scalar {path.sweep_boundary:.3f}")
        assert abs(chart.boundary[j] - first) < 0.1  # measured ≤ 0.03 (grid spacing 2.5)
        assert abs(chart.sweep_boundary[j] - path.sweep_boundary) < 0.1
        assert chart.sweep_bifurcation[j] == path.sweep_bifurcation


def test_counts_are_consistent(chart):
    assert np.all(chart.n_stable <= chart.n_solutions)
    assert np.all(chart.n_solutions[0] == 1)  # at F = 0 only the rest state
    assert np.all(chart.n_solutions % 2 == 1)  # a branch from F = 0 to beyond max F crosses an odd number of times


def test_hill_option_converges_to_the_monodromy_chart(nvai_functions):
    """``stability="hill"``: at H = 5 the boundaries equal the monodromy chart's (measured ≤ 0.01
    in F); at H = 1 Hill's method misses the Neimark–Sacker loss entirely (|μ_dom| = 0.55 at
    Ω = 1.45, F = 210 against 1.058 converged), so the paper's H = 1 needs the monodromy."""
    W = np.array([1.45, 1.6, 1.7, 1.95])
    F = np.linspace(0, 500, 201)
    for H, tol in ((5, 0.05),):
        mono = stability_chart(nvai_functions, F=F, Omega=W, n_harmonics=H)
        hill = stability_chart(nvai_functions, F=F, Omega=W, n_harmonics=H, stability="hill")
        print(f"H={H}: sweep boundary monodromy {np.round(mono.sweep_boundary, 3)}, Hill {np.round(hill.sweep_boundary, 3)}")
        assert np.array_equal(mono.sweep_bifurcation, hill.sweep_bifurcation)
        assert np.max(np.abs(mono.sweep_boundary - hill.sweep_boundary)) < tol
        assert np.max(np.abs(mono.boundary - hill.boundary)) < tol
        assert json.loads(hill.to_dataset().attrs["settings"])["stability"] == "hill"
    h1 = stability_chart(nvai_functions, F=F, Omega=W[:1], n_harmonics=1, stability="hill")
    assert np.isnan(h1.sweep_boundary[0]) and h1.boundary[0] > 300  # only the fold at F = 312


def test_the_grids_are_the_callers_not_the_librarys(nvai_functions):
    from pysweep.errors import InputError

    with pytest.raises(InputError, match="needs its grids"):
        stability_chart(nvai_functions, Omega=OMEGAS)
    with pytest.raises(InputError, match="needs its grids"):
        stability_chart(nvai_functions, F=np.linspace(0, 500, 11))

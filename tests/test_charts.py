"""Lyapunov charts: the Floquet shortcut at verified periodic points gives the same classes as
twin runs everywhere (a second method: Floquet exponents vs Lyapunov exponents)."""
import numpy as np

from pysweep.lyapunov_chart import lyapunov_chart

GRID = dict(omegas=np.linspace(1.45, 1.95, 3), F_values=np.linspace(100, 400, 7), n_transient=150, n_periods=20,
            n_lyapunov=300, workers=2)


def test_floquet_shortcut_matches_twin_runs(fmus):
    fast = lyapunov_chart(fmus["nondimensional"], **GRID, lyapunov_method="floquet")
    slow = lyapunov_chart(fmus["nondimensional"], **GRID, lyapunov_method="twin")
    cf, cs = fast.dataset["classification"].values, slow.dataset["classification"].values
    print("classes", cf.tolist(), "times", fast.wall_time, slow.wall_time)
    np.testing.assert_array_equal(cf, cs)
    periodic = cf == 0
    assert periodic.sum() >= 10 and (~periodic).sum() >= 3  # both methods really exercised
    lf, ls = fast.dataset["lambda_max"].values, slow.dataset["lambda_max"].values
    # twin runs converge to the Floquet exponent of a periodic orbit: after 300 periods the finite-time
    # error is largest near a bifurcation, where the orbit is weakly attracting
    diff = np.abs(lf[periodic] - ls[periodic])
    print("lambda_1 Floquet - twin: median", np.median(diff), "max", diff.max())
    assert np.median(diff) < 1e-3 and diff.max() < 5e-3
    np.testing.assert_array_equal(lf[~periodic], ls[~periodic])  # the same twin runs off the orbits

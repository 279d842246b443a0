"""Small real results (a few seconds each) that the figure tests draw."""
import numpy as np
import pytest

from pysweep.fmi.system import FMUSystem


@pytest.fixture(scope="session")
def bifurcation_results(fmus):
    from pysweep.timedomain.jumps import sweep_jumps
    from pysweep.timedomain.sweep import bifurcation

    with FMUSystem(fmus["nondimensional"]) as system:
        system.set_parameters(Omega=1.6903)
        res = bifurcation(system, np.linspace(0, 500, 21), "F", direction="both", omega=1.6903, n_transient=100,
                          n_periods=10, lyapunov={"n_periods": 60, "n_exponents": 2})
    return res, {d: sweep_jumps(r) for d, r in res.items()}


@pytest.fixture(scope="session")
def phase_results(fmus):
    from pysweep.timedomain.sweep import phase_portrait

    out = []
    with FMUSystem(fmus["nondimensional"]) as system:
        for F in (100.0, 300.0):
            system.set_parameters(Omega=1.6903, F=F)
            out.append(phase_portrait(system, F, 1.6903, n_approach=6, n_transient=100, n_periods=60,
                                      lyapunov={"n_periods": 60, "n_exponents": 2}))
    return out


@pytest.fixture(scope="session")
def small_chart(fmus):
    from pysweep.charts.lyapunov_chart import lyapunov_chart

    c = lyapunov_chart(fmus["nondimensional"], omegas=np.linspace(1.5, 1.9, 3), F_values=np.linspace(100, 400, 4),
                       n_transient=60, n_periods=10, n_lyapunov=60, workers=1)
    assert c.success, c.message
    return c

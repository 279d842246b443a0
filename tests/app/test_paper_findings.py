"""The paper's qualitative findings (Secs. 4.3 and 5), each as a test on a coarse grid.

Grid: 7 Ω in [1.4, 2] × 11 F in [0, 500], 100 transient + 20 recorded periods and 100 Lyapunov
periods per point, both sweep directions (the full-resolution numbers are in the paper report).
"""
import numpy as np
import pytest

from pysweep.charts.lyapunov_chart import lyapunov_chart

COARSE = dict(omegas=np.linspace(1.4, 2.0, 7), F_values=np.linspace(0, 500, 11), n_transient=100, n_periods=20,
              n_lyapunov=100, workers=2)


@pytest.fixture(scope="module")
def charts(fmus):
    cache = {}

    def chart(**parameters):
        key = tuple(sorted(parameters.items()))
        if key not in cache:
            cache[key] = lyapunov_chart(fmus["nondimensional"], parameters=parameters, **COARSE)
            assert cache[key].success, cache[key].message
        return cache[key]

    return chart


def test_backward_sweep_finds_onset_at_lower_or_equal_F(charts):
    """Fig. 7: 'the Lyapunov chart in backward sweep detects the onset ... earlier (with regards to F)'."""
    c = charts()
    back, fwd = c.onset("backward"), c.onset("forward")
    print("onset F backward", back, "forward", fwd)
    assert np.isfinite(fwd).any(), "the nominal system has an unsafe region"
    for b, f in zip(back, fwd):
        if np.isfinite(f):
            assert np.isfinite(b) and b <= f


@pytest.mark.parametrize("name, values, nominal", [
    ("krnl2", (1.3e-8, 1.9e-8, 2.7e-8), 1.9e-8),
    ("zeta3", (0.006, 0.0083, 0.014), 0.0083),
    ("alpha", (13.3, 17.5, 22.2), 17.5),
])
def test_unsafe_area_is_largest_at_the_nominal_value(charts, name, values, nominal):
    """Figs. 8-10 (i): the backward unsafe area peaks at the paper's critical value."""
    areas = {v: charts(**{name: v}).unsafe_area("backward") for v in values}
    print(name, areas)
    assert max(areas, key=areas.get) == nominal
    assert areas[nominal] > 1.5 * max(a for v, a in areas.items() if v != nominal)


def test_alpha_22_2_shows_a_single_jump_at_omega_1_6(fmus):
    """Fig. 10 (iv): 'at α = 22.2, only one location now exists where there is a significant jump
    to high amplitude motion' (forward sweep in F at Ω = 1.6), while α = 17.5 has two."""
    from pysweep.fmi.system import FMUSystem
    from pysweep.timedomain.jumps import sweep_jumps
    from pysweep.timedomain.sweep import sweep

    grid = np.linspace(0, 500, 101)
    found = {}
    with FMUSystem(fmus["nondimensional"]) as system:
        for alpha in (17.5, 22.2):
            system.set_parameters(alpha=alpha, Omega=1.6)
            r = sweep(system, grid, "F", omega=1.6, n_transient=150, n_periods=20)
            found[alpha] = sweep_jumps(r)
    print({a: (j.first, j.second) for a, j in found.items()})
    assert found[22.2].first is not None and found[22.2].second is None
    assert found[17.5].first is not None and found[17.5].second is not None

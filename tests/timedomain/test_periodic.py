"""Settled transients (``periodic.settled_period``, ``periodic.settle``): the rule against its
definition, the settling time of a damped linear oscillator against its analytic solution, and
the sweeps that use it (same results as the full transient where the motion settles, the full
transient where it does not, bad input)."""
import math

import numpy as np
import pytest

from pysweep.charts.lyapunov_chart import lyapunov_chart
from pysweep.errors import InputError
from pysweep.fmi.system import FMUSystem
from pysweep.timedomain.periodic import SETTLE_CHUNK, periodicity_gap, settle, settled_period
from pysweep.timedomain.sweep import bifurcation, sweep


def _by_definition(points, max_period, rtol, scale=0.0):
    """The rule as its docstring states it, one k at a time."""
    p = np.asarray(points, float)
    n = len(p) - 1
    for k in range(1, max_period + 1):
        if 3 * k > n:
            break
        w = p[n - 3 * k:]
        bound = rtol * max(np.max(np.abs(w)), scale)
        if all(np.max(np.abs(w[j] - w[j - k])) <= bound for j in range(k, 3 * k + 1)):
            return k
    return 0


def test_settled_period_follows_its_definition():
    rng = np.random.default_rng(7)
    found = set()
    for _ in range(2000):
        n, k0 = int(rng.integers(1, 70)), int(rng.integers(1, 7))
        orbit = rng.normal(size=(k0, 4))
        p = np.array([orbit[j % k0] for j in range(n)])
        noisy = np.arange(n)[:, None] < rng.integers(0, n + 1)  # a decaying start: noise on the first points
        p = p + noisy * rng.normal(size=p.shape) * 10.0 ** rng.uniform(-12, -6)
        scale = float(rng.choice([0.0, 1.0, 1e3]))
        for max_period in (1, 3, 16):
            k = settled_period(p, max_period=max_period, rtol=1e-9, scale=scale)
            assert k == _by_definition(p, max_period, 1e-9, scale)
            found.add(k)
    assert {0, 1, 2, 3}.issubset(found)  # the cases are not all trivial


def test_settled_period_needs_every_phase_twice():
    orbit = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0]])
    p = np.array([orbit[j % 3] for j in range(9)])  # 9 points: P_0..P_8, 3k + 1 = 10 needed for k = 3
    assert settled_period(p) == 0
    assert settled_period(np.vstack([p, orbit[0]])) == 3
    assert settled_period(np.zeros((4, 2))) == 1  # at rest
    assert settled_period(np.ones((3, 2))) == 0  # too short for any k
    drift = np.linspace(0, 1e-6, 30)[:, None] * np.ones((30, 2)) + 1.0
    assert settled_period(drift, rtol=1e-9) == 0 and settled_period(drift, rtol=1e-6) == 1


def _linear_strobe(n, F, omega, m=1.0, c=0.2, k=4.0, x0=1.0, v0=0.0):
    """Stroboscopic states x(jT), v(jT) of m x'' + c x' + k x = F cos(ωt), x(0) = x0, v(0) = v0."""
    a = F / math.hypot(k - m * omega**2, c * omega)
    phi = math.atan2(c * omega, k - m * omega**2)
    zeta_w, wd = c / (2 * m), math.sqrt(k / m - (c / (2 * m)) ** 2)
    xh0, vh0 = x0 - a * math.cos(-phi), v0 + a * omega * math.sin(-phi)  # homogeneous part at t = 0
    A, B = xh0, (vh0 + zeta_w * xh0) / wd
    t = 2 * math.pi / omega * np.arange(n + 1)
    e = np.exp(-zeta_w * t)
    x = a * np.cos(omega * t - phi) + e * (A * np.cos(wd * t) + B * np.sin(wd * t))
    v = (-a * omega * np.sin(omega * t - phi) - zeta_w * e * (A * np.cos(wd * t) + B * np.sin(wd * t))
         + e * wd * (-A * np.sin(wd * t) + B * np.cos(wd * t)))
    return np.column_stack([x, v])


def test_settle_time_of_a_linear_oscillator_matches_the_analytic_decay(fmus):
    omega, F, rtol = 1.5, 1.0, 1e-9
    exact = _linear_strobe(300, F, omega)
    n_exact = next(n for n in range(3, 301) if settled_period(exact[: n + 1], max_period=16, rtol=rtol))
    assert 30 < n_exact < 120  # the decay e^{-0.1 t}: about 50 periods to 1e-9
    with FMUSystem(fmus["linear"], tolerance=1e-10) as s:
        s.set_parameters(F=F, omega=omega)
        s.reinit(None, 0.0)
        n, settled = settle(s, 300, 2 * math.pi / omega, rtol=rtol)
        assert settled
        # detected at the end of the recording call after the first period that passes
        assert n_exact - 1 <= n <= n_exact + SETTLE_CHUNK
        assert s.t == pytest.approx(n * 2 * math.pi / omega, rel=1e-15)
        np.testing.assert_allclose(s.state, exact[n], rtol=0, atol=1e-8)
        s.reinit(None, 0.0)  # a motion that needs more than n_max periods runs all of them
        assert settle(s, 20, 2 * math.pi / omega, rtol=rtol) == (20, False)
        assert s.t == pytest.approx(20 * 2 * math.pi / omega, rel=1e-15)
        np.testing.assert_allclose(s.state, exact[20], rtol=0, atol=1e-8)
        with pytest.raises(InputError, match="rtol"):
            settle(s, 20, 2 * math.pi / omega, rtol=0)


def test_a_decay_to_rest_settles_against_the_start_state_scale(fmus):
    omega, rtol = 1.5, 1e-9
    exact = _linear_strobe(300, 0.0, omega)  # F = 0: x(0) = 1 decays to rest like e^{-0.1 t}
    # relative to the points alone a decay never repeats; with the start state's size as the floor it does
    assert not any(settled_period(exact[: n + 1], rtol=rtol) for n in range(3, 301))
    n_exact = next(n for n in range(3, 301) if settled_period(exact[: n + 1], rtol=rtol, scale=1.0))
    with FMUSystem(fmus["linear"], tolerance=1e-10) as s:
        s.set_parameters(F=0.0, omega=omega)
        s.reinit(None, 0.0)
        n, settled = settle(s, 300, 2 * math.pi / omega, rtol=rtol)
        assert settled and n_exact - 1 <= n <= n_exact + SETTLE_CHUNK and n < 150


class _Stuck:
    """A system whose state stops dead after a few periods (dry friction, a stop): the gap is exactly
    0 before the whole window repeats."""

    n_states, t = 2, 0.0

    def __init__(self, stop):
        self.stop = stop

    @property
    def state(self):
        return self._at(self.t)

    def _at(self, t):
        k = int(round(t))
        return np.array([0.0, 0.0]) if k >= self.stop else np.array([0.5 ** k, (-0.5) ** k])

    def record(self, times, out):
        for i, t in enumerate(times):
            out[i, :2] = self._at(t)
        self.t = float(times[-1])

    def advance_to(self, t, max_step=None):
        self.t = float(t)


@pytest.mark.parametrize("stop", [14, 15, 30, 31])
def test_a_state_that_stops_dead_settles_without_error(stop):
    n, settled = settle(_Stuck(stop), 300, 1.0, rtol=1e-9)
    assert settled and n <= stop + 2 * SETTLE_CHUNK


def test_bad_transient_rtol_values():
    from pysweep.timedomain.periodic import check_transient_rtol

    assert check_transient_rtol(None) == 0.0 and check_transient_rtol(np.int64(0)) == 0.0
    assert check_transient_rtol(np.float32(1e-9)) == pytest.approx(1e-9)
    for bad in (2.0, 1e-2, -1e-12, float("nan"), "1e-9", True, [1e-9]):
        with pytest.raises(InputError, match="transient_rtol"):
            check_transient_rtol(bad)


def test_settled_sweep_equals_the_full_transient_where_it_settles(nvai):
    F = np.linspace(50, 200, 6)  # period 1 below the first jump at Ω = 1.6903
    kw = dict(omega=1.6903, n_transient=300, n_periods=20)
    full = sweep(nvai, F, transient_rtol=0, **kw)
    fast = sweep(nvai, F, **kw)
    assert (full.transient_periods == 300).all()
    assert (fast.transient_periods < 150).all() and (fast.period == 1).all()
    assert fast.settings["transient_rtol"] == 1e-9 and full.settings["transient_rtol"] == 0
    scale = np.abs(full.poincare).max()
    np.testing.assert_allclose(fast.poincare, full.poincare, rtol=0, atol=1e-8 * scale)
    np.testing.assert_allclose(fast.amplitude, full.amplitude, rtol=1e-8)
    np.testing.assert_allclose(fast.multiplier, full.multiplier, rtol=1e-6)
    np.testing.assert_array_equal(fast.period, full.period)


def test_motion_that_does_not_settle_runs_the_whole_transient(nvai):
    # F = 300 at Ω = 1.6903 is quasi-periodic (a torus after the first jump; the paper's Fig. 6)
    start = sweep(nvai, np.linspace(200, 290, 4), omega=1.6903, n_transient=120, n_periods=5).end_state
    kw = dict(omega=1.6903, n_transient=120, n_periods=10, initial_state=start)
    fast, full = sweep(nvai, [300.0], **kw), sweep(nvai, [300.0], transient_rtol=0, **kw)
    assert fast.transient_periods.tolist() == full.transient_periods.tolist() == [120]
    assert fast.period[0] == full.period[0] == 0
    # the same torus: the first periods were stepped one by one, so not bit for bit
    np.testing.assert_allclose(fast.amplitude, full.amplitude, rtol=1e-5)


def test_settle_gives_up_early_on_a_torus(nvai, monkeypatch):
    start = sweep(nvai, np.linspace(200, 290, 4), omega=1.6903, n_transient=120, n_periods=5).end_state
    nvai.set_parameters(F=300.0)
    nvai.reinit(start, 0.0)
    recorded = []
    record = nvai.record
    monkeypatch.setattr(nvai, "record", lambda times, out: (recorded.append(len(times)), record(times, out))[1])
    T = 2 * math.pi / 1.6903
    assert settle(nvai, 300, T) == (300, False)
    assert sum(recorded) <= 3 * SETTLE_CHUNK  # judged within a few calls; the rest in one step
    assert nvai.t == pytest.approx(300 * T, rel=1e-14)


def test_periodicity_gap():
    orbit = np.array([[1.0, 2.0], [-1.0, 0.5]])
    p = np.array([orbit[j % 2] for j in range(6)])
    assert periodicity_gap(p) == 0.0 and periodicity_gap(p[:1]) == float("inf")
    q = p.copy()
    q[-1] += 1e-6
    assert periodicity_gap(q) == pytest.approx(1e-6 / 2.0, rel=1e-6)
    assert periodicity_gap(q, max_period=1) == pytest.approx(2.0 / 2.0, rel=1e-6)


def test_transient_periods_round_trip_through_the_dataset(nvai):
    from pysweep.timedomain.sweep import sweeps_from_dataset, sweeps_to_dataset

    res = {"forward": sweep(nvai, [60.0, 80.0], omega=1.6903, n_transient=200, n_periods=5)}
    back = sweeps_from_dataset(sweeps_to_dataset(res))["forward"]
    np.testing.assert_array_equal(back.transient_periods, res["forward"].transient_periods)


@pytest.mark.parametrize("bad", [-1.0, float("nan"), float("inf"), "1e-9", True, 0.5])
def test_bad_transient_rtol_is_one_input_error(nvai, bad):
    with pytest.raises(InputError, match="transient_rtol"):
        sweep(nvai, [10.0], omega=1.6903, n_transient=5, n_periods=2, transient_rtol=bad)


def test_bad_hyperchaos_setting_is_refused_before_any_point(nvai):
    for workers in (1, 2):
        with pytest.raises(InputError, match="hyperchaos"):
            bifurcation(nvai, [10.0, 20.0], omega=1.6903, n_transient=5, n_periods=2, workers=workers,
                        lyapunov={"method": "variational", "hyperchaos": "no", "n_periods": 10})


@pytest.mark.parametrize("bad", [-1.0, float("nan"), "x", 2.0])
def test_bad_transient_rtol_of_a_chart_is_refused_before_any_work(fmus, bad, tmp_path):
    for kw in (dict(transient_rtol=bad), dict(extra_sweep={"transient_rtol": bad})):
        with pytest.raises(InputError, match="transient_rtol"):
            lyapunov_chart(fmus["nondimensional"], omegas=[1.6], F_values=[10.0], n_transient=5, n_periods=2,
                           n_lyapunov=10, store=tmp_path / "c.zarr", **kw)
        assert not (tmp_path / "c.zarr").exists()

"""Extrema refinement: exact on polynomials, accurate on harmonics, and on the linear oscillator's
FMU the recorded amplitude equals the analytic steady-state amplitude."""
import numpy as np
import pytest

from pysweep.errors import InputError
from pysweep.fmi.system import FMUSystem
from pysweep.timedomain.periodic import periodic_orbit
from pysweep.timedomain.sampling import find_extrema, hermite_coefficients, period_of, spread_of, stroboscopic
from pysweep.timedomain.sweep import sweep
from tests.oracles import linear_free_response


def test_quintic_hermite_reproduces_a_quintic():
    p = np.polynomial.Polynomial([0.3, -1.0, 0.5, 2.0, -0.7, 0.25])
    t0, h = 0.4, 0.9
    dp, ddp = p.deriv(), p.deriv(2)
    c = hermite_coefficients(p(t0), p(t0 + h), dp(t0), dp(t0 + h), ddp(t0), ddp(t0 + h), h)
    s = np.linspace(0, 1, 7)
    val = sum(c[i] * s**i for i in range(6))
    np.testing.assert_allclose(val, p(t0 + s * h), rtol=0, atol=1e-13)


@pytest.mark.parametrize("m, bound", [(8, 2e-5), (16, 2e-7), (32, 5e-9)])
def test_extrema_of_a_sine_between_samples(m, bound):
    w, phase = 1.3, 0.37
    t = np.arange(0, 20 * m + 1) * (2 * np.pi / w / m)
    q, v, a = np.sin(w * t + phase), w * np.cos(w * t + phase), -w * w * np.sin(w * t + phase)
    te, qe, kind = find_extrema(t, q, v, a)
    assert len(qe) == 40
    np.testing.assert_allclose(np.abs(qe), 1.0, atol=bound)
    # times of the maxima: w t + phase = pi/2 + 2 pi k
    tmax = te[kind > 0]
    k = np.round((w * tmax + phase - np.pi / 2) / (2 * np.pi))
    np.testing.assert_allclose(w * tmax + phase, np.pi / 2 + 2 * np.pi * k, atol=1e-2 / m)
    # the nearest sample is far worse: the refinement matters
    nearest = np.array([np.max(np.abs(q[np.abs(t - te_i) <= np.pi / w / m])) for te_i in te])
    assert np.max(1 - nearest) > 100 * bound


def test_cubic_fallback_without_acceleration():
    t = np.linspace(0, 2 * np.pi, 33)
    _, qe, kind = find_extrema(t, np.cos(t), -np.sin(t))
    assert list(kind) == [-1]  # the maximum at t = 0 is at the first sample (v = 0, not a change)
    assert abs(qe[0] + 1) < 1e-5


def test_period_detection():
    x = np.array([[1.0, 2.0], [3.0, 1.0]] * 10)
    assert period_of(x) == 2
    assert period_of(np.ones((10, 2))) == 1
    assert period_of(np.random.default_rng(0).normal(size=(50, 2))) == 0
    np.testing.assert_array_equal(stroboscopic(np.arange(12), 4), [3, 7, 11])
    assert spread_of(x, 2) == 0.0 and spread_of(x, 1) == pytest.approx(2 / 3)


def test_period_absolute_floor_counts_rest_as_periodic():
    """A free vibration dying out: its stroboscopic points shrink together, so the relative test
    never calls it periodic; the absolute floor does, and only below the floor."""
    k = np.arange(40)[:, None]
    pts = 1e-20 * 0.6**k * np.hstack([np.cos(1.1 * k), np.sin(1.1 * k)])  # a decaying spiral
    assert period_of(pts) == 0  # relative: every step is O(1) of the points' own scale
    assert period_of(pts, atol=1e-12) == 1  # spread 2e-20 << 1e-12
    spread = np.max(np.abs(np.diff(pts, axis=0)))
    assert period_of(pts, atol=0.5 * spread) == 0 and period_of(pts, atol=spread) == 1
    with pytest.raises(InputError, match="atol"):
        period_of(pts, atol=-1.0)


def test_linear_oscillator_amplitude_equals_analytic(fmus):
    """x'' + 0.2 x' + 4 x = F cos(1.5 t): A = F / sqrt((k - m w^2)^2 + (c w)^2), to 1e-6 relative
    with the default sampling (16 per period)."""
    m, c, k, w = 1.0, 0.2, 4.0, 1.5
    s = FMUSystem(fmus["linear"], parameters=dict(m=m, c=c, k=k, omega=w))
    F = np.array([0.5, 1.0, 2.0])
    r = sweep(s, F, "F", n_transient=300, n_periods=20, coordinates=["x", "v"])
    assert r.success and r.done.all()
    A = F / np.hypot(k - m * w * w, c * w)
    for i in range(3):
        mx, mn = r.maxima[i, 0, : r.n_maxima[i, 0]], r.minima[i, 0, : r.n_minima[i, 0]]
        assert len(mx) == 20 and len(mn) == 20
        np.testing.assert_allclose(mx, A[i], rtol=1e-6)
        np.testing.assert_allclose(mn, -A[i], rtol=1e-6)
        np.testing.assert_allclose(r.amplitude[i, 0], A[i], rtol=1e-6)
        # the velocity has no "velocity state" (no acceleration of it): cubic Hermite, O(h^4)
        np.testing.assert_allclose(r.amplitude[i, 1], A[i] * w, rtol=1e-4)
    assert (r.period == 1).all()
    print("max relative amplitude error", np.max(np.abs(r.amplitude[:, 0] / A - 1)))
    s.close()


def test_free_decay_at_F0_is_periodic_with_the_analytic_multiplier(fmus):
    """x'' + 0.2 x' + 4 x = F cos(1.5 t), swept F = 0.5 -> 0: the F = 0 point is the free decay
    from the forced orbit (oracle: the analytic free response from the hand-off state), i.e. rest:
    period 1 with the floor, 0 without it. The stroboscopic map of a linear system has the Floquet
    multipliers exp(λT), |μ| = exp(-c/(2m)·T), at every F."""
    c, k, w = 0.2, 4.0, 1.5
    T = 2 * np.pi / w
    s = FMUSystem(fmus["linear"], parameters=dict(m=1.0, c=c, k=k, omega=w))
    r = sweep(s, [0.5, 0.0], "F", n_transient=300, n_periods=20)
    x0, v0 = r.final_state[0]
    t = 300 * T + T * np.arange(1, 21)
    ref = linear_free_response(t, 1.0, c, k, x0, v0)
    # the FMU's error bound is absolute at its tolerance (1e-8): a decayed motion is integration
    # noise of that size, not the exact 1e-56; the floor (1e-6 x the hand-off state, 0.55) covers it
    err = np.max(np.abs(r.poincare[1, :, 0] - ref))
    print("F = 0: max |x_k - analytic|", err, "analytic max", np.abs(ref).max())
    assert err < 1e-7 and np.abs(ref).max() < 1e-50
    np.testing.assert_array_equal(r.period, [1, 1])
    mu = np.exp(-c / 2 * T)
    print("linear |mu|", r.multiplier, "analytic", mu)
    # on the orbit (amplitude 0.55) to 1e-6; at rest the difference steps sit at their floor
    # h_min = 1e4 x tolerance and carry the FMU's absolute error ~tolerance/h: measured 1.7e-4
    assert abs(r.multiplier[0] / mu - 1) < 2e-6 and abs(r.multiplier[1] / mu - 1) < 3e-4
    # without the floor (and without the Floquet check) rest is "not periodic": the old behaviour
    r0 = sweep(s, [0.5, 0.0], "F", n_transient=300, n_periods=20, period_atol=0.0, period_check="direct")
    np.testing.assert_array_equal(r0.period, [1, 0])
    # shooting from a point off the orbit finds it: A cos(w t - phi) at t = 0
    s.set_parameters(F=1.0)
    o = periodic_orbit(s, [0.0, 0.0], T)
    A, phi = 1.0 / np.hypot(k - w * w, c * w), np.arctan2(c * w, k - w * w)
    assert o.converged and o.stable and o.iterations <= 3
    np.testing.assert_allclose(o.state, [A * np.cos(-phi), -A * w * np.sin(-phi)], rtol=1e-6)
    with pytest.raises(InputError, match="period"):
        periodic_orbit(s, [0.0, 0.0], -1.0)
    with pytest.raises(InputError, match="shape"):
        periodic_orbit(s, [0.0, 0.0, 0.0], T)
    s.close()

"""Extrema refinement: exact on polynomials, accurate on harmonics, and on the linear oscillator's
FMU the recorded amplitude equals the analytic steady-state amplitude."""
import numpy as np
import pytest

from pysweep.sampling import find_extrema, hermite_coefficients, period_of, stroboscopic
from pysweep.system import FMUSystem
from pysweep.sweep import sweep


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

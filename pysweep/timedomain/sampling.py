"""Extrema (refined between samples) and stroboscopic Poincaré samples of a recorded trajectory.

Sampling design: a recording is ``samples_per_period`` (m) communication points per forcing period
T (one ``doStep`` + one ``getReal`` of ``[x, dx/dt]`` each, written into a preallocated array), so
the per-period Python work is m C calls. Every m-th sample is a stroboscopic point (t = k·T).
Extrema of a coordinate q are where its velocity v = dq/dt changes sign between two samples; the
extremum is located on the quintic Hermite interpolant of q built from (q, v, a) at both ends
(a = dv/dt, the derivative of the velocity state), with local error O(h⁶) (cubic Hermite, O(h⁴),
when no acceleration is available). Everything after the recording is vectorised numpy.
"""
from __future__ import annotations

import numpy as np

from pysweep.errors import InputError


def hermite_coefficients(q0, q1, v0, v1, a0, a1, h):
    """hermite_coefficients(q0, q1, v0, v1, a0, a1, h) -> c, shape (6, K)

    Coefficients c[i] of p(s) = Σ c_i s^i on s ∈ [0, 1] (t = t0 + s·h) with p, p'/h, p''/h²
    matching (q, v, a) at both ends (quintic Hermite). With ``a0 = a1 = None`` the cubic
    Hermite (q, v) is returned with c[4] = c[5] = 0. Inputs are arrays of shape (K,).
    """
    q0, q1, v0, v1 = (np.asarray(x, dtype=float) for x in (q0, q1, v0, v1))
    d0, d1, dq = h * v0, h * v1, q1 - q0
    c = np.zeros((6,) + dq.shape)
    c[0], c[1] = q0, d0
    if a0 is None:
        c[2] = 3 * dq - 2 * d0 - d1
        c[3] = -2 * dq + d0 + d1
        return c
    s0, s1 = h * h * np.asarray(a0, dtype=float), h * h * np.asarray(a1, dtype=float)
    c[2] = 0.5 * s0
    c[3] = 10 * dq - 6 * d0 - 4 * d1 - 1.5 * s0 + 0.5 * s1
    c[4] = -15 * dq + 8 * d0 + 7 * d1 + 1.5 * s0 - s1
    c[5] = 6 * dq - 3 * d0 - 3 * d1 - 0.5 * s0 + 0.5 * s1
    return c


def _polyval(c, s):
    out = c[-1] * np.ones_like(s)
    for ci in c[-2::-1]:
        out = out * s + ci
    return out


def _derivative(c):
    return np.array([i * c[i] for i in range(1, len(c))])


def find_extrema(t, q, v, a=None, *, iterations: int = 40):
    """find_extrema(t, q, v, a=None, *, iterations=40) -> (t_ext, q_ext, kind)

    Extrema of a sampled coordinate, located where the velocity changes sign and refined on the
    Hermite interpolant (quintic with ``a``, cubic without) by safeguarded Newton iteration on
    p'(s) = 0 in the bracketing interval.

    Args:
        t: sample times, shape (K,), increasing.
        q, v, a: coordinate, its velocity and acceleration at the samples, shape (K,).

    Returns:
        t_ext, q_ext: shape (E,), the refined times and values, in time order.
        kind: shape (E,), +1 for a maximum (v: + → −), −1 for a minimum (v: − → +).
    """
    t, q, v = np.asarray(t, float), np.asarray(q, float), np.asarray(v, float)
    if not (t.shape == q.shape == v.shape) or t.ndim != 1:
        raise InputError("t, q, v must be 1-D arrays of one length", value=(t.shape, q.shape, v.shape),
                         rule="same shape (K,)", fix="pass one sampled coordinate")
    vl, vr = v[:-1], v[1:]
    is_max = (vl > 0) & (vr <= 0)
    is_min = (vl < 0) & (vr >= 0)
    k = np.flatnonzero(is_max | is_min)
    if k.size == 0:
        return np.zeros(0), np.zeros(0), np.zeros(0, dtype=np.int8)
    h = t[k + 1] - t[k]
    if a is None:
        c = hermite_coefficients(q[k], q[k + 1], v[k], v[k + 1], None, None, h)
    else:
        a = np.asarray(a, float)
        c = hermite_coefficients(q[k], q[k + 1], v[k], v[k + 1], a[k], a[k + 1], h)
    dc = _derivative(c)
    ddc = _derivative(dc)
    lo, hi = np.zeros(k.size), np.ones(k.size)
    f_lo = v[k] * h  # p'(0)
    # start from the linear interpolation of the velocity's zero
    s = np.clip(v[k] / (v[k] - v[k + 1]), 0.0, 1.0)
    for _ in range(iterations):
        f = _polyval(dc, s)
        same = np.sign(f) == np.sign(f_lo)
        lo = np.where(same, s, lo)
        hi = np.where(same, hi, s)
        fp = _polyval(ddc, s)
        with np.errstate(divide="ignore", invalid="ignore"):
            step = f / fp
        s_new = s - step
        # a Newton step of rounding size is converged, even if rounding put s just outside the
        # bracket (before: such a point was sent to bisection and iterated 40 times)
        conv = np.isfinite(step) & (np.abs(step) <= 1e-15)
        bad = ~conv & (~np.isfinite(s_new) | (s_new <= lo) | (s_new >= hi))
        s_new = np.where(bad, 0.5 * (lo + hi), s_new)
        s = s_new
        if np.all(conv):
            break
    t_ext = t[k] + s * h
    q_ext = _polyval(c, s)
    kind = np.where(is_max[k], 1, -1).astype(np.int8)
    return t_ext, q_ext, kind


def stroboscopic(samples: np.ndarray, samples_per_period: int) -> np.ndarray:
    """stroboscopic(samples, samples_per_period) -> points, shape (n_periods, ...)

    The rows of a recording (shape (n_periods·m, ...), first row one sample after the start
    t0 = k0·T) that fall on t = t0 + k·T, k = 1..n_periods: every m-th row, starting at m−1.
    """
    m = int(samples_per_period)
    return samples[m - 1 :: m]


def period_of(points: np.ndarray, *, max_period: int = 16, rtol: float = 1e-3, atol: float = 0.0) -> int:
    """period_of(points, *, max_period=16, rtol=1e-3, atol=0.0) -> k

    The smallest k ≤ max_period with ‖P_{j+k} − P_j‖∞ ≤ max(rtol·scale, atol) for every recorded j
    (scale = the largest absolute state value of the points); 0 if none (not periodic, or of a
    period above max_period). ``points`` has shape (n, N), one stroboscopic point per period.

    ``atol`` is an absolute floor: a motion whose stroboscopic points differ by no more than atol
    is period 1 (at rest, or decayed to rest: a free vibration dying out has points that shrink
    together, so the relative test alone never calls it periodic). Pass atol relative to the
    system's scale, e.g. 1e-6 × the largest |state| of the hand-off state (``sweep`` does).
    """
    p = np.asarray(points, float)
    n = len(p)
    if n < 2:
        return 0
    if not (rtol >= 0 and atol >= 0):
        raise InputError(f"rtol={rtol!r}, atol={atol!r}", value=(rtol, atol), rule="rtol ≥ 0 and atol ≥ 0",
                         fix="e.g. rtol=1e-3, atol=0")
    scale = float(np.max(np.abs(p)))
    bound = max(rtol * scale, float(atol))
    for k in range(1, min(max_period, n - 1) + 1):
        if np.max(np.abs(p[k:] - p[:-k])) <= bound:
            return k
    return 0


def spread_of(points: np.ndarray, k: int) -> float:
    """spread_of(points, k) -> max_j ‖P_{j+k} − P_j‖∞ / max|P| (inf if fewer than k + 1 points,
    0 if all points are 0): the relative k-step spread ``period_of`` compares with rtol."""
    p = np.asarray(points, float)
    if len(p) <= k:
        return float("inf")
    scale = float(np.max(np.abs(p)))
    d = float(np.max(np.abs(p[k:] - p[:-k])))
    return 0.0 if d == 0 else (d / scale if scale > 0 else float("inf"))

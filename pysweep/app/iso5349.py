"""ISO 5349-1 hand-arm vibration: the frequency weighting W_h, the weighted r.m.s. acceleration
a_hw, the vibration total value a_hv, the daily exposure A(8), the times to the EU action and
limit values, and the uncertainty of an a_hw estimated from a finite record.

Where it is measured. ISO 5349-1 evaluates the vibration that enters the hand: it is measured on
the vibrating surface the hand grips, as close as possible to the centre of the gripping zone of
the machine, tool or workpiece, and the transducer's location is reported (ISO 5349-2 gives the
practical guidance for such measurements at the workplace). In a lumped model that surface is the
body the hand holds: for the HIM–HAS–NVAI model the machine body H (the handle, with the skin that
moves with it), states ``xH, vH``. The hand-arm mass ``xa`` is inside the operator's arm: no
accelerometer is put there, and its motion is already filtered by the skin and the arm; its a_hw
is a different (smaller) quantity, reported by ``pysweep.app.exposure`` only as a secondary one.
(The requirement is ISO 5349-1:2001's on the location of measurement: "on the vibrating surface as
close as possible to the centre of the gripping zone", as quoted from its identical adoption
AS ISO 5349.1:2013, where it stands among the requirements that characterise the exposure, after the
coordinate systems and before the daily exposure duration. Its subclause number is not quoted: it
was not checked against the standard itself.)

Frequency weighting (ISO 5349-1 Annex A, filter definitions of ISO 8041): the product of a
band-limiting high-pass and low-pass (2nd-order Butterworth) and the acceleration–velocity
transition, with gain K,

    W_h(s) = K · s²/(s² + ω1 s/Q1 + ω1²) · ω2²/(s² + ω2 s/Q2 + ω2²)
               · (1 + s/ω3)/(1 + s/(Q4 ω4) + s²/ω4²),          ω_i = 2π f_i,

f1 = 10^0.8 Hz (6.310), f2 = 10^3.1 Hz (1258.9), Q1 = Q2 = 1/√2, f3 = f4 = 100/(2π) Hz (15.915),
Q4 = 0.64, K = 1 (ISO 8041 gives these exact values; the ISO 5349-1 table rounds them). The
upward-step stage of the other weightings is absent for W_h (f5 = f6 = ∞).

Two ways to apply it, which agree (tested):

* to a sampled time history: :func:`wh_sos` maps the analog zeros/poles to a digital
  second-order-section filter by the bilinear transform (``scipy.signal.bilinear_zpk``), and
  :func:`weighted_rms` filters, drops the filter's start-up transient (:func:`settling_time`) and
  takes the r.m.s.; the bilinear map warps a frequency f by (fs/πf)·tan(πf/fs) − 1 ≈ (πf/fs)²/3,
  so the sampling rate must be well above the signal's highest frequency (fs ≥ 16 f keeps the
  error of |W_h| below 1.3 %, fs ≥ 100 f below 3.3e-4);
* to a periodic signal given by its harmonics (from the harmonic balance): :func:`weighted_rms_harmonics`,
  a_hw² = Σ_m |W_h(f_m)|² (A_m² + B_m²)/2 (Parseval), exact.

Record length. The a_hw of a non-periodic (quasi-periodic or chaotic) response from a record of
finite length differs from its long-time value; :func:`record_uncertainty` estimates that
difference from the mean squares of the record's whole periods (see there).

Exposure (ISO 5349-1; Directive 2002/44/EC Art. 3): a_hv is the root-sum-of-squares of the three
axes' a_hw; a model with one axis gives one a_hw only, so :func:`vibration_total_value`
multiplies it by ``axis_factor`` (default 1.0: the two other axes assumed still, a lower bound;
ISO 5349-1 allows a multiplying factor of 1.0–1.7, reported with its justification, when only the
dominant axis is measured). A(8) = a_hv·√(T/T0), T0 = 8 h; the daily trigger time to reach a
level L is T0·(L/a_hv)²; the action value is 2.5 m/s², the limit value 5 m/s². A daily exposure
time T lies in [0, 24] h.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pysweep.errors import InputError

# scipy.signal is imported by the two filter functions: the argument checks here stay light (the CLI
# calls them before it imports an analysis)

# ISO 8041 exact parameters of W_h (ISO 5349-1's table rounds f1..f4 to 5 figures).
F1 = 10 ** 0.8          # Hz, band-limiting high-pass corner (6.3096)
F2 = 10 ** 3.1          # Hz, band-limiting low-pass corner (1258.9)
Q1 = Q2 = 1 / math.sqrt(2)
F3 = F4 = 100 / (2 * math.pi)  # Hz, acceleration-velocity transition (15.915)
Q4 = 0.64
K = 1.0

#: ISO 5349-1:2001, the table of W_h weighting factors at the nominal one-third-octave band centres
#: (band numbers 8..31; the factors are those of the exact band centres 10^(n/10) Hz).
TABLE_A2 = (
    (8, 6.3, 0.727), (9, 8.0, 0.873), (10, 10.0, 0.951), (11, 12.5, 0.958), (12, 16.0, 0.896),
    (13, 20.0, 0.782), (14, 25.0, 0.647), (15, 31.5, 0.519), (16, 40.0, 0.411), (17, 50.0, 0.324),
    (18, 63.0, 0.256), (19, 80.0, 0.202), (20, 100.0, 0.160), (21, 125.0, 0.127), (22, 160.0, 0.101),
    (23, 200.0, 0.0799), (24, 250.0, 0.0634), (25, 315.0, 0.0503), (26, 400.0, 0.0398),
    (27, 500.0, 0.0314), (28, 630.0, 0.0245), (29, 800.0, 0.0186), (30, 1000.0, 0.0135),
    (31, 1250.0, 0.00894),
)

T0_HOURS = 8.0
MAX_HOURS = 24.0  # a daily exposure time: at most a day
#: Directive 2002/44/EC, Art. 3(1): daily exposure action and limit values A(8), m/s².
ACTION_VALUE = 2.5
LIMIT_VALUE = 5.0


def wh_zpk() -> tuple[np.ndarray, np.ndarray, float]:
    """``wh_zpk() -> (zeros, poles, gain)`` of the analog W_h(s) (s in rad/s)."""
    w1, w2, w3, w4 = (2 * math.pi * f for f in (F1, F2, F3, F4))

    def quad(w, q):  # roots of s² + (w/q) s + w²
        return np.roots([1.0, w / q, w * w])

    zeros = np.array([0.0, 0.0, -w3])
    poles = np.concatenate([quad(w1, Q1), quad(w2, Q2), quad(w4, Q4)])
    gain = K * w2 ** 2 * (w4 ** 2 / w3)
    return zeros, poles, float(gain)


def wh_response(f) -> np.ndarray:
    """``wh_response(f) -> complex array``: W_h(j 2π f) at the frequencies ``f`` (Hz, any shape)."""
    f = np.asarray(f, float)
    s = 2j * math.pi * f
    w1, w2, w3, w4 = (2 * math.pi * x for x in (F1, F2, F3, F4))
    hh = s ** 2 / (s ** 2 + w1 * s / Q1 + w1 ** 2)
    hl = w2 ** 2 / (s ** 2 + w2 * s / Q2 + w2 ** 2)
    ht = (1 + s / w3) / (1 + s / (Q4 * w4) + (s / w4) ** 2)
    return K * hh * hl * ht


def weighting_factor(f) -> np.ndarray:
    """``weighting_factor(f) -> |W_h(f)|`` (f in Hz, any shape; 0 at f = 0)."""
    return np.abs(wh_response(f))


def _check_fs(fs) -> float:
    if isinstance(fs, bool) or not (isinstance(fs, (int, float, np.floating)) and math.isfinite(fs)) or fs <= 2 * F2:
        raise InputError(f"sampling rate fs = {fs!r} Hz is too low for the W_h filter", value=fs,
                         rule=f"fs > 2·f2 = {2 * F2:.1f} Hz (the band-limiting low-pass must lie below Nyquist); "
                              "fs ≥ 100× the highest signal frequency for |W_h| within 3.3e-4",
                         fix="sample the signal more finely (e.g. more samples per forcing period)")
    return float(fs)


def wh_sos(fs: float) -> np.ndarray:
    """``wh_sos(fs) -> sos (3, 6)``: the digital W_h filter at sampling rate ``fs`` (Hz) by the
    bilinear transform of :func:`wh_zpk` (``scipy.signal.bilinear_zpk``, ``zpk2sos``)."""
    from scipy import signal

    fs = _check_fs(fs)
    z, p, k = wh_zpk()
    zd, pd, kd = signal.bilinear_zpk(z, p, k, fs)
    return signal.zpk2sos(zd, pd, kd)


def settling_time(tol: float = 1e-6) -> float:
    """Time (s) after which the filter's start-up transient has decayed below ``tol`` of its
    initial size: ln(1/tol)/σ_min, σ_min the slowest pole's decay rate (the high-pass pair,
    ω1/(2 Q1) = 28.0 1/s): 0.49 s for tol = 1e-6."""
    _, p, _ = wh_zpk()
    return float(math.log(1.0 / tol) / np.min(-p.real))


def weighted_signal(a, fs: float) -> np.ndarray:
    """``weighted_signal(a (n,), fs) -> (n,)``: the W_h-weighted time history (filter started at
    rest; its transient lasts :func:`settling_time`)."""
    from scipy import signal

    return signal.sosfilt(wh_sos(fs), np.asarray(a, float))


def weighted_rms(a, fs: float, *, t_settle: float | None = None) -> float:
    """``weighted_rms(a, fs, t_settle=settling_time()) -> a_hw`` (units of ``a``): r.m.s. of the
    W_h-weighted signal after discarding its first ``t_settle`` seconds. For a periodic signal
    pass a record whose part after ``t_settle`` spans whole periods (the r.m.s. of uniform samples
    over whole periods is exact for a band-limited signal)."""
    a = np.asarray(a, float)
    if a.ndim != 1 or not np.all(np.isfinite(a)):
        raise InputError("the acceleration record must be a finite 1-D array", value=a.shape,
                         rule="a sampled time history, shape (n,), finite", fix="check the simulation")
    t_settle = settling_time() if t_settle is None else float(t_settle)
    skip = int(math.ceil(t_settle * fs - 1e-9))
    if skip >= a.size - 1:
        raise InputError(f"the record ({a.size / fs:.4g} s) is not longer than the filter's settling "
                         f"time {t_settle:.4g} s", value=a.size / fs,
                         rule="record length > t_settle (+ the averaging time)",
                         fix="record longer (more periods) or pass a smaller t_settle")
    y = weighted_signal(a, fs)[skip:]
    return float(np.sqrt(np.mean(y * y)))


def weighted_rms_harmonics(frequencies, cos_amplitudes, sin_amplitudes=None) -> float:
    """``weighted_rms_harmonics(f (m,), A (m,), B=None) -> a_hw`` of the periodic signal
    Σ A_m cos(2π f_m t) + B_m sin(2π f_m t): √(Σ |W_h(f_m)|² (A_m² + B_m²)/2) (distinct f_m > 0;
    a constant part is not vibration and has W_h(0) = 0)."""
    f = np.asarray(frequencies, float)
    A = np.asarray(cos_amplitudes, float)
    B = np.zeros_like(A) if sin_amplitudes is None else np.asarray(sin_amplitudes, float)
    w = weighting_factor(f)
    return float(np.sqrt(np.sum(w * w * (A * A + B * B) / 2)))


def vibration_total_value(a_hw, axis_factor: float = 1.0):
    """a_hv from the one-axis a_hw: ``axis_factor``·a_hw (1.0 = other axes still; see the module
    docstring). Three axes: pass √(a_x² + a_y² + a_z²) with factor 1."""
    if not (isinstance(axis_factor, (int, float)) and 1.0 <= axis_factor <= math.sqrt(3)):
        raise InputError(f"axis_factor = {axis_factor!r}", value=axis_factor,
                         rule="1 ≤ axis_factor ≤ √3 (ISO 5349-1: a factor of 1.0–1.7 for one measured axis)",
                         fix="use axis_factor=1.0 (default) or up to 1.7")
    return axis_factor * np.asarray(a_hw, float)


def check_hours(hours) -> np.ndarray:
    """``hours`` as an array after checking it is a daily exposure time: finite, 0 ≤ T ≤ 24 h."""
    h = np.asarray(hours, float)
    if not np.all(np.isfinite(h)) or np.any(h < 0) or np.any(h > MAX_HOURS):
        what = "negative" if np.any(h < 0) else "not a daily time"
        raise InputError(f"daily exposure time {np.asarray(hours).tolist()!r} h is {what}", value=h.tolist(),
                         rule=f"0 h ≤ T ≤ {MAX_HOURS:g} h (the exposure time of one day)", fix="e.g. --hours 2")
    return h


def daily_exposure(a_hv, hours) -> np.ndarray:
    """A(8) = a_hv·√(T/8 h) for a daily trigger time ``hours`` (h)."""
    hours = check_hours(hours)
    return np.asarray(a_hv, float) * np.sqrt(hours / T0_HOURS)


def time_to_reach(a_hv, level: float = ACTION_VALUE) -> np.ndarray:
    """Daily trigger time (h) at which A(8) reaches ``level``: 8 h·(level/a_hv)² (inf at a_hv = 0;
    NaN, a missing value, stays NaN)."""
    a = np.asarray(a_hv, float)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(a > 0, T0_HOURS * (level / np.where(a > 0, a, 1.0)) ** 2, np.inf)
    return np.where(np.isnan(a), np.nan, t)


def period_mean_squares(y, samples_per_period: int) -> np.ndarray:
    """``period_mean_squares(y (n·spp,), spp) -> (n,)``: the mean square of each whole period of a
    weighted signal sampled uniformly at ``spp`` samples per period."""
    y = np.asarray(y, float)
    n = y.size // int(samples_per_period)
    return np.mean(y[:n * samples_per_period].reshape(n, samples_per_period) ** 2, axis=1)


def record_uncertainty(period_ms, n_blocks: int = 8) -> float:
    """``record_uncertainty(p (n,), n_blocks=8) -> U``: relative expanded uncertainty (coverage
    factor 2) of a_hw = √mean(p) estimated from ``n`` whole periods whose mean squares are ``p``.

    Two estimates of the standard uncertainty u of mean(p); the larger counts:

    * batch means: the standard error s_b/√B of the means of B = ``n_blocks`` contiguous blocks
      (B = n//2 for shorter records). Consistent for a chaotic record whose correlation time is
      shorter than a block; for a quasi-periodic one, whose running mean converges like 1/n, it
      is conservative by about √B (measured: 3× at F = 300, Ω = 1.6903 over 40–320 periods);
    * half difference: |mean of the first half − mean of the second half|/2, which sees a
      modulation slower than a block (measured at F = 250, Ω = 1.8: a beat of ~680 periods that
      the block means alone miss at 320 periods).

    U = 2u/(2·mean(p)) (a_hw is the square root of the mean square). A periodic record gives U at
    rounding level. No estimate from one record sees a modulation slower than the record itself:
    lengthen the record (``pysweep.app.exposure``) until U is below the bound wanted.
    """
    p = np.asarray(period_ms, float)
    n = p.size
    if n < 2 or not np.all(np.isfinite(p)):
        return math.inf
    m = float(np.mean(p))
    if m <= 0:
        return 0.0
    nb = int(min(n_blocks, max(2, n // 2)))
    blocks = np.array([b.mean() for b in np.array_split(p, nb)])
    se = float(np.std(blocks, ddof=1)) / math.sqrt(nb)
    half = abs(float(np.mean(p[:n // 2])) - float(np.mean(p[n - n // 2:]))) / 2
    return max(se, half) / m


def format_duration(hours) -> str:
    """A daily time for people: hours from 1 h up, minutes under an hour, seconds under a minute
    (3 significant digits), "never" for an infinite time and "–" for a missing one."""
    h = float(hours)
    if math.isnan(h):
        return "–"
    if math.isinf(h):
        return "never"
    if h >= 1.0:
        return f"{h:.3g} h"
    if h * 60 >= 1.0:
        return f"{h * 60:.3g} min"
    return f"{h * 3600:.3g} s"


@dataclass(frozen=True)
class Exposure:
    """The exposure figures of one a_hw: a_hw, a_hv (m/s²), axis_factor, hours (daily trigger
    time), A8 (m/s²), hours_to_action, hours_to_limit (h)."""

    a_hw: float
    a_hv: float
    axis_factor: float
    hours: float
    A8: float
    hours_to_action: float
    hours_to_limit: float

    @classmethod
    def from_a_hw(cls, a_hw: float, *, hours: float = 8.0, axis_factor: float = 1.0) -> Exposure:
        a_hv = float(vibration_total_value(a_hw, axis_factor))
        return cls(float(a_hw), a_hv, float(axis_factor), float(hours), float(daily_exposure(a_hv, hours)),
                   float(time_to_reach(a_hv, ACTION_VALUE)), float(time_to_reach(a_hv, LIMIT_VALUE)))

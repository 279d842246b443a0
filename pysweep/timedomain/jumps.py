"""Jump detection along a sweep: where the response amplitude jumps, and where periodicity is lost
or regained (the "first and second sudden jump" points of Alabi et al. 2023, Figs. 8–10).

Rule (all thresholds are settings), for consecutive computed points i, i+1 in sweep order with
amplitudes A_i, A_{i+1} and ΔA = A_{i+1} − A_i:

    amplitude jump  ⇔  |ΔA| ≥ rel_jump · max(|A_i|, |A_{i+1}|)          (default rel_jump = 0.2)
                       and |ΔA| ≥ trend_factor · local trend           (default trend_factor = 5)

    local trend = max(median of |ΔA| over the ``window`` steps before, over the ``window`` steps
                  after)                                                 (default window = 3)

(the side without steps, at the ends of a sweep, is left out). The second condition keeps a
steep but smooth branch from counting as a jump: the step must stand out from the trend on both
sides (with "either side", the last step of a steep branch before a flat one counted).
(An earlier version compared with the median step of the whole sweep; on a
coarse grid, F ∈ [0, 8000] in steps of 50, the amplitude's proportional growth from F = 0 then
passed as four "up jumps" at F = 25–175; with the local trend it does not.) Periodicity is
"lost" where the stroboscopic period goes from k ≥ 1 to 0 (no period ≤ max_period) and
"regained" the other way; the period per point is the sweep's (``periodic.stroboscopic_period``:
repetition to rtol or to an absolute floor, then a Floquet check by shooting, so these locations
are where |μ|max of the followed orbit crosses 1, not where a slow transient happens to settle).
A jump's location is the midpoint of the two parameter values; the bracket is reported too.
``pysweep.charts.refine.refine_jumps`` locates each event to a fraction of the grid step by bisection
with state hand-off (``pysweep jumps`` does by default).
"First"/"second" jump = the first/second *upward* amplitude jump in sweep order (the paper's
jumps "to higher amplitude").

Measured at Ω = 1.6903, F ∈ [0, 500] step 2 (defaults, 300 + 100 periods; identical with
600 + 200 and 1200 + 400): forward: up jump and periodicity lost at 217, regained at 367
(Neimark–Sacker point 367.75 by shooting), second up jump at 409; backward: periodicity lost at
317, regained at 209, a down jump at 193.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pysweep.errors import InputError
from pysweep.results import Status


@dataclass(frozen=True)
class Jump:
    """One event along a sweep. kind: "up" | "down" (amplitude) | "periodicity-lost" |
    "periodicity-regained"; location = (before + after)/2 of the bracketing parameter values
    (before/after in sweep order). ``index``: the grid step (its first point, sweep order) the
    event was seen in. ``refined``: located by ``pysweep.charts.refine`` (then ``grid_before`` and
    ``grid_after`` are that grid step's values and before/after the refined bracket; else equal)."""

    kind: str
    index: int
    before: float
    after: float
    location: float
    amplitude_before: float
    amplitude_after: float
    refined: bool = False
    grid_before: float | None = None
    grid_after: float | None = None

    @property
    def width(self) -> float:
        """|after − before|: how well the event is located."""
        return abs(self.after - self.before)

    def as_dict(self) -> dict:
        return {k: (float(v) if isinstance(v, (float, np.floating)) else v) for k, v in self.__dict__.items()}


def local_trend(steps: np.ndarray, j: int, window: int) -> float:
    """The rule's local trend at step j of ``steps`` (|ΔA| per grid step, sweep order): the larger
    of the median over the ``window`` steps before and the ``window`` steps after (a side
    without steps is left out; 0 if neither has any)."""
    sides = [steps[max(0, j - window) : j], steps[j + 1 : j + 1 + window]]
    return max((float(np.median(x)) for x in sides if x.size), default=0.0)


def is_amplitude_jump(a0: float, a1: float, trend: float, *, rel_jump: float, trend_factor: float) -> bool:
    """The rule for one step from amplitude a0 to a1 against the local ``trend`` (same units)."""
    big = max(abs(a0), abs(a1))
    d = abs(a1 - a0)
    return big > 0 and d >= rel_jump * big and d >= trend_factor * trend


@dataclass(frozen=True)
class JumpResult:
    """Jumps of one sweep direction: ``jumps`` in sweep order, ``first``/``second`` upward jump
    locations (None if absent), the rule's settings."""

    parameter: str
    direction: str
    jumps: tuple
    first: float | None
    second: float | None
    success: bool
    status: int
    message: str
    settings: dict = field(default_factory=dict)

    def summary(self) -> dict:
        return {"parameter": self.parameter, "direction": self.direction, "first": self.first,
                "second": self.second, "jumps": [j.as_dict() for j in self.jumps],
                "status": self.status, "settings": self.settings}


def detect_jumps(values, amplitude, period=None, *, rel_jump: float = 0.2, trend_factor: float = 5.0,
                 window: int = 3, count: str = "up", parameter: str = "parameter",
                 direction: str = "forward") -> JumpResult:
    """detect_jumps(values, amplitude, period=None, *, rel_jump=0.2, trend_factor=5.0, window=3,
    count="up", parameter="parameter", direction="forward") -> JumpResult

    Jumps along a sweep (module docstring: the rule). values, amplitude, period: shape (n,), in
    sweep order; NaN amplitudes (points not computed) are skipped. ``count``: which amplitude
    jumps are numbered first/second: "up" (default, the paper's jumps to higher amplitude) or "any".
    """
    v = np.asarray(values, float)
    A = np.asarray(amplitude, float)
    if v.shape != A.shape or v.ndim != 1:
        raise InputError("values and amplitude must be 1-D of one length", value=(v.shape, A.shape),
                         rule="shape (n,) each", fix="pass one coordinate's amplitude")
    if not (rel_jump > 0 and trend_factor >= 0):
        raise InputError(f"rel_jump={rel_jump!r}, trend_factor={trend_factor!r}", value=(rel_jump, trend_factor),
                         rule="rel_jump > 0, trend_factor ≥ 0", fix="e.g. rel_jump=0.2, trend_factor=5")
    if isinstance(window, bool) or not isinstance(window, (int, np.integer)) or window < 1:
        raise InputError(f"window = {window!r} is not a whole number ≥ 1", value=window,
                         rule="window ≥ 1 steps each side", fix="window=3")
    ok = np.flatnonzero(np.isfinite(A))
    jumps: list[Jump] = []
    if ok.size >= 2:
        dA = np.diff(A[ok])
        adA = np.abs(dA)
        for j, d in enumerate(dA):
            i0, i1 = ok[j], ok[j + 1]
            if is_amplitude_jump(A[i0], A[i1], local_trend(adA, j, window), rel_jump=rel_jump,
                                 trend_factor=trend_factor):
                jumps.append(Jump("up" if d > 0 else "down", int(i0), float(v[i0]), float(v[i1]),
                                  float(0.5 * (v[i0] + v[i1])), float(A[i0]), float(A[i1]),
                                  grid_before=float(v[i0]), grid_after=float(v[i1])))
        if period is not None:
            p = np.asarray(period)
            for j in range(ok.size - 1):
                i0, i1 = ok[j], ok[j + 1]
                if (p[i0] > 0) != (p[i1] > 0):
                    kind = "periodicity-lost" if p[i0] > 0 else "periodicity-regained"
                    jumps.append(Jump(kind, int(i0), float(v[i0]), float(v[i1]), float(0.5 * (v[i0] + v[i1])),
                                      float(A[i0]), float(A[i1]), grid_before=float(v[i0]), grid_after=float(v[i1])))
    jumps.sort(key=lambda j: (j.index, j.kind))
    settings = dict(rel_jump=rel_jump, trend_factor=trend_factor, window=int(window), count=count)
    return jump_result(parameter, direction, jumps, count=count, settings=settings)


def jump_result(parameter: str, direction: str, jumps, *, count: str = "up", settings=None,
                message: str = "") -> JumpResult:
    """The JumpResult of ``jumps`` (in sweep order): first/second = the first/second upward
    jump's location ("up"), or of any amplitude jump ("any")."""
    if count not in ("up", "any"):
        raise InputError(f"count {count!r} is not 'up' or 'any'", value=count, rule="count = up | any",
                         fix="count='up'")
    ups = [j.location for j in jumps if j.kind == "up" or (count == "any" and j.kind == "down")]
    text = f"{len(jumps)} events, {len(ups)} upward jumps" + (f"; {message}" if message else "")
    return JumpResult(parameter, direction, tuple(jumps), float(ups[0]) if ups else None,
                      float(ups[1]) if len(ups) > 1 else None, True, Status.OK, text, dict(settings or {}))


def sweep_jumps(result, coordinate: int = 0, **kwargs) -> JumpResult:
    """sweep_jumps(result, coordinate=0, **kwargs) -> JumpResult of a SweepResult (its amplitude of
    coordinate index ``coordinate`` and its stroboscopic period), ``detect_jumps`` keywords."""
    A = np.where(result.done, result.amplitude[:, coordinate], np.nan)
    return detect_jumps(result.values, A, result.period, parameter=result.parameter,
                        direction=result.direction, **kwargs)

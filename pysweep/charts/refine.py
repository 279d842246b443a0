"""Jumps, periodicity changes and onsets located by refinement with state hand-off, not by the grid.

A sweep sees an event only between two grid points. To locate it, the grid step [v_i, v_{i+1}]
(sweep order) is re-swept from the state the sweep handed on at v_i, by bisection: the midpoint m
is run as one sweep point (``pysweep.timedomain.sweep.sweep``, the sweep's own settings) from the final state
of the bracket's first point; the half in which the change lies is kept, its first point's state
handed on, until the bracket is no wider than the tolerance. Every point is thus reached from a
point before it in sweep order, by steps that halve, as a finer sweep would reach it. When both
halves change (two events in one step), both are followed.

Tolerance (``default_tolerance``): the grid step / 16, and at most the caller's ``tolerance_cap``
(the application caps its forcing amplitude F at 0.5: ``pysweep.app.defaults``).

* **Jumps** (``refine_jumps``): every grid step with an event of the rule of ``pysweep.timedomain.jumps``,
  and every step between two periodic points whose amplitude changes by at least ``rel_jump``
  (an amplitude jump the local-trend test may have hidden, e.g. next to a second jump), is
  refined on "the periodicity changes or the amplitude changes by ≥ rel_jump". The rule is then
  applied to each final bracket, with the local trend of the grid (median |ΔA| of the
  neighbouring grid steps) scaled to the bracket's width: a step of a smooth branch halves with
  the bracket and disappears, a jump does not. A grid event the refinement does not confirm is
  dropped and counted in the message.
* **Onsets** (``refine_transition``): the step between a periodic point and a quasi-periodic or
  chaotic one (classes from Lyapunov spectra) is refined on the stroboscopic period (cheap,
  Floquet-checked); the two ends of the final bracket then get a Lyapunov spectrum with the
  given settings, and the refinement counts only if they confirm periodic / not periodic. If they
  do not (or if the grid's classes and periods disagree at the start), the bisection is repeated
  with a spectrum at every probe.
* **Chart onsets** (``refine_chart_onset``): a chart stores no states, so the column's sweeps are
  re-run up to the onset (bit for bit the chart's: the same settings, checked against the chart's
  periods) and the onset refined as above. ``chart_onset_task`` is the same on a worker process.

Measured (Ω = 1.64, krnl2 = 2.7e-8, forward from rest, defaults): the grid 0:600:61 (step 10)
gives one up jump, at 375; refined (tolerance 0.5), up jumps at 201.6 and 370.3; a grid of
step 1 gives 201.5 and 370.5 (``tests/charts/test_refine.py``).
"""
from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass, field

import numpy as np

from pysweep.errors import InputError, PysweepError
from pysweep.fmi.system import SystemSpec
from pysweep.results import Status
from pysweep.timedomain.jumps import Jump, JumpResult, is_amplitude_jump, jump_result, local_trend, sweep_jumps
from pysweep.timedomain.sweep import bifurcation, sweep

GRID_FRACTION = 16  # the default bracket width: the grid step / 16 (at most the caller's cap)
MAX_PROBES = 64  # sweep points per refined grid step, at most
# the sweep settings a probe repeats (``sweep`` keywords, as recorded in SweepResult.settings)
SWEEP_KEYS = ("omega", "omega_name", "period", "t_transient", "n_transient", "transient_rtol", "n_periods",
              "samples_per_period", "coordinates", "max_period", "period_rtol", "period_atol", "period_check",
              "period_gate")
UNSAFE_CLASSES = ("quasi-periodic", "chaotic", "hyperchaotic")


def is_unsafe_class(name) -> bool:
    """Quasi-periodic, chaotic, hyperchaotic or undecided between them: the paper's unsafe motion."""
    name = str(name)
    return name in UNSAFE_CLASSES or name.startswith("undecided")


def default_tolerance(step: float, cap: float | None = None) -> float:
    """The bracket width refined to: |step|/16, and at most ``cap`` (None: no cap)."""
    tol = abs(float(step)) / GRID_FRACTION
    return tol if cap is None else min(tol, cap)


def _positive(value, name: str) -> float:
    if not (isinstance(value, (int, float, np.floating)) and math.isfinite(value) and value > 0):
        raise InputError(f"refinement {name} {value!r} is not a positive number", value=value,
                         rule=f"{name} > 0 (a bracket width in the swept parameter)", fix=f"e.g. {name}=0.5")
    return float(value)


def _check_tolerance(tolerance, cap, step) -> float:
    if tolerance is None:
        return default_tolerance(step, None if cap is None else _positive(cap, "tolerance_cap"))
    return _positive(tolerance, "tolerance")


@dataclass(frozen=True)
class Point:
    """One computed point: parameter value, amplitude of the recorded coordinate, stroboscopic
    period (0: not periodic), the state it hands on, and its class if a spectrum was computed.
    Pure data, without success/status/message: a probe that fails raises ``RefinementFailed``."""

    value: float
    amplitude: float
    period: int
    state: np.ndarray
    classification: str | None = None
    exponents: tuple = ()
    spread: tuple = ()


class RefinementFailed(PysweepError):
    """A probe of the refinement failed (its message says where)."""


class _Prober:
    """Runs single sweep points with the settings of a sweep (``SWEEP_KEYS``), counting them."""

    def __init__(self, system, parameter: str, settings: dict, coordinate: int = 0):
        self.system, self.parameter, self.coordinate = system, parameter, coordinate
        self.keywords = {k: settings[k] for k in SWEEP_KEYS if k in settings}
        self.n = 0

    def run(self, value: float, state, lyapunov: dict | None = None) -> Point:
        self.n += 1
        r = sweep(self.system, [float(value)], self.parameter, initial_state=np.asarray(state, float),
                  lyapunov=lyapunov, **self.keywords)
        if not r.success:
            raise RefinementFailed(f"refinement probe at {self.parameter} = {value:.6g} failed: {r.message}")
        cls = None if r.lyapunov_class is None else str(r.lyapunov_class[0])
        exps = () if r.exponents is None else tuple(float(x) for x in r.exponents[0])
        unc = r.lyapunov_uncertainty if r.lyapunov_uncertainty is not None else r.lyapunov_spread  # U, else spread
        spread = () if unc is None else tuple(float(x) for x in unc[0])
        return Point(float(value), float(r.amplitude[0, self.coordinate]), int(r.period[0]), r.final_state[0].copy(),
                     cls, exps, spread)


def _bisect(prober: _Prober, left: Point, right: Point, changed, tol: float, budget: list,
            run=None) -> list:
    """[(a, b), ...]: the brackets (sweep order) no wider than ``tol`` in which ``changed(a, b)``
    holds, found by bisection from ``left`` (whose state is handed on) to ``right``. ``budget``: a
    one-element list of probes left; when spent, the brackets reached so far are returned."""
    run = run or prober.run
    if abs(right.value - left.value) <= tol or budget[0] <= 0:
        return [(left, right)]
    budget[0] -= 1
    mid = run(0.5 * (left.value + right.value), left.state)
    out = []
    if changed(left, mid):
        out += _bisect(prober, left, mid, changed, tol, budget, run)
    if changed(mid, right):
        out += _bisect(prober, mid, right, changed, tol, budget, run)
    return out


def _point(result, i: int, coordinate: int) -> Point:
    cls = None if result.lyapunov_class is None else str(result.lyapunov_class[i])
    exps = () if result.exponents is None else tuple(float(x) for x in result.exponents[i])
    unc = result.lyapunov_uncertainty if result.lyapunov_uncertainty is not None else result.lyapunov_spread
    spread = () if unc is None else tuple(float(x) for x in unc[i])
    return Point(float(result.values[i]), float(result.amplitude[i, coordinate]), int(result.period[i]),
                 result.final_state[i].copy(), cls, exps, spread)


def _configured(system, result):
    """The system set to the sweep's parameters (the swept one is set per point)."""
    if result.parameters:
        system.configure(dict(result.parameters))
    return system


def refine_jumps(system, result, *, tolerance: float | None = None, tolerance_cap: float | None = None,
                 coordinate: int = 0, rel_jump: float = 0.2, trend_factor: float = 5.0, window: int = 3,
                 count: str = "up", max_probes: int = MAX_PROBES) -> JumpResult:
    """refine_jumps(system, result, *, tolerance=None, tolerance_cap=None, coordinate=0, rel_jump=0.2,
    trend_factor=5.0, window=3, count="up", max_probes=64) -> JumpResult

    The jumps of the SweepResult ``result`` (``pysweep.timedomain.jumps`` rule and keywords) located by
    bisection with state hand-off (module docstring) to ``tolerance`` (default
    ``default_tolerance``: the grid step / 16, at most ``tolerance_cap``). ``system``: the FMUSystem of the sweep (it is configured with the
    sweep's parameters; its parameters are restored). Each Jump has ``refined=True``, its bracket
    in before/after and the grid step in grid_before/grid_after. A failed probe leaves that grid
    step's events as the grid found them (``refined=False``), with the reason in the message.
    """
    grid = sweep_jumps(result, coordinate, rel_jump=rel_jump, trend_factor=trend_factor, window=window, count=count)
    v = np.asarray(result.values, float)
    A = np.where(result.done, result.amplitude[:, coordinate], np.nan)
    ok = np.flatnonzero(np.isfinite(A))
    if ok.size < 2:
        return grid
    steps = np.abs(np.diff(A[ok]))
    p = np.asarray(result.period)
    candidates = {j.index for j in grid.jumps}
    for j in range(ok.size - 1):
        i0, i1 = ok[j], ok[j + 1]
        if p[i0] > 0 and p[i1] > 0 and steps[j] >= rel_jump * max(abs(A[i0]), abs(A[i1])):
            candidates.add(int(i0))
    position = {int(i0): j for j, i0 in enumerate(ok[:-1])}
    tol = _check_tolerance(tolerance, tolerance_cap, np.median(np.abs(np.diff(v))) if v.size > 1 else 1.0)

    def changed(a: Point, b: Point) -> bool:
        return (a.period > 0) != (b.period > 0) or abs(b.amplitude - a.amplitude) >= rel_jump * max(
            abs(a.amplitude), abs(b.amplitude))

    saved = dict(system.parameters)
    prober = _Prober(_configured(system, result), result.parameter, result.settings, coordinate)
    events, notes, confirmed = [], [], set()
    try:
        for i0 in sorted(candidates):
            j = position.get(i0)
            if j is None:
                continue
            i1 = int(ok[j + 1])
            trend = local_trend(steps, j, window) / abs(v[i1] - v[i0])  # per unit of the parameter
            try:
                brackets = _bisect(prober, _point(result, i0, coordinate), _point(result, i1, coordinate),
                                   changed, tol, [max_probes])
            except RefinementFailed as exc:
                notes.append(str(exc))
                events += [e for e in grid.jumps if e.index == i0]
                confirmed.add(i0)
                continue
            if any(abs(b.value - a.value) > tol for a, b in brackets):
                notes.append(f"probe budget ({max_probes}) spent in {v[i0]:g}–{v[i1]:g}")
            for a, b in brackets:
                for kind in _events(a, b, trend, rel_jump, trend_factor):
                    events.append(Jump(kind, int(i0), a.value, b.value, 0.5 * (a.value + b.value), a.amplitude,
                                       b.amplitude, refined=True, grid_before=float(v[i0]), grid_after=float(v[i1])))
                    confirmed.add(i0)
    finally:
        system.configure(saved)
    dropped = [e for e in grid.jumps if e.index not in confirmed]
    if dropped:
        notes.append(f"{len(dropped)} grid event(s) not confirmed by the refinement: "
                     + ", ".join(f"{e.kind} in {e.before:g}–{e.after:g}" for e in dropped))
    events.sort(key=lambda e: (e.index, abs(e.location - v[e.index]), e.kind))
    settings = dict(grid.settings, tolerance=tol, max_probes=max_probes, probes=prober.n,
                    grid_events=[e.as_dict() for e in grid.jumps])
    return jump_result(result.parameter, result.direction, events, count=count, settings=settings,
                       message=f"refined to {result.parameter} ± {tol / 2:g} with {prober.n} probes"
                       + (f"; {'; '.join(notes)}" if notes else ""))


def _events(a: Point, b: Point, trend_per_unit: float, rel_jump: float, trend_factor: float) -> list:
    """The rule of ``pysweep.timedomain.jumps`` on one refined bracket (the trend scaled to its width)."""
    kinds = []
    if (a.period > 0) != (b.period > 0):
        kinds.append("periodicity-lost" if a.period > 0 else "periodicity-regained")
    if is_amplitude_jump(a.amplitude, b.amplitude, trend_per_unit * abs(b.value - a.value), rel_jump=rel_jump,
                         trend_factor=trend_factor):
        kinds.append("up" if b.amplitude > a.amplitude else "down")
    return kinds


@dataclass(frozen=True)
class Transition:
    """Where the motion changes between periodic and unsafe (quasi-periodic/chaotic) along a sweep.

    before, after: the bracket in sweep order (before on the side the sweep comes from);
    lo, hi: the same ascending; unsafe_value: the end of the bracket on the unsafe side (an
    onset "first unsafe at"); classes: the classes of before/after; refined: located by
    bisection and confirmed by the spectra at both ends (else the grid step); probes: sweep
    points run; message: how (or why not)."""

    parameter: str
    direction: str
    before: float
    after: float
    classes: tuple
    refined: bool
    probes: int
    message: str
    grid: tuple = ()
    settings: dict = field(default_factory=dict)
    spectra: tuple = ()  # ((exponents, uncertainty) of before, of after) where computed

    @property
    def success(self) -> bool:
        """Located by refinement (False: only to the grid step; ``message`` says why)."""
        return bool(self.refined)

    @property
    def status(self) -> int:
        return int(Status.OK if self.refined else Status.UNCONVERGED)

    @property
    def lo(self) -> float:
        return min(self.before, self.after)

    @property
    def hi(self) -> float:
        return max(self.before, self.after)

    @property
    def unsafe_value(self) -> float:
        return self.after if is_unsafe_class(self.classes[1]) else self.before

    def as_dict(self) -> dict:
        return {"parameter": self.parameter, "direction": self.direction, "before": self.before,
                "after": self.after, "unsafe_value": self.unsafe_value, "classes": list(self.classes),
                "refined": self.refined, "probes": self.probes, "message": self.message, "grid": list(self.grid),
                "spectra": [[list(e), list(s)] for e, s in self.spectra]}


def refine_transition(system, result, index: int, *, lyapunov: dict, tolerance: float | None = None,
                      tolerance_cap: float | None = None, coordinate: int = 0,
                      max_probes: int = MAX_PROBES) -> Transition:
    """refine_transition(system, result, index, *, lyapunov, tolerance=None, tolerance_cap=None,
    coordinate=0, max_probes=64) -> Transition

    The change between points ``index`` and ``index + 1`` (sweep order) of ``result``, one
    periodic and one unsafe by their classes (``result.lyapunov_class``, or given by the caller
    through ``result``), refined by bisection with state hand-off (module docstring) to
    ``tolerance`` (default: the grid step / 16, at most ``tolerance_cap``); ``lyapunov``: the
    spectrum settings that classify (``sweep``'s keyword).
    """
    i0, i1 = int(index), int(index) + 1
    if result.lyapunov_class is None or not (0 <= i0 and i1 < len(result.values)):
        raise InputError(f"no classified grid step at index {index}", value=index,
                         rule="a sweep with Lyapunov classes; 0 ≤ index < n − 1", fix="sweep with lyapunov=")
    v = np.asarray(result.values, float)
    tol = _check_tolerance(tolerance, tolerance_cap, v[i1] - v[i0])
    left, right = _point(result, i0, coordinate), _point(result, i1, coordinate)
    grid = (float(v[i0]), float(v[i1]))
    unsafe_end = [is_unsafe_class(left.classification), is_unsafe_class(right.classification)]
    periodic_end = [left.classification == "periodic", right.classification == "periodic"]
    if sorted(unsafe_end) != [False, True] or sorted(periodic_end) != [False, True]:
        raise InputError(f"the grid step {grid} is not between a periodic and an unsafe point "
                         f"({left.classification}, {right.classification})", value=grid,
                         rule="one end periodic, the other quasi-periodic/chaotic", fix="pick an onset's grid step")
    saved = dict(system.parameters)
    prober = _Prober(_configured(system, result), result.parameter, result.settings, coordinate)
    base = dict(parameter=result.parameter, direction=result.direction, grid=grid,
                settings={"tolerance": tol, "lyapunov": lyapunov})
    try:
        consistent = (left.period > 0) == periodic_end[0] and (right.period > 0) == periodic_end[1]
        how = []
        if consistent:
            out = _bisect(prober, left, right, lambda a, b: (a.period > 0) != (b.period > 0), tol, [max_probes])
            if len(out) == 1:
                # each end's class: a spectrum on its attractor (the point re-run from its own final state)
                a, b = (prober.run(x.value, x.state, lyapunov) for x in out[0])
                if _confirms(a, b, periodic_end[0]):
                    return Transition(before=a.value, after=b.value, classes=(a.classification, b.classification),
                                      refined=True, probes=prober.n, message=f"refined on the stroboscopic period "
                                      f"to {tol:g}, classes confirmed by spectra", spectra=_spectra(a, b), **base)
                how.append(f"the spectra at {a.value:.6g}/{b.value:.6g} gave {a.classification}/{b.classification}")
            else:
                how.append(f"the period changes {len(out)} times in the step")
        else:
            how.append("the grid's periods and classes disagree")

        def classified(value, state):
            return prober.run(value, state, lyapunov)

        out = _bisect(prober, left, right, lambda a, b: is_unsafe_class(a.classification) != is_unsafe_class(
            b.classification), tol, [max_probes], run=classified)
        if len(out) == 1:
            a, b = out[0]
            return Transition(before=a.value, after=b.value, classes=(a.classification, b.classification),
                              refined=True, probes=prober.n, spectra=_spectra(a, b),
                              message=f"refined on the spectra' classes to {tol:g} ({'; '.join(how)})", **base)
        how.append(f"the class changes {len(out)} times in the step")
    except RefinementFailed as exc:
        how = [str(exc)]
    finally:
        system.configure(saved)
    return Transition(before=left.value, after=right.value, classes=(left.classification, right.classification),
                      refined=False, probes=prober.n, message="located to the grid step: " + "; ".join(how), **base)


def _spectra(a: Point, b: Point) -> tuple:
    return ((a.exponents, a.spread), (b.exponents, b.spread))


def _confirms(a: Point, b: Point, a_periodic: bool) -> bool:
    first, second = (a, b) if a_periodic else (b, a)
    return first.classification == "periodic" and is_unsafe_class(second.classification)


# -- charts ------------------------------------------------------------------------------------------
def _chart_settings(chart) -> dict:
    settings = json.loads(chart.dataset.attrs.get("settings", "{}"))
    if not settings:
        raise InputError("the chart carries no settings", value=None, rule="a ChartResult of lyapunov_chart",
                         fix="pass the chart lyapunov_chart returned")
    return settings


@dataclass(frozen=True)
class OnsetTask:
    """One chart column's onset to refine as a work item (``chart_onset_item`` makes it): the
    ``system`` to rebuild (the chart's FMU, parameters and Ω), the column's grid ``F_values`` in
    ``parameter``, its ``sweep`` and ``lyapunov`` settings, the ``direction``, the grid index of
    the lowest unsafe F (``onset_index``), the chart's ``periods`` of the column, and the
    refinement's ``tolerance`` and ``tolerance_cap`` (``refine_transition``)."""

    system: SystemSpec
    omega: float
    parameter: str
    F_values: tuple
    sweep: dict
    lyapunov: dict
    direction: str
    onset_index: int
    periods: tuple
    tolerance: float | None = None
    tolerance_cap: float | None = None


@dataclass(frozen=True)
class ChartOnset:
    """What ``chart_onset_task`` gives back: the column's refined onset (a failure as data: a
    ``transition`` not refined, its message says why), at Ω = ``omega``, grid onset ``onset_grid``."""

    transition: Transition
    omega: float
    onset_grid: float

    @property
    def success(self) -> bool:
        return self.transition.success

    @property
    def status(self) -> int:
        return self.transition.status

    @property
    def message(self) -> str:
        return self.transition.message

    def as_dict(self) -> dict:
        """``Transition.as_dict()`` with ``omega`` and ``onset_grid``."""
        return {**self.transition.as_dict(), "omega": self.omega, "onset_grid": self.onset_grid}


def chart_onset_item(chart, omega_index: int, direction: str, *, tolerance: float | None = None,
                     tolerance_cap: float | None = None) -> OnsetTask | None:
    """The work item of ``chart_onset_task`` for the lowest unsafe F of column ``omega_index`` of
    ``chart`` in ``direction``, or None if the column has no onset with a periodic neighbour below."""
    s = _chart_settings(chart)
    F = chart.dataset["F"].values
    unsafe = chart.unsafe(direction)[omega_index]
    if not unsafe.any():
        return None
    k = int(np.flatnonzero(unsafe)[0])
    code = chart.dataset["classification"].sel(direction=direction).values[omega_index]
    if k == 0 or code[k - 1] != 0:  # unsafe from the first point, or a failed neighbour: no bracket
        return None
    omega = float(chart.dataset["Omega"].values[omega_index])
    states = s.get("states")
    system = SystemSpec(chart.dataset.attrs["fmu_path"], s["fmu_sha256"], s["tolerance"], s.get("interface"),
                        None if states is None else tuple(states), {**s["parameters"], s["omega_name"]: omega}, {})
    return OnsetTask(system, omega, s["parameter"], tuple(float(x) for x in F), s["sweep"], s["lyapunov"], direction,
                     k, tuple(int(x) for x in chart.dataset["period"].sel(direction=direction).values[omega_index]),
                     tolerance, tolerance_cap)


def chart_onset_task(task: OnsetTask) -> ChartOnset:
    """Refine one chart column's onset (module-level: sent to worker processes): re-run the
    column's sweeps up to the onset (``task`` from ``chart_onset_item``), check them against the
    chart's periods, refine. A failure comes back as data (a Transition not refined)."""
    F = np.asarray(task.F_values, float)
    k, d = task.onset_index, task.direction
    grid = (float(F[k - 1]), float(F[k])) if d == "forward" else (float(F[k]), float(F[k - 1]))
    try:
        system = task.system.open()
        kw = dict(task.sweep, omega=task.omega)
        if d == "forward":
            r = sweep(system, F[: k + 1], task.parameter, direction="forward", **kw)
            index = k - 1  # sweep order = ascending
        else:
            r = bifurcation(system, F, task.parameter, direction="both", **kw)["backward"]
            index = len(F) - 1 - k  # sweep order = descending: F[k] (unsafe) then F[k-1]
        periods = np.asarray(task.periods)
        got = {float(x): int(p) for x, p in zip(r.values, r.period)}
        if any(got.get(float(F[i])) is not None and got[float(F[i])] != periods[i] for i in range(len(F))):
            raise RefinementFailed("the re-run column's periods differ from the chart's")
        classes = np.full(len(r.values), "periodic", dtype=object)
        classes[index + (1 if d == "forward" else 0)] = "unsafe"  # the chart's classes at the bracket
        marked = dataclasses.replace(r, lyapunov_class=np.array(
            ["quasi-periodic" if c == "unsafe" else c for c in classes], dtype=str))
        t = refine_transition(system, marked, index, lyapunov=task.lyapunov, tolerance=task.tolerance,
                              tolerance_cap=task.tolerance_cap)
    except PysweepError as exc:
        t = Transition(task.parameter, d, grid[0], grid[1], ("", ""), False, 0,
                       "located to the grid step: " + str(exc).splitlines()[0], grid)
    return ChartOnset(t, task.omega, float(F[k]))


def refine_chart_onset(chart, omega_index: int, direction: str = "backward", *,
                       tolerance: float | None = None, tolerance_cap: float | None = None) -> Transition | None:
    """refine_chart_onset(chart, omega_index, direction="backward", *, tolerance=None,
    tolerance_cap=None) -> Transition or None

    The lowest unsafe F of one column of a Lyapunov chart, refined (module docstring), in this
    process; None if the column has no onset above a periodic point."""
    task = chart_onset_item(chart, omega_index, direction, tolerance=tolerance, tolerance_cap=tolerance_cap)
    return None if task is None else chart_onset_task(task).transition

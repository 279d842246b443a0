"""Absorber design optimisation: search the absorber's parameters within bounds and a mass budget
for designs that (a) raise the onset F of the unsafe region, (b) shrink the unsafe area of the
F–Ω chart and (c) lower a_hw at the handle (the ISO 5349-1 measuring point, ``pysweep.app.exposure``)
at a named operating point.

Design variables (default bounds in :data:`DEFAULT_BOUNDS`): the cubic absorber stiffness ratio
``krnl2``, the absorber damping ratio ``zeta3``, the mass ratio ``alpha`` = m1/(m_N + b), and the
inerter share ``inerter_fraction`` β = b/(m_N + b) of the absorber's effective mass. β does not
enter the equations (only m2 = m_N + b does); it sets the physical absorber mass
m_N/m1 = (1 − β)/α, which the mass budget bounds: (1 − β)/α ≤ ``mass_budget`` (nominal design:
β = 2/3, α = 17.15, m_N/m1 = 0.0194). Any other settable parameter of the model can be added
to the bounds (e.g. ``kr2``).

Inner evaluation of a design (:func:`evaluate_design`): one HBM stability chart
(``pysweep.charts.stability_chart.stability_chart``) on the chart's Ω columns and on its F grid
extended with the same step up to ``onset_F_max`` (default 2500), its continuation step scaled so
that the F resolution is the chart's. The onset F is the smallest ``sweep_boundary`` over the
columns (where a forward sweep from rest first has no stable periodic solution), searched up to
``onset_F_max``: a design without one is reported as "> onset_F_max" (``onset_capped``). Why
2500: on the 0–500 chart alone 34 of 42 front designs tied at its top (measured again: 188 of
218 feasible designs of a default run have their onset beyond 500); the absorber-free machine
loses stability by itself at F ≈ 2068–2436 over Ω 1.4–1.775 (H = 5; none below 2500 at larger
Ω), so a good absorber's onset lies near 2100–2200 and the search up to 2500 ranks it. The chart
has H = 5 harmonics: near F ≈ 2000 H = 3 places the onset ~130 too low (2036 against 2157 at
H = 5, 2166 at H = 7, and a time-domain loss at 2175, measured). The unsafe area (Ω·F
area of the chart's cells whose forward-path solution is not a stable periodic orbit) stays on the
chart's own F grid. a_hw at the handle at the operating point from
``pysweep.app.exposure.exposure_map`` (HBM where verified, the time domain otherwise, with its
record uncertainty).

Single objectives: ``scipy.optimize.differential_evolution`` (deferred updating, the population
evaluated as one batch on ``pysweep.runner.execution.run_columns``, the mass budget a
``NonlinearConstraint``). The three together: NSGA-II of pymoo (a maintained multi-objective
library); the front is the non-dominated set of the feasible designs evaluated. A run is planned
before anything is written: more than ``evaluation_budget`` (100 000) design evaluations is
refused with the estimate of its time and store size.

Every evaluated design goes to a resumable, locked, checksummed design store
(``pysweep.app.design_store``): with the same seed a re-run asks for the same designs in the same
order, finds the finished ones in the store and continues where it was stopped.

Every design reported (the front, the best of each single-objective run, the nominal design) is
re-checked in the time domain (:func:`verify_design`): a forward FMU sweep over every Ω column of
its chart (Floquet period check of ``pysweep.timedomain.sweep``), up to the design's onset (or
``onset_F_max``) plus one step, whose first loss of periodicity per column must match the chart's
within one F step; and a_hw at the handle at the operating point from the FMU alone. A design
whose check contradicts its stored values is evaluated again from scratch: if the stored values
do not reproduce they are replaced (and the front recomputed); if they do, the design is taken off
the front and reported as contradicted, with both values. So a value its own re-check
contradicts is never reported as a result.
"""
from __future__ import annotations

import hashlib
import json
import math
import time
from dataclasses import dataclass, field

import numpy as np

from pysweep.app.design_settings import (  # noqa: F401 (re-exported: the optimiser's API)
    BYTES_PER_RECORD,
    DEFAULT_BOUNDS,
    EVALUATION_BUDGET,
    NOMINAL_DESIGN,
    OBJECTIVES,
    SECONDS_PER_EVALUATION,
    SPLIT,
    DesignSettings,
    check_run,
    mass_ratio,
    plan_evaluations,
)
from pysweep.app.design_store import DesignStore, design_key
from pysweep.app.exposure import exposure_map
from pysweep.charts.stability_chart import stability_chart
from pysweep.equations.modelfunctions import ModelFunctions
from pysweep.fmi.system import FMUSystem
from pysweep.plots.style import pyplot, save_figure
from pysweep.results import Status
from pysweep.runner.execution import run_columns
from pysweep.timedomain.sweep import sweep
from pysweep.toolchain import build_fmu

__all__ = ["DEFAULT_BOUNDS", "NOMINAL_DESIGN", "OBJECTIVES", "BatchEvaluator", "DesignSettings", "DesignStore",
           "DesignCheck", "DesignEvaluation", "DesignTask", "OptimisationResult", "SearchSettings", "VerifyTask", "design_key",
           "evaluate_design", "mass_ratio", "minimise", "non_dominated",
           "optimise_absorber", "plan_evaluations", "plot_front", "verify_design"]


def _model_parameters(design: dict) -> dict:
    return {k: float(v) for k, v in design.items() if k != SPLIT}


def _none_if_nan(v):
    return None if v is None or not math.isfinite(v) else float(v)


@dataclass(frozen=True)
class DesignTask:
    """One design to evaluate as a work item: its ``design`` ({parameter: value}) and the
    optimiser's ``settings`` (``DesignSettings.to_json()``)."""

    design: dict
    settings: dict


@dataclass(frozen=True)
class VerifyTask:
    """One design's time-domain re-check as a work item: its ``design``, the optimiser's
    ``settings`` (``DesignSettings.to_json()``) and the evaluation to check (as stored)."""

    design: dict
    settings: dict
    result: dict


_EVALUATION_HEAD = ("mass_ratio", "onset_F", "onset_capped", "unsafe_area", "a_hw", "feasible", "status", "message")
_EVALUATION_CHART = ("onset_Omega", "onset_by_column", "unsafe_cells", "a_hw_uncertainty", "a_hw_method",
                     "a_hw_periodic", "a_hw_hand_arm_mass")


@dataclass(frozen=True)
class DesignEvaluation:
    """What ``evaluate_design`` gives back: success/status/message (status 0 ok, 1 the chart or the
    exposure failed in part, 3 over the mass budget: not evaluated), ``mass_ratio``, ``feasible``,
    and for a feasible design onset_F (``onset_F_max`` when ``onset_capped``), onset_Omega,
    onset_by_column (per Ω, None: none up to onset_F_max), unsafe_area, unsafe_cells (the chart's
    (nF, nΩ) 0/1), a_hw (handle) with a_hw_uncertainty, a_hw_method, a_hw_periodic,
    a_hw_hand_arm_mass; ``wall_time``. ``as_dict()``: the record the design store keeps."""

    mass_ratio: float
    feasible: bool
    status: int
    message: str
    wall_time: float
    onset_F: float = math.nan
    onset_capped: bool = False
    unsafe_area: float = math.nan
    a_hw: float = math.nan
    onset_Omega: float | None = None
    onset_by_column: list | None = None
    unsafe_cells: list | None = None
    a_hw_uncertainty: float | None = None
    a_hw_method: int | None = None
    a_hw_periodic: bool | None = None
    a_hw_hand_arm_mass: float | None = None

    @property
    def success(self) -> bool:
        return self.status == 0

    def as_dict(self) -> dict:
        """The stored record: the head, the chart's and the exposure's values (a feasible design's
        only), the wall time, in that order."""
        names = _EVALUATION_HEAD + (_EVALUATION_CHART if self.feasible else ()) + ("wall_time",)
        return {name: getattr(self, name) for name in names}


def evaluate_design(task: DesignTask) -> DesignEvaluation:
    """The inner evaluation of one design (module level, for the executor): its HBM stability
    chart and its exposure at the operating point (``DesignEvaluation``)."""
    design = task.design
    s = DesignSettings.from_json(task.settings)
    t0 = time.perf_counter()
    ratio = mass_ratio(design)
    if not ratio <= s.mass_budget * (1 + 1e-12):
        return DesignEvaluation(ratio, False, 3, f"mass m_N/m1 = {ratio:.4g} over the budget {s.mass_budget:g}",
                                time.perf_counter() - t0)
    fns = _model_functions(s.model)
    params = _model_parameters(design)
    F, Om, F_on = s.grid("F"), s.grid("Omega"), s.onset_grid()
    # the continuation's step is relative to the F range: scaled, the F resolution is the 0-F chart's
    ch = stability_chart(fns, F=F_on, Omega=Om, n_harmonics=s.n_harmonics, parameters=params,
                         h_max=s.h_max * float(F[-1]) / float(F_on[-1]))
    b = ch.sweep_boundary
    found = np.isfinite(b)
    unsafe = ~(ch.dominant[: len(F)] < 1.0)
    dF, dO = s.F_step, (Om[-1] - Om[0]) / (len(Om) - 1)
    Fop, Oop = s.operating_point
    em = exposure_map(fns, F=[Fop], Omega=[Oop], parameters=params, n_harmonics=s.exposure_harmonics,
                      fmu=build_fmu(s.model).path)
    ok = ch.success and em.success
    return DesignEvaluation(
        ratio, True, 0 if ok else 1, "ok" if ok else f"chart: {ch.message}; exposure: {em.message}",
        time.perf_counter() - t0, onset_F=float(np.min(b[found])) if found.any() else float(F_on[-1]),
        onset_capped=not bool(found.any()), unsafe_area=float(unsafe.sum() * dF * dO), a_hw=float(em.a_hw_handle[0, 0]),
        onset_Omega=float(Om[int(np.nanargmin(b))]) if found.any() else None,
        onset_by_column=[_none_if_nan(v) for v in b], unsafe_cells=unsafe.astype(int).tolist(),
        a_hw_uncertainty=float(em.u_handle[0, 0]), a_hw_method=int(em.method[0, 0]),
        a_hw_periodic=bool(em.periodic[0, 0]), a_hw_hand_arm_mass=float(em.a_hw_hand_arm_mass[0, 0]))


_FNS_CACHE: dict = {}


def _model_functions(name):
    if name not in _FNS_CACHE:  # a worker compiles the model once
        _FNS_CACHE[name] = ModelFunctions.from_name(name)
    return _FNS_CACHE[name]


class BatchEvaluator:
    """Evaluate batches of designs: from the store, else ``task(DesignTask(design, context))`` on
    the executor (``workers``, ``scheduler``), storing each result as it arrives (a result with
    ``as_dict()`` as that dict). ``n_evaluated`` counts fresh evaluations."""

    def __init__(self, task, store: DesignStore, names, *, context=None, workers: int | None = 1, scheduler=None,
                 max_evaluations: int | None = None):
        self.task, self.store, self.names, self.context = task, store, tuple(names), context
        self.workers, self.scheduler, self.max_evaluations = workers, scheduler, max_evaluations
        self.n_evaluated = 0
        self.n_cached = 0

    def design(self, x) -> dict:
        return {n: float(v) for n, v in zip(self.names, np.asarray(x, float).tolist())}

    def __call__(self, xs) -> list[dict]:
        designs = [self.design(x) for x in xs]
        out: list = [self.store.get(d) for d in designs]
        first: dict = {}  # a design twice in one batch is evaluated once
        todo = []
        for i, r in enumerate(out):
            if r is None and first.setdefault(design_key(designs[i]), i) == i:
                todo.append((i, DesignTask(designs[i], self.context)))
        self.n_cached += len(designs) - len(todo)
        if self.max_evaluations is not None and self.n_evaluated + len(todo) > self.max_evaluations:
            raise KeyboardInterrupt(f"max_evaluations = {self.max_evaluations} reached")  # a planned stop

        def on_result(i, res):
            self.store.append(designs[i], res.as_dict() if hasattr(res, "as_dict") else res)
            out[i] = self.store.get(designs[i])  # as stored (and as a resumed run reads it)
            self.n_evaluated += 1

        run_columns(self.task, todo, workers=self.workers, scheduler=self.scheduler, on_result=on_result)
        return [r if r is not None else out[first[design_key(d)]] for r, d in zip(out, designs)]


def minimise(evaluator: BatchEvaluator, score, bounds, *, constraint=None, seed: int = 1, maxiter: int = 20,
             popsize: int = 6, tol: float = 1e-6, polish: bool = False, init: str = "latinhypercube"):
    """``minimise(evaluator, score, bounds, constraint=None, seed=1, maxiter=20, popsize=6)``: scipy's
    differential evolution on ``score(result) -> float`` with the population evaluated as one batch
    by ``evaluator``. ``constraint``: (fun(x) -> float, upper) for ``NonlinearConstraint``."""
    from scipy.optimize import NonlinearConstraint, differential_evolution

    def batch_map(fun, xs):
        return [score(r) for r in evaluator(list(xs))]

    kw = {}
    if constraint is not None:
        kw["constraints"] = (NonlinearConstraint(constraint[0], -np.inf, constraint[1]),)
    return differential_evolution(lambda x: score(evaluator([x])[0]), bounds, seed=seed, maxiter=maxiter,
                                  popsize=popsize, tol=tol, polish=polish, init=init, updating="deferred",
                                  workers=batch_map, **kw)


def _scores(r: dict) -> np.ndarray:
    """Objective vector (all minimised): −onset_F, unsafe_area, a_hw; infeasible/failed → +inf."""
    if not r.get("feasible", False) or r.get("status", 1) not in (0,):
        return np.full(3, np.inf)
    v = np.array([-r["onset_F"], r["unsafe_area"], r["a_hw"]], float)
    return np.where(np.isfinite(v), v, np.inf)


def non_dominated(points: np.ndarray) -> np.ndarray:
    """Boolean mask of the non-dominated rows of ``points`` (n, k) (minimisation; duplicates kept once)."""
    P = np.asarray(points, float)
    n = len(P)
    keep = np.isfinite(P).all(axis=1)
    for i in range(n):
        if not keep[i]:
            continue
        dom = np.all(P <= P[i], axis=1) & np.any(P < P[i], axis=1)
        dup = np.all(P == P[i], axis=1) & (np.arange(n) < i)
        if dom.any() or (dup & keep).any():
            keep[i] = False
    return keep


def _boundaries_agree(td, hbm, swept, dF: float) -> bool:
    """A time-domain first loss of periodicity (a swept grid value, or None) against the chart's
    boundary (None: none up to onset_F_max): within one F step, or both out of the swept range
    (no swept grid point at or past the chart's boundary)."""
    reachable = hbm is not None and bool(np.any(np.asarray(swept) >= hbm - 1e-9))
    if td is None:
        return not reachable
    return hbm is not None and abs(td - hbm) <= dF + 1e-9


def _probed(grid, boundary, dF: float, F_top: float) -> np.ndarray:
    """The sweep's F values: the grid, plus probes just past the chart's boundary (dF/16, dF/4 and
    dF beyond it), so that a loss of stability between two grid values is seen where it is."""
    if boundary is None:
        return grid
    probes = [boundary + dF * k for k in (1 / 16, 1 / 4, 1.0) if boundary + dF * k <= F_top + 1e-9]
    return np.unique(np.concatenate([grid, probes]))


def verify_design(task: VerifyTask) -> DesignCheck:
    """``verify_design(VerifyTask(design, settings_json, result)) -> DesignCheck``: the time-domain re-check of one
    design. For every Ω column of its chart a forward FMU sweep (Floquet period check of
    ``pysweep.timedomain.sweep``) over the chart's F grid, continued with the same step up to the design's
    onset (``onset_F_max`` when capped) plus one step, with probes dF/16, dF/4 and dF past the
    column's boundary (a loss between two grid values is seen): its first non-periodic F per column against
    the chart's ``onset_by_column``, the smallest against ``onset_F``, and its classes on the
    chart's cells against ``unsafe_cells`` (reported, not required: a cell next to a boundary may
    differ). a_hw at the handle at the operating point from the FMU alone (256 samples per
    period) against ``a_hw`` within 2e-3 plus both uncertainties. ``checked``: every comparison
    that is required agrees."""
    design, res = task.design, task.result
    s = DesignSettings.from_json(task.settings)
    params = _model_parameters(design)
    F, Om, dF = s.grid("F"), s.grid("Omega"), s.F_step
    F_on = s.onset_grid()
    F_top = max(float(F[-1]), min(float(F_on[-1]), float(res["onset_F"]) + dF))
    grid = F_on[F_on <= F_top + 1e-9]
    hbm_cols = res.get("onset_by_column") or [None] * len(Om)
    td_cols, cells, ok_cols, messages, swept = [], np.zeros((len(F), len(Om)), int), [], [], []
    with FMUSystem(build_fmu(s.model).path, parameters=params) as system:
        for j, om in enumerate(Om):
            values = _probed(grid, hbm_cols[j], dF, F_top)
            r = sweep(system, values, "F", direction="forward", omega=float(om), n_transient=200, n_periods=30)
            lost = np.flatnonzero((r.period == 0) & r.done)
            td_cols.append(float(r.values[lost[0]]) if lost.size else None)
            rows = np.searchsorted(values, F)  # the chart's own F values are among the swept ones
            cells[:, j] = ((r.period[rows] == 0) | ~r.done[rows]).astype(int)
            ok_cols.append(_boundaries_agree(td_cols[-1], hbm_cols[j], values, dF))
            swept.append(values)
            if not r.success:
                messages.append(f"Omega = {om:g}: {r.message}")
    found = [v for v in td_cols if v is not None]
    td_onset = min(found) if found else None
    onset_agrees = _boundaries_agree(td_onset, None if res.get("onset_capped") else res["onset_F"],
                                     np.concatenate(swept), dF)
    Fop, Oop = s.operating_point
    em = exposure_map(s.model, F=[Fop], Omega=[Oop], parameters=params, method="time-domain", samples_per_period=256)
    a_td, u_td = float(em.a_hw_handle[0, 0]), float(em.u_handle[0, 0])
    rel = abs(a_td - res["a_hw"]) / a_td if a_td > 0 else math.nan
    a_hw_agrees = bool(rel <= 2e-3 + u_td + float(res.get("a_hw_uncertainty", 0.0)))
    class_agrees = bool(em.periodic[0, 0]) == bool(res.get("a_hw_periodic", res.get("a_hw_method", 1) == 0))
    stored_cells = np.asarray(res.get("unsafe_cells", cells), int)
    cells_agree = float(np.mean(stored_cells == cells)) if stored_cells.shape == cells.shape else math.nan
    dO = (Om[-1] - Om[0]) / (len(Om) - 1)
    return DesignCheck({"F_checked_to": F_top, "td_onset_F": td_onset, "onset_F": res["onset_F"], "onset_agrees": onset_agrees,
            "td_onset_by_column": td_cols, "columns_agree": bool(all(ok_cols)),
            "td_unsafe_area": float(cells.sum() * dF * dO), "cells_agree": cells_agree,
            "td_a_hw": a_td, "td_a_hw_uncertainty": u_td, "a_hw": res["a_hw"], "a_hw_rel_diff": rel,
            "a_hw_agrees": a_hw_agrees, "td_periodic_at_operating_point": bool(em.periodic[0, 0]),
            "class_agrees": class_agrees,
            "checked": bool(onset_agrees and all(ok_cols) and a_hw_agrees and class_agrees and not messages),
            "sweep_message": "; ".join(messages) or "ok"}, Status.FAILED if messages else Status.OK,
                       "; ".join(messages) or "ok")


def _fmt_onset(res: dict) -> str:
    return f"> {res['onset_F']:g}" if res.get("onset_capped") else f"{res['onset_F']:.4g}"


@dataclass(frozen=True)
class DesignCheck:
    """What ``verify_design`` gives back: ``values``, the record of the time-domain re-check the
    optimiser keeps (its comparisons, ``checked`` among them: a finding, not a failure), and
    whether the re-check's sweeps ran: success/status/message (``Status.FAILED`` with the failed columns
    named when a sweep failed). ``as_dict()``: that record."""

    values: dict
    status: int
    message: str

    @property
    def success(self) -> bool:
        return self.status == 0

    def as_dict(self) -> dict:
        return dict(self.values)


@dataclass(frozen=True)
class OptimisationResult:
    """Result of :func:`optimise_absorber`.

    Attributes: ``designs`` (list of {"design", "result"} of every evaluated design, in order),
    ``best`` ({objective: record}) from the single-objective runs, ``front`` (records on the Pareto
    front, each with its time-domain ``check``, all agreeing), ``contradicted`` (records whose
    values their own check contradicts, reproduced on re-evaluation: off the front, both values
    shown), ``nominal`` (the paper's design, evaluated and checked), ``settings``,
    ``n_evaluated`` (fresh), ``n_resumed`` (found in the store), ``store_rejected`` (records the
    store dropped and recomputed), ``recomputed`` (stored results that did not reproduce and were
    replaced), ``wall_time``, success/status/message, ``timings``."""

    designs: list
    best: dict
    front: list
    nominal: dict
    settings: dict
    n_evaluated: int
    n_resumed: int
    wall_time: float
    success: bool
    status: int
    message: str
    timings: dict = field(default_factory=dict)
    contradicted: list = field(default_factory=list)
    store_rejected: list = field(default_factory=list)
    recomputed: list = field(default_factory=list)

    def _labelled(self):
        return ([("nominal", self.nominal)] + [(f"best {k}", v) for k, v in self.best.items()]
                + [(f"front {i}", r) for i, r in enumerate(self.front)]
                + [(f"contradicted {i}", r) for i, r in enumerate(self.contradicted)])

    def table(self) -> list[dict]:
        """One row per reported design (numbers; ``onset_capped``: no onset up to onset_F_max,
        ``td_onset_F`` None: no loss of periodicity up to ``F_checked_to``)."""
        rows = []
        for label, rec in self._labelled():
            res = rec["result"]
            row = {"design": label, **rec["design"], "m_N/m1": res["mass_ratio"], "onset_F": res["onset_F"],
                   "onset_capped": bool(res.get("onset_capped")), "unsafe_area": res["unsafe_area"],
                   "a_hw handle": res["a_hw"]}
            chk = rec.get("check")
            if chk:
                row.update(td_onset_F=chk["td_onset_F"], F_checked_to=chk["F_checked_to"], td_a_hw=chk["td_a_hw"],
                           checked=chk["checked"])
            rows.append(row)
        return rows

    def _display(self) -> tuple[list, list]:
        """(columns, rows of text) of the table: onsets as "> F" where none was found below F."""
        rows = []
        for r in self.table():
            r = dict(r)
            r["onset_F"] = f"> {r['onset_F']:g}" if r.pop("onset_capped") else r["onset_F"]
            if "td_onset_F" in r:
                top = r.pop("F_checked_to")
                r["td_onset_F"] = f"> {top:.4g}" if r["td_onset_F"] is None else r["td_onset_F"]
            rows.append(r)
        cols = list(dict.fromkeys(k for r in rows for k in r))
        fmt = lambda v: f"{v:.4g}" if isinstance(v, float) else str(v)  # noqa: E731
        return cols, [[fmt(r.get(c, "")) for c in cols] for r in rows]

    def table_markdown(self) -> str:
        cols, rows = self._display()
        return "\n".join(["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)] +
                         ["| " + " | ".join(r) + " |" for r in rows])

    def summary(self) -> dict:
        capped = sum(1 for r in self.front if r["result"].get("onset_capped"))
        return {"n_designs": len(self.designs), "n_evaluated": self.n_evaluated, "n_resumed": self.n_resumed,
                "n_front": len(self.front), "n_front_onset_capped": capped,
                "onset_F_max": self.settings.get("onset_F_max"),
                "front_checked": bool(self.front) and all(r.get("check", {}).get("checked", False) for r in self.front),
                "n_contradicted": len(self.contradicted), "store_rejected": list(self.store_rejected),
                "recomputed": list(self.recomputed), "table": self.table(), "settings": self.settings,
                "wall_time": self.wall_time, "timings": self.timings, "success": self.success, "status": self.status,
                "message": self.message}

    def report_blocks(self) -> list[dict]:
        """The design search as paragraphs and a table (the blocks of ``exposure_section``)."""
        s = self.summary()
        cols, rows = self._display()
        text = (f"Absorber design search (`pysweep optimise`: differential evolution per objective, NSGA-II on all "
                f"three, {s['n_designs']} designs). onset_F: the smallest F over the chart's Ω columns where a forward "
                f"sweep from rest loses its stable periodic solution (HBM stability chart), searched up to "
                f"F = {s['onset_F_max']:g} (\"> {s['onset_F_max']:g}\": none below it; {s['n_front_onset_capped']} of "
                f"{s['n_front']} front designs); unsafe_area on the chart's own F grid; a_hw at the handle (m/s²) at "
                f"the operating point. td_*: the time-domain re-check of every reported design over all Ω columns "
                f"of its chart: {'all agree' if s['front_checked'] else 'NOT all agree'}"
                + (f"; {s['n_contradicted']} designs whose values their own check contradicts are off the front"
                   if s["n_contradicted"] else "") + ".")
        return [{"kind": "para", "text": text}, {"kind": "table", "header": cols, "rows": rows}]


def optimise_absorber(settings: DesignSettings | None = None, *, store=None, fresh: bool = False,
                      objectives=OBJECTIVES, pareto: bool = True, seed: int = 1, maxiter: int = 4,
                      popsize: int = 4, pareto_generations: int = 4, pareto_population: int = 12,
                      verify: bool = True, workers: int | None = 1, scheduler=None,
                      max_evaluations: int | None = None,
                      evaluation_budget: int = EVALUATION_BUDGET) -> OptimisationResult:
    """``optimise_absorber(settings=DesignSettings(), store=None, objectives=("onset", "area", "a_hw"),
    pareto=True, seed=1, maxiter=4, popsize=4, pareto_generations=4, pareto_population=12,
    verify=True, workers=1, evaluation_budget=100000) -> OptimisationResult``: single-objective
    DE runs for each of ``objectives``, then (``pareto``) NSGA-II on the three; the front = the
    non-dominated feasible designs evaluated, each re-checked in the time domain (module
    docstring). ``store``: path of the design store (``pysweep.app.design_store``: resumable, locked;
    ``fresh`` starts it over, and refuses a path that is not a design store). Every argument is
    checked, and the run planned against ``evaluation_budget``, before the store is opened.
    ``max_evaluations``: stop (as KeyboardInterrupt) before exceeding that many fresh evaluations
    (tests of resumption)."""
    t0 = time.perf_counter()
    s = settings or DesignSettings()
    objectives = tuple(objectives)
    check_run(s, objectives=objectives, seed=seed, maxiter=maxiter, popsize=popsize, pareto=pareto,
              pareto_generations=pareto_generations, pareto_population=pareto_population, workers=workers,
              scheduler=scheduler, evaluation_budget=evaluation_budget)
    fns = _model_functions(s.model)
    for name in s.names:
        if name != SPLIT:
            fns.parameter_index(name)
    sj = s.to_json()
    st = DesignStore(store, {"settings": sj, "seed": seed, "objectives": list(objectives), "pareto": pareto,
                             "maxiter": maxiter, "popsize": popsize, "pareto_generations": pareto_generations,
                             "pareto_population": pareto_population}, fresh=fresh)
    search = SearchSettings(objectives, pareto, seed, maxiter, popsize, pareto_generations, pareto_population, verify,
                            workers, scheduler, max_evaluations)
    try:
        return _run(s, sj, st, fns, search, t0)
    finally:
        st.close()


@dataclass(frozen=True)
class SearchSettings:
    """How ``optimise_absorber`` searches and checks (its keywords of the same names)."""

    objectives: tuple
    pareto: bool
    seed: int
    maxiter: int
    popsize: int
    pareto_generations: int
    pareto_population: int
    verify: bool
    workers: int | None
    scheduler: object
    max_evaluations: int | None


def _run(s: DesignSettings, sj: dict, st: DesignStore, fns, search: SearchSettings, t0: float) -> OptimisationResult:
    objectives, seed, workers, scheduler = search.objectives, search.seed, search.workers, search.scheduler
    ev = BatchEvaluator(evaluate_design, st, s.names, context=sj, workers=workers, scheduler=scheduler,
                        max_evaluations=search.max_evaluations)
    bounds = [b for _, b in s.bounds]
    names = s.names
    default_split = NOMINAL_DESIGN[SPLIT]

    def mass_of(x):
        d = dict(zip(names, x))
        return (1 - d.get(SPLIT, default_split)) / d["alpha"]

    timings = {}
    best = {}
    for k, obj in enumerate(objectives):
        t = time.perf_counter()
        i = OBJECTIVES.index(obj)
        res = minimise(ev, lambda r, i=i: float(_scores(r)[i]) if np.isfinite(_scores(r)[i]) else 1e30, bounds,
                       constraint=(mass_of, s.mass_budget) if "alpha" in names else None, seed=seed + k,
                       maxiter=search.maxiter, popsize=search.popsize)
        d = ev.design(res.x)
        best[obj] = {"design": d, "result": st.get(d) or ev([res.x])[0], "scipy_message": str(res.message)}
        timings[f"de_{obj}"] = time.perf_counter() - t
    if search.pareto:
        t = time.perf_counter()
        _nsga2(ev, names, bounds, mass_of if "alpha" in names else None, s.mass_budget, seed,
               search.pareto_generations, search.pareto_population)
        timings["nsga2"] = time.perf_counter() - t
    nominal_design = {n: NOMINAL_DESIGN.get(n, fns.defaults.get(n)) for n in names}
    nominal = {"design": nominal_design, "result": ev([[nominal_design[n] for n in names]])[0]}
    cols = [OBJECTIVES.index(o) for o in objectives] if objectives else [0, 1, 2]
    t = time.perf_counter()
    front, contradicted, recomputed = _checked_front(st, sj, cols, [nominal] + list(best.values()), search.verify,
                                                     workers, scheduler)
    for rec in [nominal] + list(best.values()):
        rec["result"] = st.get(rec["design"])  # as re-checked (a record that did not reproduce was replaced)
    if search.verify:
        timings["verification"] = time.perf_counter() - t
    recs = st.records()
    ok = bool(front) and all(r["result"]["status"] == 0 for r in front)
    msg = "ok" if ok else ("no feasible design whose time-domain check agrees" if not front
                           else "some front designs had failed parts")
    return OptimisationResult(recs, best, front, nominal, sj, ev.n_evaluated, st.n_resumed,
                              time.perf_counter() - t0, ok, 0 if ok else 1, msg, timings, contradicted,
                              list(st.rejected), recomputed)


_COMPARED = ("onset_F", "onset_capped", "onset_by_column", "unsafe_area", "a_hw", "feasible", "status")


def _checked_front(st: DesignStore, sj: dict, cols, extra: list, verify: bool, workers, scheduler, rounds: int = 6):
    """The front of the store's records, every member (and each of ``extra``) re-checked in the
    time domain; a contradicted record is evaluated again: replaced if it does not reproduce (then
    the front is recomputed), otherwise taken off the front (``extra`` records stay, flagged by
    their check). Returns (front, contradicted, recomputed keys)."""
    checks: dict[str, dict] = {}
    off: dict[str, dict] = {}
    again_done: set = set()
    recomputed: list[str] = []
    for _ in range(rounds):
        recs = [r for r in st.records() if design_key(r["design"]) not in off]
        S = np.array([_scores(r["result"]) for r in recs]) if recs else np.zeros((0, 3))
        mask = non_dominated(S[:, cols]) if len(S) else np.zeros(0, bool)
        front = [dict(recs[i]) for i in np.flatnonzero(mask)]
        if not verify:
            return front, [], recomputed
        on_front = {design_key(r["design"]) for r in front}
        checkable = [r for r in front + extra if np.isfinite(_scores(st.get(r["design"]))).all()]  # feasible, computed
        todo = {design_key(r["design"]): r["design"] for r in checkable if design_key(r["design"]) not in checks}
        items = [(k, VerifyTask(d, sj, st.get(d))) for k, d in todo.items()]
        run_columns(verify_design, items, workers=workers, scheduler=scheduler,
                    on_result=lambda k, c: checks.__setitem__(k, c.as_dict()))
        changed = False
        for k in sorted({design_key(r["design"]) for r in checkable}):
            if checks[k]["checked"]:
                continue
            design, stored = st.results[k]["design"], st.results[k]["result"]
            if k not in again_done:
                again_done.add(k)
                again = evaluate_design(DesignTask(design, sj)).as_dict()
                if any(again.get(f) != stored.get(f) for f in _COMPARED):  # the stored values did not reproduce
                    st.replace(design, again)
                    recomputed.append(k)
                    checks.pop(k)
                    changed = True
                    continue
            if k in on_front:  # reproduced, and still contradicted by the time domain
                off[k] = {"design": design, "result": stored, "check": checks[k]}
                changed = True
        if not changed:
            break
    for r in front + extra:
        r["result"] = st.get(r["design"])
        r["check"] = checks.get(design_key(r["design"]))
    front = [r for r in front if r["check"] is not None and r["check"]["checked"]]
    return front, list(off.values()), recomputed


def _nsga2(ev, names, bounds, mass_of, budget, seed, generations, population):
    """NSGA-II (pymoo) on the three objectives, the population evaluated as one batch."""
    # imported here: pymoo's import costs ~0.5 s and only the front search needs it
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.core.problem import Problem
    from pymoo.optimize import minimize

    lo = np.array([b[0] for b in bounds])
    hi = np.array([b[1] for b in bounds])

    class _P(Problem):
        def __init__(self):
            super().__init__(n_var=len(names), n_obj=3, n_ieq_constr=1 if mass_of else 0, xl=lo, xu=hi)

        def _evaluate(self, X, out, *args, **kwargs):
            res = ev([x for x in X])
            Fv = np.array([_scores(r) for r in res])
            out["F"] = np.where(np.isfinite(Fv), Fv, 1e30)
            if mass_of:
                out["G"] = np.array([[mass_of(x) - budget] for x in X])

    minimize(_P(), NSGA2(pop_size=population), ("n_gen", generations), seed=seed, verbose=False)


def plot_front(result: OptimisationResult, path):
    """Figure: the evaluated designs and the front in the (onset F, unsafe area) and (onset F, a_hw
    at the handle) planes, the paper's nominal design marked; onsets searched up to onset_F_max
    (a capped design is drawn at it)."""
    plt = pyplot()

    R = [r["result"] for r in result.designs if r["result"].get("feasible") and r["result"]["status"] == 0]
    Fr = [r["result"] for r in result.front]
    nom = result.nominal["result"]
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.2), constrained_layout=True)
    for ax, key, label in ((axes[0], "unsafe_area", "unsafe area (Ω·F)"), (axes[1], "a_hw", "a_hw at the handle (m/s²)")):
        ax.plot([r["onset_F"] for r in R], [r[key] for r in R], ".", color="0.6", label="evaluated")
        ax.plot([r["onset_F"] for r in Fr], [r[key] for r in Fr], "o", color="C0", label="Pareto front (checked)")
        if result.contradicted:
            C = [r["result"] for r in result.contradicted]
            ax.plot([r["onset_F"] for r in C], [r[key] for r in C], "x", color="C3", label="contradicted by its check")
        ax.plot([nom["onset_F"]], [nom[key]], "r*", ms=14, label="nominal (paper)")
        cap = result.settings.get("onset_F_max")
        if cap:
            ax.axvline(cap, color="0.5", lw=0.8, ls="--")
        ax.set_xlabel("onset F of the unsafe region" + (f" (searched up to {cap:g})" if cap else ""))
        ax.set_ylabel(label)
    axes[0].legend(fontsize=8)
    return save_figure(fig, path, dpi=120)


def settings_digest(settings: dict) -> str:
    return hashlib.sha256(json.dumps(settings, sort_keys=True).encode()).hexdigest()[:12]

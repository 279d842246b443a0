"""Absorber design optimisation: search the absorber's parameters within bounds and a mass budget
for designs that (a) raise the onset F of the unsafe region, (b) shrink the unsafe area of the
F–Ω chart and (c) lower a_hw of the operator's hand at a named operating point.

Design variables (default bounds in :data:`DEFAULT_BOUNDS`): the cubic absorber stiffness ratio
``krnl2``, the absorber damping ratio ``zeta3``, the mass ratio ``alpha`` = m1/(m_N + b), and the
inerter share ``inerter_fraction`` β = b/(m_N + b) of the absorber's effective mass. β does not
enter the equations (only m2 = m_N + b does); it sets the physical absorber mass
m_N/m1 = (1 − β)/α, which the mass budget bounds: (1 − β)/α ≤ ``mass_budget`` (nominal design:
β = 2/3, α = 17.15, m_N/m1 = 0.0194). Any other settable parameter of the model can be added
to the bounds (e.g. ``kr2``).

Inner evaluation of a design (:func:`evaluate_design`): the fast HBM stability chart
(``pysweep.hbm.stability_chart.stability_chart``, coarse grid) gives the onset F (the smallest
``sweep_boundary`` over Ω: where a forward sweep from rest first has no stable periodic solution;
``F_max`` of the chart when it has none — a saturated objective: such designs tie on it, so
widen the F grid to rank them) and the unsafe area (Ω·F area of the cells whose
forward-path solution is not a stable periodic orbit); ``pysweep.exposure.exposure_map`` at the
operating point gives a_hw (HBM where verified, time domain otherwise).

Single objectives: ``scipy.optimize.differential_evolution`` (deferred updating, the population
evaluated as one batch on ``pysweep.execution.run_columns``, the mass budget a
``NonlinearConstraint``). The three together: NSGA-II of pymoo (a maintained multi-objective
library); the reported front is the non-dominated set of every feasible design evaluated.
Every evaluated design goes to a resumable JSON-lines store (one line per design, appended and
fsynced; a torn last line from a kill is ignored; another run's settings are refused): with the
same seed a re-run asks for the same designs in the same order, finds the finished ones in the
store and continues where it was stopped. Every design on the reported front is re-checked in
the time domain (:func:`verify_design`: a forward FMU sweep at the chart's onset column, with
the Floquet period check of ``pysweep.sweep``, and a_hw from the FMU at the operating point).
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pysweep.build import build_fmu
from pysweep.errors import InputError, UnknownNameError
from pysweep.execution import StoreMismatchError, run_columns
from pysweep.exposure import exposure_map
from pysweep.hbm.stability_chart import stability_chart
from pysweep.modelfunctions import ModelFunctions
from pysweep.plots.style import pyplot, save_figure
from pysweep.sweep import sweep
from pysweep.system import FMUSystem

DEFAULT_BOUNDS = {"krnl2": (0.5e-8, 5.0e-8), "zeta3": (0.004, 0.03), "alpha": (10.0, 40.0),
                  "inerter_fraction": (0.0, 0.8)}
NOMINAL_DESIGN = {"krnl2": 1.9e-8, "zeta3": 0.0083, "alpha": 17.15, "inerter_fraction": 2 / 3}
OBJECTIVES = ("onset", "area", "a_hw")  # all minimised as: -onset_F, unsafe_area, a_hw
SPLIT = "inerter_fraction"


def mass_ratio(design: dict) -> float:
    """Physical absorber mass m_N/m1 = (1 − β)/α of a design."""
    return (1.0 - float(design.get(SPLIT, NOMINAL_DESIGN[SPLIT]))) / float(design.get("alpha", NOMINAL_DESIGN["alpha"]))


@dataclass(frozen=True)
class DesignSettings:
    """What an evaluation depends on (stored with the results; a store refuses other settings).

    Keywords: chart grids ``F`` and ``Omega`` (start, stop, count), ``n_harmonics`` of the chart,
    ``operating_point`` (F, Ω) for a_hw, ``mass_budget`` (m_N/m1), ``h_max`` (the chart's largest
    continuation step: its cost is the branch length over h_max, not the grid), ``bounds``, ``model``."""

    F: tuple = (0.0, 500.0, 21)
    Omega: tuple = (1.4, 2.0, 9)
    n_harmonics: int = 3
    operating_point: tuple = (100.0, 1.6903)
    exposure_harmonics: int = 7
    mass_budget: float = 0.03
    h_max: float = 0.05
    bounds: tuple = tuple(DEFAULT_BOUNDS.items())
    model: str = "nondimensional"

    def __post_init__(self):
        for name in ("F", "Omega"):
            g = getattr(self, name)
            if len(g) != 3 or not int(g[2]) >= 2 or not g[1] > g[0]:
                raise InputError(f"{name} grid {g!r}", value=g, rule="(start, stop, count) with stop > start, count ≥ 2",
                                 fix=f"e.g. {name}=(0, 500, 21)")
        if not (0 < self.mass_budget < 1):
            raise InputError(f"mass_budget = {self.mass_budget!r}", value=self.mass_budget,
                             rule="0 < m_N/m1 budget < 1", fix="e.g. mass_budget=0.03 (nominal design: 0.0194)")
        for name, (lo, hi) in self.bounds:
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                raise InputError(f"bounds of {name}: ({lo}, {hi})", value=(lo, hi), rule="finite lo < hi",
                                 fix=f"--bound {name}=LO:HI")

    @property
    def names(self) -> tuple:
        return tuple(n for n, _ in self.bounds)

    def grid(self, name):
        a, b, n = getattr(self, name)
        return np.linspace(float(a), float(b), int(n))

    @classmethod
    def from_json(cls, d: dict) -> DesignSettings:
        kw = dict(d)
        for k in ("F", "Omega", "operating_point"):
            kw[k] = tuple(kw[k])
        kw["bounds"] = tuple((n, tuple(b)) for n, b in kw["bounds"])
        return cls(**kw)

    def to_json(self) -> dict:
        return json.loads(json.dumps({k: getattr(self, k) for k in self.__dataclass_fields__}, default=list))


def _model_parameters(design: dict) -> dict:
    return {k: float(v) for k, v in design.items() if k != SPLIT}


def evaluate_design(item) -> dict:
    """``evaluate_design((design, settings_json)) -> dict``: the inner evaluation (module level, for
    the executor): onset_F, unsafe_area, a_hw, mass_ratio, feasible, status, message, wall_time."""
    design, sj = item
    s = DesignSettings.from_json(sj)
    t0 = time.perf_counter()
    out = {"mass_ratio": mass_ratio(design), "onset_F": math.nan, "unsafe_area": math.nan, "a_hw": math.nan,
           "feasible": mass_ratio(design) <= s.mass_budget * (1 + 1e-12), "status": 0, "message": "ok"}
    if not out["feasible"]:
        out.update(status=3, message=f"mass m_N/m1 = {out['mass_ratio']:.4g} over the budget {s.mass_budget:g}")
        out["wall_time"] = time.perf_counter() - t0
        return out
    fns = _model_functions(s.model)
    params = _model_parameters(design)
    F, Om = s.grid("F"), s.grid("Omega")
    ch = stability_chart(fns, F=F, Omega=Om, n_harmonics=s.n_harmonics, parameters=params, h_max=s.h_max)
    onset = float(np.nanmin(ch.sweep_boundary)) if np.isfinite(ch.sweep_boundary).any() else float(F.max())
    unsafe = ~(ch.dominant < 1.0)
    dF, dO = (F[-1] - F[0]) / (len(F) - 1), (Om[-1] - Om[0]) / (len(Om) - 1)
    Fop, Oop = s.operating_point
    em = exposure_map(fns, F=[Fop], Omega=[Oop], parameters=params, n_harmonics=s.exposure_harmonics,
                      fmu=build_fmu(s.model).path)
    out.update(onset_F=onset, unsafe_area=float(unsafe.sum() * dF * dO), a_hw=float(em.a_hw_hand[0, 0]),
               a_hw_method=int(em.method[0, 0]), onset_Omega=float(Om[int(np.nanargmin(ch.sweep_boundary))])
               if np.isfinite(ch.sweep_boundary).any() else math.nan)
    if not (ch.success and em.success):
        out.update(status=1, message=f"chart: {ch.message}; exposure: {em.message}")
    out["wall_time"] = time.perf_counter() - t0
    return out


_FNS_CACHE: dict = {}


def _model_functions(name):
    if name not in _FNS_CACHE:  # a worker compiles the model once
        _FNS_CACHE[name] = ModelFunctions.from_name(name)
    return _FNS_CACHE[name]


def design_key(design: dict) -> str:
    """Exact key of a design (repr of each float, sorted names)."""
    return json.dumps({k: float.hex(float(v)) for k, v in sorted(design.items())})


class DesignStore:
    """A resumable store of evaluated designs: a JSON-lines file whose first line holds the
    settings; then one line per design ``{"key", "design", "result"}``."""

    def __init__(self, path, settings: dict, *, fresh: bool = False):
        self.path = None if path is None else Path(path)
        self.settings = json.loads(json.dumps(settings, sort_keys=True))
        self.results: dict[str, dict] = {}
        self.order: list[str] = []
        self.n_resumed = 0
        if self.path is None:
            return
        if fresh and self.path.exists():
            self.path.unlink()
        if self.path.exists():
            with open(self.path) as fh:
                lines = fh.read().split("\n")
            try:
                head = json.loads(lines[0])
            except (json.JSONDecodeError, IndexError) as exc:
                raise InputError(f"{self.path} is not a design store ({exc})", value=str(self.path),
                                 fix=f"delete {self.path}, pass --fresh or choose another --store") from exc
            stored = head.get("settings", {})
            if stored != self.settings:
                diff = {k: (stored.get(k), self.settings.get(k)) for k in sorted(set(stored) | set(self.settings))
                        if stored.get(k) != self.settings.get(k)}
                raise StoreMismatchError(self.path, diff)
            for line in lines[1:]:
                if not line.strip():
                    continue
                try:
                    rec = json.loads(line)
                except json.JSONDecodeError:
                    continue  # a line torn by a kill: that design is recomputed
                self._add(rec["key"], rec["design"], rec["result"])
            self.n_resumed = len(self.results)
            if lines[-1]:  # the file ends in a torn line: start the next record on a line of its own
                with open(self.path, "a") as fh:
                    fh.write("\n")
        else:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            tmp = self.path.with_name(f".{self.path.name}.{os.getpid()}.tmp")
            tmp.write_text(json.dumps({"kind": "pysweep design store", "settings": self.settings}) + "\n")
            os.replace(tmp, self.path)

    def _add(self, key, design, result):
        if key not in self.results:
            self.order.append(key)
        self.results[key] = {"design": design, "result": result}

    def append(self, design: dict, result: dict) -> None:
        key = design_key(design)
        self._add(key, design, result)
        if self.path is not None:
            line = json.dumps({"key": key, "design": design, "result": result}, default=float)
            with open(self.path, "a") as fh:
                fh.write(line + "\n")
                fh.flush()
                os.fsync(fh.fileno())

    def get(self, design: dict):
        r = self.results.get(design_key(design))
        return None if r is None else r["result"]

    def records(self) -> list[dict]:
        return [self.results[k] for k in self.order]


class BatchEvaluator:
    """Evaluate batches of designs: from the store, else ``task`` on the executor (``workers``,
    ``scheduler``), storing each result as it arrives. ``n_evaluated`` counts fresh evaluations."""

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
                todo.append((i, (designs[i], self.context)))
        self.n_cached += len(designs) - len(todo)
        if self.max_evaluations is not None and self.n_evaluated + len(todo) > self.max_evaluations:
            raise KeyboardInterrupt(f"max_evaluations = {self.max_evaluations} reached")  # a planned stop

        def on_result(i, res):
            out[i] = res
            self.store.append(designs[i], res)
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


def verify_design(item) -> dict:
    """``verify_design((design, settings_json, result)) -> dict``: the time-domain re-check of one
    design: a forward FMU sweep over the chart's F grid at the chart's onset column (Floquet period
    check of ``pysweep.sweep``) → its first non-periodic F and the class at the operating point;
    a_hw at the operating point from the FMU alone (``method="time-domain"``)."""
    design, sj, res = item
    s = DesignSettings.from_json(sj)
    params = _model_parameters(design)
    F = s.grid("F")
    Om_on = res.get("onset_Omega")
    Om_on = float(s.grid("Omega")[0]) if Om_on is None or not np.isfinite(Om_on) else float(Om_on)
    fmu = build_fmu(s.model).path
    with FMUSystem(fmu, parameters=params) as system:
        r = sweep(system, F, "F", direction="forward", omega=Om_on, n_transient=200, n_periods=30)
    nonper = np.flatnonzero((r.period == 0) & r.done)
    td_onset = float(r.values[nonper[0]]) if nonper.size else float(F.max())
    Fop, Oop = s.operating_point
    em = exposure_map(s.model, F=[Fop], Omega=[Oop], parameters=params, method="time-domain",
                      samples_per_period=256)
    a_td = float(em.a_hw_hand[0, 0])
    dF = float(F[1] - F[0])
    return {"onset_Omega": Om_on, "td_onset_F": td_onset, "onset_F": res["onset_F"],
            "onset_agrees": bool(abs(td_onset - res["onset_F"]) <= dF + 1e-9),
            "td_a_hw": a_td, "a_hw": res["a_hw"],
            "a_hw_rel_diff": float(abs(a_td - res["a_hw"]) / a_td) if a_td > 0 else math.nan,
            "td_periodic_at_operating_point": bool(em.periodic[0, 0]),
            "hbm_periodic_at_operating_point": bool(res.get("a_hw_method", 1) == 0),
            "class_agrees": bool(em.periodic[0, 0]) == bool(res.get("a_hw_method", 1) == 0),
            "status": r.status, "sweep_message": r.message}


@dataclass(frozen=True)
class OptimisationResult:
    """Result of :func:`optimise_absorber`.

    Attributes: ``designs`` (list of {"design", "result"} of every evaluated design, in order),
    ``best`` ({objective: record}) from the single-objective runs, ``front`` (records on the Pareto
    front, each with its time-domain ``check``), ``nominal`` (the paper's design, evaluated and
    checked), ``settings``, ``n_evaluated`` (fresh), ``n_resumed`` (found in the store),
    ``wall_time``, success/status/message."""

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

    def table(self) -> list[dict]:
        rows = []
        for label, rec in [("nominal", self.nominal)] + [(f"best {k}", v) for k, v in self.best.items()] + \
                [(f"front {i}", r) for i, r in enumerate(self.front)]:
            row = {"design": label, **rec["design"], "m_N/m1": rec["result"]["mass_ratio"],
                   "onset_F": rec["result"]["onset_F"], "unsafe_area": rec["result"]["unsafe_area"],
                   "a_hw": rec["result"]["a_hw"]}
            chk = rec.get("check")
            if chk:
                row.update(td_onset_F=chk["td_onset_F"], td_a_hw=chk["td_a_hw"],
                           checked=chk["onset_agrees"] and chk["class_agrees"])
            rows.append(row)
        return rows

    def table_markdown(self) -> str:
        rows = self.table()
        cols = list(dict.fromkeys(k for r in rows for k in r))
        fmt = lambda v: f"{v:.4g}" if isinstance(v, float) else str(v)  # noqa: E731
        return "\n".join(["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)] +
                         ["| " + " | ".join(fmt(r.get(c, "")) for c in cols) + " |" for r in rows])

    def summary(self) -> dict:
        return {"n_designs": len(self.designs), "n_evaluated": self.n_evaluated, "n_resumed": self.n_resumed,
                "n_front": len(self.front), "front_checked": all(r.get("check", {}).get("onset_agrees", False)
                                                               and r["check"]["class_agrees"] for r in self.front),
                "table": self.table(), "settings": self.settings, "wall_time": self.wall_time,
                "timings": self.timings, "success": self.success, "status": self.status, "message": self.message}


def optimise_absorber(settings: DesignSettings | None = None, *, store=None, fresh: bool = False,
                      objectives=OBJECTIVES, pareto: bool = True, seed: int = 1, maxiter: int = 4,
                      popsize: int = 4, pareto_generations: int = 4, pareto_population: int = 12,
                      verify: bool = True, workers: int | None = 1, scheduler=None,
                      max_evaluations: int | None = None) -> OptimisationResult:
    """``optimise_absorber(settings=DesignSettings(), store=None, objectives=("onset", "area", "a_hw"),
    pareto=True, seed=1, maxiter=4, popsize=4, pareto_generations=4, pareto_population=12,
    verify=True, workers=1) -> OptimisationResult``: single-objective DE runs for each of
    ``objectives``, then (``pareto``) NSGA-II on the three; the front = non-dominated feasible
    designs of all evaluated; each front design and the nominal one verified in the time domain.
    ``store``: path of the JSON-lines design store (resumable); ``max_evaluations``: stop (as
    KeyboardInterrupt) before exceeding that many fresh evaluations (tests of resumption)."""
    t0 = time.perf_counter()
    s = settings or DesignSettings()
    for o in objectives:
        if o not in OBJECTIVES:
            raise UnknownNameError(o, "objective", list(OBJECTIVES))
    fns = _model_functions(s.model)
    for name in s.names:
        if name != SPLIT:
            fns.parameter_index(name)
    sj = s.to_json()
    st = DesignStore(store, {"settings": sj, "seed": seed, "objectives": list(objectives), "pareto": pareto,
                             "maxiter": maxiter, "popsize": popsize, "pareto_generations": pareto_generations,
                             "pareto_population": pareto_population}, fresh=fresh)
    ev = BatchEvaluator(evaluate_design, st, s.names, context=sj, workers=workers, scheduler=scheduler,
                        max_evaluations=max_evaluations)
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
                       maxiter=maxiter, popsize=popsize)
        d = ev.design(res.x)
        best[obj] = {"design": d, "result": st.get(d) or ev([res.x])[0], "scipy_message": str(res.message)}
        timings[f"de_{obj}"] = time.perf_counter() - t
    if pareto:
        t = time.perf_counter()
        _nsga2(ev, names, bounds, mass_of if "alpha" in names else None, s.mass_budget, seed,
               pareto_generations, pareto_population)
        timings["nsga2"] = time.perf_counter() - t
    nominal_design = {n: NOMINAL_DESIGN.get(n, fns.defaults.get(n)) for n in names}
    nominal = {"design": nominal_design, "result": ev([[nominal_design[n] for n in names]])[0]}
    recs = st.records()
    S = np.array([_scores(r["result"]) for r in recs]) if recs else np.zeros((0, 3))
    cols = [OBJECTIVES.index(o) for o in objectives]
    mask = non_dominated(S[:, cols]) if len(S) else np.zeros(0, bool)
    front = [dict(recs[i]) for i in np.flatnonzero(mask)]
    if verify:
        t = time.perf_counter()
        items = [(i, (r["design"], sj, r["result"])) for i, r in enumerate(front + [nominal])]
        checks = {}
        run_columns(verify_design, items, workers=workers, scheduler=scheduler,
                    on_result=lambda i, c: checks.__setitem__(i, c))
        for i, r in enumerate(front):
            r["check"] = checks[i]
        nominal["check"] = checks[len(front)]
        timings["verification"] = time.perf_counter() - t
    ok = all(r["result"]["status"] == 0 for r in front) and len(front) > 0
    msg = "ok" if ok else ("no feasible design evaluated" if not front else "some front designs had failed parts")
    return OptimisationResult(recs, best, front, nominal, sj, ev.n_evaluated, st.n_resumed,
                              time.perf_counter() - t0, ok, 0 if ok else 1, msg, timings)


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
    """Figure: the evaluated designs and the front in the (onset F, unsafe area) and (onset F, a_hw)
    planes, the paper's nominal design marked."""
    plt = pyplot()

    R = [r["result"] for r in result.designs if r["result"].get("feasible") and r["result"]["status"] == 0]
    Fr = [r["result"] for r in result.front]
    nom = result.nominal["result"]
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.2), constrained_layout=True)
    for ax, key, label in ((axes[0], "unsafe_area", "unsafe area (Ω·F)"), (axes[1], "a_hw", "a_hw hand (m/s²)")):
        ax.plot([r["onset_F"] for r in R], [r[key] for r in R], ".", color="0.6", label="evaluated")
        ax.plot([r["onset_F"] for r in Fr], [r[key] for r in Fr], "o", color="C0", label="Pareto front")
        ax.plot([nom["onset_F"]], [nom[key]], "r*", ms=14, label="nominal (paper)")
        ax.set_xlabel("onset F of the unsafe region")
        ax.set_ylabel(label)
    axes[0].legend(fontsize=8)
    return save_figure(fig, path, dpi=120)


def settings_digest(settings: dict) -> str:
    return hashlib.sha256(json.dumps(settings, sort_keys=True).encode()).hexdigest()[:12]

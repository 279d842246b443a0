"""What an absorber design search depends on, and the checks of a run before it starts: the design
settings, the bounds, the evaluation budget. Light on purpose (numpy only): the command line checks its
arguments with it before it imports the optimiser (``pysweep.app.optimise`` re-exports every name)."""
from __future__ import annotations

import json
import math
from dataclasses import dataclass

import numpy as np

from pysweep.app import defaults
from pysweep.errors import InputError, UnknownNameError
from pysweep.runner.execution_check import check_execution

DEFAULT_BOUNDS = {"krnl2": (0.5e-8, 5.0e-8), "zeta3": (0.004, 0.03), "alpha": (10.0, 40.0),
                  "inerter_fraction": (0.0, 0.8)}
NOMINAL_DESIGN = {"krnl2": 1.9e-8, "zeta3": 0.0083, "alpha": 17.15, "inerter_fraction": 2 / 3}
OBJECTIVES = ("onset", "area", "a_hw")  # all minimised as: -onset_F, unsafe_area, a_hw
SPLIT = "inerter_fraction"
#: At most this many design evaluations per run (overridable: ``evaluation_budget``).
EVALUATION_BUDGET = 100_000
#: For the estimate in a refusal: seconds per evaluation on one core and bytes per stored record
#: (measured: 2.2-2.4 s with the 0-500 chart; the extended onset search adds to it).
SECONDS_PER_EVALUATION = 3.0
BYTES_PER_RECORD = 2500


def mass_ratio(design: dict) -> float:
    """Physical absorber mass m_N/m1 = (1 − β)/α of a design."""
    return (1.0 - float(design.get(SPLIT, NOMINAL_DESIGN[SPLIT]))) / float(design.get("alpha", NOMINAL_DESIGN["alpha"]))


@dataclass(frozen=True)
class DesignSettings:
    """What an evaluation depends on (stored with the results; a store refuses other settings).

    Keywords: chart grids ``F`` and ``Omega`` (start, stop, count), ``n_harmonics`` of the chart,
    ``operating_point`` (F, Ω) for a_hw, ``mass_budget`` (m_N/m1), ``h_max`` (the 0–F chart's
    largest continuation step: its cost is the branch length over h_max, not the grid),
    ``onset_F_max`` (the onset is searched up to it: "> onset_F_max" beyond), ``bounds``, ``model``."""

    F: tuple = (0.0, 500.0, 21)
    Omega: tuple = (1.4, 2.0, 9)
    n_harmonics: int = 5
    operating_point: tuple = (100.0, 1.6903)
    exposure_harmonics: int = 7
    mass_budget: float = 0.03
    h_max: float = 0.05
    onset_F_max: float = 2500.0
    bounds: tuple = tuple(DEFAULT_BOUNDS.items())
    model: str = defaults.MODEL

    def __post_init__(self):
        for name in ("F", "Omega"):
            g = getattr(self, name)
            if not (isinstance(g, (tuple, list)) and len(g) == 3 and all(_finite(v) for v in g)
                    and float(g[2]) == int(g[2]) and int(g[2]) >= 2 and g[1] > g[0]):
                raise InputError(f"{name} grid {g!r}", value=g, rule="(start, stop, count) with stop > start, count ≥ 2",
                                 fix=f"e.g. {name}=(0, 500, 21)")
        if self.F[0] < 0 or self.Omega[0] <= 0:
            raise InputError(f"grids F {self.F!r}, Omega {self.Omega!r}", value=[self.F[0], self.Omega[0]],
                             rule="F ≥ 0 (the branches start from rest), Omega > 0", fix="e.g. F=(0, 500, 21)")
        if not (_finite(self.mass_budget) and 0 < self.mass_budget < 1):
            raise InputError(f"mass_budget = {self.mass_budget!r}", value=self.mass_budget,
                             rule="0 < m_N/m1 budget < 1", fix="e.g. mass_budget=0.03 (nominal design: 0.0194)")
        if not (_finite(self.onset_F_max) and self.onset_F_max >= self.F[1]):
            raise InputError(f"onset_F_max = {self.onset_F_max!r}", value=self.onset_F_max,
                             rule=f"a finite F ≥ the chart's largest F ({self.F[1]:g})", fix="e.g. onset_F_max=2500")
        if not (_finite(self.h_max) and 0 < self.h_max <= 0.5):
            raise InputError(f"h_max = {self.h_max!r}", value=self.h_max, rule="0 < h_max ≤ 0.5", fix="h_max=0.05")
        for name, n in (("n_harmonics", self.n_harmonics), ("exposure_harmonics", self.exposure_harmonics)):
            if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= 50:
                raise InputError(f"{name} = {n!r}", value=n, rule="a whole number 1-50", fix=f"{name}=3")
        op = self.operating_point
        if not (isinstance(op, (tuple, list)) and len(op) == 2 and all(_finite(v) for v in op) and op[0] >= 0 < op[1]):
            raise InputError(f"operating_point = {op!r}", value=op, rule="(F ≥ 0, Ω > 0)",
                             fix="e.g. operating_point=(100, 1.6903)")
        for item in self.bounds:
            if not (isinstance(item, (tuple, list)) and len(item) == 2 and isinstance(item[0], str)
                    and isinstance(item[1], (tuple, list)) and len(item[1]) == 2):
                raise InputError(f"bounds entry {item!r}", value=item, rule="(name, (lo, hi))",
                                 fix="--bound NAME=LO:HI")
            name, (lo, hi) = item
            if not (_finite(lo) and _finite(hi) and lo < hi):
                raise InputError(f"bounds of {name}: ({lo}, {hi})", value=(lo, hi), rule="finite lo < hi",
                                 fix=f"--bound {name}=LO:HI")

    @property
    def names(self) -> tuple:
        return tuple(n for n, _ in self.bounds)

    def grid(self, name):
        a, b, n = getattr(self, name)
        return np.linspace(float(a), float(b), int(n))

    @property
    def F_step(self) -> float:
        a, b, n = self.F
        return (float(b) - float(a)) / (int(n) - 1)

    def onset_grid(self) -> np.ndarray:
        """The chart's F grid extended with the same step (or a slightly smaller one) to onset_F_max."""
        F = self.grid("F")
        k = int(math.ceil((self.onset_F_max - F[-1]) / self.F_step - 1e-9))
        return F if k <= 0 else np.concatenate([F, np.linspace(F[-1], self.onset_F_max, k + 1)[1:]])

    @classmethod
    def from_json(cls, d: dict) -> DesignSettings:
        if not isinstance(d, dict) or not set(d) <= set(cls.__dataclass_fields__):
            raise InputError("the design settings are not a settings object", value=str(d)[:80],
                             rule=f"a dict with the keys {sorted(cls.__dataclass_fields__)}", fix="DesignSettings(...)")
        kw = dict(d)
        try:
            for k in ("F", "Omega", "operating_point"):
                if k in kw:
                    kw[k] = tuple(kw[k])
            if "bounds" in kw:
                kw["bounds"] = tuple((n, tuple(b)) for n, b in kw["bounds"])
        except (TypeError, ValueError):
            raise InputError("the design settings have malformed grids or bounds", value=str(d)[:80],
                             rule="grids (start, stop, count), bounds [(name, (lo, hi)), ...]", fix="DesignSettings(...)") from None
        return cls(**kw)

    def to_json(self) -> dict:
        return json.loads(json.dumps({k: getattr(self, k) for k in self.__dataclass_fields__}, default=list))


def _finite(v) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool) and math.isfinite(v)


def plan_evaluations(n_variables: int, *, objectives=OBJECTIVES, pareto: bool = True, maxiter: int = 4,
                     popsize: int = 4, pareto_generations: int = 4, pareto_population: int = 12) -> int:
    """The number of design evaluations a run asks for at most (DE: max(5, popsize·n) members ×
    (maxiter + 1) generations per objective; NSGA-II: population × generations; the nominal)."""
    de = len(objectives) * max(5, popsize * n_variables) * (maxiter + 1)
    return int(de + (pareto_population * pareto_generations if pareto else 0) + 1)


def _check_count(name: str, value, minimum: int) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise InputError(f"{name} = {value!r} is not a whole number ≥ {minimum}", value=value,
                         rule=f"{name} ≥ {minimum}", fix=f"e.g. --{name.replace('_', '-')} {max(minimum, 4)}")


def check_run(settings: DesignSettings, *, objectives, seed, maxiter, popsize, pareto, pareto_generations,
              pareto_population, workers, scheduler, evaluation_budget: int = EVALUATION_BUDGET) -> int:
    """Refuse a run that cannot start or would not fit, before anything is created or deleted;
    returns the planned number of evaluations."""
    for o in objectives:
        if o not in OBJECTIVES:
            raise UnknownNameError(o, "objective", list(OBJECTIVES))
    if not objectives and not pareto:
        raise InputError("no objective and no Pareto search", value=list(objectives),
                         rule="at least one single-objective run or the Pareto front", fix="--objectives onset,area,a_hw")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed < 2 ** 32:
        raise InputError(f"seed = {seed!r} is not a whole number 0 ≤ seed < 2**32", value=seed,
                         rule="the optimisers' seed is a whole number 0 ≤ seed < 2**32", fix="e.g. --seed 1")
    for name, value, lo in (("maxiter", maxiter, 1), ("popsize", popsize, 1), ("generations", pareto_generations, 1),
                            ("population", pareto_population, 2), ("evaluation_budget", evaluation_budget, 1)):
        _check_count(name, value, lo)
    check_execution(workers=workers, scheduler=scheduler)
    n = plan_evaluations(len(settings.bounds), objectives=objectives, pareto=pareto, maxiter=maxiter, popsize=popsize,
                         pareto_generations=pareto_generations, pareto_population=pareto_population)
    if n > evaluation_budget:
        cores = workers or 1
        hours = n * SECONDS_PER_EVALUATION / 3600 / cores
        raise InputError(
            f"this run asks for up to {n:.3g} design evaluations (≈ {hours:.3g} h on {cores} worker"
            f"{'s' if cores > 1 else ''} at ~{SECONDS_PER_EVALUATION:g} s each, a store of ≈ "
            f"{n * BYTES_PER_RECORD / 1e9:.3g} GB)", value=n,
            rule=f"at most {evaluation_budget} evaluations per run (DE: popsize × variables × (maxiter + 1) per "
                 "objective; NSGA-II: population × generations)",
            fix="lower --population/--generations/--popsize/--maxiter, or raise --evaluation-budget")
    return n

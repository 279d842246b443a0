"""The F–Ω stability chart (Alabi, Gupta & Barry 2023, Fig. 3), vectorised across the grid.

Method: for every Ω column at once, batched pseudo-arclength continuation of the HBM residual in F
from rest (F = 0, X = 0) up to ``overshoot``·max(F) (default 1.25, so that pieces coming back into
the chart after a fold above max F are seen) — one stacked ``np.linalg.solve`` per Newton
iteration for all columns, per-column step sizes — so folds in F are passed and every coexisting
periodic solution on the branch is found. At every branch point the Floquet multipliers come from
a batched RK4 monodromy (``n_steps`` per period) whose Jacobian along the orbit is synthesised from
its exact Fourier coefficients: for a degree-d polynomial nonlinearity ∂f/∂x(t) holds harmonics up
to (d−1)H, so it is sampled at 2(d−1)H+1 phases (model functions called once per point) and
evaluated at the RK4 nodes by one matrix product; or (``stability="hill"``) from Hill's method on
the HBM Jacobian. The branch is then cut at each F of the grid (interpolation between branch
points in arclength, with the monodromy matrix interpolated across multiplier collisions:
:func:`analyse_column`):

* ``dominant`` — |μ_dom| of the solution a forward sweep from rest is on (the branch from rest;
  at a fold the path jumps to the next piece of the branch on which F increases, preferring a
  stable one);
* ``n_solutions`` / ``n_stable`` — how many branch crossings (periodic solutions) exist at (F, Ω)
  and how many of them are stable;
* ``boundary`` (per Ω) — the first F along the branch from rest where it loses stability: |μ_dom|
  reaches 1, or the branch folds, with its ``bifurcation`` type (fold / period-doubling /
  Neimark–Sacker);
* ``sweep_boundary`` (per Ω) — the first F where the forward-sweep path has no stable periodic
  solution left: where a fold jump lands on a stable piece this is that piece's later
  Neimark–Sacker (or period-doubling) point, otherwise it equals ``boundary``. This is what a
  time-domain forward sweep from rest measures as its first loss of periodicity.

The continuation and the monodromies run on compiled C kernels generated from the model
(:mod:`pysweep.hbm.kernels`, ``kernel="auto"``) or on the NumPy reference path
(``kernel="numpy"``); the two agree to rounding.

Only the branch connected to rest is continued: solutions on isolas are not counted, nor pieces
that return below max F only after a fold above ``overshoot``·max F.

Accuracy notes (measured, nondimensional model): the H = 1 monodromy of a truncated orbit can call
the middle (saddle) piece of an S-shaped response stable (|μ| down to 0.61 on the piece from
F = 375 back to 312 at Ω = 1.6; at H = 3 and 5 ≥ 0.99, reaching 1 only at the folds), so n_stable
at H = 1 is too large there; H = 1 Hill misses the Neimark–Sacker loss
altogether (|μ| = 0.55 at Ω = 1.45, F = 210, converged 1.058). Use H ≥ 3 for the boundaries.
"""
from __future__ import annotations

import json
import multiprocessing
import os
import time
from dataclasses import dataclass, field

import numpy as np
import xarray as xr

from pysweep.charts.column_analysis import analyse_column
from pysweep.equations.modelfunctions import describe_equations
from pysweep.errors import InputError
from pysweep.hbm.batch_continuation import batch_continuation
from pysweep.hbm.floquet import BIFURCATION_CODES, check_n_steps
from pysweep.hbm.frf import _functions, _names
from pysweep.hbm.kernels import compiled_hbm
from pysweep.hbm.residual import HBMProblem
from pysweep.provenance import provenance_attrs
from pysweep.results import Outcome
from pysweep.runner.execution import current_graph

#: the one definition of the chart's "no stable" fraction (CLI, figure and report quote it)
NO_STABLE_DEFINITION = ("no stable periodic solution: the fraction of the chart's (F, Ω) grid points at which "
                        "none of the periodic solutions on the branch continued from rest is stable")


COLUMNS_PER_TASK = 20  # Ω columns per task when a chart is distributed (a task of ~0.3-1 s at the paper's grids)


@dataclass(frozen=True)
class ModelSource:
    """Where a worker process gets the model's functions from: a shipped model ``name`` (or a class
    in the Modelica file ``mo``), or the Model Exchange ``fmu`` at a path."""

    name: str | None = None
    mo: str | None = None
    fmu: str | None = None

    def functions(self):
        key = (self.name, self.mo, self.fmu)
        if key not in _FUNCTIONS:  # once per process: workers keep the compiled model between tasks
            from pysweep.equations.modelfunctions import ModelFunctions, fmu_functions

            _FUNCTIONS[key] = fmu_functions(self.fmu) if self.fmu else ModelFunctions.from_name(self.name, self.mo)
        return _FUNCTIONS[key]


_FUNCTIONS: dict = {}


def _source_of(model) -> ModelSource:
    if isinstance(model, ModelSource):
        return model
    if isinstance(model, str):
        return ModelSource(name=model)
    raise InputError(f"a distributed stability chart needs the model by name, not {type(model).__name__}",
                     value=type(model).__name__, rule="model = a shipped model's name or a ModelSource",
                     fix="pass stability_chart('nondimensional', ...) or ModelSource(fmu=PATH)")


@dataclass(frozen=True)
class BlockSettings:
    """The ``stability_chart`` keywords every block of Ω columns of a distributed chart is computed
    with (all but ``Omega``, ``progress`` and ``scheduler``)."""

    F: np.ndarray
    n_harmonics: int
    parameters: dict | None
    n_steps: int
    n_samples: int | None
    forcing_frequency: str
    amplitude_name: str
    h_max: float
    stability: str
    overshoot: float
    kernel: str
    threads: int | None

    def keywords(self) -> dict:
        return {name: getattr(self, name) for name in self.__dataclass_fields__}


@dataclass(frozen=True)
class StabilityBlockTask:
    """One block of Ω columns of a chart as a work item: the ``model`` a worker rebuilds, the
    block's ``Omega`` values and the chart's ``settings``."""

    model: ModelSource
    Omega: np.ndarray
    settings: BlockSettings


def stability_block(task: StabilityBlockTask) -> StabilityChart:
    """One block of Ω columns of a chart (module-level: sent to worker processes)."""
    return stability_chart(task.model.functions(), Omega=task.Omega, **task.settings.keywords())


def _chart_in_blocks(model, settings: BlockSettings, Om, scheduler, columns_per_task: int,
                     t_start: float) -> StabilityChart:
    """The chart computed as blocks of Ω columns on ``run_columns`` (a task graph's executor, or the
    Dask cluster at ``scheduler``), put back together in Ω order."""
    from pysweep.runner.execution import run_columns

    if isinstance(columns_per_task, bool) or not isinstance(columns_per_task, (int, np.integer)) or columns_per_task < 1:
        raise InputError(f"columns_per_task = {columns_per_task!r}", value=columns_per_task,
                         rule="a whole number >= 1", fix="columns_per_task=20")
    source = _source_of(model)
    blocks = [Om[i:i + int(columns_per_task)] for i in range(0, len(Om), int(columns_per_task))]
    items = [(k, StabilityBlockTask(source, b, settings)) for k, b in enumerate(blocks)]
    parts: dict = {}
    run_columns(stability_block, items, scheduler=scheduler, on_result=parts.__setitem__,
                description="stability chart columns")
    return _joined([parts[k] for k in range(len(blocks))], time.perf_counter() - t_start)


def _joined(parts: list, wall_time: float) -> StabilityChart:
    """One chart from blocks of its Ω columns (the arrays side by side, counters summed)."""
    first = parts[0]
    cat = lambda name, axis=0: np.concatenate([getattr(p, name) for p in parts], axis=axis)  # noqa: E731
    status = cat("column_status")
    ok = bool(np.all(status == 0))
    msg = "ok" if ok else f"{int(np.sum(status != 0))} columns did not reach max F (see column_status)"
    Om = cat("Omega")
    timings = {k: sum(p.timings.get(k, 0) for p in parts) for k in first.timings if k != "branch_points_per_column"}
    timings["branch_points_per_column"] = float(sum(p.timings["branch_points_per_column"] * len(p.Omega) for p in parts)
                                                / len(Om))
    settings = dict(first.settings, Omega=[float(Om.min()), float(Om.max()), len(Om)], tasks=len(parts))
    return StabilityChart(first.F, Om, cat("dominant", 1), cat("n_solutions", 1), cat("n_stable", 1), cat("boundary"),
                          cat("bifurcation"), cat("sweep_boundary"), cat("sweep_bifurcation"), cat("first_jump"), status,
                          first.n_harmonics, first.n_samples, first.n_steps, ok, 0 if ok else 1, msg, wall_time,
                          timings, settings, first.parameters)


def select_kernels(problem, parameter: str, n_steps: int, kernel: str = "auto"):
    """``-> Outcome`` (the kernels or None, and a note): the batch kernels for ``kernel`` = "auto", "compiled" or
    "numpy" (see :func:`stability_chart`); ``note`` says which path runs and why."""
    if kernel not in ("auto", "compiled", "numpy"):
        raise InputError(f"kernel = {kernel!r}", value=kernel, rule="'auto', 'compiled' or 'numpy'",
                         fix="use kernel='auto' (default) or 'numpy' (the reference path)")
    if kernel == "numpy":
        return Outcome(None, "NumPy reference path (requested)")
    kern, note = compiled_hbm(problem, parameter, n_steps)
    if kern is None and kernel == "compiled":
        raise InputError(f"compiled kernels are not available: {note}", value=kernel,
                         rule="kernel='compiled' needs a model with a CasADi graph and a C compiler",
                         fix="use kernel='auto' or 'numpy', or install gcc")
    return Outcome(kern, note)


def default_threads() -> int:
    """One thread per CPU this process may use, or 1 in a worker process (multiprocessing or a
    Dask nanny), whose sibling workers use the other CPUs."""
    if multiprocessing.parent_process() is not None:
        return 1
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def _check_grid(values, name):
    v = np.atleast_1d(np.asarray(values, float))
    if v.ndim != 1 or v.size < 1:
        raise InputError(f"the {name} grid has {v.size} points", value=v.size,
                         rule="a grid has at least 1 point", fix=f"e.g. {name} = np.linspace(...)")
    if not np.all(np.isfinite(v)):
        raise InputError(f"the {name} grid has non-finite values", value=v, rule="finite values",
                         fix="remove NaN/inf")
    return v


@dataclass(frozen=True)
class StabilityChart:
    """The F–Ω stability chart.

    Arrays (nF × nΩ grid):
        F (nF,), Omega (nΩ,);
        dominant (nF, nΩ): |μ_dom| of the solution the forward-sweep path is on (the branch from
            rest, jumping at folds as in :func:`analyse_column`);
        n_solutions, n_stable (nF, nΩ) int: periodic solutions on the continued branch at (F, Ω)
            and how many are stable;
        boundary (nΩ,): first F where the branch followed from rest loses stability, before any
            jump (NaN: stable up to max F); a fold is given at its located F;
        bifurcation (nΩ,) int: BIFURCATION_CODES of that crossing;
        sweep_boundary (nΩ,), sweep_bifurcation (nΩ,): first F where the forward-sweep path has
            no stable periodic solution (= where a time-domain forward sweep from rest should first
            lose periodicity) and its type; equal to boundary unless the first loss is a fold whose
            jump lands on a stable piece;
        first_jump (nΩ,): F of the first fold jump of the path (NaN: none);
        column_status (nΩ,): 0 ok, 1 step limit, 2 step below h_min (continuation failed).
    Also: n_harmonics, n_samples, n_steps (RK4 per period), wall_time, timings (dict), settings.
    """

    F: np.ndarray
    Omega: np.ndarray
    dominant: np.ndarray
    n_solutions: np.ndarray
    n_stable: np.ndarray
    boundary: np.ndarray
    bifurcation: np.ndarray
    sweep_boundary: np.ndarray
    sweep_bifurcation: np.ndarray
    first_jump: np.ndarray
    column_status: np.ndarray
    n_harmonics: int
    n_samples: int
    n_steps: int
    success: bool
    status: int
    message: str
    wall_time: float
    timings: dict = field(default_factory=dict)
    settings: dict = field(default_factory=dict)
    parameters: dict = field(default_factory=dict)

    def to_dataset(self):


        attrs = provenance_attrs(self.settings, parameters=self.parameters)
        attrs.update(kind="stability_chart", n_harmonics=self.n_harmonics, n_samples=self.n_samples,
                     n_steps=self.n_steps, success=int(self.success), status=self.status,
                     message=self.message, wall_time=self.wall_time,
                     bifurcation_codes=json.dumps(BIFURCATION_CODES))
        return xr.Dataset(
            {"dominant_modulus": (("F", "Omega"), self.dominant),
             "n_solutions": (("F", "Omega"), self.n_solutions.astype(np.int16)),
             "n_stable": (("F", "Omega"), self.n_stable.astype(np.int16)),
             "boundary": ("Omega", self.boundary),
             "bifurcation": ("Omega", self.bifurcation.astype(np.int8)),
             "sweep_boundary": ("Omega", self.sweep_boundary),
             "sweep_bifurcation": ("Omega", self.sweep_bifurcation.astype(np.int8)),
             "first_jump": ("Omega", self.first_jump),
             "column_status": ("Omega", self.column_status.astype(np.int8))},
            coords={"F": self.F, "Omega": self.Omega}, attrs=attrs)

    @property
    def no_stable_fraction(self) -> float:
        """``NO_STABLE_DEFINITION``: the fraction of grid points with no stable periodic solution."""
        return float(np.mean(self.n_stable == 0))

    def summary(self) -> dict:
        inv = {v: k for k, v in BIFURCATION_CODES.items()}
        return {"n_harmonics": self.n_harmonics, "stability": self.settings.get("stability", "monodromy"),
                "n_steps": self.n_steps, "shape": [len(self.F), len(self.Omega)],
                "F": [float(self.F.min()), float(self.F.max())],
                "Omega": [float(self.Omega.min()), float(self.Omega.max())],
                "no_stable_fraction": self.no_stable_fraction,
                "max_coexisting": int(self.n_solutions.max()),
                "boundary_min_F": float(np.nanmin(self.boundary)) if np.isfinite(self.boundary).any() else None,
                "bifurcations": {inv[k]: int(np.sum(self.bifurcation == k)) for k in inv},
                "sweep_boundary_min_F": float(np.nanmin(self.sweep_boundary))
                if np.isfinite(self.sweep_boundary).any() else None,
                "columns_with_jump_to_stable_branch": int(np.sum(np.isfinite(self.first_jump)
                                                                 & (self.sweep_boundary != self.boundary))),
                "success": self.success, "status": self.status, "message": self.message,
                "wall_time": self.wall_time, "timings": self.timings,
                "equations": self.settings.get("equations")}


def stability_chart(model, *, F=None, Omega=None, n_harmonics: int = 1,
                    parameters: dict | None = None, n_steps: int = 48, n_samples: int | None = None,
                    forcing_frequency: str | None = None, amplitude_name: str | None = None, h_max: float = 0.05,
                    stability: str = "monodromy", overshoot: float = 1.25,
                    progress: bool = False, kernel: str = "auto", threads: int | None = None,
                    scheduler=None) -> StabilityChart:
    """``stability_chart(model, F, Omega, n_harmonics=1, parameters=None, n_steps=48, h_max=0.05,
    stability="monodromy", overshoot=1.25, progress=False) -> StabilityChart`` (``F`` and
    ``Omega`` are required: the paper's are np.linspace(0, 500, 1000) and np.linspace(1.4, 2, 500)).

    See the module docstring for the method. ``F`` must start at or above 0 (the branches start
    from rest at F = 0). ``stability``: "monodromy" (the paper's; batched RK4 with ``n_steps``) or
    "hill" (Hill's method on the continuation's HBM Jacobian: consistent with the HBM's own folds
    at any H, where the monodromy of a truncated H = 1 orbit can call a middle, saddle piece
    stable; no monodromy matrices, so |μ_dom| is not refined across multiplier collisions).
    ``overshoot``: the branches are continued to ``overshoot``·max(F), so that pieces which come
    back into the chart after a fold above max(F) are counted.
    ``kernel``: "auto" (default: compiled C kernels generated from the model,
    :mod:`pysweep.hbm.kernels`, when the model has a CasADi graph and a C compiler is present,
    else the NumPy path), "compiled" (the same, but an error when not possible) or "numpy" (the
    reference path). ``settings["kernel"]`` says which ran.
    ``threads``: threads of the compiled batch loops and of the batched eigenvalues (default: one
    per CPU in a main process, 1 in a worker process, whose siblings use the other CPUs). Every
    column is computed alike whatever the count: the chart does not depend on it.
    ``scheduler``: a Dask scheduler address or Client; then, and inside a
    ``pysweep.runner.execution.task_graph`` block, the Ω columns are computed in blocks of
    ``COLUMNS_PER_TASK`` as separate tasks (each column is continued on its own, so the arrays are
    those of one call; ``model`` must then be a model name or a ``ModelSource``, which a worker can
    rebuild).
    """

    t_start = time.perf_counter()
    fns = _functions(model.functions() if isinstance(model, ModelSource) else model)
    frequency, amplitude_name = _names(fns, forcing_frequency, amplitude_name)
    if F is None or Omega is None:  # a model's own ranges are not the library's to guess
        raise InputError("stability_chart needs its grids F= and Omega=", value=None,
                         rule="the chart's axes are given (the amplitude from 0, the frequency > 0)",
                         fix="e.g. F=np.linspace(0, 500, 1000), Omega=np.linspace(1.4, 2.0, 500) (CLI --F, --Omega)")
    F, Om = _check_grid(F, "F"), _check_grid(Omega, "Omega")
    if not np.all(Om > 0):
        raise InputError(f"the Omega grid holds non-positive values (min {Om.min():g})", value=float(Om.min()),
                         rule="forcing frequencies are > 0 (the period is 2π/Ω)", fix="e.g. --Omega 1.4:2:500")
    check_n_steps(n_steps)
    if F.min() < 0:
        raise InputError(f"F grid starts at {F.min()}", value=float(F.min()), rule="F ≥ 0 (branches start from rest at F = 0)",
                         fix="use F from 0 upwards")
    problem = HBMProblem(fns, n_harmonics, frequency=frequency, n_samples=n_samples)
    over = dict(parameters or {})
    over[amplitude_name] = 0.0
    p = fns.parameter_vector(over)
    P = np.broadcast_to(p, (len(Om), len(p))).copy()
    P[:, problem.frequency_index] = Om
    t0 = time.perf_counter()
    if not (isinstance(overshoot, (int, float)) and overshoot >= 1):
        raise InputError(f"overshoot = {overshoot!r}", value=overshoot, rule="overshoot ≥ 1",
                         fix="use overshoot=1.25 (default) or 1 (stop at max F)")
    F_end = float(F.max()) * float(overshoot) * (1 + 1e-9) + 1e-9
    n_threads = default_threads() if threads is None else threads
    if isinstance(n_threads, bool) or not isinstance(n_threads, (int, np.integer)) or n_threads < 1:
        raise InputError(f"threads = {threads!r} is not a whole number >= 1", value=threads,
                         rule="threads >= 1 (or None: one per CPU)", fix="threads=2")
    kernels, kernel_note = select_kernels(problem, amplitude_name, n_steps, kernel)
    if scheduler is not None or current_graph() is not None:
        settings = BlockSettings(F, n_harmonics, parameters, n_steps, n_samples, frequency, amplitude_name, h_max,
                                 stability, overshoot, kernel, threads)
        return _chart_in_blocks(model, settings, Om, scheduler, COLUMNS_PER_TASK, t_start)
    if kernels is not None:
        n_threads = kernels.set_threads(int(n_threads))  # without OpenMP the C loops ignore it
    t_kernel = time.perf_counter() - t0
    try:
        br = batch_continuation(problem, P, amplitude_name, F_end, n_steps=n_steps, h_max=h_max,
                                stability=stability, progress=progress, kernels=kernels, threads=int(n_threads))
    finally:
        if kernels is not None:
            kernels.set_threads(1)
    t1 = time.perf_counter()
    nF, nO = len(F), len(Om)
    dom = np.full((nF, nO), np.nan)
    nsol = np.zeros((nF, nO), int)
    nst = np.zeros((nF, nO), int)
    boundary, sweep_b, first_jump = (np.full(nO, np.nan) for _ in range(3))
    bif, sweep_code = np.zeros(nO, int), np.zeros(nO, int)
    def column(j):
        ok = np.isfinite(br.lam[:, j])
        return analyse_column(br.lam[ok, j], br.multipliers[ok, j], br.arclength[ok, j], F,
                              None if br.monodromy is None else br.monodromy[ok, j])

    # serial: on threads the per-column NumPy work (small arrays) contends for the GIL and was slower
    # (0.53-0.95 s serial vs 0.84-1.14 s on 2 threads for 100 columns, measured on a quiet machine)
    for j, c in enumerate(column(j) for j in range(nO)):
        dom[:, j], nsol[:, j], nst[:, j] = c.dominant, c.n_solutions, c.n_stable
        boundary[j], bif[j] = c.boundary, c.bifurcation
        sweep_b[j], sweep_code[j], first_jump[j] = c.sweep_boundary, c.sweep_bifurcation, c.first_jump
    t2 = time.perf_counter()
    ok = bool(np.all(br.column_status == 0))
    msg = "ok" if ok else f"{int(np.sum(br.column_status != 0))} columns did not reach max F (see column_status)"
    beyond = lambda v: v > F.max() * (1 + 1e-12)  # noqa: E731 - found in the overshoot only
    bif[beyond(boundary)] = 0
    sweep_code[beyond(sweep_b)] = 0
    boundary[beyond(boundary)] = np.nan
    sweep_b[beyond(sweep_b)] = np.nan
    first_jump[beyond(first_jump)] = np.nan
    method = ("batched pseudo-arclength in F + " +
              ("Hill's method on the HBM Jacobian" if stability == "hill" else "batched RK4 monodromy"))
    settings = dict(n_harmonics=n_harmonics, n_samples=problem.n_samples, n_steps=n_steps, h_max=h_max,
                    F=[float(F.min()), float(F.max()), nF], Omega=[float(Om.min()), float(Om.max()), nO],
                    model=fns.name, stability=stability, overshoot=overshoot, method=method,
                    equations=describe_equations(fns), kernel=kernel_note, threads=int(n_threads))
    return StabilityChart(F, Om, dom, nsol, nst, boundary, bif, sweep_b, sweep_code, first_jump,
                          br.column_status, problem.n_harmonics,
                          problem.n_samples, n_steps, ok, 0 if ok else 1, msg, time.perf_counter() - t_start,
                          {"kernel_setup": t_kernel, "continuation_and_floquet": t1 - t0 - t_kernel,
                           "gridding": t2 - t1,
                           "newton_iterations": br.n_newton, "rejected_steps": br.n_rejected,
                           "branch_points_per_column": float(np.mean(br.n_points))},
                          settings, {k: float(v) for k, v in (parameters or {}).items()})

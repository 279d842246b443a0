"""Continuation (bifurcation) sweeps in any parameter, forward and backward, on a system.

Each point (``pysweep.timedomain.point``): set the parameter → ``reinit(previous final state,
t=0)`` → transient of n_transient forcing periods → ``n_periods`` recorded periods at
``samples_per_period`` communication points each (``record``) → extrema of the chosen
coordinates (velocity sign change, Hermite-refined, ``pysweep.timedomain.sampling``) and the stroboscopic
Poincaré points (t = k·T) → the period of the attractor reached (``stroboscopic_period``:
repetition of the Poincaré points, an absolute floor for motion decayed to rest, and a Floquet
check of the orbit by shooting, so that periodicity changes sit where |μ|max crosses 1 whatever
the transient length) → its Lyapunov spectrum when asked (``pysweep.timedomain.spectra``).
Every point runs an integer number of periods from t = 0, so the forcing phase at hand-off is 0 and
re-initialising at t = 0 continues the motion exactly in phase, for sweeps in F as well as in Ω.
The backward sweep starts from the forward sweep's last final state. A sweep resumed from a
previous run's ``end_state`` reproduces the single run bit for bit (every point re-initialises).
"""
from __future__ import annotations

import dataclasses
import functools
import math
import time

import numpy as np
import xarray as xr

from pysweep.dynamics.protocol import source_of
from pysweep.errors import InputError, RunError
from pysweep.fmi.system import FMUSystem, SystemSpec
from pysweep.results import Outcome, PhaseResult, Status, SweepResult, write_dataset
from pysweep.runner.execution import check_execution, run_columns
from pysweep.timedomain.lyapunov import TwinRuns, lyapunov_spectrum
from pysweep.timedomain.periodic import (
    DEFAULT_PERIOD_ATOL,
    DEFAULT_PERIOD_RTOL,
    DEFAULT_TRANSIENT_RTOL,
    TRANSIENT_CHUNK,
    check_transient_rtol,
    stroboscopic_period,
)
from pysweep.timedomain.point import (  # noqa: F401  (re-exported: the sweep's public names)
    DEFAULT_N_PERIODS,
    DEFAULT_N_TRANSIENT,
    DEFAULT_SAMPLES_PER_PERIOD,
    SweepPlan,
    SweepSettings,
    check_count,
    default_coordinate,
    forcing_period,
    new_arrays,
    plan_sweep,
    point_orbit,
    point_period,
    record_point,
    run_transient,
    store_extrema,
    swept_parameter,
)
from pysweep.timedomain.spectra import (  # noqa: F401
    LYAPUNOV_METHODS,
    PointSpectrum,
    SpectrumTask,
    point_spectrum,
    spectrum_method,
)


@dataclasses.dataclass(frozen=True)
class BifurcationTask:
    """A whole ``bifurcation`` as a work item for another process: the ``system`` to rebuild, the
    grid ``values`` in ``parameter``, and the other keywords of ``bifurcation``."""

    system: SystemSpec
    values: np.ndarray
    parameter: str
    keywords: dict


def bifurcation_task(task: BifurcationTask) -> dict[str, SweepResult]:
    """A whole ``bifurcation`` on a worker process (module-level: it is sent there), the spectra
    inline. Returns {direction: SweepResult}, the arrays of the same call in the calling process."""
    system = task.system.open()
    return bifurcation(system, task.values, task.parameter, workers=1, **task.keywords)


def bifurcation_item(system: FMUSystem, values, parameter: str | None = None, **kwargs) -> BifurcationTask:
    """The work item of ``bifurcation_task`` for ``bifurcation(system, values, parameter, **kwargs)``
    with the system's current parameters."""
    return BifurcationTask(SystemSpec.of(system), np.asarray(values, float), parameter, kwargs)


class _DeferredSpectra:
    """Twin-run spectra of sweep points collected while the sweeps run and computed afterwards on
    ``workers`` processes (``pysweep.runner.execution.run_columns``): a sweep hands its state from point
    to point, but each point's spectrum starts from that point's transient state and depends on
    nothing else, so the spectra are independent work items. Results equal the serial sweep's."""

    def __init__(self, system: FMUSystem, workers):
        self.system, self.workers = system, workers
        self.items: list = []

    def add(self, task: SpectrumTask) -> None:
        self.items.append((len(self.items), task))

    def run(self, progress: bool = False) -> dict:
        out = {}
        keys = {i: task.key for i, task in self.items}
        run_columns(point_spectrum, self.items, workers=self.workers, progress=progress,
                    description="Lyapunov spectra", on_result=lambda i, value: out.__setitem__(keys[i], value))
        return out


def _fill_spectra(results: dict, computed: dict) -> dict:
    """The sweeps with the deferred spectra written in (``computed``: (direction, index) ->
    PointSpectrum)."""
    out = {}
    for d, r in results.items():
        exps, spread, unc = r.exponents, r.lyapunov_spread, r.lyapunov_uncertainty
        cls = None if r.lyapunov_class is None else r.lyapunov_class.astype(object)
        method = (np.full(len(r.values), "", dtype=object) if r.lyapunov_method is None
                  else r.lyapunov_method.astype(object))
        for (dd, i), res in computed.items():
            if dd != d:
                continue
            if exps is None and res.exponents is not None:
                m = len(res.exponents)
                exps, spread = np.full((len(r.values), m), np.nan), np.full((len(r.values), m), np.nan)
                unc = np.full((len(r.values), m), np.nan)
            if cls is None:  # also when every spectrum failed: the class "failed" is kept
                cls = np.full(len(r.values), "", dtype=object)
            if res.exponents is not None and len(res.exponents) == exps.shape[1]:
                exps[i], spread[i] = res.exponents, res.spread
                unc[i] = res.uncertainty if res.uncertainty is not None else np.nan
            cls[i] = res.classification
            method[i] = res.method
        out[d] = dataclasses.replace(r, exponents=exps, lyapunov_spread=spread, lyapunov_uncertainty=unc,
                                     lyapunov_class=None if cls is None else cls.astype(str),
                                     lyapunov_method=None if cls is None else method.astype(str))
    return out


class _SweepRun:
    """The state of one sweep while it runs: the plan, the per-point arrays, the spectra so far,
    the recording buffer and the checkpoint clock."""

    def __init__(self, system, plan: SweepPlan, deferred: _DeferredSpectra | None):
        self.system, self.plan, self.deferred = system, plan, deferred
        N, n = system.n_states, len(plan.values)
        self.arrays = new_arrays(plan, N)
        self.lyap = None
        self.twins = None
        if plan.method is not None:
            self.twins = None if deferred is not None else TwinRuns(system, n_twins=plan.method.n_exponents)
            self.lyap = dict(exponents=None, spread=None, uncertainty=None, cls=np.full(n, "", dtype=object),
                             method=np.full(n, "", dtype=object))
        self.buf = np.empty((plan.n_periods * plan.samples + 1, 2 * N))
        self.steps0 = system.n_steps
        self.last_write = time.perf_counter()

    def result(self, status: Status, message: str) -> SweepResult:
        plan, system, lyap = self.plan, self.system, self.lyap
        extra = {}
        if lyap is not None and lyap["exponents"] is not None:
            extra = dict(exponents=lyap["exponents"].copy(), lyapunov_spread=lyap["spread"].copy(),
                         lyapunov_uncertainty=lyap["uncertainty"].copy(),
                         lyapunov_class=lyap["cls"].astype(str), lyapunov_method=lyap["method"].astype(str))
        return SweepResult(parameter=plan.settings.parameter, direction=plan.settings.direction,
                           values=plan.values.copy(), coordinates=plan.coordinates,
                           state_names=tuple(system.state_names),
                           **{k: a.copy() for k, a in self.arrays.items()},
                           n_steps=system.n_steps - self.steps0, success=status == Status.OK, status=status,
                           message=message, settings=plan.record, fmu_path=source_of(system),
                           parameters=dict(system.parameters), **extra)

    def flush(self, status: Status, message: str) -> None:
        if self.plan.settings.checkpoint is not None:
            write_dataset(self.result(status, message).to_dataset(), self.plan.settings.checkpoint)

    def point(self, i: int, x: np.ndarray) -> Outcome:
        """Run point ``i`` from the state ``x``: an ``Outcome`` whose value is the state handed to
        the next point (None, with why, when the point failed)."""
        system, plan, arrays, buf = self.system, self.plan, self.arrays, self.buf
        value, N, parameter = plan.values[i], system.n_states, plan.settings.parameter
        system.set_parameters(**{parameter: value})
        T = point_period(plan, value)
        x_start = x.copy()
        try:
            ntr = run_transient(system, plan, x, T)
            arrays["transient_periods"][i] = ntr
            times = record_point(system, plan, ntr, T, buf)
        except (RunError, InputError) as exc:
            return Outcome(None, f"point {i} ({parameter} = {value:g}) failed: {exc}")
        if not np.all(np.isfinite(buf)):
            return Outcome(None, f"point {i} ({parameter} = {value:g}) diverged (non-finite state)")
        arrays["transient_state"][i] = buf[0, :N]
        x = buf[-1, :N].copy()
        arrays["final_state"][i] = x
        store_extrema(arrays, i, plan, buf, np.concatenate([[ntr * T], times]), N)
        pts = buf[plan.samples::plan.samples, :N]
        arrays["poincare"][i] = pts
        arrays["period"][i], arrays["multiplier"][i], orbit = point_orbit(system, plan, pts, x_start, T)
        if self.lyap is not None:
            self.spectrum(i, orbit, T)
        return Outcome(x, "ok")

    def spectrum(self, i: int, orbit, T: float) -> None:
        """Point ``i``'s spectrum by the sweep's method: its Floquet exponents, a task for the
        workers (computed after the sweeps), or computed here."""
        method, period, lyap = self.plan.method, self.plan.settings.period, self.lyap
        state = self.arrays["transient_state"][i]
        omega = None if period else 2 * math.pi / T
        res = method.floquet(orbit)
        if res is None and self.deferred is not None:
            self.deferred.add(SpectrumTask(SystemSpec.of(self.system), tuple(state.tolist()), omega, period, method,
                                           key=(self.plan.settings.direction, i)))
            return
        if res is None:
            res = method.spectrum(self.twins, state=state, omega=omega, period=period)
        if lyap["exponents"] is None:
            lyap["exponents"] = np.full((len(self.plan.values), res.exponents.size), np.nan)
            lyap["spread"] = np.full((len(self.plan.values), res.exponents.size), np.nan)
            lyap["uncertainty"] = np.full((len(self.plan.values), res.exponents.size), np.nan)
        lyap["exponents"][i] = res.exponents
        lyap["spread"][i] = res.spread
        lyap["uncertainty"][i] = res.uncertainty if res.uncertainty is not None else np.nan
        lyap["cls"][i] = res.classification
        lyap["method"][i] = spectrum_method(res)

    def after_point(self, i: int, t_start: float, bar) -> None:
        s, n = self.plan.settings, len(self.plan.values)
        self.arrays["done"][i] = True
        self.arrays["wall_time"][i] = time.perf_counter() - t_start
        if bar is not None:
            bar.update(1)
        if s.on_point is not None:
            s.on_point(i, self.arrays)
        if s.checkpoint is not None and time.perf_counter() - self.last_write > s.checkpoint_every:
            self.flush(Status.PARTIAL, f"{i + 1} of {n} points done")
            self.last_write = time.perf_counter()

    def execute(self) -> SweepResult:
        plan, n = self.plan, len(self.plan.values)
        status, message = Status.OK, f"{n} points"
        bar = None
        if plan.settings.progress:
            from tqdm import tqdm

            bar = tqdm(total=n, desc=f"{plan.settings.direction} sweep in {plan.settings.parameter}", unit="pt")
        x = plan.initial_state
        try:
            for i in range(n):
                t_start = time.perf_counter()
                handed = self.point(i, x)
                if not handed.success:
                    status, message = Status.FAILED, handed.message
                    break
                x = handed.value
                self.after_point(i, t_start, bar)
        except KeyboardInterrupt:
            done = int(self.arrays["done"].sum())
            self.flush(Status.INTERRUPTED, f"interrupted after {done} of {n} points")
            raise
        finally:
            if bar is not None:
                bar.close()
        result = self.result(status, message)
        self.flush(status, message)
        return result


def _sweep(system: FMUSystem, values, parameter: str | None = None, *, settings: SweepSettings | None = None,
           _deferred: _DeferredSpectra | None = None, **keywords) -> SweepResult:
    """sweep(system, values, parameter=None, *, direction="forward", omega=None, omega_name=None,
    period=None, t_transient=None, n_transient=300, transient_rtol=1e-9, n_periods=100,
    samples_per_period=16, coordinates=None, initial_state=None, max_extrema=None, max_period=16, period_rtol=1e-3,
    period_atol=1e-6, period_check="floquet", period_gate=0.1, lyapunov=None, checkpoint=None,
    checkpoint_every=10.0, progress=False, on_point=None) -> SweepResult

    One continuation sweep (numerical bifurcation diagram, Alabi et al. 2023 Sec. 4.3).

    Keywords:
        values: the parameter grid in the order given (``direction="backward"`` reverses it).
        parameter: the swept parameter (default: the system's declared forcing amplitude,
            ``amplitude_name``).
        omega: forcing frequency Ω (default: the FMU's value of ``omega_name``); T = 2π/Ω. When the
            swept parameter is the frequency itself, T follows it point by point.
        period: sampling period for autonomous systems (overrides omega).
        t_transient: transient time, rounded up to whole periods (default n_transient periods).
        n_transient: transient periods discarded per point (default 300), at most: see transient_rtol.
        transient_rtol: the transient of a point ends early, at a whole period, once its
            stroboscopic states repeat with a period k ≤ max_period to this relative tolerance
            (``periodic.settle``: every phase twice, ‖P_j − P_{j−k}‖∞ ≤ rtol·max(‖P‖∞, ‖x_start‖∞));
            motion that does not settle is recognised within a few dozen periods and runs them all.
            The periods run are ``transient_periods``. Default 1e-9, at most 1e-3; 0 or None: all
            n_transient periods in one step (the reference path, as before this setting existed).
        n_periods: recorded periods per point (default 100).
        samples_per_period: communication points per period m (default 16; extrema are refined on
            a quintic Hermite interpolant between them).
        coordinates: state names whose extrema are recorded (default ``xa`` or the first state).
        initial_state: the first point's start (default the FMU's start values: rest).
        max_extrema: extremum slots per coordinate and point (default 4·n_periods).
        max_period, period_rtol, period_atol, period_check, period_gate: the stroboscopic
            period of each point (``stroboscopic_period``: repetition to rtol or to the absolute
            floor atol·|hand-off state|, then a Floquet check of the orbit by shooting; "direct"
            skips the check). The check runs only for forced systems (not with ``period``).
        lyapunov: None, or keywords for ``lyapunov.lyapunov_spectrum`` (n_periods, dt, d0, tol):
            a spectrum per point from the state after the transient, on twin instances; with
            ``"method"`` one of ``LYAPUNOV_METHODS``: "twin" (default) twin runs at every point;
            "floquet" the exact Floquet exponents where shooting verified a stable periodic orbit,
            twin runs elsewhere; "variational" as "floquet", and elsewhere the variational
            equations (``variational.sweep_spectrum``), twin runs where the motion changed while
            averaged; ``"hyperchaos": False`` counts chaotic and hyperchaotic as one class there (a
            chart's). Every method averages longer while the class is undecided by the exponents'
            uncertainty, up to ``"max_periods"`` (8000), then gives "undecided (A or B)".
        checkpoint: a .nc/.zarr path; the points done are written (atomically) every
            ``checkpoint_every`` seconds, at the end and on interruption.
        progress: show a tqdm progress bar. on_point: callback(i, result_so_far_dict).

    Returns:
        SweepResult (status ``Status.OK``, or ``FAILED`` at the first point whose integration failed; the
        points before it are kept, ``done`` marks them).
    """
    s = settings or SweepSettings()
    s = dataclasses.replace(s, **keywords, **({} if parameter is None else {"parameter": parameter}))
    return _SweepRun(system, plan_sweep(system, values, s), _deferred).execute()


def _leaves_parameters_as_found(function):
    """The wrapped analysis restores the caller's parameter set when it returns or raises (it sets
    the swept parameter point by point; every run re-initialises, so nothing else carries over)."""

    @functools.wraps(function)
    def wrapper(system, *args, **kwargs):
        saved = dict(system.parameters)
        try:
            return function(system, *args, **kwargs)
        finally:
            system.configure(saved)

    return wrapper


sweep = _leaves_parameters_as_found(_sweep)


def bifurcation(system: FMUSystem, values, parameter: str | None = None, *, direction: str = "both",
                checkpoint=None, workers: int | None = 1, **kwargs) -> dict[str, SweepResult]:
    """bifurcation(system, values, parameter=None, *, direction="both", checkpoint=None, workers=1,
    **kwargs) -> {"forward": SweepResult, "backward": SweepResult}

    Forward and/or backward sweeps (``sweep`` keywords). With "both", the backward sweep starts
    from the forward sweep's end state and covers the same grid reversed. ``checkpoint`` paths get
    the direction inserted before the suffix when both are run (``out.forward.nc``).
    ``workers``: with ``lyapunov``, the twin-run spectra of the points run on this many local
    processes after the sweeps (1 = inline, serial; None = one per CPU); the sweeps themselves
    hand their state on and stay serial. The results are the same either way.
    """
    from pathlib import Path

    if direction not in ("forward", "backward", "both"):
        raise InputError(f"direction {direction!r} is not forward, backward or both", value=direction,
                         rule="forward | backward | both", fix="--direction both")
    check_execution(workers=workers)
    deferred = _DeferredSpectra(system, workers) if workers != 1 and kwargs.get("lyapunov") is not None else None
    dirs = ("forward", "backward") if direction == "both" else (direction,)
    out: dict[str, SweepResult] = {}
    paths = {}
    for d in dirs:
        cp = checkpoint
        if checkpoint is not None and len(dirs) > 1:
            p = Path(checkpoint)
            cp = p.with_name(f"{p.stem}.{d}{p.suffix}")
        paths[d] = cp
        kw = dict(kwargs)
        if d == "backward" and "forward" in out:
            if not out["forward"].success:
                break
            kw["initial_state"] = out["forward"].end_state
        out[d] = sweep(system, values, parameter, direction=d, checkpoint=cp, _deferred=deferred, **kw)
    if deferred is not None and deferred.items:
        out = _fill_spectra(out, deferred.run(progress=bool(kwargs.get("progress"))))
        for d, r in out.items():
            if paths.get(d) is not None:
                write_dataset(r.to_dataset(), paths[d])
    return out


def sweeps_to_dataset(results: dict[str, SweepResult]):
    """sweeps_to_dataset(results) -> xarray.Dataset with a leading ``direction`` dimension; points
    are indexed by the parameter value in ascending order so the directions align."""

    parts = []
    for d, r in results.items():
        ds = r.to_dataset()
        order = np.argsort(r.values, kind="stable")
        ds = ds.isel(point=order).assign_coords(point=np.asarray(r.values)[order])
        ds = ds.drop_vars(r.parameter).rename(point=r.parameter)
        for k in ("status", "message", "n_done", "n_steps", "success", "direction", "settings"):
            ds[f"{k}"] = ((), ds.attrs.pop(k)) if k in ds.attrs else ((), "")
        parts.append(ds.expand_dims(direction=[d]))
    ds = xr.concat(parts, dim="direction", combine_attrs="drop_conflicts")
    return ds


def sweeps_from_dataset(ds) -> dict[str, SweepResult]:
    """sweeps_from_dataset(ds) -> {direction: SweepResult}

    The inverse of ``sweeps_to_dataset`` (e.g. of a file written by ``pysweep bifurcation --out``,
    opened with ``xarray.open_dataset``): each direction's points back in sweep order, to re-plot
    or to detect jumps with other settings without re-running. Arrays round-trip exactly;
    ``parameters`` are not stored per direction and come back empty.
    """
    import json

    par = ds.attrs.get("parameter")
    if par is None or "direction" not in ds.dims:
        raise InputError("the dataset is not a sweeps_to_dataset result", value=list(ds.dims),
                         rule="dims (direction, <parameter>, ...) and a 'parameter' attribute",
                         fix="open a file written by pysweep bifurcation --out / sweeps_to_dataset")
    out = {}
    for d in ds["direction"].values.tolist():
        x = ds.sel(direction=d)
        settings = json.loads(str(x["settings"].values))
        vals = np.asarray(settings["values"], float)
        grid = x[par].values
        idx = np.array([int(np.flatnonzero(grid == v)[0]) for v in vals])

        def arr(name, dtype=None):
            a = x[name].values[idx]
            return a.astype(dtype) if dtype is not None else a

        has_lyap = "exponents" in x and np.isfinite(x["exponents"].values).any()
        out[d] = SweepResult(
            parameter=par, direction=d, values=vals, coordinates=tuple(x["coordinate"].values.tolist()),
            state_names=tuple(x["state"].values.tolist()), done=arr("done", bool),
            transient_state=arr("transient_state"), final_state=arr("final_state"), maxima=arr("maxima"),
            minima=arr("minima"), n_maxima=arr("n_maxima"), n_minima=arr("n_minima"), poincare=arr("poincare"),
            amplitude=arr("amplitude"), period=arr("stroboscopic_period", np.int64), wall_time=arr("wall_time"),
            n_steps=int(x["n_steps"].values), success=bool(x["success"].values), status=Status.of(str(x["status"].values)),
            message=str(x["message"].values), settings=settings, fmu_path=ds.attrs.get("fmu_path"),
            exponents=arr("exponents") if has_lyap else None,
            lyapunov_spread=arr("lyapunov_spread") if has_lyap else None,
            lyapunov_uncertainty=arr("lyapunov_uncertainty") if has_lyap and "lyapunov_uncertainty" in x else None,
            lyapunov_class=arr("lyapunov_class").astype(str) if has_lyap else None,
            lyapunov_method=arr("lyapunov_method").astype(str) if has_lyap and "lyapunov_method" in x else None,
            multiplier=arr("floquet_multiplier") if "floquet_multiplier" in x else None,
            transient_periods=arr("transient_periods", np.int64) if "transient_periods" in x else None)
    return out


def run_column(system: FMUSystem, F_values, omega: float, *, parameter: str | None = None,
               lyapunov: dict | None = None, **kwargs) -> dict[str, SweepResult]:
    """run_column(system, F_values, omega, *, parameter=None, lyapunov=None, **kwargs)
    -> {"forward": SweepResult, "backward": SweepResult}

    One Ω column of a Lyapunov chart: a forward sweep in F from rest and a backward sweep from its
    end state, with a Lyapunov spectrum and class per point when ``lyapunov`` is given (default
    ``{}`` = the ``lyapunov_spectrum`` defaults; pass None to skip). Each direction's result has
    its per-point arrays in ascending F (``values``; the class is ``lyapunov_class``: a class, or
    "undecided (A or B)" after the averaging budget) and the sweep's success, status and message.
    """
    res = bifurcation(system, F_values, parameter, direction="both", omega=omega,
                      lyapunov={} if lyapunov is None else lyapunov, **kwargs)
    return {d: _ascending(r) for d, r in res.items()}


def _ascending(r: SweepResult) -> SweepResult:
    """``r`` with every per-point array in ascending order of its values."""
    order, n = np.argsort(r.values, kind="stable"), len(r.values)
    fields = {f.name: getattr(r, f.name) for f in dataclasses.fields(r)}
    return dataclasses.replace(r, **{k: v[order] for k, v in fields.items()
                                     if isinstance(v, np.ndarray) and v.ndim and v.shape[0] == n})


def _phase_portrait(system: FMUSystem, F: float | None = None, omega: float | None = None, *,
                   parameter: str | None = None, approach: str = "forward", n_approach: int = 51,
                   state=None, n_transient: int = DEFAULT_N_TRANSIENT,
                   transient_rtol: float | None = DEFAULT_TRANSIENT_RTOL, n_periods: int = 200,
                   samples_per_period: int = 64, lyapunov: dict | None = None, max_period: int = 16,
                   period_rtol: float = DEFAULT_PERIOD_RTOL, period_atol: float = DEFAULT_PERIOD_ATOL,
                   period_check: str = "floquet"):
    """phase_portrait(system, F=None, omega=None, *, parameter=None, approach="forward",
    n_approach=51, state=None, n_transient=300, transient_rtol=1e-9, n_periods=200,
    samples_per_period=64, lyapunov=None, max_period=16, period_rtol=1e-3, period_atol=1e-6,
    period_check="floquet") -> PhaseResult

    Phase portrait (trajectory samples) and stroboscopic Poincaré map at (F, Ω) after the transient
    (Alabi et al. 2023 Fig. 6). ``approach="forward"`` reaches F by a forward sweep from rest over
    ``n_approach`` points of [0, F] (the paper's Fig. 6 states), ``"rest"`` starts at rest at F,
    or pass ``state``. The approach's points, the last of which is F itself, end settled transients
    early (``transient_rtol``, as ``sweep``); with ``"rest"`` or ``state`` the point runs all
    ``n_transient`` periods. With ``lyapunov``
    (keywords of ``lyapunov_spectrum``, ``{}`` = defaults) the
    class comes from the spectrum; otherwise from the Poincaré points ("periodic" with period k,
    else "not periodic"). Arrays: t (K,), trajectory (K, 2N), poincare (n_periods, N).
    """

    parameter = swept_parameter(system, parameter)
    if F is None:
        F = system.parameter_value(parameter)
    transient_rtol = check_transient_rtol(transient_rtol)
    T, omega_name = forcing_period(system, omega)
    if omega is not None and omega_name is not None:
        system.set_parameters(**{omega_name: omega})
    n_periods = check_count("n_periods", n_periods, 1)
    m = check_count("samples_per_period", samples_per_period, 2)
    if state is None:
        if approach == "forward":
            pre = sweep(system, np.linspace(0.0, F, max(2, int(n_approach))), parameter, omega=omega,
                        n_transient=n_transient, transient_rtol=transient_rtol, n_periods=1)
            if not pre.success:
                return PhaseResult(np.zeros(0), np.zeros((0, 2 * system.n_states)), np.zeros((0, system.n_states)),
                                   tuple(system.state_names), 0, "failed", None, False, Status.FAILED, pre.message)
            state, ntr = pre.transient_state[-1], 0
        elif approach == "rest":
            state, ntr = system.default_state, n_transient
        else:
            raise InputError(f"approach {approach!r} is not forward or rest", value=approach,
                             rule="approach = 'forward' | 'rest' (or pass state=)", fix="approach='forward'")
    else:
        ntr = n_transient
    system.set_parameters(**{parameter: F})
    system.reinit(state, 0.0)
    if ntr:
        system.advance_to(ntr * T, max_step=TRANSIENT_CHUNK * T)
    x_start = system.state
    times = T * (ntr + np.arange(1, n_periods * m + 1) / m)
    buf = np.empty((len(times), 2 * system.n_states))
    system.record(times, buf)
    pts = buf[m - 1 :: m, : system.n_states].copy()
    per, mult = stroboscopic_period(system, pts, x_start, T, max_period=max_period, rtol=period_rtol,
                                    atol=period_atol, check=period_check)
    lres = None
    if lyapunov is not None:

        lres = lyapunov_spectrum(system, state=x_start, n_transient=0, omega=2 * math.pi / T, **lyapunov)
        cls = lres.classification
    else:
        cls = "periodic" if per else "not periodic"
    # the forcing frequency the run used (the system's own value when none was given)
    ran_at = omega if omega is not None else (system.parameter_value(omega_name) if omega_name else 2 * math.pi / T)
    settings = dict(F=F, parameter=parameter, omega=ran_at, approach=approach,
                    n_approach=n_approach,
                    n_transient=n_transient, transient_rtol=transient_rtol, n_periods=n_periods,
                    samples_per_period=m, lyapunov=lyapunov, period_rtol=period_rtol, period_atol=period_atol,
                    period_check=period_check, **system.settings)
    return PhaseResult(times, buf, pts, tuple(system.state_names), per, cls, lres, True, Status.OK,
                       f"{cls}, " + (f"repeats every {per} forcing period{'s' if per > 1 else ''}" if per
                                     else "its Poincaré points do not repeat"), settings, source_of(system),
                       dict(system.parameters), multiplier=mult)


phase_portrait = _leaves_parameters_as_found(_phase_portrait)

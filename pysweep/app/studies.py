"""Parametric studies of the absorber (Alabi, Gupta & Barry 2023, Sec. 5, Figs. 8–10): for each
value of a parameter, the Lyapunov chart (unsafe area, onset F) and, at a chosen Ω, the
bifurcation diagram in F with its detected jump points."""
from __future__ import annotations

import contextlib
from dataclasses import dataclass, field, replace
from functools import partial
from pathlib import Path

import numpy as np

from pysweep.app import defaults
from pysweep.app.figures import draw
from pysweep.charts.lyapunov_chart import ChartSettings, chart_key, lyapunov_chart
from pysweep.errors import InputError
from pysweep.fmi.system import open_system  # an FMU, or an .ssp's composed system
from pysweep.plots.charts import plot_study_charts
from pysweep.plots.timedomain import plot_bifurcation
from pysweep.runner.execution import check_execution, concurrently, current_graph, spawn, task_graph
from pysweep.timedomain.graph import bifurcation_in_graph
from pysweep.timedomain.jumps import sweep_jumps
from pysweep.timedomain.periodic import DEFAULT_TRANSIENT_RTOL, check_transient_rtol
from pysweep.timedomain.sweep import bifurcation, bifurcation_item
from pysweep.toolchain import build_fmu


@dataclass(frozen=True)
class PendingChart:
    """A chart still being computed elsewhere in a task graph (``handle.result()`` waits for its
    ChartResult), with its ``key`` (``pysweep.charts.lyapunov_chart.chart_key``): given in ``reuse``, a
    study waits for it only for the value whose chart it is."""

    key: str
    handle: object


@dataclass(frozen=True)
class StudyResult:
    """Result of ``parametric_study``.

    Attributes:
        parameter: the studied parameter; values: its values (k,).
        charts: value -> ChartResult. bifurcations: value -> {"forward", "backward": SweepResult}.
        jumps: value -> {direction: JumpResult}. figures: paths written.
        direction: the sweep direction the table uses (the paper: backward).
        success, status, message.
    """

    parameter: str
    values: tuple
    charts: dict
    bifurcations: dict
    jumps: dict
    figures: tuple
    direction: str = "backward"
    success: bool = True
    status: int = 0
    message: str = "done"
    settings: dict = field(default_factory=dict)

    def table(self) -> list[dict]:
        rows = []
        for v in self.values:
            c = self.charts[v]
            onset = c.onset(self.direction)
            row = {self.parameter: v, "unsafe_area": c.unsafe_area(self.direction),
                   "unsafe_area_forward": c.unsafe_area("forward"),
                   "min_onset_F": None if np.all(np.isnan(onset)) else float(np.nanmin(onset))}
            for d, j in self.jumps.get(v, {}).items():
                row[f"first_jump_{d}"] = j.first
                row[f"second_jump_{d}"] = j.second
            rows.append(row)
        return rows

    def largest_unsafe_value(self) -> float:
        return max(self.values, key=lambda v: self.charts[v].unsafe_area(self.direction))

    def table_markdown(self) -> str:
        rows = self.table()
        keys = list(rows[0])
        fmt = lambda x: "–" if x is None else (f"{x:.4g}" if isinstance(x, float) else str(x))  # noqa: E731
        lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
        lines += ["| " + " | ".join(fmt(r[k]) for k in keys) + " |" for r in rows]
        return "\n".join(lines)

    def summary(self) -> dict:
        return {"parameter": self.parameter, "direction": self.direction, "table": self.table(),
                "largest_unsafe_area_at": self.largest_unsafe_value(), "figures": [str(f) for f in self.figures],
                "success": self.success, "message": self.message}


@dataclass(frozen=True)
class StudySettings:
    """The settings of a parametric study (the keywords of ``parametric_study``), one object."""

    model: str = defaults.MODEL
    parameters: dict | None = None
    bifurcation_omega: float | None = None
    bifurcation_F: object = None
    n_transient: int = 300
    transient_rtol: float | None = DEFAULT_TRANSIENT_RTOL
    n_periods: int = 50
    n_lyapunov: int = 1000
    tolerance: float = 1e-8
    n_exponents: int | None = 2
    lyapunov_method: str = "variational"
    workers: int | None = 1
    scheduler: object = None
    fresh: bool = False
    store_dir: object = None
    out_dir: object = None
    figure_format: str = "png"
    bifurcation_figures: bool = True  # False: the caller draws the diagrams (the paper: with refined jumps)
    progress: bool = False
    direction: str = "backward"
    jump_settings: dict | None = None
    bifurcation_lyapunov: dict | None = None
    interface: str | None = None
    states: object = None
    reuse: tuple = ()
    forcing_frequency: str | None = None  # as FMUSystem's (CLI --forcing-frequency)
    figure_kind: str | None = None  # the figures' units (``pysweep.plots.style.model_kind``; None: the model's)
    physical_axes: bool = False  # the figures' Table 1 physical axes (the paper's scaled model only)

    def chart(self, parameters: dict, store) -> ChartSettings:
        """The settings of one value's chart."""
        return ChartSettings(parameters=parameters, n_transient=self.n_transient, transient_rtol=self.transient_rtol,
                             n_periods=self.n_periods, n_lyapunov=self.n_lyapunov, tolerance=self.tolerance,
                             n_exponents=self.n_exponents, lyapunov_method=self.lyapunov_method, store=store,
                             fresh=self.fresh, workers=self.workers, scheduler=self.scheduler, progress=self.progress,
                             interface=self.interface, states=self.states, reuse=self.reuse,
                             forcing_frequency=self.forcing_frequency)

    def sweeps(self) -> dict:
        """The keywords of one value's bifurcation diagram."""
        return dict(direction="both", omega=self.bifurcation_omega, n_transient=self.n_transient,
                    transient_rtol=self.transient_rtol, n_periods=self.n_periods, lyapunov=self.bifurcation_lyapunov)


def parametric_study(parameter: str, values, *, fmu=None, omegas, F_values, settings: StudySettings | None = None,
                     **keywords) -> StudyResult:
    """parametric_study(parameter, values, *, fmu=None, model="nondimensional", omegas, F_values,
    parameters=None, bifurcation_omega=None, bifurcation_F=None, n_transient=300, transient_rtol=1e-9, n_periods=50,
    n_lyapunov=1000, tolerance=1e-8, workers=1, scheduler=None, fresh=False, store_dir=None,
    out_dir=None, figure_format="png", bifurcation_figures=True, progress=False, direction="backward") -> StudyResult

    The Lyapunov chart for each value of ``parameter`` (any parameter by name), compared on one
    figure, with the bifurcation diagram at ``bifurcation_omega`` and its jumps
    (``pysweep.timedomain.jumps.detect_jumps`` rule, ``jump_settings``) for each value, with the Lyapunov
    spectrum along it when ``bifurcation_lyapunov`` (keywords of ``lyapunov_spectrum``); a table of unsafe
    area and onset F (``direction`` sweeps, the paper's choice: backward). ``interface`` and
    ``states`` as ``FMUSystem``. ``workers`` run the chart columns and the bifurcation diagrams'
    twin-run spectra. ``reuse``: charts already computed (``lyapunov_chart``'s ``reuse``: e.g. the
    nominal chart, equal to the chart of a value that is the FMU's own). ``n_transient`` and
    ``transient_rtol`` (a point's transient ends once it has settled) apply to charts and diagrams.
    ``bifurcation_figures=False``: the diagrams are not drawn (the caller draws them, e.g. with refined jumps).
    The keywords are the fields of ``StudySettings`` (``settings=`` passes them as one object).
    """
    s = replace(settings or StudySettings(), **keywords)
    if parameter in (defaults.AMPLITUDE, defaults.FREQUENCY):
        raise InputError(f"{parameter} is an axis of the charts, it cannot be the studied parameter",
                         value=parameter, rule="study an absorber (or other) parameter, not F or Omega",
                         fix="e.g. --parameter krnl2")
    s = replace(s, transient_rtol=check_transient_rtol(s.transient_rtol),  # before any background work starts
                parameters=dict(s.parameters or {}))
    values = tuple(float(v) for v in np.atleast_1d(values))
    if not values:
        raise InputError("no values to study", value=values, rule="at least one value",
                         fix="e.g. --values 1.3e-8,1.9e-8,2.7e-8")
    if fmu is None:
        fmu = build_fmu(s.model).path
    check_execution(workers=s.workers, scheduler=s.scheduler, reach=False)
    # with workers or a scheduler: one task graph, every value's chart columns and diagram at once
    together = s.scheduler is not None or s.workers != 1 or current_graph() is not None
    with task_graph(s.workers, s.scheduler) if together else contextlib.nullcontext():
        return _study(parameter, values, fmu, omegas, F_values, s)


def _background_diagrams(parameter, values, fmu, s: StudySettings, grid) -> dict:
    """In a task graph: each value's bifurcation diagram started, to run alongside the charts
    ({value: Handle})."""
    background = {}
    if s.bifurcation_omega is None or current_graph() is None:
        return background
    with open_system(fmu, tolerance=s.tolerance, interface=s.interface, states=s.states,
                     forcing_frequency=s.forcing_frequency) as probe:
        for v in values:
            probe.configure({**s.parameters, parameter: v, defaults.FREQUENCY: s.bifurcation_omega})
            item = bifurcation_item(probe, grid, defaults.AMPLITUDE, **s.sweeps())
            background[v] = spawn(bifurcation_in_graph, item, name=f"{parameter}={v:g} diagram")
    return background


def _diagrams(parameter, values, fmu, s: StudySettings, grid, background: dict) -> tuple[dict, dict]:
    bifs, jumps = {}, {}
    with open_system(fmu, tolerance=s.tolerance, interface=s.interface, states=s.states,
                     forcing_frequency=s.forcing_frequency) as system:
        for v in values:
            if v in background:
                bifs[v] = background.pop(v).result()
            else:
                system.configure({**s.parameters, parameter: v, defaults.FREQUENCY: s.bifurcation_omega})
                bifs[v] = bifurcation(system, grid, defaults.AMPLITUDE, progress=s.progress,
                                      workers=s.workers if s.scheduler is None else 1, **s.sweeps())
            jumps[v] = {d: sweep_jumps(r, **(s.jump_settings or {})) for d, r in bifs[v].items()}
    return bifs, jumps


def _value_chart(parameter, v, fmu, omegas, F_values, s: StudySettings):
    """The chart of one value; a ``PendingChart`` of ``reuse`` with its key is waited for and reused."""
    store = Path(s.store_dir) / f"{parameter}={v:g}.zarr" if s.store_dir else None
    settings = s.chart({**s.parameters, parameter: v}, store)
    pending = [r for r in s.reuse if isinstance(r, PendingChart)]
    ready = tuple(r for r in s.reuse if not isinstance(r, PendingChart))
    if pending:
        key = chart_key(fmu, omegas=omegas, F_values=F_values, settings=settings)
        ready += tuple(p.handle.result() for p in pending if p.key == key)
    return lyapunov_chart(fmu, omegas=omegas, F_values=F_values, settings=replace(settings, reuse=ready))


def _study(parameter, values, fmu, omegas, F_values, s: StudySettings) -> StudyResult:
    charts, figures = {}, []
    grid = np.linspace(0, 500, 251) if s.bifurcation_F is None else np.asarray(s.bifurcation_F, float)
    background = _background_diagrams(parameter, values, fmu, s, grid)
    charts = dict(zip(values, concurrently(*[partial(_value_chart, parameter, v, fmu, omegas, F_values, s)
                                             for v in values], names=[f"{parameter}={v:g} chart" for v in values])))
    bifs, jumps = ({}, {}) if s.bifurcation_omega is None else _diagrams(parameter, values, fmu, s, grid, background)
    if s.out_dir is not None:
        out = Path(s.out_dir)
        figures.append(draw(plot_study_charts, parameter, charts, out / f"study_{parameter}_charts.{s.figure_format}",
                            direction=s.direction, kind=s.figure_kind, physical=s.physical_axes))
        for v in values if bifs and s.bifurcation_figures else ():
            figures.append(draw(
                plot_bifurcation, bifs[v], out / f"study_{parameter}={v:g}_bifurcation.{s.figure_format}",
                jumps=jumps[v], title=f"{parameter} = {v:g}, Ω = {s.bifurcation_omega:g}", kind=s.figure_kind,
                physical=s.physical_axes))
    ok = all(c.success for c in charts.values()) and all(r.success for b in bifs.values() for r in b.values())
    return StudyResult(parameter, values, charts, bifs, jumps, tuple(figures), direction=s.direction, success=ok,
                       status=0 if ok else 1, message="done" if ok else "some points failed (see charts)",
                       settings=dict(omegas=list(map(float, omegas)), F_values=list(map(float, F_values)),
                                     bifurcation_omega=s.bifurcation_omega, parameters=s.parameters))

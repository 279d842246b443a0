"""Reproduce every analysis of Alabi, Gupta & Barry (2023), Figs. 2–10, into a folder of figures,
datasets and a report (``report.md`` and the self-contained ``report.html``) with the key numbers,
and check the paper's qualitative statements against what we compute.

Two modes: ``quick`` (coarse grids, a few minutes on two cores; the README's main job) and
``full`` (the paper's resolution). Every setting of both is in ``MODES``. Each statement gets a
verdict by the rules of ``pysweep.app.report.verdict`` (yes / no / tie / missing, stated in the
report); every verdict other than "yes" is explained, with the other mode's value when a
``reference`` run is given.
"""
from __future__ import annotations

import dataclasses
import json
import logging
import math
import time
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path

import numpy as np

from pysweep.app import paper_claims as claims
from pysweep.app.defaults import AMPLITUDE, FREQUENCY, refine_tolerance_cap
from pysweep.app.exposure import exposure_section
from pysweep.app.figures import draw
from pysweep.app.optimise import OptimisationResult, optimise_absorber
from pysweep.app.report import document as doc
from pysweep.app.report.verdict import (
    RULES,
    Value,
    Verdict,
    all_of,
    boolean,
    class_verdict,
    qualitative,
    verdict,
)
from pysweep.app.studies import PendingChart, parametric_study
from pysweep.charts.lyapunov_chart import chart_key, lyapunov_chart
from pysweep.charts.refine import (
    Transition,
    chart_onset_item,
    chart_onset_task,
    is_unsafe_class,
    refine_jumps,
    refine_transition,
)
from pysweep.charts.stability_chart import NO_STABLE_DEFINITION, stability_chart
from pysweep.equations.modelfunctions import ModelFunctions
from pysweep.errors import InputError
from pysweep.fmi.system import FMUSystem, SystemSpec
from pysweep.hbm.frf import frf_analysis
from pysweep.plots.charts import plot_lyapunov_chart
from pysweep.plots.hbm import plot_frf, plot_stability_chart
from pysweep.plots.style import SCALED, UNSAFE_DEFINITION
from pysweep.plots.timedomain import plot_bifurcation, plot_phase
from pysweep.results import PhaseResult, SweepResult, write_dataset
from pysweep.runner.execution import call, check_execution, concurrently, spawn, start, task_graph
from pysweep.timedomain.classes import undecided_between as classes_between
from pysweep.timedomain.graph import bifurcation_in_graph
from pysweep.timedomain.jumps import JumpResult, sweep_jumps
from pysweep.timedomain.lyapunov import DEFAULT_MAX_PERIODS, DEFAULT_TOL
from pysweep.timedomain.periodic import DEFAULT_TRANSIENT_RTOL, check_transient_rtol
from pysweep.timedomain.sweep import bifurcation_item, phase_portrait, sweeps_to_dataset
from pysweep.toolchain import build_fmu

OMEGA_BIF = 1.6903  # the paper's Ω for Figs. 4-6
#: the paper's figures: its scaled model's units, with Table 1's physical axes (ω = Ω ω_1, x = y x_0)
PAPER_AXES = dict(kind=SCALED, physical=True)
# Lyapunov spectra in the charts and along the bifurcation diagrams: at points where shooting verified
# an asymptotically stable periodic orbit its exact Floquet exponents; elsewhere the compiled
# variational equations (averaged longer where undecided), twin runs where the motion changed
LYAPUNOV_METHOD = "variational"

MODES = {
    "quick": dict(
        frf_sweep=31, frf_transient=200, frf_periods=10,
        stability_F=200, stability_Omega=100,
        fig4_F=51, fig4_lyap=200, fig5_F=41, fig5_lyap=150,
        fig6_lyap=1000, fig6_periods=1000, transient=300, periods=50,
        chart_Omega=13, chart_F=11, chart_transient=100, chart_periods=20, chart_lyap=300,
        study_Omega=7, study_F=11, study_bif_F=51, study_bif_lyap=50,
    ),
    "full": dict(
        frf_sweep=121, frf_transient=300, frf_periods=20,
        stability_F=1000, stability_Omega=500,
        fig4_F=251, fig4_lyap=1000, fig5_F=401, fig5_lyap=1000,
        fig6_lyap=1000, fig6_periods=3000, transient=300, periods=100,
        chart_Omega=60, chart_F=50, chart_transient=300, chart_periods=50, chart_lyap=1000,
        study_Omega=60, study_F=50, study_bif_F=251, study_bif_lyap=500,
    ),
}

STUDIES = (  # Figs. 8-10: parameter, values, Ω of the bifurcation diagrams, the paper's "critical" value
    ("krnl2", (1.3e-8, 1.9e-8, 2.7e-8), 1.64, 1.9e-8),
    ("zeta3", (0.006, 0.0083, 0.014), 1.8, 0.0083),
    ("alpha", (13.3, 17.5, 22.2), 1.6, 17.5),
)


@dataclass(frozen=True)
class Check:
    """One statement of the paper and our verdict on it (``pysweep.app.report.verdict``): ``outcome``
    yes / no / tie / missing, ``evidence`` the values that decided it, ``explanation`` why a
    verdict other than "yes" is what it is (grid resolution or a real difference)."""

    figure: str
    statement: str
    outcome: str
    evidence: str
    explanation: str = ""

    @property
    def holds(self) -> bool:
        return self.outcome == "yes"

    def as_dict(self) -> dict:
        return {"figure": self.figure, "statement": self.statement, "outcome": self.outcome, "holds": self.holds,
                "evidence": self.evidence, "explanation": self.explanation}


def _check(figure, statement, v, evidence="", explanation="") -> Check:
    """A Check from a Verdict; the verdict's reason leads the evidence."""
    ev = v.reason + (f"; {evidence}" if evidence else "")
    return Check(figure, statement, v.outcome, ev, explanation)


@dataclass(frozen=True)
class PaperResult:
    """Result of ``reproduce_paper``: the report path, the figures, the key numbers, the checks."""

    out_dir: Path
    report: Path
    html: Path
    figures: tuple
    numbers: dict
    checks: tuple
    wall_time: float
    mode: str
    success: bool = True
    message: str = "done"

    @property
    def status(self) -> int:
        return 0 if self.success else 1
    timings: dict = field(default_factory=dict)
    sources: dict = field(default_factory=dict)

    def summary(self) -> dict:
        return {"mode": self.mode, "report": str(self.report), "figures": [str(f) for f in self.figures],
                "html": str(self.html),
                "numbers": self.numbers, "checks": [c.as_dict() for c in self.checks],
                "wall_time_s": round(self.wall_time, 1), "timings_s": self.timings, "sources": self.sources,
                "success": self.success}


def _fmt(x, digits=4):
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "–"
    if isinstance(x, (float, np.floating)):
        return f"{x:.{digits}g}"
    return str(x)


PARTS = ("frf", "stability", "bifurcation", "phase", "chart", "studies", "exposure")

SETTING_MEANINGS = {
    "frf_sweep": "Fig. 2: points of the time-domain sweeps in Ω", "frf_transient": "Fig. 2: transient periods per point",
    "frf_periods": "Fig. 2: recorded periods per point", "stability_F": "Fig. 3: F grid points",
    "stability_Omega": "Fig. 3: Ω grid points", "fig4_F": "Fig. 4: F grid points in [0, 500]",
    "fig4_lyap": "Fig. 4: Lyapunov periods per point", "fig5_F": "Fig. 5: F grid points in [0, 8000]",
    "fig5_lyap": "Fig. 5: Lyapunov periods per point", "fig6_lyap": "Fig. 6: Lyapunov periods",
    "fig6_periods": "Fig. 6: recorded periods (Poincaré points) of the chaotic case (the others: 200)",
    "transient": "Figs. 4–6: transient periods per point",
    "periods": "Figs. 4–5: recorded periods per point", "chart_Omega": "Fig. 7: Ω grid points in [1.4, 2]",
    "chart_F": "Figs. 7: F grid points in [0, 500]", "chart_transient": "Figs. 7–10: transient periods per point",
    "chart_periods": "Figs. 7–10: recorded periods per point", "chart_lyap": "Figs. 7–10: Lyapunov periods per point",
    "study_Omega": "Figs. 8–10: Ω grid points of each chart", "study_F": "Figs. 8–10: F grid points of each chart",
    "study_bif_F": "Figs. 8–10: F points of each bifurcation diagram",
    "study_bif_lyap": "Figs. 8–10: Lyapunov periods per bifurcation point",
}


@dataclass
class _Run:
    """What the parts of one ``reproduce_paper`` call collect."""

    out: Path
    s: dict
    fmt: str
    mode: str
    workers: int | None = 2
    progress: bool = True
    fresh: bool = False
    transient_rtol: float = DEFAULT_TRANSIENT_RTOL
    figures: list = field(default_factory=list)
    captions: dict = field(default_factory=dict)  # figure path -> (section key, caption)
    numbers: dict = field(default_factory=dict)
    checks: list = field(default_factory=list)
    sources: dict = field(default_factory=dict)  # section key -> "computed" / "loaded from store ..."
    charts: dict = field(default_factory=dict)  # Lyapunov charts computed, reused by the studies when equal
    profile: dict = field(default_factory=dict)  # seconds per sub-part (the parts' own timings)
    stability: dict = field(default_factory=dict)  # H -> StabilityChart (Fig. 3), for the claims
    studies: dict = field(default_factory=dict)  # fig key -> {value: {"onset": Value, "area": float, ...}}
    onsets: dict = field(default_factory=dict)  # (chart settings, direction, column) -> Handle of its Transition dict
    scheduler: object = None
    pending: dict = field(default_factory=dict)  # name -> PendingChart: charts started ahead (task graph)

    def figure(self, key, path, caption):
        self.figures.append(path)
        self.captions[path] = (key, caption)

    def view(self) -> _Run:
        """A collector for one part run beside others: the same settings and caches, its own
        figures, numbers, checks, ... (``merge`` adds them, in the parts' order)."""
        return dataclasses.replace(self, figures=[], captions={}, numbers={}, checks=[], sources={},
                                   charts=dict(self.charts), profile={}, stability={}, studies={})

    def merge(self, view: _Run) -> None:
        self.figures += view.figures
        self.checks += view.checks
        for name in ("captions", "numbers", "sources", "charts", "profile", "stability", "studies"):
            getattr(self, name).update(getattr(view, name))


def reproduce_paper(out_dir="results/paper", *, mode: str = "quick", workers: int | None = 2,
                    fmt: str = "png", progress: bool = True, only: tuple | None = None,
                    fresh: bool = False, reference=None,
                    transient_rtol: float = DEFAULT_TRANSIENT_RTOL, scheduler=None,
                    settings: dict | None = None, trace=None) -> PaperResult:
    """reproduce_paper(out_dir="results/paper", *, mode="quick", workers=2, fmt="png",
    progress=True, only=None, fresh=False, reference=None, transient_rtol=1e-9, scheduler=None,
    settings=None, trace=None) -> PaperResult

    Runs Figs. 2–10 of Alabi et al. (2023) on the nondimensional model (settings: ``MODES[mode]``)
    and writes ``out_dir/report.md`` and ``out_dir/report.html`` (self-contained) with the figures.
    ``only``: a subset of ("frf", "stability", "bifurcation", "phase", "chart", "studies"). The
    Lyapunov charts are stored in ``out_dir/data`` and resumed on a re-run with the same settings
    (the report says which were loaded); ``fresh`` starts over. ``reference``: the
    ``summary.json`` of another run (e.g. the full mode) whose verdicts the explanations quote.
    ``transient_rtol``: the sweeps' (``pysweep.timedomain.sweep``): a point's transient ends once settled;
    0 runs all of every transient (the reference path).

    Where the work runs: ``workers=1`` (and no scheduler) runs every part in turn in this process;
    otherwise the whole run is one task graph (``pysweep.runner.execution.task_graph``) on ``workers``
    local processes or on the Dask cluster at ``scheduler``: the parts run side by side, every
    column of every chart, every bifurcation diagram's sweeps and spectra, each stability chart's
    blocks of columns and each refinement are tasks, and what depends on a result (refinement,
    verdicts, figures) runs when it is there. The results are those of the serial run, bit for bit.
    ``settings``: values that replace ``MODES[mode]``'s (e.g. smaller grids). ``trace``: a path for
    the task graph's record (JSON: every task and stretch of client code with its duration and
    dependencies; ``pysweep.runner.execution.critical_path`` reads it).
    """

    if mode not in MODES:
        raise InputError(f"mode {mode!r} is not quick or full", value=mode, rule="quick | full", fix="--quick")
    parts = set(only or PARTS)
    bad = parts - set(PARTS)
    if bad:
        raise InputError(f"unknown part(s) {sorted(bad)}", value=sorted(bad), rule=" | ".join(PARTS),
                         fix="--only frf phase")
    ref = _load_reference(reference)
    transient_rtol = check_transient_rtol(transient_rtol)
    unknown = sorted(set(settings or {}) - set(MODES[mode]))
    if unknown:
        raise InputError(f"unknown paper settings {unknown}", value=unknown, rule=" | ".join(MODES[mode]),
                         fix="settings={'chart_F': 6}")
    together = workers != 1 or scheduler is not None
    if together:
        check_execution(workers=workers, scheduler=scheduler)  # before anything is written
    run = _Run(Path(out_dir), {**MODES[mode], **(settings or {})}, fmt, mode, workers, progress, fresh, transient_rtol,
               scheduler=scheduler)
    (run.out / "data").mkdir(parents=True, exist_ok=True)
    t_all = time.perf_counter()
    fmu = build_fmu("nondimensional").path
    timings = {}

    def timed(name, fn):
        t0 = time.perf_counter()
        fn()
        timings[name] = round(time.perf_counter() - t0, 1)
        stages = logging.getLogger("pysweep.stages")  # one line per stage, terminal or not (pysweep.cli)
        if stages.isEnabledFor(logging.INFO):
            stages.info("paper: %s done in %.1f s", name, timings[name])
        elif progress:
            print(f"[paper] {name}: {timings[name]} s", flush=True)

    if together:  # one task graph for all parts
        with task_graph(workers, scheduler) as graph:
            _run_parts_together(run, parts, fmu, timed)
        order = [name for _, name, _ in _STEPS]
        timings = {name: timings[name] for name in order if name in timings}
        if trace is not None:
            doc.write_atomic(Path(trace), json.dumps({"workers": graph.workers, "scheduler": str(scheduler),
                                                      "mode": mode, "nodes": graph.nodes}, default=str))
    else:
        _run_parts(run, parts, fmu, timed)
    checks = [_explained(c, run, ref) for c in run.checks]
    wall = time.perf_counter() - t_all
    report, page = _write_report(run, checks, timings, wall, ref)
    summary = {"mode": mode, "numbers": run.numbers, "checks": [c.as_dict() for c in checks], "timings_s": timings,
               "profile_s": run.profile,
               "sources": run.sources, "settings": dict(run.s, transient_rtol=run.transient_rtol)}
    doc.write_atomic(run.out / "summary.json", json.dumps(summary, indent=1, default=float))
    return PaperResult(run.out, report, page, tuple(run.figures), run.numbers, tuple(checks), wall, mode,
                       timings=timings, sources=dict(run.sources))


_STEPS = (  # part, stage name, function(fmu, run)
    ("frf", "fig2_frf", lambda fmu, run: _fig2(fmu, run)),
    ("stability", "fig3_stability", lambda fmu, run: _fig3(run)),
    ("bifurcation", "fig4_5_bifurcation", lambda fmu, run: _fig45(fmu, run)),
    ("phase", "fig6_phase", lambda fmu, run: _fig6(fmu, run)),
    ("chart", "fig7_chart", lambda fmu, run: _fig7(fmu, run)),
    ("studies", "fig8_10_studies", lambda fmu, run: _figs8_10(fmu, run)),
    ("exposure", "exposure", lambda fmu, run: _exposure(run)),
)


def _run_parts_together(run, parts, fmu, timed):
    """The parts side by side in a task graph, each collecting into a view of ``run``; the views
    are merged in the order of ``_run_parts``, so the report is the same as the serial run's."""
    if "chart" in parts:  # started first: the studies reuse the nominal chart where it is theirs
        for key, model, name in (("fig7", fmu, "fig7_chart"), ("no_absorber", None, "fig7_no_absorber_chart")):
            chart_fmu = model or build_fmu("no-absorber").path
            run.pending[key] = PendingChart(chart_key(chart_fmu, **_chart_keywords(run, name)),
                                            spawn(_chart, chart_fmu, run, name, name=f"chart {name}"))
    started = []
    for part, name, fn in _STEPS:
        if part in parts:
            view = run.view()
            started.append((part, view, spawn(timed, name, partial(fn, fmu, view), name=part)))
    for part, view, handle in started:
        handle.result()
        run.merge(view)
        if part == "bifurcation":
            _fig3_vs_fig4(run)
    if "bifurcation" not in parts:
        _fig3_vs_fig4(run)
    _claims(run)


def _run_parts(run, parts, fmu, timed):
    if "frf" in parts:
        timed("fig2_frf", lambda: _fig2(fmu, run))
    if "stability" in parts:
        timed("fig3_stability", lambda: _fig3(run))
    if "bifurcation" in parts:
        timed("fig4_5_bifurcation", lambda: _fig45(fmu, run))
    _fig3_vs_fig4(run)
    if "phase" in parts:
        timed("fig6_phase", lambda: _fig6(fmu, run))
    if "chart" in parts:
        timed("fig7_chart", lambda: _fig7(fmu, run))
    if "studies" in parts:
        timed("fig8_10_studies", lambda: _figs8_10(fmu, run))
    if "exposure" in parts:
        timed("exposure", lambda: _exposure(run))
    _claims(run)


def _exposure(run):
    """Beyond the paper: the operator's ISO 5349-1 exposure at the paper's operating points, with and
    without the absorber (``pysweep.app.exposure``); in full mode also an absorber design search
    (``pysweep.app.optimise``, resumable store in ``data/``) and its best designs."""
    optimisation = None
    if run.mode == "full":
        t0 = time.perf_counter()
        optimisation = optimise_absorber(store=run.out / "data" / "optimise.jsonl", fresh=run.fresh,
                                         workers=run.workers)
        run.profile["exposure optimisation"] = round(time.perf_counter() - t0, 1)
    _, numbers = call(_exposure_numbers, optimisation, name="exposure")
    run.numbers["exposure"] = numbers
    run.sources["exposure"] = "computed in this run" + (
        "; designs from the store data/optimise.jsonl where already evaluated" if optimisation is not None else "")


def _exposure_numbers(optimisation: OptimisationResult | None) -> tuple:
    """``exposure_section(optimisation=...)`` (module-level: a task)."""
    return exposure_section(optimisation=optimisation)


def _exposure_blocks(numbers) -> list:
    # the section's paragraphs and tables are written by pysweep.app.exposure.exposure_section
    blocks = [doc.Heading("Beyond the paper — the operator's hand: ISO 5349-1 vibration exposure at the handle",
                          anchor="exposure")]
    for b in numbers["blocks"]:
        blocks.append(doc.Table(tuple(b["header"]), tuple(tuple(r) for r in b["rows"])) if b["kind"] == "table"
                      else doc.Para(b["text"]))
    if "optimisation" not in numbers:
        blocks.append(doc.Para("The absorber design search (`pysweep optimise`) runs in full mode."))
    return blocks


def _load_reference(reference) -> dict | None:
    """The summary of a reference run, or None; bad input is one clear error."""
    if reference is None:
        return None
    p = Path(reference)
    if p.is_dir():
        p = p / "summary.json"
    try:
        data = json.loads(p.read_text())
    except (OSError, ValueError) as exc:
        raise InputError(f"reference {str(p)!r} is not a readable summary.json ({exc.__class__.__name__})",
                         value=str(p), rule="the summary.json written by a `pysweep paper` run",
                         fix="--reference results/paper-full/summary.json") from None
    if not isinstance(data, dict) or not isinstance(data.get("checks"), list):
        raise InputError(f"reference {str(p)!r} has no list of checks", value=str(p),
                         rule="the summary.json written by a `pysweep paper` run",
                         fix="--reference results/paper-full/summary.json")
    data["path"] = str(p)
    return data


# -- Fig. 2: HBM frequency response at F = 100 against time-domain sweeps ---------------------------
def _fig2(fmu, run):

    s, out = run.s, run.out
    F, lo, hi = 100.0, 0.5, 2.5  # wide enough to show the resonances, not only the studied band
    grid = np.linspace(lo, hi, s["frf_sweep"])
    res = call(_frf, FRFTask(F=F, omega_grid=grid, fmu=fmu, n_transient=s["frf_transient"],
                             transient_rtol=run.transient_rtol, n_periods=s["frf_periods"]),
               name="fig2 frf", priority=5)
    branch, sweeps, check, H = res.branches[0], res.sweeps, res.harmonics_check, res.n_harmonics
    write_dataset(branch.to_dataset(), out / "data" / "fig2_frf.nc")
    path = draw(plot_frf, list(res.branches), out / f"fig2_frf.{run.fmt}", sweeps=sweeps, **PAPER_AXES,
                    title=f"Fig. 2: F = {F:g}, HBM H = {H}" + (" and H = 1" if H != 1 else "")
                    + " vs FMU time-domain sweeps")
    run.figure("fig2", path, f"Fig. 2: amplitude of the hand-arm displacement y_a against Ω at F = {F:g}: HBM "
               f"branches (solid stable, dashed unstable, circles folds) and the FMU sweeps up and down (markers); "
               "below, their relative difference.")
    run.sources["fig2"] = "computed in this run"
    # agreement HBM vs time domain on the stable branch: interpolate the HBM amplitude at the sweep Ω
    up = sweeps["forward"]
    amp_td = up.amplitude[:, 0]
    order = np.argsort(branch.values)
    amp_hbm = np.interp(up.values, branch.values[order], branch.amplitude[order])
    rel = np.abs(amp_td - amp_hbm) / np.abs(amp_hbm)
    run.numbers["fig2"] = {"n_harmonics": H, "harmonics_check": check.message,
                           "max_rel_difference_hbm_vs_time_domain_up": float(np.nanmax(rel)),
                           "median_rel_difference": float(np.nanmedian(rel)),
                           "peak_amplitude_xa": float(np.nanmax(branch.amplitude))}
    run.checks.append(_check("Fig. 2", "the HBM frequency response at F = 100 matches the numerical simulation",
                             boolean(bool(np.nanmax(rel) < 0.02),
                                     f"max relative difference {np.nanmax(rel):.2e} (threshold 0.02, H = {H}) "
                                     f"over {len(grid)} sweep points")))


@dataclass(frozen=True)
class FRFTask:
    """Fig. 2's frequency response as a work item: ``frf_analysis`` of the paper's model at ``F``
    on ``omega_grid``, compared with the H = 1 branch and with the FMU's time-domain sweeps."""

    F: float
    omega_grid: np.ndarray
    fmu: Path  # the FMU of the time-domain sweeps
    n_transient: int
    transient_rtol: float
    n_periods: int


def _frf(task: FRFTask):
    """Fig. 2's ``frf_analysis`` (module-level: a task)."""
    return frf_analysis(ModelFunctions.from_name("nondimensional"), F=task.F, omega_grid=task.omega_grid,
                        compare_h1=True, fmu=task.fmu, n_transient=task.n_transient,
                        transient_rtol=task.transient_rtol, n_periods=task.n_periods)


# -- Fig. 3: F–Ω stability chart (the paper's H = 1 and the converged H = 3) ------------------------
CONVERGENCE_GRID = (100, 50)  # F × Ω points of the H = 3 vs H = 5 check (both modes: it is about H, not the grid)


def _fig3(run):

    s, out = run.s, run.out
    mf = "nondimensional"  # by name: a task graph computes the charts' columns on its workers
    F = np.linspace(0, 500, s["stability_F"])
    Om = np.linspace(1.4, 2.0, s["stability_Omega"])
    run.numbers["fig3"] = {}
    # every chart of the figure at once (one after the other outside a task graph)
    Fc, Oc = np.linspace(0, 500, CONVERGENCE_GRID[0]), np.linspace(1.4, 2.0, CONVERGENCE_GRID[1])
    same = (len(F), len(Om)) == CONVERGENCE_GRID
    jobs = [(F, Om, 1), (F, Om, 3), (Fc, Oc, 5)] + ([] if same else [(Fc, Oc, 3)])
    charts = concurrently(*[partial(_timed_stability_chart, mf, *job) for job in jobs],
                          names=[f"stability H={job[2]}" for job in jobs])
    for H in (1, 3):
        chart, dt = charts[0 if H == 1 else 1]
        run.profile[f"fig3 H={H}"] = round(dt, 1)
        run.stability[H] = chart
        write_dataset(chart.to_dataset(), out / "data" / f"fig3_stability_H{H}.nc")
        path = draw(plot_stability_chart, chart, out / f"fig3_stability_H{H}.{run.fmt}", **PAPER_AXES,
                    forcing_frequency=FREQUENCY, forcing_amplitude=AMPLITUDE,
                                    title=f"Fig. 3: dominant Floquet multiplier, H = {H}, {len(F)} x {len(Om)}")
        run.figure("fig3", path, f"Fig. 3, H = {H}: left, |μ_dom| of the solution a forward sweep from rest is on, "
                   "with the first fold (jump) and the predicted loss of periodicity; right, how many coexisting "
                   "periodic solutions are stable.")
        summ = chart.summary()
        j = int(np.argmin(np.abs(Om - OMEGA_BIF)))
        run.numbers["fig3"][f"H{H}"] = {
            "grid": [len(F), len(Om)], "F_step": float(F[1] - F[0]), "wall_time_s": round(dt, 2),
            "sweep_boundary_at_Omega": [float(Om[j]), float(chart.sweep_boundary[j])],
            **{k: v for k, v in summ.items() if isinstance(v, (int, float, str, bool)) and k != "wall_time"},
            "bifurcations": summ.get("bifurcations", {})}
    # is H = 3 converged? H = 5 on the same grid (the quick grid in both modes: a question about H)
    h3 = run.stability[3] if same else charts[3][0]
    h5 = charts[2][0]
    v, numbers = claims.boundaries_agree(h3, h5, label_low="H = 3", label_high="H = 5")
    run.numbers["fig3"]["convergence"] = dict(numbers, outcome=v.outcome, grid=list(CONVERGENCE_GRID))
    run.profile["fig3 H=5 convergence check"] = round(sum(c[1] for c in charts[2:]), 1)
    run.sources["fig3"] = "computed in this run"


def _timed_stability_chart(model, F, Omega, H) -> tuple:
    t0 = time.perf_counter()
    chart = stability_chart(model, F=F, Omega=Omega, n_harmonics=H)
    return chart, time.perf_counter() - t0


def _fig3_vs_fig4(run):
    """The Floquet chart's predicted loss of periodicity on a forward sweep vs the time-domain sweep's
    first non-periodic point (refined: ``pysweep.charts.refine``)."""
    n = run.numbers
    if "fig3" not in n or "fig4" not in n:
        return
    e = n["fig4"]["forward"]
    td = claims.onset_value(e["onset"], e["first_unsafe_grid_F"], n["fig4"]["dF"], 500.0)
    for H, entry in n["fig3"].items():
        if not H.startswith("H"):
            continue
        om, pred = entry["sweep_boundary_at_Omega"]
        v = verdict([Value.of(pred, entry["F_step"], kind="centred"), td],
                    relation="equal", labels=[f"chart (H = {H[1:]})", "time-domain sweep"])
        run.checks.append(_check("Figs. 3-4", f"the {H[1:]}-harmonic Floquet chart predicts where the forward sweep "
                                 f"at Ω ≈ {om:.4g} first leaves periodic motion", v,
                                 f"chart F step {entry['F_step']:.3g}; sweep: {_onset_text(e)}"))


# -- Figs. 4-5: bifurcation diagrams with Lyapunov spectra ------------------------------------------
def _unsafe_mask(classes) -> np.ndarray:
    return np.array([is_unsafe_class(c) for c in classes], bool)


def _onset_step(r) -> int | None:
    """The grid step (sweep-order index of its first point) holding the lowest unsafe F of a
    classified sweep, if a periodic point lies next to it below: forward, the step into the first
    unsafe point; backward, the step out of the last one."""
    if r.lyapunov_class is None:
        return None
    cls = np.asarray(r.lyapunov_class)
    unsafe = np.flatnonzero(_unsafe_mask(cls) & r.done)
    if not unsafe.size:
        return None
    if r.direction == "forward":
        k = int(unsafe[0])
        return k - 1 if k >= 1 and cls[k - 1] == "periodic" else None
    k = int(unsafe[-1])
    return k if k + 1 < len(cls) and cls[k + 1] == "periodic" else None


def _timed_diagram(item, name) -> tuple:
    t0 = time.perf_counter()
    result = bifurcation_in_graph(item, name=name)
    return result, round(time.perf_counter() - t0, 1)


@dataclass(frozen=True)
class SweepRefinementTask:
    """One sweep's jumps or onset to refine as a work item: the ``system`` to rebuild, the sweep's
    ``result`` and (for the onset) the ``lyapunov`` settings that classify."""

    system: SystemSpec
    result: SweepResult
    lyapunov: dict | None = None


def _refine_jumps_task(task: SweepRefinementTask) -> JumpResult:
    """``refine_jumps`` of one sweep (module-level: a task)."""
    return refine_jumps(task.system.open(), task.result, tolerance_cap=refine_tolerance_cap(task.result.parameter))


def _refined_onset_task(task: SweepRefinementTask) -> Transition | None:
    """``_refined_onset`` of one sweep (a task)."""
    if _onset_step(task.result) is None:
        return None
    return _refined_onset(task.system.open(), task.result, task.lyapunov)


def _refined_onset(system, r, lyapunov) -> Transition | None:
    """The lowest unsafe F of a sweep, refined, or None if there is none next to a periodic point."""
    k = _onset_step(r)
    if k is None:
        return None
    return refine_transition(system, r, k, lyapunov=lyapunov, tolerance_cap=refine_tolerance_cap(r.parameter))


def _as_dict(transition: Transition | None) -> dict | None:
    """A refined onset as the summary records it (``Transition.as_dict()``)."""
    return None if transition is None else transition.as_dict()


def _state_lambda1(exponents, spread) -> tuple | None:
    """(λ1, its spread) of the state part of a spectrum in the autonomous form (the forcing phase's
    exact 0 left out), or None if there is none."""
    if exponents is None or not len(exponents):
        return None
    exps, spread = np.asarray(exponents, float), np.asarray(spread if spread is not None else [], float)
    if spread.size != exps.size:
        spread = np.full(exps.size, np.nan)
    zero = np.flatnonzero(exps == 0.0)[:1]
    exps, spread = np.delete(exps, zero), np.delete(spread, zero)
    if not exps.size or not np.isfinite(exps).any():
        return None
    i = int(np.nanargmax(exps))
    return float(exps[i]), float(spread[i])


def _estimate(exponents, spread) -> tuple | None:
    """(λ1, spread, tol) for ``class_verdict``, or None."""
    lam = _state_lambda1(exponents, spread)
    return None if lam is None else (*lam, DEFAULT_TOL)


def _onset_text(e) -> str:
    t = e.get("onset")
    if e["first_unsafe_grid_F"] is None:
        return "no unsafe point"
    if t is None or not t["refined"]:
        why = "" if t is None else f" ({t['message']})"
        return f"first unsafe grid point {_fmt(e['first_unsafe_grid_F'])}, not refined{why}"
    lo, hi = sorted((t["before"], t["after"]))
    return (f"onset in [{lo:.5g}, {hi:.5g}] ({t['classes'][0]} → {t['classes'][1]}; grid "
            f"{_fmt(e['first_unsafe_grid_F'])})")


def _jump_entry(r, j, onset=None):
    cls = np.asarray(r.lyapunov_class) if r.lyapunov_class is not None else np.array([], str)
    unsafe = np.flatnonzero(_unsafe_mask(cls) & r.done) if cls.size else np.array([], int)
    kinds = {k: [float(x.location) for x in j.jumps if x.kind == k]
             for k in ("up", "down", "periodicity-lost", "periodicity-regained")}
    brackets = {k: [[x.before, x.after] for x in j.jumps if x.kind == k] for k in ("up", "down")}
    chaotic = [float(x) for x in r.values[np.char.find(cls.astype(str), "chaotic") >= 0]] if cls.size else []
    decided = [float(x) for x, c in zip(r.values, cls)
               if set(classes_between(c)) <= {"chaotic", "hyperchaotic"}] if cls.size else []  # chaotic either way
    first_grid = float(r.values[unsafe].min()) if unsafe.size else None
    refined = onset is not None and onset["refined"]
    return {"first_jump": j.first, "second_jump": j.second, "jumps_up": kinds["up"], "jumps_down": kinds["down"],
            "jumps_up_brackets": brackets["up"], "jumps_down_brackets": brackets["down"],
            "first_jump_down": kinds["down"][0] if kinds["down"] else None,
            "periodicity_lost": kinds["periodicity-lost"], "periodicity_regained": kinds["periodicity-regained"],
            "refined": all(x.refined for x in j.jumps), "jump_message": j.message,
            "first_unsafe_F": onset["unsafe_value"] if refined else first_grid, "first_unsafe_grid_F": first_grid,
            "first_unsafe_class": str(cls[unsafe[np.argmin(r.values[unsafe])]]) if unsafe.size else None,
            "first_unsafe_spectrum": _spectrum_at(r, unsafe[np.argmin(r.values[unsafe])]) if unsafe.size else None,
            "onset": onset, "chaotic_F": chaotic[:50], "chaotic_decided_F": decided[:50],
            "chaotic_windows": _windows(r.values, cls),
            "status": r.status}


def _spectrum_at(r, i) -> list | None:
    """[exponents, uncertainty] of point i of a sweep (the spread where no uncertainty was stored), or None."""
    if r.exponents is None:
        return None
    unc = r.lyapunov_uncertainty if r.lyapunov_uncertainty is not None else r.lyapunov_spread
    spread = unc[i] if unc is not None else np.full(r.exponents.shape[1], np.nan)
    return [[float(x) for x in r.exponents[i]], [float(x) for x in spread]]


def _windows(values, cls) -> dict | None:
    """Where the chaotic points lie: their range, how many of the grid points in it are chaotic,
    and the runs of other classes inside it (the periodic or quasi-periodic windows)."""
    if not cls.size or not np.any(cls == "chaotic"):
        return None
    order = np.argsort(values)
    v, c = np.asarray(values)[order], cls[order]
    idx = np.flatnonzero(c == "chaotic")
    inside = slice(idx[0], idx[-1] + 1)
    runs, start = [], None
    for i in range(idx[0], idx[-1] + 1):
        if c[i] != "chaotic" and start is None:
            start = i
        if start is not None and (i == idx[-1] or c[i + 1] == "chaotic"):
            names = sorted(set(c[start : i + 1].tolist()))
            runs.append([float(v[start]), float(v[i]), "/".join(names)])
            start = None
    return {"range": [float(v[idx[0]]), float(v[idx[-1]])], "chaotic_points": int(idx.size),
            "points": int(len(v[inside])), "windows": runs}


def _fig45(fmu, run):

    s, out = run.s, run.out
    figs = (("fig4", 500.0, s["fig4_F"], s["fig4_lyap"]), ("fig5", 8000.0, s["fig5_F"], s["fig5_lyap"]))
    lyap = {fig: {"n_periods": n_lyap, "method": LYAPUNOV_METHOD} for fig, _, _, n_lyap in figs}
    with FMUSystem(fmu) as system:
        system.set_parameters(Omega=OMEGA_BIF)

        def keywords(fig):
            return dict(direction="both", omega=OMEGA_BIF, n_transient=s["transient"], n_periods=s["periods"],
                        transient_rtol=run.transient_rtol, lyapunov=lyap[fig])

        items = {fig: bifurcation_item(system, np.linspace(0, F_max, n), "F", **keywords(fig)) for fig, F_max, n, _ in figs}
    # both diagrams at once (in a task graph: the sweeps of each as one task, the spectra as one task per point)
    results = dict(zip(items, concurrently(*[partial(_timed_diagram, items[fig], fig) for fig in items],
                                           names=list(items))))
    for fig, (_, seconds) in results.items():
        run.profile[fig] = seconds
    results = {fig: r for fig, (r, _) in results.items()}
    # Fig. 4's jumps and onsets located by refinement (tasks); Fig. 5's (no statement uses them) to the grid
    t1 = time.perf_counter()
    spec = items["fig4"].system
    refined = {d: (start(_refine_jumps_task, SweepRefinementTask(spec, r), name="fig4 jumps"),
                   start(_refined_onset_task, SweepRefinementTask(spec, r, lyap["fig4"]), name="fig4 onset"))
               for d, r in results["fig4"].items()}
    jumps = {"fig4": {d: j.result() for d, (j, _) in refined.items()},
             "fig5": {d: sweep_jumps(r) for d, r in results["fig5"].items()}}
    onsets = {"fig4": {d: _as_dict(o.result()) for d, (_, o) in refined.items()},
              "fig5": {d: None for d in results["fig5"]}}
    run.profile["fig4 refinement"] = round(time.perf_counter() - t1, 1)
    for fig, F_max, n, _ in figs:
        res = results[fig]
        write_dataset(sweeps_to_dataset(res), out / "data" / f"{fig}_bifurcation.nc")
        path = draw(plot_bifurcation, res, out / f"{fig}_bifurcation.{run.fmt}", jumps=jumps[fig], **PAPER_AXES,
                                title=f"{fig[:3].title()}. {fig[3:]}: Ω = {OMEGA_BIF}, F ∈ [0, {F_max:g}], "
                                f"{n} points")
        run.figure(fig, path, f"{fig[:3].title()}. {fig[3:]}: extrema of y_a along the forward and backward sweeps "
                   "in F with the Lyapunov spectrum below; shading: quasi-periodic / chaotic; dashed: jumps up, "
                   "dotted: jumps down" + (" (located by refinement)." if fig == "fig4" else " (grid midpoints)."))
        entry = {d: _jump_entry(r, jumps[fig][d], onsets[fig][d]) for d, r in res.items()}
        entry["dF"] = float(F_max / (n - 1))
        run.numbers[fig] = entry
        run.sources[fig] = "computed in this run"
    f4 = run.numbers["fig4"]["forward"]
    grid_spec = f4["first_unsafe_spectrum"] or [None, None]
    classes = [class_verdict(f4["first_unsafe_class"], "quasi-periodic",
                             f"first non-periodic grid point F = {_fmt(f4['first_unsafe_grid_F'])}",
                             estimate=_estimate(*grid_spec))]
    if f4["onset"] is not None and f4["onset"]["refined"]:
        t = f4["onset"]
        spec = t["spectra"][1] if t.get("spectra") else [None, None]
        classes.append(class_verdict(t["classes"][1], "quasi-periodic", f"first non-periodic point found by "
                                     f"refinement F = {t['after']:.5g} (after {t['before']:.5g}, {t['classes'][0]})",
                                     estimate=_estimate(*spec)))
    v = all_of(classes) if f4["first_unsafe_class"] is not None else boolean(False, "no non-periodic point")
    run.checks.append(_check("Fig. 4", "the periodic solution loses stability through quasi-periodic motion (two zero "
                             "exponents) within F ∈ [0, 500] at Ω = 1.6903 (forward sweep)", v,
                             f"class by {s['fig4_lyap']}-period spectra (averaged longer where undecided, up to "
                             f"{DEFAULT_MAX_PERIODS} periods), tolerance {DEFAULT_TOL:g}"))
    f5 = run.numbers["fig5"]
    found = {d: f5[d]["chaotic_F"] for d in ("forward", "backward")}
    decided = {d: f5[d]["chaotic_decided_F"] for d in ("forward", "backward")}
    text = (f"chaotic or undecided-chaotic points (forward) at F = {found['forward'][:6]}"
            + (" …" if len(found["forward"]) > 6 else "")
            + f"; of them {len(decided['forward'])} forward and {len(decided['backward'])} backward decided chaotic "
            f"(λ1 − U > tol = {DEFAULT_TOL:g})")
    if decided["forward"] or decided["backward"]:
        v5 = boolean(True, text)
    elif found["forward"] or found["backward"]:
        v5 = Verdict("undecided", text + " (every such class is undecided at the averaging budget)")
    else:
        v5 = boolean(False, "no chaotic point")
    run.checks.append(_check("Fig. 5", "chaotic attractors appear at larger F (F up to 8000)", v5))


# -- Fig. 6: phase portraits and Poincaré maps -------------------------------------------------------
def _fig6(fmu, run):

    s, out = run.s, run.out
    expected = {100.0: "periodic", 300.0: "quasi-periodic", 7900.0: "chaotic"}
    entry = {}
    with FMUSystem(fmu) as system:
        items = []
        for F, want in expected.items():  # the three portraits at once (tasks in a task graph)
            system.set_parameters(Omega=OMEGA_BIF, F=F)
            items.append(PhaseTask(SystemSpec.of(system), F, dict(
                approach="forward", n_transient=s["transient"], transient_rtol=run.transient_rtol,
                n_periods=s["fig6_periods"] if want == "chaotic" else 200,  # a cloud needs many points
                lyapunov={"n_periods": s["fig6_lyap"]})))
        portraits = [start(_phase_task, item, name=f"fig6 F={item.F:g}", priority=5) for item in items]
        for (F, want), portrait in zip(expected.items(), portraits):
            r = portrait.result()
            write_dataset(r.to_dataset(), out / "data" / f"fig6_phase_F{F:g}.nc")
            path = draw(plot_phase, r, out / f"fig6_phase_F{F:g}.{run.fmt}", coordinate="xa", **PAPER_AXES)
            run.figure("fig6", path, f"Fig. 6, F = {F:g}: phase portrait and Poincaré map of y_a after a forward sweep "
                       f"({len(r.poincare)} stroboscopic points).")
            exps = None if r.lyapunov is None else [float(x) for x in r.lyapunov.exponents]
            entry[f"{F:g}"] = {"classification": r.classification, "exponents": exps,
                               "spread_lambda1": None if r.lyapunov is None else float(r.lyapunov.spread.max()),
                               "stroboscopic_period": r.period, "poincare_points": int(len(r.poincare))}
            spread = None if r.lyapunov is None else [float(x) for x in r.lyapunov.uncertainty]
            run.checks.append(_check("Fig. 6", f"F = {F:g}, Ω = {OMEGA_BIF} (forward sweep) is {want}",
                                     class_verdict(r.classification, want, f"exponents "
                                                   f"{np.round(exps, 4).tolist() if exps else None}",
                                                   estimate=_estimate(exps, spread))))
    run.numbers["fig6"] = entry
    run.sources["fig6"] = "computed in this run"


@dataclass(frozen=True)
class PhaseTask:
    """One of Fig. 6's phase portraits as a work item: the ``system`` to rebuild, the forcing
    amplitude ``F`` (at Ω = OMEGA_BIF) and the other keywords of ``phase_portrait``."""

    system: SystemSpec
    F: float
    keywords: dict


def _phase_task(task: PhaseTask) -> PhaseResult:
    """One of Fig. 6's phase portraits (module-level: a task)."""
    return phase_portrait(task.system.open(), task.F, OMEGA_BIF, **task.keywords)


# -- Fig. 7: Lyapunov charts -------------------------------------------------------------------------
def _source_of(chart) -> str:
    total = chart.n_computed + chart.n_resumed
    if chart.reused:
        return f"the Fig. 7 chart (the same parameter values and settings), reused ({total} columns)"
    if chart.n_resumed and not chart.n_computed:
        return f"loaded from the store {chart.store.name} (all {total} columns; nothing recomputed)"
    if chart.n_resumed:
        return f"resumed from the store {chart.store.name}: {chart.n_resumed} of {total} columns loaded, " \
               f"{chart.n_computed} computed"
    return f"computed in this run ({total} columns)" + (f", stored in {chart.store.name}" if chart.store else "")


def _chart_key(chart) -> str:
    return chart.dataset.attrs.get("fmu_path", "") + chart.dataset.attrs.get("settings", "")


def _refine_onsets(run, chart, wanted) -> dict:
    """{(direction, column): Transition dict or None} for ``wanted`` [(direction, column)]: each
    column's lowest unsafe F refined (``pysweep.charts.refine.chart_onset_task``, on the run's workers),
    computed once per chart and column in a run."""
    key = _chart_key(chart)
    t0 = time.perf_counter()
    for d, j in wanted:
        if (key, d, j) not in run.onsets:  # started once (a task), awaited by whoever needs it
            task = chart_onset_item(chart, j, d)
            if task is not None:
                task = dataclasses.replace(task, tolerance_cap=refine_tolerance_cap(task.parameter))
            run.onsets[(key, d, j)] = None if task is None else start(chart_onset_task, task, name="onset")
    out = {(d, j): None if run.onsets[(key, d, j)] is None else run.onsets[(key, d, j)].result().as_dict()
           for d, j in wanted}
    run.profile["onset refinement"] = round(run.profile.get("onset refinement", 0.0) + time.perf_counter() - t0, 1)
    return out


def _column_onsets(run, chart, direction, refine=()) -> list:
    """The onset Value of every column of ``chart`` (``direction``), refined in the columns ``refine``."""
    F = chart.dataset["F"].values
    dF, F_max = float(F[1] - F[0]), float(F[-1])
    coarse, lower = chart.onset(direction), chart.onset(direction, undecided=True)
    refined = _refine_onsets(run, chart, [(direction, j) for j in refine])
    return [claims.onset_value(refined.get((direction, j)), None if np.isnan(c) else float(c), dF, F_max, lower[j])
            for j, c in enumerate(coarse)]


def _min_onset(run, chart, direction="backward") -> Value:
    """The chart's lowest onset over Ω, refined in every column whose grid interval reaches the
    lowest grid onset (any of them may hold the true minimum)."""
    coarse = chart.onset(direction)
    if np.all(np.isnan(coarse)):
        return _column_onsets(run, chart, direction)[0]
    F = chart.dataset["F"].values
    m, dF = float(np.nanmin(coarse)), float(F[1] - F[0])
    cols = [j for j, c in enumerate(coarse) if not np.isnan(c) and c - dF <= m]
    values = _column_onsets(run, chart, direction, refine=cols)
    return claims.lowest([values[j] for j in cols])


def _chart_keywords(run, name) -> dict:
    s = run.s
    return dict(omegas=np.linspace(1.4, 2.0, s["chart_Omega"]), F_values=np.linspace(0, 500, s["chart_F"]),
                n_transient=s["chart_transient"], transient_rtol=run.transient_rtol,
                n_periods=s["chart_periods"], n_lyapunov=s["chart_lyap"],
                lyapunov_method=LYAPUNOV_METHOD, workers=run.workers, scheduler=run.scheduler,
                store=run.out / "data" / f"{name}.zarr", fresh=run.fresh, progress=run.progress)


def _chart(fmu, run, name, **kwargs):
    return lyapunov_chart(fmu, **_chart_keywords(run, name), **kwargs)


def _started_chart(fmu, run, key, name):
    """The chart ``key`` started ahead of its part (``run.pending``, task graph), else computed now."""
    return run.pending[key].handle.result() if key in run.pending else _chart(fmu, run, name)


def _fig7(fmu, run):

    s, out = run.s, run.out
    chart = _started_chart(fmu, run, "fig7", "fig7_chart")
    path = draw(plot_lyapunov_chart, chart, out / f"fig7_lyapunov_chart.{run.fmt}", **PAPER_AXES,
                               title=f"Fig. 7: Lyapunov charts ({s['chart_Omega']} Ω x {s['chart_F']} F)")
    run.figure("fig7", path, "Fig. 7: class of every (Ω, F) cell after the forward (left) and backward (right) sweeps "
               "in F; black line: the onset (lowest unsafe F of each Ω).")
    run.sources["fig7"] = _source_of(chart)
    run.charts["fig7"] = chart
    run.profile["fig7 chart"] = round(chart.wall_time, 1)
    # the same chart of the absorber-free model (the abstract's claim, ``_claims``)
    bare = _started_chart(build_fmu("no-absorber").path, run, "no_absorber", "fig7_no_absorber_chart")
    path = draw(plot_lyapunov_chart, bare, out / f"fig7_no_absorber_chart.{run.fmt}", **PAPER_AXES,
                               title=f"Without the absorber: Lyapunov charts ({s['chart_Omega']} Ω x {s['chart_F']} F)")
    run.figure("fig7", path, "The same chart for the model without the absorber (machine and hand-arm system only; "
               "the same grid and settings).")
    run.sources["fig7"] += f"; without the absorber: {_source_of(bare)}"
    run.charts["no_absorber"] = bare
    run.profile["fig7 chart without the absorber"] = round(bare.wall_time, 1)
    run.numbers["fig7"] = {}
    directions = spawn(_fig7_directions, run, chart, name="fig7 directions")  # its refinements beside those below
    pairs = (("forward", chart), ("backward", chart), ("no_absorber_forward", bare), ("no_absorber_backward", bare))
    lowest = concurrently(*[partial(_min_onset, run, c, key.rsplit("_", 1)[-1]) for key, c in pairs],
                          names=[f"fig7 onset {key}" for key, _ in pairs])
    for (key, c), onset in zip(pairs, lowest):
        d = key.rsplit("_", 1)[-1]
        run.numbers["fig7"][key] = {"unsafe_area": c.unsafe_area(d), "unsafe_area_upper": c.unsafe_area_range(d)[1],
                                    "undecided_cells": int(c.undecided(d).sum()), "unsafe_cells": int(c.unsafe(d).sum()),
                                    "min_onset_F": c.summary()[d]["min_onset_F"], "onset": _interval(onset),
                                    "onset_text": onset.text}
    run.numbers["fig7"]["cells"] = int(chart.unsafe("forward").size)
    run.numbers["fig7"]["cell_area"] = float((0.6 / max(s["chart_Omega"] - 1, 1)) * (500 / max(s["chart_F"] - 1, 1)))
    directions.result()


def _interval(v: Value) -> list:
    """[lo, hi] of a Value for the summary (JSON): an open end (beyond the range) is None."""
    return [v.lo, None if math.isinf(v.hi) else v.hi]


def _value(interval, text) -> Value:
    lo, hi = interval
    return Value(lo, math.inf if hi is None else hi, text)


def _fig7_directions(run, chart):
    """Backward vs forward onset per Ω column; the columns whose grid onsets tie are refined."""
    on_f, on_b = chart.onset("forward"), chart.onset("backward")
    F = chart.dataset["F"].values
    dF, F_max = float(F[1] - F[0]), float(F[-1])
    both = [j for j in range(len(on_f)) if not (np.isnan(on_f[j]) and np.isnan(on_b[j]))]
    grid = {d: [claims.onset_value(None, None if np.isnan(x) else float(x), dF, F_max) for x in on]
            for d, on in (("forward", on_f), ("backward", on_b))}
    tied = [j for j in both if verdict([grid["forward"][j], grid["backward"][j]], relation="at most").outcome == "tie"]
    values = {d: _column_onsets(run, chart, d, refine=tied) for d in ("forward", "backward")}
    om = chart.dataset["Omega"].values
    vals, labels, count = [], [], {"earlier": 0, "tied": 0, "later": 0}
    for j in both:
        pair = [values["forward"][j], values["backward"][j]]
        vals += pair
        labels += [f"forward Ω = {om[j]:.4g}", f"backward Ω = {om[j]:.4g}"]
        count[{"yes": "earlier", "tie": "tied", "no": "later"}.get(verdict(pair, relation="at most").outcome,
                                                                   "tied")] += 1
    v = verdict(vals, relation="at most", labels=labels)
    run.checks.append(_check("Fig. 7", "the backward sweep detects the unsafe onset at lower or equal F than the "
                             "forward one (per Ω column)", v,
                             f"backward earlier in {count['earlier']} columns, tied in {count['tied']} (after refining "
                             f"the {len(tied)} columns tied on the grid), later in {count['later']}; unsafe area "
                             f"backward {chart.unsafe_area('backward'):.4g}, forward "
                             f"{chart.unsafe_area('forward'):.4g} (Ω·F)"))


# -- Figs. 8-10: parametric studies ------------------------------------------------------------------
def _figs8_10(fmu, run):

    s, out = run.s, run.out
    F_bif = np.linspace(0, 500, s["study_bif_F"])
    F_chart = np.linspace(0, 500, s["study_F"])
    dJ, dC, F_max = float(F_bif[1] - F_bif[0]), float(F_chart[1] - F_chart[0]), float(F_bif[-1])
    def one(run, fig, name, values, om, critical):  # one study (the three side by side in a task graph)
        t0 = time.perf_counter()
        study = parametric_study(name, values, fmu=fmu, omegas=np.linspace(1.4, 2.0, s["study_Omega"]),
                                 F_values=F_chart, bifurcation_omega=om, bifurcation_F=F_bif,
                                 n_transient=s["chart_transient"], transient_rtol=run.transient_rtol,
                                 n_periods=s["chart_periods"],
                                 n_lyapunov=s["chart_lyap"], lyapunov_method=LYAPUNOV_METHOD, workers=run.workers,
                                 scheduler=run.scheduler, store_dir=out / "data" / "stores",
                                 out_dir=out, figure_format=run.fmt, bifurcation_figures=False,
                                 progress=run.progress, fresh=run.fresh,
                                 bifurcation_lyapunov={"n_periods": s["study_bif_lyap"], "n_exponents": 2,
                                                       "method": LYAPUNOV_METHOD},
                                 reuse=tuple(run.charts.values()) + tuple(run.pending.values()),
                                 figure_kind=SCALED, physical_axes=True)
        t_study = time.perf_counter() - t0
        for v in values:
            c = study.charts[v]
            run.profile[f"{fig} chart {name}={v:g}"] = 0.0 if c.reused else round(c.wall_time, 1)
        run.profile[f"{fig} bifurcations and figures"] = round(max(  # (0 when they ran beside the charts)
            0.0, t_study - sum(0.0 if c.reused else c.wall_time for c in study.charts.values())), 1)
        diagrams = [out / f"study_{name}={v:g}_bifurcation.{run.fmt}" for v in values]  # drawn below, refined
        for k, f in enumerate([*study.figures, *diagrams]):
            run.figure(fig, f, f"Fig. {fig[3:]} (i): unsafe cells of each {name} value (backward sweeps)" if k == 0 else
                       f"Fig. {fig[3:]}: bifurcation diagram at Ω = {om} for {name} = {values[k - 1]:g}, λ1 and λ2 below")
        run.sources[fig] = "; ".join(f"{name} = {v:g}: {_source_of(study.charts[v])}" for v in values) \
            + "; bifurcation diagrams computed in this run"
        t1 = time.perf_counter()
        jumps = spawn(_refined_study_jumps, fmu, study, name=f"{fig} jumps")  # beside the onsets
        onsets = dict(zip(values, concurrently(*[partial(_min_onset, run, study.charts[v], "backward") for v in values],
                                               names=[f"{fig} onset {v:g}" for v in values])))
        jumps = jumps.result()
        run.profile[f"{fig} refinement"] = round(time.perf_counter() - t1, 1)
        for v, path in zip(values, diagrams):  # the diagrams with the refined jumps (drawn once, here)
            draw(plot_bifurcation, study.bifurcations[v], path, **PAPER_AXES,
                 jumps=jumps[v], title=f"{name} = {v:g}, Ω = {om:g} (jumps located by refinement)")
        rows = {r[name]: r for r in study.table()}
        for v in values:
            for d in ("forward", "backward"):
                j = jumps[v][d]
                rows[v][f"first_jump_{d}"], rows[v][f"second_jump_{d}"] = j.first, j.second
                rows[v][f"first_jump_down_{d}"] = next((x.location for x in j.jumps if x.kind == "down"), None)
            rows[v]["min_onset_F_grid"] = rows[v]["min_onset_F"]
            rows[v]["min_onset_F"] = onsets[v].text if not onsets[v].missing else None
            rows[v]["onset_interval"] = _interval(onsets[v])
        run.numbers[fig] = {"parameter": name, "bifurcation_omega": om, "table": [rows[v] for v in values],
                            "dF_jumps": dJ, "dF_chart": dC,
                            "refinement": {f"{v:g}": jumps[v]["forward"].message for v in values}}
        labels = [f"{name} = {v:g}" for v in values]
        areas = {v: claims.area_value(study.charts[v], "backward") for v in values}  # a range if cells are undecided
        run.studies[fig] = {"parameter": name, "values": values, "labels": labels, "areas": areas,
                            "onsets": onsets, "charts": study.charts, "F_max": F_max}
        others = [v for v in values if v != critical]
        run.checks.append(_check(f"Fig. {fig[3:]}", f"the unsafe area is largest at {name} = {critical:g} among "
                                 f"{values}", verdict([areas[critical]] + [areas[v] for v in others],
                                                      relation="largest",
                                                      labels=[f"{name} = {critical:g}"] + [f"{name} = {v:g}"
                                                                                            for v in others]),
                                 "unsafe areas (backward, Ω·F)"))
        first = [_jump_value(jumps[v]["forward"], 0, F_max) for v in values]
        second = [_jump_value(jumps[v]["forward"], 1, F_max) for v in values]
        onset = [onsets[v] for v in values]
        gaps = [b.minus(a) for a, b in zip(first, second)]
        where = (f"forward sweeps at Ω = {om} (grid step {dJ:g}), jumps located by refinement; "
                 f"onsets: lowest over the {len(study.charts[values[0]].dataset['Omega'])} Ω columns of each chart "
                 f"(grid step {dC:g}), refined")
        if name == "krnl2":
            run.checks.append(_check("Fig. 8", "the first jump's F increases with krnl2",
                                     verdict(first, relation="increasing", labels=labels), where))
            run.checks.append(_check("Fig. 8", "the second jump's F decreases with krnl2",
                                     verdict(second, relation="decreasing", labels=labels), where))
            run.checks.append(_check("Fig. 8", "the onset of the unsafe region moves to lower F as krnl2 grows",
                                     verdict(onset, relation="decreasing", labels=labels), where + " (backward)"))
        if name == "zeta3":
            run.checks.append(_check("Fig. 9", "a larger zeta3 delays the onset of the unsafe region",
                                     verdict(onset, relation="increasing", labels=labels), where + " (backward)"))
            run.checks.append(_check("Fig. 9", "a larger zeta3 widens the gap between the first and second jump",
                                     verdict(gaps, relation="increasing", labels=labels), where))
        if name == "alpha":
            run.checks.append(_check("Fig. 10", "from alpha = 13.3 to 17.5, the gap between the first and second "
                                     "jump narrows", verdict(gaps[:2], relation="decreasing", labels=labels[:2]),
                                     where))
            fwd = jumps.get(22.2, {}).get("forward")
            single = fwd is not None and fwd.first is not None and fwd.second is None
            run.checks.append(_check("Fig. 10", "α = 22.2 shows a single jump to high amplitude at Ω = 1.6",
                                     boolean(single, f"forward sweep: first jump {_fmt(fwd.first if fwd else None)}, "
                                             f"second {_fmt(fwd.second if fwd else None)} in F ≤ {F_max:g} "
                                             "(located by refinement)")))
            spans = [claims.span_value(study.charts[v], "backward", onsets[v]) for v in values]
            run.checks.append(_check("Fig. 10", "the F span of the unsafe region grows as alpha decreases",
                                     verdict(spans, relation="decreasing", labels=labels),
                                     "span = highest unsafe F − onset, backward charts; the onset refined, the top "
                                     "to the grid step"))

    views = [run.view() for _ in STUDIES]
    concurrently(*[partial(one, view, fig, *study) for view, fig, study in zip(views, ("fig8", "fig9", "fig10"), STUDIES)],
                 names=[study[0] for study in STUDIES])
    for view in views:
        run.merge(view)


def _refined_study_jumps(fmu, study) -> dict:
    """{value: {direction: JumpResult}}: each bifurcation diagram's jumps located by refinement (tasks)."""
    with FMUSystem(fmu) as system:
        spec = SystemSpec.of(system)
    started = {v: {d: start(_refine_jumps_task, SweepRefinementTask(spec, r), name="study jumps") for d, r in res.items()}
               for v, res in study.bifurcations.items()}
    return {v: {d: h.result() for d, h in hs.items()} for v, hs in started.items()}


def _jump_value(j, k: int, F_max: float) -> Value:
    """The k-th upward jump of a JumpResult as an interval: its bracket (refined or the grid step);
    none: beyond the range."""
    ups = [x for x in j.jumps if x.kind == "up"]
    if len(ups) <= k:
        return Value.of(None, beyond=F_max)
    x = ups[k]
    return Value(min(x.before, x.after), max(x.before, x.after), f"{x.location:.4g}")


# -- the abstract's and the conclusion's claims ------------------------------------------------------
def _claims(run):
    """The paper's central claims, each checked under the verdict rules with the numbers computed
    by the parts that ran (a claim whose inputs did not run is not listed)."""
    n = run.numbers.setdefault("claims", {})
    run.sources["claims"] = ("the charts, bifurcation diagrams and stability charts of this run (the sections below) "
                             "and the Fig. 7 chart of the model without the absorber")
    if "no_absorber" in run.charts:
        _absorber_claims(run, n)
    if {"fig8", "fig9", "fig10"} <= set(run.studies):
        _design_claims(run)
    if 3 in run.stability and "fig7" in run.charts:
        v, counts = claims.stable_means_periodic(run.stability[3], run.charts["fig7"], tol=DEFAULT_TOL)
        n["stable_vs_periodic"] = counts
        extra = ""
        if 1 in run.stability:
            v1, c1 = claims.stable_means_periodic(run.stability[1], run.charts["fig7"], tol=DEFAULT_TOL)
            extra = f"; with the paper's H = 1 chart: {v1.outcome} ({', '.join(f'{k} {x}' for k, x in c1.items() if x)})"
        run.checks.append(_check("Conclusion", "the motion is periodic where the Floquet chart is stable and "
                                 "quasi-periodic where it is unstable, over the whole Lyapunov chart", v,
                                 "forward sweeps of Fig. 7 against the H = 3 chart's forward-sweep solution at the "
                                 f"nearest grid point; boundary cells: |ln|μ||/T ≤ {DEFAULT_TOL:g} or the stability "
                                 f"changes within one grid step{extra}"))
    if 1 in run.stability and 3 in run.stability:
        v, numbers = claims.boundaries_agree(run.stability[1], run.stability[3], label_low="H = 1", label_high="H = 3")
        conv = run.numbers["fig3"].get("convergence", {})
        n["harmonics"] = dict(numbers, convergence=conv)
        run.checks.append(_check("Sec. 3.1", "a single harmonic suffices for the harmonic balance (H = 1 against "
                                 "the converged H = 3 over the chart)", v,
                                 f"largest shift of the predicted loss of periodicity {_fmt(numbers['max_boundary_difference_F'])} "
                                 f"in F (F step {numbers['F_step']:.3g}, {numbers['columns_apart']} of "
                                 f"{numbers['columns']} columns apart); stability differs on "
                                 f"{numbers['cells_differing_in_stability']:.1%} of the cells; H = 3 against H = 5 on "
                                 f"a {conv.get('grid', ['?', '?'])[0]} × {conv.get('grid', ['?', '?'])[1]} grid: "
                                 f"{conv.get('outcome', '–')} (largest shift {_fmt(conv.get('max_boundary_difference_F'))})"))
    if "fig6" in run.numbers:
        e = run.numbers["fig6"]
        text = ", ".join(f"F = {F}: {x['classification']}, {x['poincare_points']} Poincaré points" for F, x in e.items())
        run.checks.append(_check("Conclusion", "Poincaré maps distinguish quasi-periodic from chaotic motion better "
                                 "than phase portraits", qualitative(
                                     f"to be judged by eye from the Fig. 6 figures; no rule decides it ({text}). In the "
                                     "figures we looked at, the quasi-periodic map is one closed curve and the chaotic "
                                     "one a scattered set, while both phase portraits are dense bands")))


def _absorber_claims(run, n):
    f7 = run.numbers["fig7"]
    rows = {}
    for d in ("backward", "forward"):
        w, wo = f7[d], f7[f"no_absorber_{d}"]
        rows[d] = {"with": w, "without": wo}
    n["absorber"] = rows
    b = rows["backward"]
    areas = [Value(b[k]["unsafe_area"], b[k]["unsafe_area_upper"], _fmt(b[k]["unsafe_area"])) for k in ("without", "with")]
    evidence = "; ".join(
        f"{d}: unsafe cells {r['without']['unsafe_cells']} without, {r['with']['unsafe_cells']} with the absorber "
        f"(of {f7['cells']}), lowest onset F {r['without']['onset_text']} without, {r['with']['onset_text']} with"
        for d, r in rows.items())
    run.checks.append(_check("Abstract", "the absorber decreases the area of quasi-periodic and chaotic motion in the "
                             "F–Ω plane", verdict(areas, relation="decreasing",
                                                 labels=["without the absorber", "with the absorber"]),
                             "unsafe areas (backward, Ω·F, the paper's chart); " + evidence))
    onsets = [_value(b[k]["onset"], b[k]["onset_text"]) for k in ("without", "with")]
    run.checks.append(_check("Abstract", "the absorber delays the onset of quasi-periodic and chaotic motion",
                             verdict(onsets, relation="increasing", labels=["without the absorber", "with the absorber"]),
                             "lowest onset over Ω (backward, refined); " + evidence))


def _design_claims(run):
    st = run.studies
    z, a, k = st["fig9"], st["fig10"], st["fig8"]

    def onsets(study, order):
        return [study["onsets"][v] for v in order]

    def labels(study, order):
        return [f"{study['parameter']} = {v:g}" for v in order]

    criteria = "criteria: the latest onset (lowest unsafe F over Ω, backward, refined) first, the smaller unsafe area second"
    run.checks.append(_check("Abstract", "more absorber damping (larger zeta3) improves the absorber (delays the "
                             "onset)", verdict(onsets(z, z["values"]), relation="increasing",
                                               labels=labels(z, z["values"])),
                             "unsafe areas " + ", ".join(z["areas"][v].text for v in z["values"]) + "; " + criteria))
    desc = sorted(a["values"], reverse=True)
    run.checks.append(_check("Abstract", "more absorber mass and inertance (smaller alpha = m1/(mN + b)) improve the "
                             "absorber (delay the onset)", verdict(onsets(a, desc), relation="increasing",
                                                                   labels=labels(a, desc)),
                             "alpha decreasing; mass and inertance are varied together through alpha; unsafe areas "
                             + ", ".join(a["areas"][v].text for v in desc) + "; " + criteria))
    for study, best, what in ((z, max(z["values"]), "largest"), (a, min(a["values"]), "smallest"),
                              (k, min(k["values"]), "smallest")):
        order = [best] + [v for v in study["values"] if v != best]
        v = claims.best_design(onsets(study, order), [study["areas"][x] for x in order], labels(study, order))
        run.checks.append(_check("Conclusion", f"the {what} {study['parameter']} ({best:g}) is the best design among "
                                 f"{study['values']}", v, criteria))


def _explained(c: Check, run, ref) -> Check:
    """The check with its explanation: for every verdict other than "yes", whether it is the grid
    (a tie), a real difference (no) or a missing value, with the reference run's verdict if known."""
    if c.outcome == "yes":
        return c
    grid = {"tie": "not resolved: the values overlap within their resolution (a jump or onset after refinement to "
                   "its tolerance, other values to their grid step), so they cannot be ordered; a tie is not a pass",
            "no": "a real difference at these settings: the values are ordered against the statement by more than "
                  "their resolution, or a class differs; a sweep hands its state from point to point, so a longer "
                  "transient can still move a jump (compare the full mode)",
            "undecided": "a class the statement needs is undecided between two classes after the averaging budget "
                         "(its uncertainty covers a threshold): neither a pass nor a fail",
            "qualitative": "judged by eye from the figures; no rule decides it",
            "missing": "a value the statement needs could not be computed (see the evidence)"}[c.outcome]
    if run.mode == "quick":
        grid += "; this is the quick grid (`pysweep paper --full` uses the paper's resolution)"
    if ref is not None:
        match = [r for r in ref["checks"] if r.get("figure") == c.figure and r.get("statement") == c.statement]
        if match:
            r = match[0]
            grid += f"; {ref.get('mode', 'reference')} mode ({ref['path']}): **{r.get('outcome')}** — {r.get('evidence')}"
        else:
            grid += f"; the reference run ({ref['path']}) has no such statement"
    else:
        grid += "; the other mode's value is not known to this run (pass `--reference` with its summary.json)"
    return Check(c.figure, c.statement, c.outcome, c.evidence, grid)


# how much an early-ended transient changes the handed-off state: the bound is the settle tolerance
# (``pysweep.timedomain.periodic.settle``); the typical value measured here (60 settled points at Ω = 1.5, 1.6903, 1.9,
# F ≤ 200, against transient_rtol = 0: 1.8e-13 to 2.0e-12; up to 1.0e-9 at a point that settled late)
HANDOFF_CHANGE = (f"by up to about transient_rtol = {DEFAULT_TRANSIENT_RTOL:g} (relative, `pysweep.timedomain.periodic.settle`), "
                  "typically ~1e-12")

DIFFERENCES = f"""\
- **Equations.** We implement the model as documented in `modelica/NVAI/MODEL.md`: positive damping (the paper's Eq. 4b
  prints negative damping), rows 4d/4f swapped back (read literally the system is linearly unstable), and the
  hand-arm displacement `xa` as the plotted "HAS" coordinate. Figures computed from the printed equations
  would differ.
- **Table 1 values.** The analyses use the nondimensional values of Table 1 even where they do not follow from
  the dimensional ones (k_r2, ζ_3, k_rnl2); the dimensional model reproduces its own derived values exactly.
- **Harmonic balance order.** The paper uses one harmonic. At larger amplitudes H = 1 misplaces the folds and
  the stability boundary; the report states the H of every HBM result, and the stability chart (Fig. 3) is
  computed with H = 1 as in the paper and with H = 3 for comparison.
- **Grids.** Quick mode uses coarse grids. Unsafe areas move with the grid; jumps, periodicity changes and
  onsets are located by refinement to ΔF ≤ 0.5 within the grid step that shows them (an event the grid does
  not show at all, e.g. a short window inside one step, is not found), and a chart's onset over Ω is
  refined in F only, not in Ω. The full mode uses the paper's resolutions (1000 × 500 stability chart,
  60 × 50 Lyapunov charts, 251-point bifurcation diagrams).
- **Classification.** Periodic / quasi-periodic / chaotic from the largest exponent of the 6-D part with a
  tolerance (`pysweep.timedomain.lyapunov.DEFAULT_TOL`); the paper gives no threshold. Every exponent carries a
  calibrated uncertainty U (95 % batch means, the running average's window term, the twin-separation and
  tolerance checks: `pysweep.timedomain.classes`); a class is decided only where no λ ± U covers a threshold.
  Elsewhere the averaging is doubled up to 8000 periods; a class still undecided is "undecided (A or B)":
  counted unsafe when both are unsafe (quasi-periodic or chaotic), otherwise apart, with the unsafe area and
  onset then given as ranges.
- **How the Lyapunov exponents are computed.** The paper computes every exponent by twin runs. Where shooting
  verified an asymptotically stable periodic orbit (Newton on the stroboscopic map, |μ| < 1) we give its exact
  Floquet exponents ln|μ|/T instead (the values the twin runs converge to), in the charts and along the
  bifurcation diagrams. At the other points the variational equations (compiled from the FMU's own Modelica
  sources and checked against its der(x), integrated by DOP853) give the exponents, averaged longer while the
  class is undecided by their uncertainty; twin runs give them where the motion changed during the average
  (`pysweep.timedomain.variational.is_stationary`).
  Every chart point records its method (`lyapunov_method`). The classes of all ten charts were identical to a
  run with twin runs at every non-periodic point. `--lyapunov-method twin` uses twin runs everywhere,
  `floquet` Floquet exponents and twin runs.
- **Transients.** The paper discards 300 periods at every sweep point. Here a point's transient ends early
  once its stroboscopic states repeat to 1e-9 (relative), which a point on a stable periodic orbit reaches in
  40–100 periods (`transient_rtol`; each point records `transient_periods`). This changes the state handed to
  the next point {HANDOFF_CHANGE}. Where a sweep reaches one of two coexisting attractors through transient
  chaos (in the paper's charts: Ω ≳ 1.86, F ≳ 300), such a change can select the other attractor. A
  change of the hand-off of 1e-12 (relative) does the same to the full 300-period transients
  (`benchmarks/bench_sensitivity.py`), so there the class of a point is not fixed by the settings alone.
  `--transient-rtol 0` runs every period.
"""

SECTIONS = (  # key, heading
    ("claims", "The abstract's and conclusion's claims, checked"),
    ("fig2", "Fig. 2 — frequency response at F = 100 (HBM vs FMU time domain)"),
    ("fig3", "Fig. 3 — Floquet stability chart, H = 1 (the paper's) and H = 3"),
    ("fig4", f"Fig. 4 — bifurcation diagram, Ω = {OMEGA_BIF}, F ∈ [0, 500]"),
    ("fig5", f"Fig. 5 — bifurcation diagram, Ω = {OMEGA_BIF}, F ∈ [0, 8000]"),
    ("fig6", f"Fig. 6 — phase portraits and Poincaré maps, Ω = {OMEGA_BIF}"),
    ("fig7", "Fig. 7 — Lyapunov charts"),
    ("fig8", "Fig. 8 — parametric study of krnl2"),
    ("fig9", "Fig. 9 — parametric study of zeta3"),
    ("fig10", "Fig. 10 — parametric study of alpha"),
)


def _section_of(check: Check) -> list[str]:
    if not check.figure.startswith("Fig"):
        return ["claims"]  # Abstract, Conclusion, Sec. 3.1
    fig = check.figure.replace("Figs. ", "Fig. ").split("-")[0].replace("Fig. ", "fig").strip()
    keys = [fig]
    if check.figure.startswith("Figs. 3-4"):
        keys = ["fig3", "fig4"]
    return keys


def _list(xs) -> str:
    return ", ".join(_fmt(x) for x in xs) if xs else "none"


def _chaotic_text(w) -> str:
    """Fig. 5's chaotic points with the windows of other classes inside their range."""
    if not w:
        return "none"
    lo, hi = w["range"]
    text = f"{w['chaotic_points']} of the {w['points']} points in {_fmt(lo)}–{_fmt(hi)}"
    if w["windows"]:
        text += "; not chaotic at " + ", ".join(
            (f"{_fmt(a)}" if a == b else f"{_fmt(a)}–{_fmt(b)}") + f" ({c})" for a, b, c in w["windows"])
    return text


def _bracketed(locations, brackets) -> str:
    if not locations:
        return "none"
    return ", ".join(f"{x:.5g} [{min(b):.5g}, {max(b):.5g}]" for x, b in zip(locations, brackets))


def _numbers_table(key, n) -> doc.Table | None:
    if key == "claims":
        return _claims_table(n)
    if key == "fig2":
        return doc.Table(("quantity", "value"), (
            ("harmonics H (convergence check)", f"{n['n_harmonics']} ({n['harmonics_check']})"),
            ("max relative difference HBM vs FMU sweep up", _fmt(n["max_rel_difference_hbm_vs_time_domain_up"])),
            ("median relative difference", _fmt(n["median_rel_difference"])),
            ("peak amplitude of y_a (nondimensional)", _fmt(n["peak_amplitude_xa"]))))
    if key == "fig3":
        hs = [h for h in n if h.startswith("H")]
        rows = [("grid F × Ω", *[f"{n[h]['grid'][0]} × {n[h]['grid'][1]}" for h in hs]),
                ("F step", *[_fmt(n[h]["F_step"]) for h in hs]),
                ("predicted loss of periodicity on a forward sweep at Ω ≈ "
                 f"{n[hs[0]]['sweep_boundary_at_Omega'][0]:.4g}", *[_fmt(n[h]["sweep_boundary_at_Omega"][1]) for h in hs]),
                ("lowest F of that boundary over Ω", *[_fmt(n[h].get("sweep_boundary_min_F")) for h in hs]),
                ("lowest F of the first fold/bifurcation of the branch from rest",
                 *[_fmt(n[h].get("boundary_min_F")) for h in hs]),
                ("largest number of coexisting periodic solutions", *[_fmt(n[h].get("max_coexisting")) for h in hs]),
                ("no stable periodic solution (fraction of the chart)",
                 *[f"{n[h].get('no_stable_fraction', float('nan')):.1%}" for h in hs]),
                ("first bifurcations by kind (columns)",
                 *[", ".join(f"{k} {v}" for k, v in n[h].get("bifurcations", {}).items() if v) or "none" for h in hs]),
                ("wall time (s)", *[_fmt(n[h]["wall_time_s"]) for h in hs])]
        conv = n.get("convergence")
        check = "" if not conv else (
            f" H = 3 against H = 5 on a {conv['grid'][0]} × {conv['grid'][1]} grid: the predicted loss of periodicity "
            f"moves by at most {_fmt(conv['max_boundary_difference_F'])} in F ({conv['columns_apart']} of "
            f"{conv['columns']} columns beyond the F step), so H = 3 is taken as converged.")
        return doc.Table(("quantity", *[f"H = {h[1:]}" for h in hs]), tuple(rows),
                         caption=f"No stable periodic solution: {NO_STABLE_DEFINITION.split(': ', 1)[1]}.{check}")
    if key in ("fig4", "fig5"):
        rows = []
        for d in ("forward", "backward"):
            e = n[d]
            rows.append((d, _bracketed(e["jumps_up"], e["jumps_up_brackets"]),
                         _bracketed(e["jumps_down"], e["jumps_down_brackets"]),
                         _list(e["periodicity_lost"]), _list(e["periodicity_regained"]), _onset_text(e),
                         _chaotic_text(e["chaotic_windows"])))
        how = ("located by refinement (bisection with state hand-off, `pysweep.charts.refine`), with their brackets"
               if key == "fig4" else f"at the midpoints of a grid step (ΔF = {n['dF']:g}; no statement uses them), "
               "with the grid step")
        return doc.Table(("sweep", "jumps up F [bracket]", "jumps down F [bracket]", "periodicity lost F",
                          "periodicity regained F", "first unsafe (lowest quasi-periodic/chaotic) F",
                          "chaotic points (grid)"), tuple(rows),
                         caption=f"Jumps and periodicity changes {how}; grid ΔF = {n['dF']:g}; \"none\": not found "
                                 "in the swept range.")
    if key == "fig6":
        return doc.Table(("F", "class", "stroboscopic period", "Poincaré points", "exponents (autonomous form)"),
                         tuple((F, e["classification"], e["stroboscopic_period"] or "none", e["poincare_points"],
                                ", ".join(f"{x:.4g}" for x in (e["exponents"] or []))) for F, e in n.items()))
    if key == "fig7":
        rows = [(f"{'without' if k.startswith('no_') else 'with'} the absorber, {k.rsplit('_', 1)[-1]}",
                 _fmt(n[k]["unsafe_area"]) + ("" if n[k].get("unsafe_area_upper", n[k]["unsafe_area"])
                                              == n[k]["unsafe_area"] else f"–{_fmt(n[k]['unsafe_area_upper'])}"),
                 f"{n[k]['unsafe_cells']} of {n['cells']}"
                 + (f" (+{n[k]['undecided_cells']} undecided)" if n[k].get("undecided_cells") else ""),
                 _fmt(n[k]["min_onset_F"]),
                 n[k]["onset_text"] + ("" if n[k]["onset"][1] is None else
                                      f" [{n[k]['onset'][0]:.5g}, {n[k]['onset'][1]:.5g}]"))
                for k in ("forward", "backward", "no_absorber_forward", "no_absorber_backward") if k in n]
        return doc.Table(("chart, sweep", "unsafe area (Ω·F, nondimensional)", "unsafe cells", "lowest onset F (grid)",
                          "lowest onset F (refined) [bracket]"), tuple(rows),
                         caption=f"One cell is {_fmt(n['cell_area'])} (Ω·F); unsafe area = unsafe cells × cell area.")
    if key in ("fig8", "fig9", "fig10"):
        name = n["parameter"]
        rows = tuple((_fmt(r[name]), _fmt(r["unsafe_area"]), _fmt(r["unsafe_area_forward"]),
                      f"{r['min_onset_F'] or '–'} (grid {_fmt(r.get('min_onset_F_grid'))})",
                      _fmt(r.get("first_jump_forward")), _fmt(r.get("second_jump_forward")),
                      _fmt(r.get("first_jump_down_forward")), _fmt(r.get("first_jump_backward")),
                      _fmt(r.get("first_jump_down_backward"))) for r in n["table"])
        return doc.Table((name, "unsafe area backward (Ω·F)", "unsafe area forward (Ω·F)", "lowest onset F (backward)",
                          "1st jump up F (forward)", "2nd jump up F (forward)", "1st jump down F (forward)",
                          "1st jump up F (backward)", "1st jump down F (backward)"), rows,
                         caption=f"Jumps at Ω = {n['bifurcation_omega']} (grid ΔF = {n['dF_jumps']:g}) and onsets "
                                 f"(charts: grid ΔF = {n['dF_chart']:g}) located by refinement to ΔF ≤ 0.5; "
                                 "\"–\": not found in F ≤ 500.")
    return None


def _claims_table(n) -> doc.Table | None:
    a = n.get("absorber")
    if not a:
        return None
    rows = []
    for d, r in a.items():
        for k in ("without", "with"):
            e = r[k]
            rows.append((f"{k} the absorber", d, f"{e['unsafe_cells']}", _fmt(e["unsafe_area"]), e["onset_text"]))
    return doc.Table(("model", "sweep", "unsafe cells", "unsafe area (Ω·F)", "lowest onset F (refined)"), tuple(rows),
                     caption="The Fig. 7 chart of the model with and without the absorber, the same grid and settings.")


def _verdict_cell(outcome: str) -> str:
    return outcome if outcome == "yes" else f"**{outcome}**"


def _write_report(run, checks, timings, wall, ref) -> tuple[Path, Path]:
    s, out, n = run.s, run.out, run.numbers
    other = "full" if run.mode == "quick" else "quick"
    d = doc.Document(f"Alabi, Gupta & Barry (2023) reproduced with pysweep — {run.mode} mode")
    d.add(doc.Para(f"**Mode: {run.mode}.** " + (
        "Coarse grids (a few minutes on two cores); jumps and onsets are located by refinement (bisection with "
        "state hand-off) to ΔF ≤ 0.5, unsafe areas only to the grid. `pysweep paper --full` runs the paper's "
        "resolutions."
        if run.mode == "quick" else "The paper's resolutions (1000 × 500 stability charts, 60 × 50 Lyapunov charts, "
        "251-point bifurcation diagrams).")),
        doc.Para(f"Total time {wall:.0f} s; per part: " + ", ".join(f"{k} {v} s" for k, v in timings.items())
                 + (f". Reference run for the explanations: `{ref['path']}` ({ref.get('mode', '?')} mode)." if ref else ".")),
        doc.Heading("The paper's statements and our verdicts"),
        doc.Table(("figure", "statement", "reproduced", "evidence"),
                  tuple((c.figure, c.statement, _verdict_cell(c.outcome), c.evidence) for c in checks)),
        doc.Heading("How a verdict is decided"), doc.Para("One function (`pysweep.app.report.verdict.verdict`) applies "
                                                          "these rules to every comparison:"),
        doc.Bullets(tuple(" ".join(x.split()) for x in RULES.strip().removeprefix("- ").split("\n- "))),
        doc.Para(f"**Definitions.** {UNSAFE_DEFINITION[0].upper()}{UNSAFE_DEFINITION[1:]}. The unsafe area is the "
                 "number of unsafe cells of a chart times the cell area ΔΩ·ΔF, in units of Ω·F (both "
                 "nondimensional). A jump up/down is an amplitude step of at least 20 % that stands out from the "
                 "local trend (`pysweep.timedomain.jumps`); a jump, periodicity change or onset seen between two grid points is "
                 "located by re-sweeping that step from the state of the point before it, by bisection, to a bracket "
                 "of ΔF ≤ 0.5 or the grid step/16 (`pysweep.charts.refine`); its value is that bracket. All quantities are "
                 f"those of the nondimensional model; the figures' opposite axes give the physical scale "
                 f"(ω = Ω·ω₁, ω₁ = 414.16 rad/s; x = y·x₀, x₀ = 5.72e-5 m)."))
    for key, heading in SECTIONS:
        if key not in n:
            continue
        d.add(doc.Heading(heading, anchor=key))
        d.add(doc.Para(f"**Source:** {run.sources.get(key, 'computed in this run')}."))
        mine = [c for c in checks if key in _section_of(c)]
        if mine:
            d.add(doc.Table(("paper's statement", "verdict", "evidence"),
                            tuple((c.statement, _verdict_cell(c.outcome), c.evidence) for c in mine)))
        t = _numbers_table(key, n[key])
        if t is not None:
            d.add(t)
        for f in run.figures:
            k, cap = run.captions[f]
            if k == key:
                d.add(doc.Figure(Path(f), cap))
    if "exposure" in n:
        d.add(*_exposure_blocks(n["exposure"]))
    d.add(doc.Heading("Where our results differ from the paper, and why"))
    not_yes = [c for c in checks if c.outcome != "yes"]
    if not_yes:
        d.add(doc.Para("Every verdict other than **yes**:"),
              doc.Bullets(tuple(f"**{c.figure}: {c.statement}** — {c.outcome}: {c.explanation}. Evidence: {c.evidence}"
                                for c in not_yes)))
    else:
        d.add(doc.Para(f"Every checked statement is reproduced in {run.mode} mode."))
    d.add(doc.Para("In general:"), doc.Bullets(tuple(" ".join(x.split()) for x in DIFFERENCES.strip()[2:].split("\n- "))))
    d.add(doc.Heading("Settings"),
          doc.Table(("setting", f"{run.mode} (this run)", other, "meaning"),
                    tuple((k, v, MODES[other].get(k, "–"), SETTING_MEANINGS.get(k, "")) for k, v in s.items())))
    return doc.write(d, out)

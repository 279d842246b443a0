"""Reproduce every analysis of Alabi, Gupta & Barry (2023), Figs. 2–10, into a folder of figures,
datasets and a Markdown report with the key numbers, and check the paper's qualitative statements
against what we compute.

Two modes: ``quick`` (coarse grids, a few minutes on two cores; the README's main job) and
``full`` (the paper's resolution). Every setting of both is in ``MODES``.
"""
from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pysweep.build import build_fmu
from pysweep.charts import lyapunov_chart
from pysweep.errors import InputError
from pysweep.hbm.charts import stability_chart
from pysweep.hbm.frf import frf_analysis
from pysweep.jumps import sweep_jumps
from pysweep.modelfunctions import ModelFunctions
from pysweep.plots_charts import plot_lyapunov_chart
from pysweep.plots_hbm import plot_frf, plot_stability_chart
from pysweep.plots_timedomain import plot_bifurcation, plot_phase
from pysweep.results import write_dataset
from pysweep.studies import parametric_study
from pysweep.sweep import bifurcation, phase_portrait, sweeps_to_dataset
from pysweep.system import FMUSystem

OMEGA_BIF = 1.6903  # the paper's Ω for Figs. 4-6

MODES = {
    "quick": dict(
        frf_sweep=31, frf_transient=200, frf_periods=10,
        stability_F=200, stability_Omega=100,
        fig4_F=51, fig4_lyap=200, fig5_F=41, fig5_lyap=150,
        fig6_lyap=1000, transient=300, periods=50,
        chart_Omega=13, chart_F=11, chart_transient=100, chart_periods=20, chart_lyap=300,
        study_Omega=7, study_F=11, study_bif_F=51,
    ),
    "full": dict(
        frf_sweep=121, frf_transient=300, frf_periods=20,
        stability_F=1000, stability_Omega=500,
        fig4_F=251, fig4_lyap=1000, fig5_F=401, fig5_lyap=1000,
        fig6_lyap=1000, transient=300, periods=100,
        chart_Omega=60, chart_F=50, chart_transient=300, chart_periods=50, chart_lyap=1000,
        study_Omega=60, study_F=50, study_bif_F=251,
    ),
}

STUDIES = (  # Figs. 8-10: parameter, values, Ω of the bifurcation diagrams, the paper's "critical" value
    ("krnl2", (1.3e-8, 1.9e-8, 2.7e-8), 1.64, 1.9e-8),
    ("zeta3", (0.006, 0.0083, 0.014), 1.8, 0.0083),
    ("alpha", (13.3, 17.5, 22.2), 1.6, 17.5),
)


@dataclass(frozen=True)
class Check:
    """One statement of the paper and whether our results reproduce it."""

    figure: str
    statement: str
    holds: bool
    evidence: str


@dataclass(frozen=True)
class PaperResult:
    """Result of ``reproduce_paper``: the report path, the figures, the key numbers, the checks."""

    out_dir: Path
    report: Path
    figures: tuple
    numbers: dict
    checks: tuple
    wall_time: float
    mode: str
    success: bool = True
    message: str = "done"
    timings: dict = field(default_factory=dict)

    def summary(self) -> dict:
        return {"mode": self.mode, "report": str(self.report), "figures": [str(f) for f in self.figures],
                "numbers": self.numbers, "checks": [c.__dict__ for c in self.checks],
                "wall_time_s": round(self.wall_time, 1), "timings_s": self.timings, "success": self.success}


def _fmt(x, digits=4):
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "–"
    if isinstance(x, (float, np.floating)):
        return f"{x:.{digits}g}"
    return str(x)


def reproduce_paper(out_dir="results/paper", *, mode: str = "quick", workers: int | None = 2,
                    fmt: str = "png", progress: bool = True, only: tuple | None = None,
                    fresh: bool = False) -> PaperResult:
    """reproduce_paper(out_dir="results/paper", *, mode="quick", workers=2, fmt="png",
    progress=True, only=None, fresh=False) -> PaperResult

    Runs Figs. 2–10 of Alabi et al. (2023) on the nondimensional model (settings: ``MODES[mode]``)
    and writes ``out_dir/report.md`` with the figures. ``only``: a subset of
    ("frf", "stability", "bifurcation", "phase", "chart", "studies"). The Lyapunov charts are
    stored in ``out_dir/data`` and resumed on a re-run with the same settings; ``fresh`` starts over.
    """

    if mode not in MODES:
        raise InputError(f"mode {mode!r} is not quick or full", value=mode, rule="quick | full", fix="--quick")
    s = MODES[mode]
    parts = set(only or ("frf", "stability", "bifurcation", "phase", "chart", "studies"))
    out = Path(out_dir)
    (out / "data").mkdir(parents=True, exist_ok=True)
    t_all = time.perf_counter()

    fmu = build_fmu("nondimensional").path
    figures, numbers, checks, timings = [], {}, [], {}

    def timed(name, fn):
        t0 = time.perf_counter()
        value = fn()
        timings[name] = round(time.perf_counter() - t0, 1)
        if progress:
            print(f"[paper] {name}: {timings[name]} s", flush=True)
        return value

    if "frf" in parts:
        timed("fig2_frf", lambda: _fig2(fmu, out, s, fmt, figures, numbers, checks))
    if "stability" in parts:
        timed("fig3_stability", lambda: _fig3(out, s, fmt, figures, numbers, checks))
    if "bifurcation" in parts:
        timed("fig4_5_bifurcation", lambda: _fig45(fmu, out, s, fmt, figures, numbers, checks))
    _fig3_vs_fig4(numbers, checks)
    if "phase" in parts:
        timed("fig6_phase", lambda: _fig6(fmu, out, s, fmt, figures, numbers, checks))
    if "chart" in parts:
        timed("fig7_chart", lambda: _fig7(fmu, out, s, fmt, figures, numbers, checks, workers, progress, fresh))
    if "studies" in parts:
        timed("fig8_10_studies", lambda: _figs8_10(fmu, out, s, fmt, figures, numbers, checks, workers, progress,
                                                           fresh))
    wall = time.perf_counter() - t_all
    report = _write_report(out, mode, s, figures, numbers, checks, timings, wall)
    (out / "summary.json").write_text(json.dumps(
        {"numbers": numbers, "checks": [c.__dict__ for c in checks], "timings_s": timings}, indent=1, default=float))
    return PaperResult(out, report, tuple(figures), numbers, tuple(checks), wall, mode, timings=timings)


# -- Fig. 2: HBM frequency response at F = 100 against time-domain sweeps ---------------------------
def _fig2(fmu, out, s, fmt, figures, numbers, checks):

    mf = ModelFunctions.from_name("nondimensional")
    F, lo, hi = 100.0, 0.5, 2.5  # wide enough to show the resonances, not only the studied band
    grid = np.linspace(lo, hi, s["frf_sweep"])
    res = frf_analysis(mf, F=F, omega_grid=grid, compare_h1=True, fmu=fmu, n_transient=s["frf_transient"],
                       n_periods=s["frf_periods"])
    branch, sweeps, check, H = res.branches[0], res.sweeps, res.harmonics_check, res.n_harmonics
    write_dataset(branch.to_dataset(), out / "data" / "fig2_frf.nc")
    figures.append(plot_frf(list(res.branches), out / f"fig2_frf.{fmt}", sweeps=sweeps,
                            title=f"Fig. 2: F = {F:g}, HBM H = {H}" + (" and H = 1" if H != 1 else "")
                            + " vs FMU time-domain sweeps"))
    # agreement HBM vs time domain on the stable branch: interpolate the HBM amplitude at the sweep Ω
    up = sweeps["forward"]
    amp_td = up.amplitude[:, 0]
    order = np.argsort(branch.values)
    amp_hbm = np.interp(up.values, branch.values[order], branch.amplitude[order])
    rel = np.abs(amp_td - amp_hbm) / np.abs(amp_hbm)
    numbers["fig2"] = {"n_harmonics": H, "harmonics_check": check.message,
                       "max_rel_difference_hbm_vs_time_domain_up": float(np.nanmax(rel)),
                       "median_rel_difference": float(np.nanmedian(rel)),
                       "peak_amplitude_xa": float(np.nanmax(branch.amplitude))}
    checks.append(Check("Fig. 2", "the HBM frequency response at F = 100 matches the numerical simulation",
                        bool(np.nanmax(rel) < 0.02),
                        f"max relative difference {np.nanmax(rel):.2e} (H = {H}) over {len(grid)} sweep points"))


# -- Fig. 3: F–Ω stability chart (the paper's H = 1 and the converged H = 3) ------------------------
def _fig3(out, s, fmt, figures, numbers, checks):

    mf = ModelFunctions.from_name("nondimensional")
    F = np.linspace(0, 500, s["stability_F"])
    Om = np.linspace(1.4, 2.0, s["stability_Omega"])
    numbers["fig3"] = {}
    for H in (1, 3):
        t0 = time.perf_counter()
        chart = stability_chart(mf, F=F, Omega=Om, n_harmonics=H)
        dt = time.perf_counter() - t0
        write_dataset(chart.to_dataset(), out / "data" / f"fig3_stability_H{H}.nc")
        figures.append(plot_stability_chart(chart, out / f"fig3_stability_H{H}.{fmt}",
                                            title=f"Fig. 3: dominant Floquet multiplier, H = {H}, {len(F)} x {len(Om)}"))
        summ = chart.summary()
        j = int(np.argmin(np.abs(Om - OMEGA_BIF)))
        numbers["fig3"][f"H{H}"] = {
            "grid": [len(F), len(Om)], "wall_time_s": round(dt, 2),
            "sweep_boundary_at_Omega": [float(Om[j]), float(chart.sweep_boundary[j])],
            **{k: v for k, v in summ.items() if isinstance(v, (int, float, str, bool))}}


def _fig3_vs_fig4(numbers, checks):
    """The Floquet chart's predicted loss of periodicity on a forward sweep vs the time-domain sweep."""
    if "fig3" not in numbers or "fig4" not in numbers:
        return
    td = numbers["fig4"]["forward"]["first_unsafe_F"]
    for H, entry in numbers["fig3"].items():
        om, pred = entry["sweep_boundary_at_Omega"]
        checks.append(Check("Figs. 3-4", f"the {H[1:]}-harmonic Floquet chart predicts where the forward sweep at "
                            f"Ω ≈ {om:.4g} first leaves periodic motion",
                            td is not None and abs(pred - td) <= numbers["fig4"]["dF"] + 1e-9,
                            f"chart (H = {H[1:]}) {pred:.4g}, time-domain sweep {_fmt(td)} "
                            f"(F step {numbers['fig4']['dF']:g})"))


# -- Figs. 4-5: bifurcation diagrams with Lyapunov spectra ------------------------------------------
def _fig45(fmu, out, s, fmt, figures, numbers, checks):

    with FMUSystem(fmu) as system:
        for fig, F_max, n, n_lyap in (("fig4", 500.0, s["fig4_F"], s["fig4_lyap"]),
                                      ("fig5", 8000.0, s["fig5_F"], s["fig5_lyap"])):
            system.set_parameters(Omega=OMEGA_BIF)
            res = bifurcation(system, np.linspace(0, F_max, n), "F", direction="both", omega=OMEGA_BIF,
                              n_transient=s["transient"], n_periods=s["periods"], lyapunov={"n_periods": n_lyap})
            jumps = {d: sweep_jumps(r) for d, r in res.items()}
            write_dataset(sweeps_to_dataset(res), out / "data" / f"{fig}_bifurcation.nc")
            figures.append(plot_bifurcation(res, out / f"{fig}_bifurcation.{fmt}", jumps=jumps,
                                            title=f"{fig[:3].title()}. {fig[3:]}: Ω = {OMEGA_BIF}, F ∈ [0, {F_max:g}]"))
            entry = {}
            for d, r in res.items():
                cls = np.asarray(r.lyapunov_class)
                unsafe = np.flatnonzero(np.isin(cls, ("quasi-periodic", "chaotic")) & r.done)
                entry[d] = {"first_jump": jumps[d].first, "second_jump": jumps[d].second,
                            "first_unsafe_F": float(r.values[unsafe].min()) if unsafe.size else None,
                            "chaotic_F": [float(x) for x in r.values[cls == "chaotic"]][:50],
                            "status": r.status}
            entry["dF"] = float(F_max / (n - 1))
            numbers[fig] = entry
    f4 = numbers["fig4"]
    checks.append(Check("Fig. 4", "the periodic solution loses stability through quasi-periodic motion (two zero "
                        "exponents) within F ∈ [0, 500] at Ω = 1.6903",
                        f4["forward"]["first_unsafe_F"] is not None,
                        f"forward: first quasi-periodic/chaotic point at F = {_fmt(f4['forward']['first_unsafe_F'])}; "
                        f"backward: {_fmt(f4['backward']['first_unsafe_F'])}"))
    f5 = numbers["fig5"]
    checks.append(Check("Fig. 5", "chaotic attractors appear at larger F (F up to 8000)",
                        bool(f5["forward"]["chaotic_F"] or f5["backward"]["chaotic_F"]),
                        f"chaotic points (forward) at F = {f5['forward']['chaotic_F'][:6]}"))


# -- Fig. 6: phase portraits and Poincaré maps -------------------------------------------------------
def _fig6(fmu, out, s, fmt, figures, numbers, checks):

    expected = {100.0: "periodic", 300.0: "quasi-periodic", 7900.0: "chaotic"}
    entry = {}
    with FMUSystem(fmu) as system:
        for F, want in expected.items():
            system.set_parameters(Omega=OMEGA_BIF, F=F)
            r = phase_portrait(system, F, OMEGA_BIF, approach="forward", n_transient=s["transient"],
                               lyapunov={"n_periods": s["fig6_lyap"]})
            write_dataset(r.to_dataset(), out / "data" / f"fig6_phase_F{F:g}.nc")
            figures.append(plot_phase(r, out / f"fig6_phase_F{F:g}.{fmt}"))
            exps = None if r.lyapunov is None else [float(x) for x in r.lyapunov.exponents]
            entry[f"{F:g}"] = {"classification": r.classification, "exponents": exps,
                               "spread_lambda1": None if r.lyapunov is None else float(r.lyapunov.spread.max()),
                               "stroboscopic_period": r.period}
            checks.append(Check("Fig. 6", f"F = {F:g}, Ω = {OMEGA_BIF} (forward sweep) is {want}",
                                r.classification == want,
                                f"{r.classification}; exponents {np.round(exps, 4).tolist() if exps else None}"))
    numbers["fig6"] = entry


# -- Fig. 7: Lyapunov charts -------------------------------------------------------------------------
def _fig7(fmu, out, s, fmt, figures, numbers, checks, workers, progress, fresh):

    chart = lyapunov_chart(fmu, omegas=np.linspace(1.4, 2.0, s["chart_Omega"]),
                           F_values=np.linspace(0, 500, s["chart_F"]), n_transient=s["chart_transient"],
                           n_periods=s["chart_periods"], n_lyapunov=s["chart_lyap"], workers=workers,
                           store=out / "data" / "fig7_chart.zarr", fresh=fresh, progress=progress)
    figures.append(plot_lyapunov_chart(chart, out / f"fig7_lyapunov_chart.{fmt}",
                                       title=f"Fig. 7: Lyapunov charts ({s['chart_Omega']} Ω x {s['chart_F']} F)"))
    summ = chart.summary()
    numbers["fig7"] = {d: {k: summ[d][k] for k in ("unsafe_area", "unsafe_cells", "min_onset_F")} for d in ("forward", "backward")}
    on_b, on_f = chart.onset("backward"), chart.onset("forward")
    both = ~np.isnan(on_b) & ~np.isnan(on_f)
    only_forward = np.isnan(on_b) & ~np.isnan(on_f)
    earlier = bool(np.all(on_b[both] <= on_f[both]) and not only_forward.any())
    om = chart.dataset["Omega"].values
    checks.append(Check("Fig. 7", "the backward sweep detects the unsafe onset at lower or equal F than the forward one",
                        earlier, f"columns unsafe in both directions: {int(both.sum())}, backward ≤ forward in "
                        f"{int(np.sum(on_b[both] <= on_f[both]))}; unsafe only in the forward sweep at Ω = "
                        f"{[round(float(o), 4) for o in om[only_forward]]}; unsafe area backward "
                        f"{chart.unsafe_area('backward'):.4g}, forward {chart.unsafe_area('forward'):.4g}"))


# -- Figs. 8-10: parametric studies ------------------------------------------------------------------
def _figs8_10(fmu, out, s, fmt, figures, numbers, checks, workers, progress, fresh):

    for fig, (name, values, om, critical) in zip(("fig8", "fig9", "fig10"), STUDIES):
        study = parametric_study(name, values, fmu=fmu, omegas=np.linspace(1.4, 2.0, s["study_Omega"]),
                                 F_values=np.linspace(0, 500, s["study_F"]), bifurcation_omega=om,
                                 bifurcation_F=np.linspace(0, 500, s["study_bif_F"]),
                                 n_transient=s["chart_transient"], n_periods=s["chart_periods"],
                                 n_lyapunov=s["chart_lyap"], workers=workers, store_dir=out / "data" / "stores",
                                 out_dir=out, figure_format=fmt, progress=progress, fresh=fresh)
        figures.extend(study.figures)
        numbers[fig] = {"parameter": name, "bifurcation_omega": om, "table": study.table()}
        largest = study.largest_unsafe_value()
        checks.append(Check(f"Fig. {fig[3:]}", f"the unsafe area is largest at {name} = {critical:g} among {values}",
                            math.isclose(largest, critical), "unsafe areas (backward): " + ", ".join(
                                f"{v:g}: {study.charts[v].unsafe_area('backward'):.4g}" for v in values)))
        rows = {r[name]: r for r in study.table()}
        first = [rows[v].get("first_jump_forward") for v in values]
        second = [rows[v].get("second_jump_forward") for v in values]
        onset = [rows[v]["min_onset_F"] for v in values]
        gaps = [None if a is None or b is None else b - a for a, b in zip(first, second)]
        evidence = f"forward sweeps at Ω = {om}: first jumps {first}, second jumps {second}, onset F {onset}"
        if name == "krnl2":
            checks.append(Check("Fig. 8", "the first jump's F increases with krnl2", _increasing(first, strict=True), evidence))
            checks.append(Check("Fig. 8", "the second jump's F decreases with krnl2", _increasing(second[::-1], strict=True),
                                evidence))
        if name == "zeta3":
            checks.append(Check("Fig. 9", "a larger zeta3 delays the onset of the unsafe region", _increasing(onset),
                                evidence))
            checks.append(Check("Fig. 9", "a larger zeta3 widens the gap between the first and second jump",
                                _increasing(gaps, strict=True), evidence + f", gaps {gaps}"))
        if name == "alpha":
            checks.append(Check("Fig. 10", "from alpha = 13.3 up, the gap between the first and second jump narrows",
                                gaps[0] is not None and gaps[1] is not None and gaps[1] < gaps[0],
                                evidence + f", gaps {gaps}"))
            j = study.jumps.get(22.2, {})
            fwd = j.get("forward")
            single = fwd is not None and fwd.first is not None and fwd.second is None
            checks.append(Check("Fig. 10", "α = 22.2 shows a single jump to high amplitude at Ω = 1.6", single,
                                f"forward sweep: first jump {_fmt(fwd.first if fwd else None)}, "
                                f"second {_fmt(fwd.second if fwd else None)}"))


def _increasing(values, strict: bool = False) -> bool:
    """True if every value is known and the sequence increases (non-strictly unless ``strict``)."""
    if any(v is None or (isinstance(v, float) and math.isnan(v)) for v in values):
        return False
    pairs = list(zip(values, values[1:]))
    return all(b > a for a, b in pairs) if strict else all(b >= a for a, b in pairs)


DIFFERENCES = """\
- **Equations.** We implement the model as documented in `modelica/NVAI/MODEL.md`: positive damping (the paper's Eq. 4b
  prints negative damping), rows 4d/4f swapped back (read literally the system is linearly unstable), and the
  hand-arm displacement `xa` as the plotted "HAS" coordinate. Figures computed from the printed equations
  would differ.
- **Table 1 values.** The analyses use the nondimensional values of Table 1 even where they do not follow from
  the dimensional ones (k_r2, ζ_3, k_rnl2); the dimensional model reproduces its own derived values exactly.
- **Harmonic balance order.** The paper uses one harmonic. At larger amplitudes H = 1 misplaces the folds and
  the stability boundary (see the FRF and the HBM notes); the report states the H of every HBM result, and the
  stability chart (Fig. 3) is computed with H = 1 as in the paper for comparison.
- **Grids.** Quick mode uses coarse grids; numbers such as unsafe areas and onsets move with the grid. The full
  mode uses the paper's resolutions (1000 × 500 stability chart, 60 × 50 Lyapunov charts).
- **Classification.** Periodic / quasi-periodic / chaotic from the largest exponent of the 6-D part with a
  tolerance (`pysweep.lyapunov.DEFAULT_TOL`); the paper gives no threshold.
"""


def _write_report(out, mode, s, figures, numbers, checks, timings, wall) -> Path:
    lines = [f"# Alabi, Gupta & Barry (2023) reproduced with pysweep ({mode} mode)", "",
             f"Total time {wall:.0f} s; per part: " + ", ".join(f"{k} {v} s" for k, v in timings.items()), "",
             "## The paper's statements, checked", "", "| figure | statement | reproduced | evidence |", "|---|---|---|---|"]
    lines += [f"| {c.figure} | {c.statement} | {'yes' if c.holds else '**no**'} | {c.evidence} |" for c in checks]
    if "fig2" in numbers:
        n = numbers["fig2"]
        lines += ["", "## Fig. 2 — frequency response at F = 100", "",
                  f"H = {n['n_harmonics']} (convergence check: {n['harmonics_check']}); HBM vs FMU time-domain "
                  f"amplitude of xa: max relative difference {_fmt(n['max_rel_difference_hbm_vs_time_domain_up'])}, "
                  f"median {_fmt(n['median_rel_difference'])}; peak amplitude {_fmt(n['peak_amplitude_xa'])}."]
    if "fig3" in numbers:
        lines += ["", "## Fig. 3 — Floquet stability chart, H = 1 (the paper's) and H = 3 (converged)", "",
                  "```", json.dumps(numbers["fig3"], indent=1, default=float), "```"]
    for fig in ("fig4", "fig5"):
        if fig in numbers:
            lines += ["", f"## Fig. {fig[3:]} — bifurcation diagram, Ω = {OMEGA_BIF}", "",
                      "| direction | first jump F | second jump F | first unsafe F |", "|---|---|---|---|"]
            for d, e in numbers[fig].items():
                if d == "dF":
                    continue
                lines.append(f"| {d} | {_fmt(e['first_jump'])} | {_fmt(e['second_jump'])} | {_fmt(e['first_unsafe_F'])} |")
    if "fig6" in numbers:
        lines += ["", "## Fig. 6 — Lyapunov exponents after a forward sweep, Ω = 1.6903", "",
                  "| F | class | exponents (autonomous form) |", "|---|---|---|"]
        for F, e in numbers["fig6"].items():
            ex = ", ".join(f"{x:.4g}" for x in (e["exponents"] or []))
            lines.append(f"| {F} | {e['classification']} | {ex} |")
    if "fig7" in numbers:
        lines += ["", "## Fig. 7 — Lyapunov charts", "", "| direction | unsafe area (Ω·F) | unsafe cells | first onset F |",
                  "|---|---|---|---|"]
        for d, e in numbers["fig7"].items():
            lines.append(f"| {d} | {_fmt(e['unsafe_area'])} | {e['unsafe_cells']} | {_fmt(e['min_onset_F'])} |")
    for fig in ("fig8", "fig9", "fig10"):
        if fig in numbers:
            n = numbers[fig]
            rows = n["table"]
            keys = list(rows[0])
            lines += ["", f"## Fig. {fig[3:]} — parametric study of {n['parameter']} (jumps at Ω = {n['bifurcation_omega']})", "",
                      "| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
            lines += ["| " + " | ".join(_fmt(r[k]) for k in keys) + " |" for r in rows]
    lines += ["", "## Where our results differ from the paper, and why", "", DIFFERENCES, "## Figures", ""]
    lines += [f"![{Path(f).stem}]({Path(f).relative_to(out) if Path(f).is_relative_to(out) else f})" for f in figures]
    lines += ["", "## Settings", "", "```", json.dumps(s, indent=1), "```", ""]
    path = out / "report.md"
    path.write_text("\n".join(lines))
    return path

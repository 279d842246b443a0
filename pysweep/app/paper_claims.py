"""The comparisons behind the paper's abstract and conclusion, as Verdicts (``pysweep.app.report.verdict``):
with and without the absorber, the best design by the paper's criteria, the F span of the unsafe
region, periodic motion where the Floquet chart is stable and quasi-periodic where it is not, and
one harmonic against the converged harmonic order. ``pysweep.app.paper`` computes the inputs."""
from __future__ import annotations

import math

import numpy as np

from pysweep.app.report.verdict import Value, Verdict, is_undecided, undecided_between, verdict
from pysweep.charts.lyapunov_chart import name_of_token


def chart_class_names(chart, direction: str) -> np.ndarray:
    """(nΩ, nF) class names of a Lyapunov chart from its own code table (``flag_meanings``), so that
    a class added to the chart (e.g. undecided) is read by name, never by a guessed code."""
    var = chart.dataset["classification"]
    values = [int(x) for x in str(var.attrs.get("flag_values", "-1 0 1 2")).split()]
    names = [name_of_token(t) for t in str(var.attrs.get("flag_meanings", "failed periodic quasi-periodic chaotic")).split()]
    table = dict(zip(values, names))
    codes = var.sel(direction=direction).values
    return np.vectorize(lambda c: table.get(int(c), "failed"), otypes=[object])(codes)


def area_value(chart, direction: str) -> Value:
    """The unsafe area of a chart as an interval: [decided unsafe, decided unsafe + the cells
    undecided between a safe and an unsafe class] (exact where every cell is decided)."""
    lo, hi = chart.unsafe_area_range(direction)
    return Value(lo, hi, f"{lo:.4g}" if hi == lo else f"{lo:.4g}–{hi:.4g}")


def onset_value(transition: dict | None, grid_onset: float | None, step: float, F_max: float,
                lower: float | None = None) -> Value:
    """The onset (lowest unsafe F) as an interval: the refined bracket (``Transition.as_dict()``)
    when refined, else the grid's [F_k − ΔF, F_k]; none: beyond the range (F_max, ∞). ``lower``: the
    lowest F counting the cells undecided between a safe and an unsafe class as unsafe
    (``ChartResult.onset(d, undecided=True)``); below the onset, it widens the interval down to
    [lower − ΔF, ...] (the true onset may lie there)."""
    lower = None if lower is None or (isinstance(lower, float) and math.isnan(lower)) else float(lower)
    if grid_onset is None or (isinstance(grid_onset, float) and math.isnan(grid_onset)):
        if lower is not None:
            return Value(lower - step, math.inf, f"> {lower - step:.4g} (undecided cells from {lower:.4g})")
        return Value.of(None, step, kind="upper", beyond=F_max)
    if transition is not None and transition.get("refined"):
        lo, hi = sorted((transition["before"], transition["after"]))
        value = Value(lo, hi, f"{transition['unsafe_value']:.4g}")
    else:
        value = Value.of(grid_onset, step, kind="upper")
    if lower is not None and lower < float(grid_onset):
        return Value(min(value.lo, lower - step), value.hi, f"{value.text} (undecided cells from {lower:.4g})")
    return value


def lowest(values: list) -> Value:
    """The lowest of several interval values: [min lo, min hi] (missing if any is)."""
    vals = [v for v in values if not v.missing]
    if not vals or len(vals) < len(values):
        return Value()
    lo, hi = min(v.lo for v in vals), min(v.hi for v in vals)
    best = min(vals, key=lambda v: (v.hi, v.lo))
    return Value(lo, hi, best.text)


def span_value(chart, direction: str, onset: Value) -> Value:
    """The F span of the unsafe cells: highest unsafe F (its cell reaches up to F + ΔF, or is
    beyond the range at the chart's top; up to the highest undecided cell above it, which may be
    unsafe) minus the onset interval."""
    F = chart.dataset["F"].values
    unsafe = chart.unsafe(direction)
    if not unsafe.any() or onset.missing:
        return Value(0.0, 0.0, "0") if not unsafe.any() else Value()
    top = float(F[np.flatnonzero(unsafe.any(axis=0))[-1]])
    step = float(F[1] - F[0]) if len(F) > 1 else 0.0
    undecided = chart.undecided(direction).any(axis=0)
    top_maybe = max(top, float(F[np.flatnonzero(undecided)[-1]])) if undecided.any() else top
    hi_top = math.inf if top_maybe >= F[-1] else top_maybe + step
    lo, hi = top - onset.hi, hi_top - onset.lo
    return Value(lo, hi, f"≥ {lo:.4g}" if math.isinf(hi) else f"{top - (onset.lo + onset.hi) / 2:.4g}")


def best_design(onsets: list, areas: list, labels: list) -> Verdict:
    """"The first design is the best" by the paper's criteria: the latest onset first (primary),
    the smaller unsafe area where the onsets cannot be ordered (secondary). ``onsets``: Values;
    ``areas``: Values (``area_value``: an interval where cells are undecided) or exact numbers; the
    first of each is the stated best."""
    areas = [a if isinstance(a, Value) else Value.of(a, kind="exact") for a in areas]
    shown = ", ".join(f"{lab}: onset {o.text}, area {a.text}" for lab, o, a in zip(labels, onsets, areas))
    if any(o.missing for o in onsets):
        return Verdict("missing", f"an onset is missing ({shown})")
    against, ties = [], []
    for lab, o, a in zip(labels[1:], onsets[1:], areas[1:]):
        v = verdict([o, onsets[0]], relation="increasing", labels=[lab, labels[0]])
        if v.outcome == "no":
            against.append(f"{lab} has a later onset")
        elif v.outcome == "tie":
            by_area = verdict([a, areas[0]], relation="decreasing", labels=[lab, labels[0]]).outcome
            if by_area == "yes":
                continue  # secondary criterion decides for the stated best
            (against if by_area == "no" else ties).append(f"{lab}: onsets tied, area {a.text} vs {areas[0].text}")
    if against:
        return Verdict("no", "; ".join(against) + f" ({shown})")
    if ties:
        return Verdict("tie", "; ".join(ties) + f" ({shown})")
    return Verdict("yes", f"{labels[0]} is best by onset, then area, as stated ({shown})")


def _stable_band(chart, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """(stable, near) on the stability chart's grid (nF, nΩ): |μ_dom| < 1 of the forward-sweep
    solution, and where that is not decidable at the Lyapunov class's resolution: |ln|μ||/T ≤ tol
    (the class rule calls such an orbit quasi-periodic) or the stability changes within one grid
    step."""
    D = chart.dominant
    T = 2 * np.pi / chart.Omega[None, :]
    stable = D < 1
    with np.errstate(divide="ignore", invalid="ignore"):
        near = np.abs(np.log(D)) / T <= tol
    near |= ~np.isfinite(D)
    s = np.pad(stable, 1, mode="edge")
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            near |= s[1 + di : s.shape[0] - 1 + di, 1 + dj : s.shape[1] - 1 + dj] != stable
    return stable, near


def stable_means_periodic(stability, lyapunov_chart, *, tol: float, direction: str = "forward") -> tuple:
    """-> (Verdict, counts): "periodic motion where the Floquet chart is stable, quasi-periodic where it
    is unstable", at every cell of the Lyapunov chart (``direction`` sweeps), the stability read at
    the nearest point of its grid: stable where the forward-sweep solution is (|μ_dom| < 1), unstable
    where no periodic solution on the branch is (n_stable = 0). Counted apart: cells at the boundary
    (``_stable_band``), cells whose class is undecided between classes that include the stated one
    (the class by name: decided only outside the exponents' uncertainty, ``pysweep.timedomain.classes``;
    an undecided class that excludes the stated one is a difference), and cells where the
    forward-sweep solution is unstable but another coexisting one is stable (the sweep may have
    reached it)."""
    stable, near = _stable_band(stability, tol)
    names = chart_class_names(lyapunov_chart, direction)
    om, F = lyapunov_chart.dataset["Omega"].values, lyapunov_chart.dataset["F"].values
    jo = np.abs(stability.Omega[None, :] - om[:, None]).argmin(axis=1)
    iF = np.abs(stability.F[None, :] - F[:, None]).argmin(axis=1)
    n_stable = getattr(stability, "n_stable", np.zeros_like(stable, int))
    counts = {k: 0 for k in ("stable periodic", "stable not periodic", "unstable quasi-periodic",
                             "unstable periodic", "unstable chaotic", "undecided", "at the boundary",
                             "another solution stable", "failed")}
    wrong = []
    for a, j in enumerate(jo):
        for b, i in enumerate(iF):
            cls = names[a, b]
            wanted = "periodic" if stable[i, j] else "quasi-periodic"
            if cls == "failed":
                counts["failed"] += 1
            elif near[i, j]:
                counts["at the boundary"] += 1
            elif is_undecided(cls) and wanted in undecided_between(cls):
                counts["undecided"] += 1  # undecided between the stated class and another
            elif not stable[i, j] and n_stable[i, j] > 0:
                counts["another solution stable"] += 1  # the sweep may sit on it: not the paper's case
            elif stable[i, j]:
                key = "stable periodic" if cls == "periodic" else "stable not periodic"
                counts[key] += 1
                if cls != "periodic":
                    wrong.append(f"(Ω {om[a]:.4g}, F {F[b]:.4g}) stable but {cls}")
            else:
                key = {"quasi-periodic": "unstable quasi-periodic", "periodic": "unstable periodic"}.get(
                    cls, "unstable chaotic")
                counts[key] += 1
                if cls != "quasi-periodic":
                    wrong.append(f"(Ω {om[a]:.4g}, F {F[b]:.4g}) unstable but {cls}")
    text = ", ".join(f"{k} {v}" for k, v in counts.items() if v) + f" of {len(om) * len(F)} cells"
    if wrong:
        return Verdict("no", f"{len(wrong)} cells differ: " + "; ".join(wrong[:4])
                       + (" …" if len(wrong) > 4 else "") + f" ({text})"), counts
    if counts["undecided"]:
        return Verdict("undecided", f"no cell differs, {counts['undecided']} undecided ({text})"), counts
    return Verdict("yes", f"every cell away from the boundary agrees ({text})"), counts


def boundaries_agree(low, high, *, label_low: str, label_high: str) -> tuple:
    """-> (Verdict, numbers): the predicted loss of periodicity of a forward sweep (``sweep_boundary``)
    of two stability charts on one grid, column by column, each located to its F step (an
    "equal" statement); with the fraction of cells whose stability (|μ_dom| < 1) differs."""
    dF = float(low.F[1] - low.F[0]) if len(low.F) > 1 else 0.0
    F_max = float(low.F[-1])
    vals, labels = [], []
    for o, a, b in zip(low.Omega, low.sweep_boundary, high.sweep_boundary):
        vals += [Value.of(None if np.isnan(a) else a, dF, beyond=F_max),
                 Value.of(None if np.isnan(b) else b, dF, beyond=F_max)]
        labels += [f"{label_low} Ω = {o:.4g}", f"{label_high} Ω = {o:.4g}"]
    v = verdict(vals, relation="equal", labels=labels)
    d = np.abs(low.sweep_boundary - high.sweep_boundary)
    numbers = {"max_boundary_difference_F": float(np.nanmax(d)) if np.isfinite(d).any() else None,
               "median_boundary_difference_F": float(np.nanmedian(d)) if np.isfinite(d).any() else None,
               "columns_apart": int(np.sum(d > dF)), "columns": len(low.Omega), "F_step": dF,
               "cells_differing_in_stability": float(np.mean((low.dominant < 1) != (high.dominant < 1)))}
    return v, numbers

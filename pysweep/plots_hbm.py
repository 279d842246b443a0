"""Figures of the harmonic-balance analyses: one function per figure kind."""
from __future__ import annotations

import numpy as np

from pysweep.hbm.floquet import BIFURCATION_CODES
from pysweep.plotting import pyplot as _pyplot
from pysweep.plotting import save_figure

STATE_LABELS = {"xa": r"$y_a$ (hand-arm, xa)", "xH": r"$y_H$ (machine, xH)", "xN": r"$y_N$ (absorber, xN)"}


def _split_runs(mask):
    """Index runs where ``mask`` is constant: [(start, stop_inclusive, value)] (sharing end points)."""
    runs, s = [], 0
    for i in range(1, len(mask) + 1):
        if i == len(mask) or mask[i] != mask[s]:
            runs.append((s, min(i, len(mask) - 1), bool(mask[s])))
            s = i
    return runs




def _branch_amplitude_near(branch, omega, amp):
    """HBM amplitude on ``branch`` at ``omega`` closest to ``amp`` (the branch may fold back)."""
    v, a = branch.values, branch.amplitude
    best = np.nan
    for k in range(len(v) - 1):
        lo, hi = min(v[k], v[k + 1]), max(v[k], v[k + 1])
        if lo <= omega <= hi and hi > lo:
            w = (omega - v[k]) / (v[k + 1] - v[k])
            cand = a[k] + w * (a[k + 1] - a[k])
            if not np.isfinite(best) or abs(cand - amp) < abs(best - amp):
                best = cand
    return best


def plot_frf(branches, path, *, sweeps=None, title=None):
    """``plot_frf(branches, path, sweeps=None, title=None) -> path``: Fig. 2 — HBM amplitude of the
    branch's state vs Ω, stable solid / unstable dashed, folds marked (circles); ``sweeps``
    {"forward": SweepResult, "backward": ...} of a time-domain FMU sweep in Ω overlaid as markers
    (up: open triangles, down: filled; points that are not period-1 as crosses), and below them
    the relative difference between each sweep point and the nearest HBM solution of the first
    branch. ``branches``: one HBMBranch or a list (e.g. the converged H and the paper's H = 1)."""
    plt = _pyplot()
    branches = branches if isinstance(branches, (list, tuple)) else [branches]
    b0 = branches[0]
    if sweeps:
        fig, (ax, axd) = plt.subplots(2, 1, figsize=(10, 6.2), sharex=True,
                                      gridspec_kw={"height_ratios": [3, 1.2]})
    else:
        fig, ax = plt.subplots(figsize=(10, 4.8))
        axd = None
    colors = ["C0", "C1", "C2", "C4"]
    for b, col in zip(branches, colors):
        st = b.stable if b.stable is not None else np.ones(len(b.values), bool)
        labelled = {True: False, False: False}
        for s, e, stable in _split_runs(st):
            lab = None
            if not labelled[stable]:
                lab = f"HBM H = {b.n_harmonics}, {'stable' if stable else 'unstable'}"
                labelled[stable] = True
            ax.plot(b.values[s:e + 1], b.amplitude[s:e + 1], "-" if stable else "--", color=col,
                    lw=1.8 if stable else 1.4, label=lab, zorder=2)
        if b.folds:
            ax.plot([f[0] for f in b.folds], [f[1] for f in b.folds], "o", mfc="none", color=col, ms=7,
                    label=f"fold (H = {b.n_harmonics})", zorder=3)
    state = b0.state
    if sweeps:
        styles = {"forward": dict(marker="^", mfc="none", mec="C3", ms=6, label="time domain (FMU), sweep up"),
                  "backward": dict(marker="v", mfc="k", mec="k", ms=3.5, label="time domain (FMU), sweep down")}
        for d, style in styles.items():
            r = sweeps.get(d)
            if r is None:
                continue
            ci = list(r.coordinates).index(state) if state in r.coordinates else 0
            amp = r.amplitude[:, ci]
            periodic = np.asarray(r.period) == 1
            ax.plot(r.values[periodic], amp[periodic], ls="none", zorder=4, **style)
            if (~periodic).any():
                ax.plot(r.values[~periodic], amp[~periodic], "x" if d == "forward" else "+", color="0.4",
                        ms=5, ls="none", zorder=4,
                        label=f"sweep {'up' if d == 'forward' else 'down'}: not period-1")
            ref = np.array([_branch_amplitude_near(b0, w, a) for w, a in zip(r.values, amp)])
            rel = np.abs(amp - ref) / np.abs(ref)
            axd.semilogy(r.values[periodic], rel[periodic], ls="none", marker=style["marker"],
                         mfc=style["mfc"], mec=style["mec"], ms=style["ms"],
                         label=f"sweep {'up' if d == 'forward' else 'down'}")
        from matplotlib.ticker import NullFormatter

        axd.yaxis.set_minor_formatter(NullFormatter())
        lines = [ln.get_ydata() for ln in axd.get_lines()]
        vals = np.concatenate([np.asarray(v, float) for v in lines]) if lines else np.array([])
        vals = vals[np.isfinite(vals) & (vals > 0)]
        if vals.size:  # whole decades, so that major (labelled) ticks are always in view
            axd.set_ylim(10.0 ** np.floor(np.log10(vals.min())), 10.0 ** np.ceil(np.log10(vals.max())))
        axd.set_ylabel("|A_td − A_HBM| / A_HBM", fontsize=8)
        axd.set_xlabel(r"forcing frequency $\Omega$")
        axd.grid(alpha=0.3, which="both")
        axd.set_title(f"relative difference to HBM H = {b0.n_harmonics}", fontsize=8)
        axd.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    else:
        ax.set_xlabel(r"forcing frequency $\Omega$")
    ax.set_ylabel(f"amplitude of {STATE_LABELS.get(state, state)}")
    F = b0.settings.get("F")
    Hs = " and ".join(f"H = {b.n_harmonics}" for b in branches)
    ax.set_title(title or f"Frequency response, F = {F:g}: HBM ({Hs})" + (" vs FMU time domain" if sweeps else ""))
    ax.legend(fontsize=7.5, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    ax.grid(alpha=0.3)
    fig.tight_layout(rect=(0, 0, 0.8, 1))
    return save_figure(fig, path)


def plot_stability_chart(chart, path, *, title=None):
    """``plot_stability_chart(chart, path, title=None) -> path``: Fig. 3.

    Left: |μ_dom| over (Ω, F) of the solution a forward sweep from rest is on (colour bar,
    diverging at |μ| = 1: blue stable, red unstable), with the stability boundaries: the first
    loss of stability of the branch from rest (``boundary``; dashed where it is a fold, i.e. a
    jump) and where the forward sweep is predicted to lose periodicity (``sweep_boundary``, solid).
    Right: how many of the coexisting periodic solutions (on the branch from rest) are stable, with
    contours of how many coexist."""
    plt = _pyplot()
    from matplotlib.colors import BoundaryNorm, ListedColormap, TwoSlopeNorm


    Om, F = chart.Omega, chart.F
    fig, axes = plt.subplots(1, 2, figsize=(13, 5.2), sharey=True)
    ax = axes[0]
    D = chart.dominant
    finite = np.isfinite(D)
    vmin = float(np.nanmin(D)) if finite.any() else 0.0
    vmax = float(np.nanmax(D)) if finite.any() else 2.0
    vmin, vmax = min(vmin, 0.99), max(vmax, 1.01)
    norm = TwoSlopeNorm(vcenter=1.0, vmin=vmin, vmax=min(vmax, 2.0))
    grid2d = len(Om) > 1 and len(F) > 1
    if grid2d:
        m = ax.pcolormesh(Om, F, D, shading="auto", cmap="RdBu_r", norm=norm)
        fig.colorbar(m, ax=ax, label=r"$|\mu_{dom}|$ of the solution a forward sweep is on", extend="max")
    import matplotlib.patheffects as pe

    halo = [pe.Stroke(linewidth=3.2, foreground="w"), pe.Normal()]
    fold = chart.bifurcation == BIFURCATION_CODES["fold"]
    b_fold = np.where(fold, chart.boundary, np.nan)
    ax.plot(Om, b_fold, "--", color="k", lw=1.3, marker="." if len(Om) < 30 else None,
            label="first fold on the branch from rest (jump)", path_effects=halo)
    ax.plot(Om, chart.sweep_boundary, "-", color="k", lw=2.0, marker="o" if len(Om) < 30 else None, ms=3,
            label="forward sweep loses periodicity (predicted)", path_effects=halo)
    ns = chart.sweep_bifurcation == BIFURCATION_CODES["neimark-sacker"]
    if ns.any():
        ax.plot(Om[ns], chart.sweep_boundary[ns], "o", ms=2.5, color="gold", ls="none",
                label="… by a Neimark–Sacker bifurcation")
    ax.set_xlabel(r"forcing frequency $\Omega$")
    ax.set_ylabel("forcing amplitude F")
    ax.set_xlim(Om.min(), Om.max()) if len(Om) > 1 else None
    ax.set_ylim(F.min(), F.max()) if len(F) > 1 else None
    ax.set_title(r"dominant Floquet multiplier $|\mu_{dom}|$")
    ax.legend(fontsize=7.5, loc="upper left", framealpha=0.85)

    ax = axes[1]
    nst = np.where(chart.n_solutions == 0, np.nan, chart.n_stable.astype(float))
    top = int(max(3, np.nanmax(nst) if np.isfinite(nst).any() else 3))
    cmap = ListedColormap(["#c0392b", "#f3e3b5", "#7fc97f", "#1b7837", "#00441b"][:top + 1])
    bnorm = BoundaryNorm(np.arange(-0.5, top + 1.5), cmap.N)
    if grid2d:
        m2 = ax.pcolormesh(Om, F, nst, shading="auto", cmap=cmap, norm=bnorm)
        cb = fig.colorbar(m2, ax=ax, ticks=np.arange(top + 1))
        cb.set_label("number of stable periodic solutions")
        cs = ax.contour(Om, F, chart.n_solutions, levels=np.arange(1.5, chart.n_solutions.max() + 0.5),
                        colors="k", linewidths=0.7)
        if cs.levels.size:
            ax.clabel(cs, fmt=lambda v: f"{int(v + 0.5)}", fontsize=7, inline_spacing=2)
    ax.plot(Om, chart.sweep_boundary, "-", color="k", lw=1.2, alpha=0.6)
    no_stable = float(np.mean(chart.n_stable == 0))
    ax.set_xlabel(r"forcing frequency $\Omega$")
    ax.set_title("stable periodic solutions (colour) among those coexisting on the branch from rest\n"
                 f"(contours: how many coexist; none stable on {no_stable:.1%} of the chart)", fontsize=9.5)
    fig.suptitle(title or f"F–Ω stability chart, HBM H = {chart.n_harmonics}, monodromy RK4 "
                 f"{chart.n_steps} steps/period, grid {len(F)} × {len(Om)}", fontsize=11)
    fig.tight_layout()
    return save_figure(fig, path)

"""Figures of the harmonic-balance analyses (Alabi et al. 2023 Figs. 2 and 3): ``frf_figure`` /
``stability_chart_figure`` build the Figure, ``plot_frf`` / ``plot_stability_chart`` save it.
Labels, units and the physical axes come from ``pysweep.plots.style``: ``kind`` gives the units
(default: the model's declared units, else "units not recorded"); Table 1's physical axes only with
``physical=True`` (the application, for the paper's scaled model)."""
from __future__ import annotations

import numpy as np

from pysweep.hbm.floquet import BIFURCATION_CODES
from pysweep.plots import style
from pysweep.plots.style import pyplot as _pyplot
from pysweep.plots.style import save_figure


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


def frf_figure(branches, *, sweeps=None, title=None, kind=None, physical=False):
    """``frf_figure(branches, sweeps=None, title=None, kind=None, physical=False) -> Figure``: Fig. 2 — HBM amplitude of the
    branch's state vs Ω, stable solid / unstable dashed, folds marked (circles); ``sweeps``
    {"forward": SweepResult, "backward": ...} of a time-domain FMU sweep in Ω overlaid as small
    hollow markers under the HBM lines (up: triangles up, down: triangles down; points that are
    not period-1 as crosses), and below them the relative difference between each sweep point
    and the nearest HBM solution of the first branch. ``branches``: one HBMBranch or a list (e.g.
    the converged H and the paper's H = 1). The frequency axis is named by the branch's
    continuation parameter. With ``physical`` (and ``kind`` SCALED), Table 1's physical scales on
    the opposite axes (ω, mm)."""
    plt = _pyplot()
    branches = branches if isinstance(branches, (list, tuple)) else [branches]
    b0 = branches[0]
    kind = style.model_kind(b0, kind)
    physical = physical and kind == style.SCALED
    x_label = style.label(b0.parameter, kind, what="forcing frequency")
    if sweeps:
        fig, (ax, axd) = plt.subplots(2, 1, figsize=(9, 6.6), sharex=True, gridspec_kw={"height_ratios": [3, 1.3]})
    else:
        fig, ax = plt.subplots(figsize=(9, 5.0))
        axd = None
    colors = ["C0", "C1", "C2", "C4"]
    for b, col in zip(branches, colors):
        st = b.stable if b.stable is not None else np.ones(len(b.values), bool)
        for s, e, stable in _split_runs(st):
            lab = f"HBM H = {b.n_harmonics}, {'stable' if stable else 'unstable'}"
            ax.plot(b.values[s:e + 1], b.amplitude[s:e + 1], "-" if stable else "--", color=col,
                    lw=1.6 if stable else 1.3, label=lab, zorder=5)
        if b.folds:
            ax.plot([f[0] for f in b.folds], [f[1] for f in b.folds], "o", mfc="none", color=col, ms=7,
                    label=f"fold (H = {b.n_harmonics})", zorder=6)
    state = b0.state
    if sweeps:
        styles = {"forward": dict(marker="^", mfc="none", mec="C3", ms=4, mew=0.8, label="time domain (FMU), sweep up"),
                  "backward": dict(marker="v", mfc="none", mec="k", ms=4, mew=0.8, label="time domain (FMU), sweep down")}
        for d in style.DIRECTIONS:
            r, st_ = sweeps.get(d), styles[d]
            if r is None:
                continue
            ci = list(r.coordinates).index(state) if state in r.coordinates else 0
            amp = r.amplitude[:, ci]
            periodic = np.asarray(r.period) == 1
            ax.plot(r.values[periodic], amp[periodic], ls="none", zorder=3, alpha=0.85, **st_)
            if (~periodic).any():
                ax.plot(r.values[~periodic], amp[~periodic], "x" if d == "forward" else "+", color="0.4",
                        ms=5, ls="none", zorder=3,
                        label=f"sweep {'up' if d == 'forward' else 'down'}: not period-1")
            ref = np.array([_branch_amplitude_near(b0, w, a) for w, a in zip(r.values, amp)])
            rel = np.abs(amp - ref) / np.abs(ref)
            axd.semilogy(r.values[periodic], rel[periodic], ls="none", **{**st_, "label": st_["label"]})
        from matplotlib.ticker import NullFormatter

        axd.yaxis.set_minor_formatter(NullFormatter())
        lines = [ln.get_ydata() for ln in axd.get_lines()]
        vals = np.concatenate([np.asarray(v, float) for v in lines]) if lines else np.array([])
        vals = vals[np.isfinite(vals) & (vals > 0)]
        if vals.size:  # whole decades, so that major (labelled) ticks are always in view
            axd.set_ylim(10.0 ** np.floor(np.log10(vals.min())), 10.0 ** np.ceil(np.log10(vals.max())))
        axd.set_ylabel("|A_td − A_HBM| / A_HBM\n(nondimensional)", fontsize=8)
        axd.set_xlabel(x_label)
        axd.grid(alpha=0.3, which="both")
        axd.set_title(f"relative difference to HBM H = {b0.n_harmonics}", fontsize=8)
    else:
        ax.set_xlabel(x_label)
    ax.set_ylabel(style.label(state, kind, prefix="amplitude of", short=True))
    if physical:
        style.physical_axis(ax, "x", "frequency")
    if physical and style.physical_quantity(state):
        style.physical_axis(ax, "y", style.physical_quantity(state))
    F = b0.settings.get("F")
    Hs = " and ".join(f"H = {b.n_harmonics}" for b in branches)
    fig.suptitle(title or f"Frequency response, F = {F:g}: HBM ({Hs})" + (" vs FMU time domain" if sweeps else ""),
                 fontsize=11)
    ax.grid(alpha=0.3)
    leg = style.legend_below(fig, style.handles_of(ax), ncol=3)
    style.fit_legend_below(fig, leg)
    return fig


def plot_frf(branches, path, *, sweeps=None, title=None, kind=None, physical=False):
    """``plot_frf(branches, path, sweeps=None, title=None, kind=None, physical=False) -> path``:
    ``frf_figure`` saved."""
    return save_figure(frf_figure(branches, sweeps=sweeps, title=title, kind=kind, physical=physical), path)


def stability_chart_figure(chart, *, title=None, kind=None, physical=False, forcing_frequency=None,
                           forcing_amplitude=None):
    """``stability_chart_figure(chart, title=None, kind=None, physical=False, forcing_frequency=None,
    forcing_amplitude=None) -> Figure``: Fig. 3.

    Left: |μ_dom| over (Ω, F) of the solution a forward sweep from rest is on (colour bar over the
    whole data range, diverging at |μ| = 1: blue stable, red unstable), with the stability
    boundaries: the first fold of the branch from rest (a jump; thick dashed green over a white
    halo) and where the forward sweep is predicted to lose periodicity (solid black).
    Right: how many of the coexisting periodic solutions (on the branch from rest) are stable
    (colour bar from 0 to the largest number of coexisting solutions), with one line style per
    "at least k coexist" boundary, in the legend.

    ``forcing_frequency``, ``forcing_amplitude``: the names of the chart's Ω and F parameters (default: as the
    chart's settings record them, else the axes say "forcing frequency" / "forcing amplitude");
    ``kind`` and ``physical`` as ``frf_figure``."""
    plt = _pyplot()
    import matplotlib.patheffects as pe
    from matplotlib.colors import BoundaryNorm, ListedColormap, TwoSlopeNorm
    from matplotlib.lines import Line2D

    Om, F = chart.Omega, chart.F
    kind = style.model_kind(chart, kind)
    physical = physical and kind == style.SCALED
    settings = getattr(chart, "settings", None) or {}
    x_label = style.label(forcing_frequency or settings.get("frequency"), kind, what="forcing frequency")
    y_label = style.label(forcing_amplitude or settings.get("amplitude"), kind, what="forcing amplitude")
    fig, axes = plt.subplots(1, 2, figsize=(12.5, 5.6), sharey=True)
    ax = axes[0]
    D = chart.dominant
    finite = np.isfinite(D)
    vmin = float(np.nanmin(D)) if finite.any() else 0.0
    vmax = float(np.nanmax(D)) if finite.any() else 2.0
    norm = TwoSlopeNorm(vcenter=1.0, vmin=min(vmin, 0.99), vmax=max(vmax, 1.01))  # covers the data
    grid2d = len(Om) > 1 and len(F) > 1
    if grid2d:
        m = ax.pcolormesh(Om, F, D, shading="auto", cmap="RdBu_r", norm=norm)
        fig.colorbar(m, ax=ax, label=r"$|\mu_{dom}|$ of the forward-sweep solution (nondimensional)")
    halo = [pe.Stroke(linewidth=4.5, foreground="w"), pe.Normal()]
    fold = chart.bifurcation == BIFURCATION_CODES["fold"]
    b_fold = np.where(fold, chart.boundary, np.nan)
    ax.plot(Om, b_fold, "--", color="#00a000", lw=2.4, marker="." if len(Om) < 30 else None,
            label="first fold on the branch from rest (jump)", path_effects=halo, zorder=4)
    ax.plot(Om, chart.sweep_boundary, "-", color="k", lw=1.8, marker="o" if len(Om) < 30 else None, ms=3,
            label="forward sweep loses periodicity (predicted)", path_effects=halo, zorder=5)
    ns = chart.sweep_bifurcation == BIFURCATION_CODES["neimark-sacker"]
    if ns.any():
        ax.plot(Om[ns], chart.sweep_boundary[ns], "o", ms=3, color="gold", mec="k", mew=0.3, ls="none",
                label="… by a Neimark–Sacker bifurcation", zorder=6)
    ax.set_xlabel(x_label)
    ax.set_ylabel(y_label)
    if len(Om) > 1:
        ax.set_xlim(Om.min(), Om.max())
    if len(F) > 1:
        ax.set_ylim(F.min(), F.max())
    if physical:
        style.physical_axis(ax, "x", "frequency")
    ax.set_title(r"dominant Floquet multiplier $|\mu_{dom}|$", fontsize=10)
    handles = style.handles_of(ax)

    ax = axes[1]
    nst = np.where(chart.n_solutions == 0, np.nan, chart.n_stable.astype(float))
    top = int(max(1, np.nanmax(chart.n_solutions) if chart.n_solutions.size else 1))
    palette = ["#c0392b", "#f3e3b5", "#7fc97f", "#1b7837", "#00441b", "#002a11", "#001508"]
    cmap = ListedColormap(palette[:top + 1])
    bnorm = BoundaryNorm(np.arange(-0.5, top + 1.5), cmap.N)
    dashes = ["-", "--", ":", "-.", (0, (5, 1, 1, 1, 1, 1))]
    if grid2d:
        m2 = ax.pcolormesh(Om, F, nst, shading="auto", cmap=cmap, norm=bnorm)
        cb = fig.colorbar(m2, ax=ax, ticks=np.arange(top + 1))
        cb.set_label("number of stable periodic solutions (count)")
        for k, lev in enumerate(np.arange(1.5, chart.n_solutions.max() + 0.5)):
            ls = dashes[k % len(dashes)]
            cs = ax.contour(Om, F, chart.n_solutions, levels=[lev], colors="k", linewidths=1.0, linestyles=[ls])
            text = f"boundary: ≥ {int(lev + 0.5)} periodic solutions coexist"
            cs.set_label(text)
            handles.append(Line2D([], [], color="k", lw=1.0, ls=ls, label=text))
    ax.plot(Om, chart.sweep_boundary, "-", color="k", lw=1.8, path_effects=halo,
            label="forward sweep loses periodicity (predicted)")
    no_stable = chart.no_stable_fraction
    ax.set_xlabel(x_label)
    ax.tick_params(labelleft=True)
    ax.set_ylabel(y_label)
    if physical:
        style.physical_axis(ax, "x", "frequency")
    ax.set_title("stable periodic solutions among those coexisting on the branch from rest\n"
                 f"(no stable periodic solution on {no_stable:.1%} of the chart)", fontsize=9.5)
    fig.suptitle(title or f"F–Ω stability chart, HBM H = {chart.n_harmonics}, monodromy RK4 "
                 f"{chart.n_steps} steps/period, grid {len(F)} × {len(Om)}", fontsize=11)
    leg = style.legend_below(fig, handles, ncol=3)
    style.fit_legend_below(fig, leg)
    return fig


def plot_stability_chart(chart, path, *, title=None, kind=None, physical=False, forcing_frequency=None,
                         forcing_amplitude=None):
    """``plot_stability_chart(chart, path, title=None, kind=None, physical=False, forcing_frequency=None,
    forcing_amplitude=None) -> path``: ``stability_chart_figure`` saved."""
    return save_figure(stability_chart_figure(chart, title=title, kind=kind, physical=physical,
                                              forcing_frequency=forcing_frequency,
                                              forcing_amplitude=forcing_amplitude), path)

"""Figures of the harmonic-balance analyses: one function per figure kind."""
from __future__ import annotations

from pathlib import Path

import numpy as np


def _split_runs(mask):
    """Index runs where ``mask`` is constant: [(start, stop_inclusive, value)] (sharing end points)."""
    runs, s = [], 0
    for i in range(1, len(mask) + 1):
        if i == len(mask) or mask[i] != mask[s]:
            runs.append((s, min(i, len(mask) - 1), bool(mask[s])))
            s = i
    return runs


def plot_frf(branches, path, *, sweeps=None, title=None):
    """``plot_frf(branches, path, sweeps=None)``: Fig. 2 — HBM amplitude of the branch's state vs Ω,
    stable solid / unstable dashed, folds marked; ``sweeps`` {"forward": SweepResult, "backward":
    ...} of a time-domain FMU sweep in Ω overlaid (markers). ``branches``: one HBMBranch or a list."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    branches = branches if isinstance(branches, (list, tuple)) else [branches]
    fig, ax = plt.subplots(figsize=(7, 4.5))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for b, col in zip(branches, colors):
        st = b.stable if b.stable is not None else np.ones(len(b.values), bool)
        labelled = {True: False, False: False}
        for s, e, stable in _split_runs(st):
            lab = None
            if not labelled[stable]:
                lab = f"HBM H={b.n_harmonics} ({'stable' if stable else 'unstable'})"
                labelled[stable] = True
            ax.plot(b.values[s:e + 1], b.amplitude[s:e + 1], "-" if stable else "--", color=col, lw=1.6, label=lab)
        for f in b.folds:
            ax.plot(f[0], f[1], "o", mfc="none", color=col, ms=6)
    if sweeps:
        for d, marker in (("forward", "^"), ("backward", "v")):
            r = sweeps.get(d)
            if r is None:
                continue
            ci = list(r.coordinates).index(branches[0].state) if branches[0].state in r.coordinates else 0
            ax.plot(r.values, r.amplitude[:, ci], marker, ms=3.5, color="k", alpha=0.7, ls="none",
                    label=f"time domain (FMU), sweep {'up' if d == 'forward' else 'down'}")
    b0 = branches[0]
    ax.set_xlabel(r"$\Omega$")
    ax.set_ylabel(f"amplitude of {b0.state}")
    F = b0.settings.get("F")
    ax.set_title(title or f"Frequency response, F = {F}")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=150)
    plt.close(fig)
    return path


def plot_stability_chart(chart, path, *, title=None):
    """``plot_stability_chart(chart, path)``: Fig. 3 — |μ_dom| over (Ω, F) on the branch followed from
    rest, the stability boundary |μ_dom| = 1, and (right panel) how many of the coexisting periodic
    solutions are stable."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8), sharey=True)
    ax = axes[0]
    m = ax.pcolormesh(chart.Omega, chart.F, chart.dominant, shading="auto", cmap="viridis",
                      vmin=np.nanmin(chart.dominant), vmax=max(1.5, np.nanmax(chart.dominant) if np.isfinite(chart.dominant).any() else 1.5))
    fig.colorbar(m, ax=ax, label=r"$|\mu_{dom}|$ (followed branch)")
    if chart.dominant.shape[0] > 1 and chart.dominant.shape[1] > 1:
        ax.contour(chart.Omega, chart.F, chart.dominant, levels=[1.0], colors="w", linewidths=1.2)
    ax.plot(chart.Omega, chart.boundary, "r.", ms=2, label="stability boundary")
    ax.set_xlabel(r"$\Omega$")
    ax.set_ylabel("F")
    ax.set_title(title or f"Dominant Floquet multiplier (HBM H={chart.n_harmonics})")
    ax.legend(fontsize=8, loc="upper left")
    ax = axes[1]
    n_unst = chart.n_solutions - chart.n_stable
    code = np.where(chart.n_solutions == 0, np.nan, chart.n_stable + 0.0)
    m2 = ax.pcolormesh(chart.Omega, chart.F, code, shading="auto", cmap="RdYlGn", vmin=0, vmax=max(2, np.nanmax(code) if np.isfinite(code).any() else 2))
    fig.colorbar(m2, ax=ax, label="number of stable periodic solutions")
    if chart.n_solutions.shape[0] > 1 and chart.n_solutions.shape[1] > 1:
        ax.contour(chart.Omega, chart.F, chart.n_solutions, levels=[1.5, 2.5, 3.5], colors="k", linewidths=0.6)
    ax.set_xlabel(r"$\Omega$")
    ax.set_title(f"coexisting solutions (contours: count); unstable-only area {np.mean((n_unst > 0) & (chart.n_stable == 0)):.1%}")
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=150)
    plt.close(fig)
    return path

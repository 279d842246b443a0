"""Figures of Lyapunov charts and parametric studies (one function per figure kind)."""
from __future__ import annotations

from pathlib import Path

from pysweep.plotting import pyplot as _plt
from pysweep.plotting import save_figure

CLASS_COLOURS = ("#d9ecd0", "#f4b183", "#c00000")  # periodic, quasi-periodic, chaotic
FAILED_COLOUR = "#bbbbbb"




def _save(fig, path) -> Path:
    return save_figure(fig, path, dpi=130)


def _class_mesh(ax, chart, direction):
    from matplotlib.colors import ListedColormap

    ds = chart.dataset
    om, F = ds["Omega"].values, ds["F"].values
    c = ds["classification"].sel(direction=direction).values.T.astype(float)  # (F, Omega)
    cmap = ListedColormap([FAILED_COLOUR, *CLASS_COLOURS])
    mesh = ax.pcolormesh(om, F, c, cmap=cmap, vmin=-1.5, vmax=2.5, shading="nearest")
    onset = chart.onset(direction)
    ax.plot(om, onset, "k.-", lw=0.8, ms=3, label="onset F")
    ax.set_xlabel("Ω")
    ax.set_ylabel("F")
    ax.set_title(f"{direction} sweep: unsafe area {chart.unsafe_area(direction):.4g}", fontsize=9)
    return mesh


def plot_lyapunov_chart(chart, path, title: str | None = None) -> Path:
    """Fig. 7: the safe/unsafe chart of each sweep direction (Ω horizontal, F vertical)."""
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    for ax, d in zip(axes, ("backward", "forward")):
        mesh = _class_mesh(ax, chart, d)
    cbar = fig.colorbar(mesh, ax=axes, ticks=[-1, 0, 1, 2], fraction=0.03)
    cbar.ax.set_yticklabels(["failed", "periodic", "quasi-periodic", "chaotic"])
    if title:
        fig.suptitle(title, fontsize=10)
    return _save(fig, path)


def plot_study_charts(parameter: str, charts: dict, path, direction: str = "backward") -> Path:
    """Figs. 8–10 (i): the unsafe region of each studied value on one figure (its boundary)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for colour, (value, chart) in zip(colours, charts.items()):
        ds = chart.dataset
        om, F = ds["Omega"].values, ds["F"].values
        unsafe = chart.unsafe(direction).T.astype(float)
        if unsafe.any() and len(om) > 1 and len(F) > 1:
            ax.contourf(om, F, unsafe, levels=[0.5, 1.5], colors=[colour], alpha=0.25)
            ax.contour(om, F, unsafe, levels=[0.5], colors=[colour])
        ax.plot([], [], color=colour, label=f"{parameter} = {value:g}: area {chart.unsafe_area(direction):.4g}")
    ax.set_xlabel("Ω")
    ax.set_ylabel("F")
    ax.set_title(f"unsafe regions ({direction} sweeps)", fontsize=9)
    ax.legend(fontsize=8)
    return _save(fig, path)

"""Figures of Lyapunov charts and parametric studies (Alabi et al. 2023 Figs. 7 and 8–10 (i)).

``lyapunov_chart_figure`` / ``study_charts_figure`` build the Figure; ``plot_*`` save it.
Class colours, labels and the physical ω axis come from ``pysweep.plots.style``: ``kind`` gives the
units (default: the chart's model's declared units, else "units not recorded"), the axes are named
by the chart's recorded forcing frequency and amplitude, and Table 1's physical ω axis is drawn only
with ``physical=True`` (the application, for the paper's scaled model)."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from pysweep.plots import style
from pysweep.plots.style import pyplot as _plt
from pysweep.plots.style import save_figure

CLASS_COLOURS = tuple(style.CLASS_COLOURS[k] for k in ("periodic", "quasi-periodic", "chaotic"))
FAILED_COLOUR = style.CLASS_COLOURS["failed"]
#: the chart's undecided codes 3-5 (``pysweep.charts.lyapunov_chart.CODES``): between the colours of the
#: classes they may be (quasi-periodic or chaotic: unsafe either way; the others may be safe)
UNDECIDED_COLOURS = {3: "#e8743b", 4: "#ead9a0", 5: "#9e7bb5"}
UNDECIDED_LABELS = {3: "undecided: QP or chaotic", 4: "undecided: periodic or QP", 5: "undecided: any class"}


def _cells(values):
    """Cell edges of a grid (half a step either side of each value)."""
    _, lo, hi = style.class_edges(values)
    return np.concatenate([lo[:1], hi])


def _axes_of(chart, kind, physical: bool):
    """(kind, physical, x label, y label, (the area's quantity, its units)) of a chart's figure: the
    units resolved (``style.model_kind``), the axes named by the chart's recorded Ω and F parameters."""
    kind = style.model_kind(chart, kind)
    record = json.loads(chart.dataset.attrs.get("settings", "{}") or "{}")
    x = style.label(record.get("omega_name"), kind, what="forcing frequency")
    y = style.label(record.get("parameter"), kind, what="forcing amplitude")
    area = ("Ω·F", "nondimensional") if kind == style.SCALED else ("frequency × amplitude", "in the axes' units")
    return kind, physical and kind == style.SCALED, x, y, area


def _class_mesh(ax, chart, direction, kind=None, physical=False):
    from matplotlib.colors import ListedColormap

    ds = chart.dataset
    om, F = ds["Omega"].values, ds["F"].values
    c = ds["classification"].sel(direction=direction).values.T.astype(float)  # (F, Omega)
    cmap = ListedColormap([FAILED_COLOUR, *CLASS_COLOURS, *UNDECIDED_COLOURS.values()])
    mesh = ax.pcolormesh(_cells(om), _cells(F), c, cmap=cmap, vmin=-1.5, vmax=5.5, shading="flat")
    mesh.set_gid("class-mesh")  # explained by the class patches of the legend
    ax.plot(om, chart.onset(direction), **style.ONSET_STYLE)
    kind, physical, x_label, y_label, (quantity, units) = _axes_of(chart, kind, physical)
    ax.set_xlabel(x_label)
    ax.set_ylabel(y_label)
    lo, hi = chart.unsafe_area_range(direction)
    area = f"{lo:.4g}" if hi == lo else f"{lo:.4g}–{hi:.4g}"  # a range: cells undecided between safe and unsafe
    ax.set_title(f"{direction} sweep: unsafe area {area} ({quantity}, {units})", fontsize=9)
    if physical:
        style.physical_axis(ax, "x", "frequency")


def undecided_patches(chart):
    """Legend handles for the undecided codes present in the chart (none if every class is decided)."""
    from matplotlib.patches import Patch

    codes = set(np.unique(chart.dataset["classification"].values).tolist())
    return [Patch(facecolor=UNDECIDED_COLOURS[c], edgecolor="0.5", lw=0.5, label=UNDECIDED_LABELS[c])
            for c in UNDECIDED_COLOURS if c in codes]


def lyapunov_chart_figure(chart, title: str | None = None, *, kind: str | None = None, physical: bool = False):
    """Fig. 7: the class of every (Ω, F) cell for each sweep direction (forward left, backward
    right), in the class colours (undecided cells in colours of their own, ``UNDECIDED_COLOURS``),
    with the onset line (the lowest unsafe F of each Ω column); one legend explains the colours and
    the line. ``kind``, ``physical``: the units and Table 1's physical ω axis (module docstring)."""
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.6), sharey=True)
    for ax, d in zip(axes, style.DIRECTIONS):
        _class_mesh(ax, chart, d, kind, physical)
    axes[1].tick_params(labelleft=True)
    undecided = undecided_patches(chart)
    handles = style.class_patches() + undecided + style.handles_of(axes[0])
    if title:
        fig.suptitle(title, fontsize=10)
    leg = style.legend_below(fig, handles, ncol=4 if undecided else 5)
    fig.text(0.5, 0.005, style.UNSAFE_DEFINITION, ha="center", va="bottom", fontsize=7)
    style.fit_legend_below(fig, leg, pad=0.04)
    leg.set_bbox_to_anchor((0.5, 0.03), transform=fig.transFigure)
    return fig


def plot_lyapunov_chart(chart, path, title: str | None = None, *, kind: str | None = None,
                        physical: bool = False) -> Path:
    """``lyapunov_chart_figure`` saved (PNG/SVG by the suffix); returns the path."""
    return save_figure(lyapunov_chart_figure(chart, title=title, kind=kind, physical=physical), path, dpi=130)


def _outline(ax, om_edges, F_edges, mask, colour, text):
    """The boundary of the True cells of ``mask`` (nΩ, nF) as cell edges (a single cell is a
    rectangle, never a diamond as a contour of cell centres would draw it)."""
    from matplotlib.collections import LineCollection

    segs = []
    m = np.pad(mask, 1, constant_values=False)
    for i in range(mask.shape[0]):
        for j in range(mask.shape[1]):
            if not mask[i, j]:
                continue
            x0, x1, y0, y1 = om_edges[i], om_edges[i + 1], F_edges[j], F_edges[j + 1]
            if not m[i, j + 1]:
                segs.append([(x0, y0), (x0, y1)])
            if not m[i + 2, j + 1]:
                segs.append([(x1, y0), (x1, y1)])
            if not m[i + 1, j]:
                segs.append([(x0, y0), (x1, y0)])
            if not m[i + 1, j + 2]:
                segs.append([(x0, y1), (x1, y1)])
    if segs:
        ax.add_collection(LineCollection(segs, colors=[colour], linewidths=1.4, label=text))


def study_charts_figure(parameter: str, charts: dict, direction: str = "backward", *, kind: str | None = None,
                        physical: bool = False):
    """Figs. 8–10 (i): the unsafe cells of each studied value on one chart (filled translucent in
    the value's colour, outlined along cell edges; cells undecided between safe and unsafe marked
    "x"), the legend giving each value's unsafe area (a range where cells are undecided).
    ``kind``, ``physical``: as ``lyapunov_chart_figure`` (the names and units of the first chart)."""
    from matplotlib.patches import Patch

    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.8, 5.0))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    handles = []
    for colour, (value, chart) in zip(colours, charts.items()):
        ds = chart.dataset
        om, F = ds["Omega"].values, ds["F"].values
        oe, fe = _cells(om), _cells(F)
        unsafe = chart.unsafe(direction)
        lo, hi = chart.unsafe_area_range(direction)
        text = f"{parameter} = {value:g}: unsafe area {lo:.4g}" + ("" if hi == lo else f"–{hi:.4g} (undecided cells x)")
        if unsafe.any():
            ax.pcolormesh(oe, fe, np.where(unsafe.T, 1.0, np.nan), cmap=_single(colour), vmin=0, vmax=1,
                          alpha=0.25, shading="flat", label=text)
            _outline(ax, oe, fe, unsafe, colour, text)
        undecided = chart.undecided(direction)
        if undecided.any():
            i, j = np.nonzero(undecided)
            handles += ax.plot(om[i], F[j], "x", color=colour, ms=6, mew=1.2, ls="none",
                               label=f"{parameter} = {value:g}: undecided cells (safe or unsafe)")
        handles.append(Patch(facecolor=colour, alpha=0.5, edgecolor=colour, label=text))
        ax.set_xlim(oe[0], oe[-1])
        ax.set_ylim(fe[0], fe[-1])
    if charts:
        kind, physical, x_label, y_label, (quantity, units) = _axes_of(next(iter(charts.values())), kind, physical)
        ax.set_xlabel(x_label)
        ax.set_ylabel(y_label)
        if physical:
            style.physical_axis(ax, "x", "frequency")
        ax.set_title(f"unsafe cells ({direction} sweeps); area in {quantity} ({units})", fontsize=9)
    leg = style.legend_below(fig, handles, ncol=1)
    fig.text(0.5, 0.005, style.UNSAFE_DEFINITION, ha="center", va="bottom", fontsize=6.5, wrap=True)
    style.fit_legend_below(fig, leg, pad=0.04)
    leg.set_bbox_to_anchor((0.5, 0.03), transform=fig.transFigure)
    return fig


def _single(colour):
    from matplotlib.colors import ListedColormap

    return ListedColormap([colour])


def plot_study_charts(parameter: str, charts: dict, path, direction: str = "backward", *, kind: str | None = None,
                      physical: bool = False) -> Path:
    """``study_charts_figure`` saved (PNG/SVG by the suffix); returns the path."""
    return save_figure(study_charts_figure(parameter, charts, direction=direction, kind=kind, physical=physical),
                       path, dpi=130)

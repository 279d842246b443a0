"""The one figure style of pysweep: every figure module draws through here.

What it fixes once, so that every figure reads the same:

- the headless backend and the writer (``pyplot``, ``save_figure``; the suffix picks PNG/SVG/PDF);
- the class colours (periodic / quasi-periodic / chaotic / failed), the same in every figure, and
  the shading of classified parameter ranges with a legend entry per class (``shade_classes``);
- sweep directions in one order (forward before backward) and one marker style each;
- axis labels with units: the nondimensional model's quantities say "(nondimensional)", the
  dimensional model's carry SI units (``label``), a result whose units are not recorded says so;
- for the paper's scaled model only, and only when the caller asks (``physical=True`` of the figure
  functions, passed by the application), a secondary axis in physical units (``physical_axis``):
  ω = Ω ω_1 (rad/s) and x = y x_0 (mm), with ω_1 = √(k_HL/m_1) = 414.16 rad/s and
  x_0 = g/ω_1² = 5.72e-5 m from Table 1 of Alabi, Gupta & Barry (2023) (another model's scales
  are not these, so no figure draws them unasked);
- markers that thin out with density (``density_marker``) so a 251-point diagram is not a blob;
- legends that do not hide data and layouts that use the canvas (``legend_below``).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

# Table 1 of Alabi et al. (2023): m_1 = m_H + m_s, k_HL; the scaling of the model specification
K_HL = 3.0e5  # N/m
M_1 = 1.7 + 0.049  # kg
G = 9.81  # m/s²
OMEGA_1 = math.sqrt(K_HL / M_1)  # rad/s, 414.16
X_0 = G / OMEGA_1**2  # m, 5.72e-5

CLASS_COLOURS = {"periodic": "#d9ecd0", "quasi-periodic": "#f4b183", "chaotic": "#c00000", "failed": "#bbbbbb"}
CLASS_ALPHA = 0.3  # shading behind data in diagrams
UNDECIDED_COLOUR = "#9e7bb5"  # a class undecided at the averaging budget ("undecided (A or B)")
DIRECTIONS = ("forward", "backward")  # drawing order everywhere
DIRECTION_STYLE = {"forward": dict(marker="^", color="C3", label="sweep up (forward)"),
                   "backward": dict(marker="v", color="k", label="sweep down (backward)")}
JUMP_STYLE = {"up": dict(color="C2", ls="--", lw=0.9, label="amplitude jump up"),
              "down": dict(color="C4", ls=":", lw=1.2, label="amplitude jump down")}
ONSET_STYLE = dict(color="k", marker=".", lw=0.9, ms=4, label="onset: lowest unsafe F of each Ω")
UNSAFE_DEFINITION = ("unsafe = quasi-periodic or chaotic (largest Lyapunov exponent of the state part "
                     "≥ 0 within the tolerance), the paper's criterion")

# name -> (symbol, what); the nondimensional model's quantities
_NONDIM = {
    "Omega": (r"$\Omega$", "forcing frequency"), "F": ("F", "forcing amplitude"),
    "xH": (r"$y_H$", "machine displacement"), "xa": (r"$y_a$", "hand-arm displacement"),
    "xN": (r"$y_N$", "absorber displacement"), "vH": (r"$y_H'$", "machine velocity"),
    "va": (r"$y_a'$", "hand-arm velocity"), "vN": (r"$y_N'$", "absorber velocity"),
}
# the dimensional model (NVAI.HIMHASNVAI): SI units
_DIM = {
    "omega": (r"$\omega$", "forcing frequency", "rad/s"), "Fref": (r"$F_{ref}$", "forcing amplitude", "N"),
    "xH": (r"$x_H$", "machine displacement", "m"), "xa": (r"$x_a$", "hand-arm displacement", "m"),
    "xN": (r"$x_N$", "absorber displacement", "m"), "vH": (r"$\dot x_H$", "machine velocity", "m/s"),
    "va": (r"$\dot x_a$", "hand-arm velocity", "m/s"), "vN": (r"$\dot x_N$", "absorber velocity", "m/s"),
}


def pyplot():
    """matplotlib.pyplot on the non-interactive Agg backend (no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, path, dpi: int = 150) -> Path:
    """Write ``fig`` to ``path`` (creating its folder; written to a temporary name and renamed, so
    a reader never sees half a file) and close it; returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.tmp{path.suffix}")
    fig.savefig(tmp, dpi=dpi)
    tmp.replace(path)
    pyplot().close(fig)
    return path


#: the kinds of units of a figure's axes (``label``): a scaled model's quantities (unit "1", worded
#: "nondimensional" in the labels) or SI units
SCALED, SI = "nondimensional", "dimensional"


def model_kind(result=None, kind: str | None = None) -> str | None:
    """The units of a result's axes: ``kind`` when the caller gives it (the application knows its
    model), else what the model the result came from declares (SI units on its states: ``SI``,
    else ``SCALED``; ``pysweep.metadata.model_info``), or None when the result names no model file
    that can be read (the labels then say the units are not recorded). The model file is the
    result's ``fmu_path``, or its dataset's ``fmu_path`` attribute (a Lyapunov chart)."""
    if kind is not None:
        return kind
    fmu = getattr(result, "fmu_path", None)
    if not fmu:
        fmu = (getattr(getattr(result, "dataset", None), "attrs", None) or {}).get("fmu_path")
    return fmu_kind(fmu)


def fmu_kind(fmu) -> str | None:
    """The units a model file declares (``SI`` or ``SCALED``, as ``model_kind``), None for no file
    or one that cannot be read."""
    if not fmu:
        return None
    from pysweep.errors import InputError
    from pysweep.metadata import model_info

    try:
        return SI if model_info(fmu)[3] else SCALED
    except (OSError, ValueError, InputError):
        return None


def label(name: str | None, kind: str | None, *, prefix: str = "", short: bool = False, what: str = "") -> str:
    """Axis label of a quantity with its unit: e.g. "forcing frequency Ω (nondimensional)",
    "forcing frequency ω (rad/s)"; unknown names keep their name, described by ``what`` (e.g.
    "forcing frequency w (SI units)"), and say which kind of units; ``kind`` None: the name, its
    units not recorded; ``name`` None (not recorded): ``what`` alone ("forcing frequency (...)")."""
    if kind == SI:
        sym, what, unit = _DIM.get(name, (name, what, "SI units"))
    elif kind == SCALED:
        sym, what = _NONDIM.get(name, (name, what))
        unit = kind
    else:
        sym, unit = name, "units not recorded"
    text = " ".join(p for p in (prefix, "" if short else what, sym) if p)
    return f"{text} ({unit})"


def physical_axis(ax, which: str, quantity: str):
    """A secondary axis in physical units for a nondimensional axis: ``quantity`` "frequency"
    (ω = Ω ω_1 in rad/s) or "displacement" (x = y x_0 in mm) or "velocity" (ẋ = y' x_0 ω_1 in
    mm/s); ``which`` "x" (on top) or "y" (on the right). Returns the secondary axis."""
    scale, text = {"frequency": (OMEGA_1, r"$\omega = \Omega\,\omega_1$ (rad/s)"),
                   "displacement": (X_0 * 1e3, r"$x = y\,x_0$ (mm)"),
                   "velocity": (X_0 * OMEGA_1 * 1e3, r"$\dot x = y'\,x_0\,\omega_1$ (mm/s)")}[quantity]
    fwd, inv = (lambda v: v * scale), (lambda v: v / scale)
    if which == "x":
        sec = ax.secondary_xaxis("top", functions=(fwd, inv))
        sec.set_xlabel(text, fontsize=8)
    else:
        sec = ax.secondary_yaxis("right", functions=(fwd, inv))
        sec.set_ylabel(text, fontsize=8)
    sec.tick_params(labelsize=7)
    return sec


def physical_quantity(name: str) -> str | None:
    """Which of Table 1's physical scales applies to a quantity of the paper's scaled model (None
    if not known); used only where the caller asked for the physical axes (``physical=True``)."""
    if name == "Omega":
        return "frequency"
    if name in ("xH", "xa", "xN"):
        return "displacement"
    if name in ("vH", "va", "vN"):
        return "velocity"
    return None


def density_marker(n_points: int, n_columns: int, width_px: float = 900.0) -> dict:
    """Marker size (pt) and alpha for ``n_points`` dots spread over ``n_columns`` parameter values
    on an axis ``width_px`` wide: small, translucent dots where many overlap, so that structure
    (period doubling, clouds) shows instead of a solid blob."""
    per_column = n_points / max(n_columns, 1)
    px_per_column = width_px / max(n_columns, 1)
    ms = float(np.clip(0.45 * px_per_column, 0.6, 3.0))
    alpha = float(np.clip(12.0 / max(per_column, 1.0), 0.12, 0.9))
    return dict(ms=ms, alpha=alpha)


def class_edges(values) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sorted values and the cell edges half a grid step either side of each."""
    v = np.sort(np.asarray(values, float))
    if v.size < 2:
        return v, v - 0.5, v + 0.5
    step = np.diff(v)
    lo = np.concatenate([[v[0] - step[0] / 2], v[1:] - step / 2])
    hi = np.concatenate([v[:-1] + step / 2, [v[-1] + step[-1] / 2]])
    return v, lo, hi


def runs(mask):
    """(start, stop) index pairs of the runs of True in a boolean array (stop exclusive)."""
    m = np.concatenate([[False], np.asarray(mask, bool), [False]])
    d = np.diff(m.astype(int))
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1)))


def shade_classes(ax, values, classes):
    """Shade the parameter ranges classified quasi-periodic / chaotic (half a grid step each side),
    labelled by class (``legend_below`` keeps one entry per class; periodic ranges stay unshaded)."""
    if classes is None:
        return
    order = np.argsort(values)
    c = np.asarray(classes, dtype=str)[order]
    _, lo, hi = class_edges(values)
    for name in ("quasi-periodic", "chaotic"):
        for a, b in runs(c == name):
            ax.axvspan(lo[a], hi[b - 1], color=CLASS_COLOURS[name], alpha=CLASS_ALPHA, lw=0, zorder=0,
                       label=f"{name} (Lyapunov)")
    for a, b in runs(np.char.startswith(c, "undecided")):  # the class not decided at the averaging budget
        ax.axvspan(lo[a], hi[b - 1], color=UNDECIDED_COLOUR, alpha=CLASS_ALPHA, lw=0, zorder=0,
                   label="undecided class (Lyapunov)")


def class_patches(names=("periodic", "quasi-periodic", "chaotic", "failed")):
    """Legend handles for the classes (filled squares in the class colours)."""
    from matplotlib.patches import Patch

    return [Patch(facecolor=CLASS_COLOURS[n], edgecolor="0.5", lw=0.5, label=n) for n in names]


def legend_below(fig, handles, *, ncol: int = 4, fontsize: float = 8, y: float = 0.0, markerscale: float = 1.0):
    """One figure legend under the axes (does not cover data; uses the width of the canvas).
    Returns the legend; call ``fig.tight_layout(rect=(0, h, 1, 1))`` with ``h`` its height."""
    seen, uniq = set(), []
    for h in handles:
        lab = h.get_label()
        if lab and not lab.startswith("_") and lab not in seen:
            seen.add(lab)
            uniq.append(h)
    leg = fig.legend(handles=uniq, loc="lower center", bbox_to_anchor=(0.5, y), ncol=ncol, fontsize=fontsize,
                     frameon=False, markerscale=markerscale)
    for h in leg.legend_handles:  # dots faded for density still read clearly in the key
        if h is not None and h.__class__.__name__ == "Line2D" and h.get_linestyle() in ("None", "none", ""):
            h.set_alpha(1.0)
            h.set_markersize(max(h.get_markersize(), 4.0))
    return leg


def handles_of(*axes):
    """Every labelled artist of the axes (lines, collections, patches), in drawing order."""
    out = []
    for ax in axes:
        h, _ = ax.get_legend_handles_labels()
        out.extend(h)
    return out


def fit_legend_below(fig, legend, pad: float = 0.01):
    """tight_layout leaving room for ``legend`` (drawn under the axes) at the bottom."""
    fig.canvas.draw()
    h = legend.get_window_extent().height / fig.bbox.height
    fig.tight_layout(rect=(0, h + pad, 1, 1))

"""What every pysweep figure must satisfy (issue 13): every plotted artist with a meaning has a
legend entry (or a colour bar), every axis with tick labels has a label that carries a unit or
"(nondimensional)", and nothing is clipped (the tight bounding box lies inside the canvas)."""
from __future__ import annotations

import re

from matplotlib.collections import QuadMesh

UNIT = re.compile(r"[(\[][^()\[\]]*\b(nondimensional|rad/s|Hz|mm/s|mm|m/s|m|N|s|kg|count)\b[^()\[\]]*[)\]]")


def _legend_texts(fig) -> set[str]:
    legends = list(fig.legends) + [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]
    return {t.get_text() for leg in legends for t in leg.get_texts()}


def _ticklabels_shown(axis) -> bool:
    return any(t.get_visible() and t.get_text() for t in axis.get_ticklabels())


def problems(fig) -> list[str]:
    """Every violation, one line each (empty: the figure passes)."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    texts = _legend_texts(fig)
    out = []
    for ax in fig.axes:
        if not ax.get_visible() or not ax.axison:
            continue
        cbar = getattr(ax, "_colorbar", None)
        if cbar is not None:
            lab = (ax.get_ylabel() if cbar.orientation == "vertical" else ax.get_xlabel()).strip()
            if not lab:
                out.append(f"colour bar without a label in {ax.get_title()!r}")
            continue
        name = ax.get_title() or "axes"
        for which, axis, lab in (("x", ax.xaxis, ax.get_xlabel()), ("y", ax.yaxis, ax.get_ylabel())):
            if _ticklabels_shown(axis) and not UNIT.search(lab or ""):
                out.append(f"{name}: {which} label {lab!r} has no unit or '(nondimensional)'")
        for child in ax.child_axes:  # secondary (physical) axes
            for axis, lab in ((child.xaxis, child.get_xlabel()), (child.yaxis, child.get_ylabel())):
                if _ticklabels_shown(axis) and not UNIT.search(lab or ""):
                    out.append(f"{name}: secondary axis label {lab!r} has no unit")
        for art in [*ax.lines, *ax.collections, *ax.patches]:
            if not art.get_visible():
                continue
            lab = art.get_label() or ""
            if isinstance(art, QuadMesh):
                if getattr(art, "colorbar", None) is not None or lab in texts:
                    continue
                if art.get_gid() == "class-mesh" and {"periodic", "quasi-periodic", "chaotic"} <= texts:
                    continue
                out.append(f"{name}: colour mesh without a colour bar or legend entry")
                continue
            if lab.startswith("_") or lab not in texts:
                out.append(f"{name}: {type(art).__name__} {lab!r} has no legend entry")
    bb = fig.get_tightbbox(renderer)
    w, h = fig.get_size_inches()
    tol = 0.02
    if bb.x0 < -tol or bb.y0 < -tol or bb.x1 > w + tol or bb.y1 > h + tol:
        out.append(f"clipped: tight bbox {bb.bounds} outside the canvas (0, 0, {w}, {h}) inches")
    return out

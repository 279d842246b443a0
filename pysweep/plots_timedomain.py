"""Figures of the time-domain analyses (matplotlib, Agg): bifurcation diagrams with the Lyapunov
spectrum below (Alabi et al. 2023 Figs. 4–5), phase portraits with Poincaré maps (Fig. 6)."""
from __future__ import annotations

from pathlib import Path

import numpy as np


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_bifurcation(results: dict, path, *, coordinate: int = 0, jumps: dict | None = None,
                     show_poincare: bool = False, title: str | None = None):
    """plot_bifurcation(results, path, *, coordinate=0, jumps=None, show_poincare=False, title=None)
    -> path

    One column per sweep direction: the refined extrema (maxima and minima) of the coordinate
    against the parameter, Lyapunov exponents below when the sweeps have them; jump locations
    (``{direction: JumpResult}``) as vertical lines. PNG or SVG by the suffix of ``path``.
    """
    plt = _plt()
    dirs = list(results)
    has_lyap = any(r.exponents is not None for r in results.values())
    rows = 2 if has_lyap else 1
    fig, axes = plt.subplots(rows, len(dirs), figsize=(5.5 * len(dirs), 3.6 * rows), squeeze=False,
                             sharex="col")
    for c, d in enumerate(dirs):
        r = results[d]
        ax = axes[0, c]
        name = r.coordinates[coordinate]
        for arr, col in ((r.maxima, "C0"), (r.minima, "C0")):
            vals = arr[:, coordinate, :]
            xs = np.repeat(r.values[:, None], vals.shape[1], axis=1)
            ok = np.isfinite(vals)
            ax.plot(xs[ok], vals[ok], ",", color=col, alpha=0.6)
        if show_poincare:
            si = r.state_names.index(name)
            pv = r.poincare[:, :, si]
            xs = np.repeat(r.values[:, None], pv.shape[1], axis=1)
            ok = np.isfinite(pv)
            ax.plot(xs[ok], pv[ok], ".", ms=1, color="C3")
        ax.set_title(f"{d} sweep")
        ax.set_ylabel(f"extrema of {name}")
        if jumps and d in jumps:
            for j in jumps[d].jumps:
                if j.kind in ("up", "down"):
                    ax.axvline(j.location, color="k", lw=0.6, ls="--")
            for label, x in (("1st", jumps[d].first), ("2nd", jumps[d].second)):
                if x is not None:
                    ax.annotate(f"{label} jump F={x:.4g}", (x, 1.0), xycoords=("data", "axes fraction"),
                                fontsize=7, rotation=90, va="top", ha="right")
        if has_lyap and r.exponents is not None:
            ax2 = axes[1, c]
            for k in range(r.exponents.shape[1]):
                ax2.plot(r.values, r.exponents[:, k], ".", ms=2)
            ax2.axhline(0, color="k", lw=0.5)
            ax2.set_ylabel("Lyapunov exponents")
            ax2.set_xlabel(r.parameter)
        else:
            ax.set_xlabel(r.parameter)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=150)
    plt.close(fig)
    return path


def plot_phase(result, path, *, coordinate: str | None = None):
    """plot_phase(result, path, *, coordinate=None) -> path

    Phase portrait (coordinate against its velocity) and the stroboscopic Poincaré map of a
    PhaseResult: a point set (periodic), a closed curve (quasi-periodic) or a cloud (chaotic).
    """
    plt = _plt()
    names = list(result.state_names)
    coordinate = coordinate or ("xa" if "xa" in names else names[0])
    i = names.index(coordinate)
    n = len(names)
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4))
    a1.plot(result.trajectory[:, i], result.trajectory[:, n + i], lw=0.3)
    a1.set_xlabel(coordinate)
    a1.set_ylabel(f"d{coordinate}/dt")
    a1.set_title("phase portrait")
    a2.plot(result.poincare[:, i], _velocity(result, i), ".", ms=2, color="C3")
    a2.set_xlabel(coordinate)
    a2.set_ylabel(f"d{coordinate}/dt")
    a2.set_title(f"Poincaré map ({result.classification})")
    fig.suptitle(", ".join(f"{k}={v:g}" for k, v in result.settings.items()
                           if k in ("F", "omega") and v is not None))
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=150)
    plt.close(fig)
    return path


def _velocity(result, i):
    n = len(result.state_names)
    m = result.settings["samples_per_period"]
    return result.trajectory[m - 1 :: m, n + i]

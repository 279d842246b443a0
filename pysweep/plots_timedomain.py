"""Figures of the time-domain analyses (matplotlib, Agg): bifurcation diagrams with the Lyapunov
spectrum below (Alabi et al. 2023 Figs. 4–5), phase portraits with Poincaré maps (Fig. 6).

``bifurcation_figure`` / ``phase_figure`` build the matplotlib Figure (tests inspect it);
``plot_bifurcation`` / ``plot_phase`` / ``plot_phase_grid`` save it (PNG or SVG by the suffix)."""
from __future__ import annotations

import numpy as np

from pysweep.plotting import pyplot as _plt
from pysweep.plotting import save_figure as _save

CLASS_COLOURS = {"quasi-periodic": "#f4b183", "chaotic": "#c00000"}  # as plots_charts; periodic unshaded
CLASS_ALPHA = 0.25




def _omega_of(r) -> float | None:
    s = getattr(r, "settings", {}) or {}
    om = s.get("omega")
    if om is None:
        name = s.get("omega_name") or "Omega"
        om = (getattr(r, "parameters", {}) or {}).get(name)
    return om


def _runs(mask):
    """(start, stop) index pairs of the runs of True in a boolean array."""
    m = np.concatenate([[False], np.asarray(mask, bool), [False]])
    d = np.diff(m.astype(int))
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1)))


def _shade_classes(ax, values, classes):
    """Shade the parameter ranges classified quasi-periodic / chaotic (half a grid step each side)."""
    if classes is None:
        return
    order = np.argsort(values)
    v, c = np.asarray(values, float)[order], np.asarray(classes, dtype=str)[order]
    if v.size < 2:
        return
    step = np.diff(v)
    lo_edge = np.concatenate([[v[0] - step[0] / 2], v[1:] - step / 2])
    hi_edge = np.concatenate([v[:-1] + step / 2, [v[-1] + step[-1] / 2]])
    for name, colour in CLASS_COLOURS.items():
        for a, b in _runs(c == name):
            ax.axvspan(lo_edge[a], hi_edge[b - 1], color=colour, alpha=CLASS_ALPHA, lw=0, zorder=0)


def _state_part(E):
    """The exponents of the state part: each row without its phase exponent (the exact 0.0 that
    ``lyapunov_spectrum`` inserts for the autonomous form)."""
    out = np.full((E.shape[0], E.shape[1] - 1), np.nan)
    for i, row in enumerate(E):
        if np.all(np.isnan(row)):
            continue
        z = np.flatnonzero(row == 0.0)
        out[i] = np.delete(row, z[0]) if z.size else row[:-1]
    return out


def bifurcation_figure(results: dict, *, coordinate: int = 0, jumps: dict | None = None,
                       show_poincare: bool = False, title: str | None = None):
    """bifurcation_figure(results, *, coordinate=0, jumps=None, show_poincare=False, title=None) -> Figure

    One column per sweep direction (``{direction: SweepResult}``): the refined extrema of the
    coordinate against the parameter (black dots; the stroboscopic Poincaré points in red with
    ``show_poincare``), and, when the sweeps have Lyapunov spectra, the spectrum below (the N
    exponents of the state part as coloured dots, the forcing phase's exact 0 as the black line),
    with the quasi-periodic / chaotic ranges shaded in both panels. Column titles name the
    direction and Ω; amplitude jumps (``{direction: JumpResult}``) are dashed lines, the first and
    second upward jumps labelled.
    """
    plt = _plt()
    dirs = list(results)
    has_lyap = any(r.exponents is not None for r in results.values())
    rows = 2 if has_lyap else 1
    fig, axes = plt.subplots(rows, len(dirs), figsize=(6.0 * len(dirs), 3.4 * rows + 0.6), squeeze=False,
                             sharex="col", gridspec_kw={"height_ratios": [3, 2]} if has_lyap else None)
    for c, d in enumerate(dirs):
        r = results[d]
        ax = axes[0, c]
        name = r.coordinates[coordinate]
        for arr, label in ((r.maxima, "extrema"), (r.minima, None)):
            vals = arr[:, coordinate, :]
            xs = np.repeat(r.values[:, None], vals.shape[1], axis=1)
            ok = np.isfinite(vals)
            ax.plot(xs[ok], vals[ok], ".", ms=1.2, color="k", alpha=0.7, label=label, rasterized=True)
        if show_poincare:
            si = r.state_names.index(name)
            pv = r.poincare[:, :, si]
            xs = np.repeat(r.values[:, None], pv.shape[1], axis=1)
            ok = np.isfinite(pv)
            ax.plot(xs[ok], pv[ok], ".", ms=1.2, color="C3", alpha=0.7, label="Poincaré points",
                    rasterized=True)
        lyap_cls = r.lyapunov_class if r.exponents is not None else None
        _shade_classes(ax, r.values, lyap_cls)
        om = _omega_of(r)
        ax.set_title(f"{d} sweep in {r.parameter}" + (f", Ω = {om:g}" if om is not None else ""), fontsize=10)
        ax.set_ylabel(f"extrema of {name}")
        if show_poincare:
            ax.legend(loc="upper left", fontsize=7, markerscale=6, frameon=False)
        if jumps and d in jumps:
            for j in jumps[d].jumps:
                if j.kind in ("up", "down"):
                    ax.axvline(j.location, color="0.3", lw=0.7, ls="--")
            for label, x in (("1st", jumps[d].first), ("2nd", jumps[d].second)):
                if x is not None:
                    ax.annotate(f"{label} jump {r.parameter} = {x:.4g}", (x, 0.02), xycoords=("data", "axes fraction"),
                                fontsize=7, rotation=90, va="bottom", ha="right",
                                bbox=dict(boxstyle="square,pad=0.1", fc="white", ec="none", alpha=0.8))
        if has_lyap and r.exponents is not None:
            ax2 = axes[1, c]
            order = np.argsort(r.values)
            v = r.values[order]
            E = r.exponents[order]
            n = E.shape[1]
            forced = n == len(r.state_names) + 1
            S = _state_part(E) if forced else E
            for k in range(S.shape[1]):
                ax2.plot(v, S[:, k], ".-", ms=2.5, lw=0.5, color=f"C{k}", label=f"λ{k + 1}")
            ax2.axhline(0, color="k", lw=0.8, label="phase (0)" if forced else None)
            _shade_classes(ax2, r.values, lyap_cls)
            tol = (r.settings.get("lyapunov") or {}).get("tol")
            lo = np.nanmin(S[:, 0]) if np.isfinite(S[:, 0]).any() else -1
            hi = np.nanmax(S[:, 0]) if np.isfinite(S[:, 0]).any() else 1
            ax2.set_ylim(min(-0.02, 1.3 * lo, np.nanpercentile(S, 2) if np.isfinite(S).any() else -1),
                         max(0.02, 1.3 * hi))
            ax2.set_ylabel("Lyapunov exponents")
            ax2.set_xlabel(r.parameter)
            ax2.legend(loc="lower left", fontsize=6, ncol=4, frameon=False)
            if tol is not None:
                ax2.text(0.99, 0.02, f"tol {tol:g}", transform=ax2.transAxes, fontsize=6, ha="right")
        else:
            ax.set_xlabel(r.parameter)
    if title:
        fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    return fig


def plot_bifurcation(results: dict, path, *, coordinate: int = 0, jumps: dict | None = None,
                     show_poincare: bool = False, title: str | None = None):
    """plot_bifurcation(results, path, *, coordinate=0, jumps=None, show_poincare=False, title=None)
    -> path

    ``bifurcation_figure`` saved as PNG or SVG (by the suffix of ``path``); returns the path.
    """
    return _save(bifurcation_figure(results, coordinate=coordinate, jumps=jumps, show_poincare=show_poincare,
                                    title=title), path)


def _phase_axes(result, a1, a2, coordinate, label=""):
    names = list(result.state_names)
    i = names.index(coordinate)
    n = len(names)
    traj = result.trajectory
    a1.plot(traj[:, i], traj[:, n + i], lw=0.3, color="C0", rasterized=True)
    pv = _velocity(result, i)
    px = result.poincare[:, i]
    a1.plot(px, pv, ".", ms=3, color="C3", zorder=3)
    a1.set_xlabel(coordinate)
    a1.set_ylabel(f"d{coordinate}/dt")
    a1.set_title(f"{label}phase portrait", fontsize=9)
    # Poincaré map: a few distinct points (periodic) get large markers, many get small ones
    distinct = len(np.unique(np.round(np.column_stack([px, pv]) / max(np.ptp(traj[:, i]), 1e-300), 6), axis=0))
    ms = 8 if distinct <= 16 else (2.5 if len(px) <= 500 else 1.2)
    a2.plot(px, pv, "o" if distinct <= 16 else ".", ms=ms, color="C3", mfc="none" if distinct <= 16 else None)
    a2.set_xlabel(coordinate)
    a2.set_ylabel(f"d{coordinate}/dt")
    cls = result.classification
    per = f", period {result.period}" if result.period else ""
    a2.set_title(f"{label}Poincaré map ({cls}{per}, {len(px)} points)", fontsize=9)
    if distinct <= 16:  # zoom out so that a single point is not centred on a degenerate range
        xr = np.ptp(traj[:, i]) or 1.0
        vr = np.ptp(traj[:, n + i]) or 1.0
        a2.set_xlim(px.mean() - 0.3 * xr, px.mean() + 0.3 * xr)
        a2.set_ylim(pv.mean() - 0.3 * vr, pv.mean() + 0.3 * vr)


def _phase_title(result) -> str:
    s = result.settings
    parts = []
    par = s.get("parameter", "F")
    if s.get(par, s.get("F")) is not None:
        parts.append(f"{par} = {s.get(par, s.get('F')):g}")
    om = s.get("omega") if s.get("omega") is not None else (result.parameters or {}).get("Omega")
    if om is not None:
        parts.append(f"Ω = {om:g}")
    ap = s.get("approach")
    if ap == "forward":
        parts.append("after a forward sweep")
    elif ap == "rest":
        parts.append("from rest")
    if result.lyapunov is not None:
        lam = result.lyapunov.state_exponents
        parts.append(f"λ1 = {lam[0]:.2g}, λ2 = {lam[1]:.2g}" if lam.size > 1 else f"λ1 = {lam[0]:.2g}")
    return ", ".join(parts)


def phase_figure(results, *, coordinate: str | None = None, title: str | None = None):
    """phase_figure(results, *, coordinate=None, title=None) -> Figure

    One row per PhaseResult (a single result or a list; Fig. 6 of the paper is the list at
    F = 100, 300, 7900): the phase portrait (coordinate against its velocity, the stroboscopic
    points in red on it) and the Poincaré map (a point set: periodic, a closed curve:
    quasi-periodic, a cloud: chaotic). Row titles give F, Ω, how the state was reached, the class
    and λ1, λ2."""
    plt = _plt()
    rs = list(results) if isinstance(results, (list, tuple)) else [results]
    fig, axes = plt.subplots(len(rs), 2, figsize=(10, 3.6 * len(rs) + 0.4), squeeze=False)
    roman = ("i", "ii", "iii", "iv", "v", "vi", "vii", "viii", "ix", "x", "xi", "xii")
    for k, r in enumerate(rs):
        names = list(r.state_names)
        co = coordinate or ("xa" if "xa" in names else names[0])
        lab = (f"({roman[2 * k]}) ", f"({roman[2 * k + 1]}) ") if len(rs) > 1 and 2 * k + 1 < len(roman) else ("", "")
        _phase_axes(r, axes[k, 0], axes[k, 1], co)
        axes[k, 0].set_title(lab[0] + axes[k, 0].get_title(), fontsize=9)
        axes[k, 1].set_title(lab[1] + axes[k, 1].get_title(), fontsize=9)
        axes[k, 0].text(0.0, 1.13, _phase_title(r), transform=axes[k, 0].transAxes, fontsize=9, fontweight="bold")
    if title:
        fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    return fig


def plot_phase(result, path, *, coordinate: str | None = None, title: str | None = None):
    """plot_phase(result, path, *, coordinate=None, title=None) -> path

    ``phase_figure`` of one PhaseResult saved as PNG or SVG; returns the path.
    """
    return _save(phase_figure(result, coordinate=coordinate, title=title), path)


def plot_phase_grid(results, path, *, coordinate: str | None = None, title: str | None = None):
    """plot_phase_grid(results, path, *, coordinate=None, title=None) -> path

    ``phase_figure`` of several PhaseResults (one row each, Fig. 6 layout) saved; returns the path.
    """
    return _save(phase_figure(list(results), coordinate=coordinate, title=title), path)


def _velocity(result, i):
    n = len(result.state_names)
    m = result.settings["samples_per_period"]
    return result.trajectory[m - 1 :: m, n + i]


def plot_lyapunov(result, path, *, title: str | None = None):
    """plot_lyapunov(result, path, *, title=None) -> path

    The running Lyapunov estimates of a LyapunovResult against the renormalisation interval (the
    convergence of the twin-run average), the tolerance band ±tol shaded; saved, returns the path.
    """
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4))
    h = np.asarray(result.history)
    for j in range(h.shape[1] if h.ndim == 2 else 0):
        ax.plot(np.arange(1, len(h) + 1), h[:, j], lw=0.9, label=f"λ{j + 1} = {result.state_exponents[j]:.3g}")
    ax.axhspan(-result.tol, result.tol, color="0.85", zorder=0, label=f"±tol = {result.tol:g}")
    ax.set_xlabel("renormalisation interval")
    ax.set_ylabel("running estimate")
    ax.set_title(title or f"Lyapunov spectrum: {result.classification}", fontsize=10)
    ax.legend(fontsize=7, loc="best")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return _save(fig, path)

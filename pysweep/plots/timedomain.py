"""Figures of the time-domain analyses: bifurcation diagrams with the Lyapunov spectrum below
(Alabi et al. 2023 Figs. 4–5, 8–10 (ii)–(iv)), phase portraits with Poincaré maps (Fig. 6), the
running Lyapunov estimates, and one simulation's time series (``plot_simulation``).

``bifurcation_figure`` / ``phase_figure`` build the matplotlib Figure (tests inspect it);
``plot_bifurcation`` / ``plot_phase`` / ``plot_phase_grid`` save it (PNG or SVG by the suffix).
Style (class colours, labels with units, physical secondary axes, markers): ``pysweep.plots.style``;
``kind``: the units (default: the model's declared units); Table 1's physical secondary axes only
with ``physical=True`` (the application, for the paper's scaled model)."""
from __future__ import annotations

import numpy as np

from pysweep.plots import style
from pysweep.plots.style import pyplot as _plt
from pysweep.plots.style import save_figure as _save


def _omega_of(r) -> float | None:
    """The forcing frequency a result ran at: its setting, else its value of the frequency
    parameter the result records (``settings["omega_name"]``); None if it records neither."""
    s = getattr(r, "settings", {}) or {}
    om = s.get("omega")
    if om is None and s.get("omega_name"):
        om = (getattr(r, "parameters", {}) or {}).get(s["omega_name"])
    return om


def _frequency_text(r, symbol: str) -> str:
    """", Ω = 1.69" for a title; ", forcing frequency not recorded" for a store that records
    neither the frequency nor its parameter's name (an older one); "" for an autonomous system."""
    s = getattr(r, "settings", {}) or {}
    om = _omega_of(r)
    if om is not None:
        return f", {symbol} = {om:g}"
    return ", forcing frequency not recorded" if "omega_name" not in s and s.get("period") is None else ""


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


def _ordered(results: dict) -> list:
    """Directions in the style's order (forward before backward), then any others."""
    return [d for d in style.DIRECTIONS if d in results] + [d for d in results if d not in style.DIRECTIONS]


def _jump_lines(ax, r, jumps_d):
    """Dashed (up) / dotted (down) lines at the amplitude jumps, the first and second jump up and
    the first jump down annotated with their parameter value."""
    for j in jumps_d.jumps:
        if j.kind in style.JUMP_STYLE:
            ax.axvline(j.location, zorder=1, **style.JUMP_STYLE[j.kind])
    downs = [j.location for j in jumps_d.jumps if j.kind == "down"]
    notes = [("1st jump up", jumps_d.first), ("2nd jump up", jumps_d.second),
             ("1st jump down", downs[0] if downs else None)]
    for text, x in notes:
        if x is not None:
            ax.annotate(f"{text} {r.parameter} = {x:.4g}", (x, 0.98), xycoords=("data", "axes fraction"),
                        fontsize=7, rotation=90, va="top", ha="right",
                        bbox=dict(boxstyle="square,pad=0.1", fc="white", ec="none", alpha=0.8))


def bifurcation_figure(results: dict, *, coordinate: int = 0, jumps: dict | None = None,
                       show_poincare: bool = False, title: str | None = None, kind: str | None = None,
                       physical: bool = False):
    """bifurcation_figure(results, *, coordinate=0, jumps=None, show_poincare=False, title=None, kind=None,
    physical=False) -> Figure

    One column per sweep direction (``{direction: SweepResult}``, forward first): the refined
    extrema of the coordinate against the parameter (black dots, sized and faded by density; the
    stroboscopic Poincaré points in red with ``show_poincare``), and, when the sweeps have Lyapunov
    spectra, the spectrum below (the N exponents of the state part as coloured dots on a symlog
    axis so that all of them show; the forcing phase's exact 0 as the black line), with the
    quasi-periodic / chaotic ranges shaded in both panels. Amplitude jumps (``{direction:
    JumpResult}``) are dashed (up) or dotted (down) lines; the first and second jump up and the
    first jump down are annotated. One legend under the panels explains every mark. ``kind``: the
    units of the axes (``style.SCALED`` or ``style.SI``; default: what the results' model declares);
    ``physical``: Table 1's physical scale opposite a scaled axis (the paper's model only).
    """
    plt = _plt()
    dirs = _ordered(results)
    has_lyap = any(r.exponents is not None for r in results.values())
    rows = 2 if has_lyap else 1
    fig, axes = plt.subplots(rows, len(dirs), figsize=(6.0 * len(dirs), 3.3 * rows + 1.2), squeeze=False,
                             sharex="col", gridspec_kw={"height_ratios": [3, 2]} if has_lyap else None)
    handles = []
    for c, d in enumerate(dirs):
        r = results[d]
        kind = style.model_kind(r, kind)
        ax = axes[0, c]
        name = r.coordinates[coordinate]
        n_pts = int(np.isfinite(r.maxima[:, coordinate, :]).sum() + np.isfinite(r.minima[:, coordinate, :]).sum())
        mk = style.density_marker(n_pts, len(r.values), width_px=6.0 * 150)
        for arr in (r.maxima, r.minima):
            vals = arr[:, coordinate, :]
            xs = np.repeat(r.values[:, None], vals.shape[1], axis=1)
            ok = np.isfinite(vals)
            ax.plot(xs[ok], vals[ok], ".", color="k", mec="none", label="extrema (maxima and minima)",
                    rasterized=True, **mk)
        if show_poincare:
            si = r.state_names.index(name)
            pv = r.poincare[:, :, si]
            xs = np.repeat(r.values[:, None], pv.shape[1], axis=1)
            ok = np.isfinite(pv)
            ax.plot(xs[ok], pv[ok], ".", color="C3", mec="none", label="Poincaré points", rasterized=True,
                    **style.density_marker(int(ok.sum()), len(r.values)))
        lyap_cls = r.lyapunov_class if r.exponents is not None else None
        style.shade_classes(ax, r.values, lyap_cls)
        if jumps and d in jumps:
            _jump_lines(ax, r, jumps[d])
        om_sym = "ω" if kind == style.SI else "Ω"
        ax.set_title(f"{d} sweep in {r.parameter}" + _frequency_text(r, om_sym), fontsize=10)
        ax.set_ylabel(style.label(name, kind, prefix="extrema of", short=True))
        if physical and kind == style.SCALED and style.physical_quantity(name):
            style.physical_axis(ax, "y", style.physical_quantity(name))
        handles += style.handles_of(ax)
        if has_lyap and r.exponents is not None:
            ax2 = axes[1, c]
            order = np.argsort(r.values)
            v = r.values[order]
            E = r.exponents[order]
            rows_ok = np.isfinite(E).all(axis=1)
            # the autonomous form's phase exponent is an exact 0.0 in every row (full or truncated spectrum)
            forced = E.shape[1] == len(r.state_names) + 1 or bool(rows_ok.any() and (E[rows_ok] == 0.0).any(axis=1).all())
            S = _state_part(E) if forced else E
            for k in range(S.shape[1]):
                ax2.plot(v, S[:, k], ".-", ms=2.5, lw=0.5, color=f"C{k % 10}", label=f"λ{k + 1}")
            if forced:
                ax2.axhline(0, color="k", lw=0.8, label="forcing phase: λ = 0 exactly")
            style.shade_classes(ax2, r.values, lyap_cls)
            tol = (r.settings.get("lyapunov") or {}).get("tol")
            finite = S[np.isfinite(S)]
            lin = max(1e-3, 10 * (tol or 1e-4))
            ax2.set_yscale("symlog", linthresh=lin, linscale=1.5)
            if finite.size:  # every exponent in view, the most negative ones included
                lo, hi = float(finite.min()), float(finite.max())
                ax2.set_ylim(min(-lin, 1.5 * lo), max(lin, 1.5 * hi))
            if tol:
                ax2.axhspan(-tol, tol, color="0.6", alpha=0.3, lw=0, label=f"|λ| ≤ tol = {tol:g}: counted as 0")
            per = {style.SCALED: "nondimensional, per unit τ", style.SI: "1/s"}.get(kind, "per unit time")
            ax2.set_ylabel(f"Lyapunov exponents λ\n({per}; symlog)", fontsize=9)
            ax2.set_xlabel(style.label(r.parameter, kind))
            handles += style.handles_of(ax2)
        else:
            ax.set_xlabel(style.label(r.parameter, kind))
            if has_lyap:
                axes[1, c].set_axis_off()
    if title:
        fig.suptitle(title, fontsize=11)
    leg = style.legend_below(fig, handles, ncol=5, markerscale=3)
    style.fit_legend_below(fig, leg)
    return fig


def plot_bifurcation(results: dict, path, *, coordinate: int = 0, jumps: dict | None = None,
                     show_poincare: bool = False, title: str | None = None, kind: str | None = None,
                     physical: bool = False):
    """plot_bifurcation(results, path, *, coordinate=0, jumps=None, show_poincare=False, title=None,
    kind=None, physical=False) -> path

    ``bifurcation_figure`` saved as PNG or SVG (by the suffix of ``path``); returns the path.
    """
    return _save(bifurcation_figure(results, coordinate=coordinate, jumps=jumps, show_poincare=show_poincare,
                                    title=title, kind=kind, physical=physical), path)


def _phase_axes(result, a1, a2, coordinate, kind, physical):
    names = list(result.state_names)
    i = names.index(coordinate)
    n = len(names)
    traj = result.trajectory
    vname = "v" + coordinate[1:] if coordinate.startswith("x") else f"d{coordinate}/dt"
    m = int(result.settings.get("samples_per_period") or 1)
    keep = 200 * m  # the last 200 periods: the attractor's shape without an opaque blob
    shown = traj[-keep:] if len(traj) > keep else traj
    what = "trajectory, last 200 periods" if len(traj) > keep else "trajectory after the transient"
    a1.plot(shown[:, i], shown[:, n + i], lw=0.25, color="C0", alpha=0.8, rasterized=True, label=what)
    pv = _velocity(result, i)
    px = result.poincare[:, i]
    a1.plot(px, pv, ".", ms=3, color="C3", zorder=3, label="stroboscopic (Poincaré) points, one per period")
    a1.set_title("phase portrait", fontsize=9)
    # Poincaré map: a few distinct points (periodic) get large rings, many get density-aware dots
    distinct = len(np.unique(np.round(np.column_stack([px, pv]) / max(np.ptp(traj[:, i]), 1e-300), 6), axis=0))
    if distinct <= 16:
        a2.plot(px, pv, "o", ms=8, color="C3", mfc="none", label="stroboscopic (Poincaré) points, one per period")
    else:
        mk = style.density_marker(len(px), max(int(np.sqrt(len(px))), 1), width_px=600)
        a2.plot(px, pv, ".", color="C3", mec="none", label="stroboscopic (Poincaré) points, one per period",
                rasterized=True, **mk)
    cls = result.classification
    per = f", period {result.period}" if result.period else ""
    a2.set_title(f"Poincaré map ({cls}{per}, {len(px)} points)", fontsize=9)
    if distinct <= 16:  # zoom out so that a single point is not centred on a degenerate range
        xr = np.ptp(traj[:, i]) or 1.0
        vr = np.ptp(traj[:, n + i]) or 1.0
        a2.set_xlim(px.mean() - 0.3 * xr, px.mean() + 0.3 * xr)
        a2.set_ylim(pv.mean() - 0.3 * vr, pv.mean() + 0.3 * vr)
    for a in (a1, a2):
        a.set_xlabel(style.label(coordinate, kind))
        a.set_ylabel(style.label(vname, kind))
        if physical and kind == style.SCALED:
            style.physical_axis(a, "x", "displacement")
            style.physical_axis(a, "y", "velocity")


def _phase_title(result, kind) -> str:
    s = result.settings
    parts = []
    par = s.get("parameter")  # phase_portrait records the parameter F is the value of
    if par and s.get(par, s.get("F")) is not None:
        parts.append(f"{par} = {s.get(par, s.get('F')):g}")
    om = s.get("omega")
    parts.append(("ω" if kind == style.SI else "Ω") + f" = {om:g}" if om is not None
                 else "forcing frequency not recorded")
    ap = s.get("approach")
    if ap == "forward":
        parts.append("after a forward sweep")
    elif ap == "rest":
        parts.append("from rest")
    if result.lyapunov is not None:
        lam = result.lyapunov.state_exponents
        parts.append(f"λ1 = {lam[0]:.2g}, λ2 = {lam[1]:.2g}" if lam.size > 1 else f"λ1 = {lam[0]:.2g}")
    return ", ".join(parts)


def phase_figure(results, *, coordinate: str | None = None, title: str | None = None, kind: str | None = None,
                 physical: bool = False):
    """phase_figure(results, *, coordinate=None, title=None, kind=None, physical=False) -> Figure

    One row per PhaseResult (a single result or a list; Fig. 6 of the paper is the list at
    F = 100, 300, 7900): the phase portrait (coordinate against its velocity, the stroboscopic
    points in red on it) and the Poincaré map (a point set: periodic, a closed curve:
    quasi-periodic, a cloud: chaotic), of ``coordinate`` (default: the result's first state), with
    ``physical`` Table 1's physical scale (mm, mm/s) opposite the scaled axes. Row titles give F, Ω,
    how the state was reached, the class and λ1, λ2."""
    plt = _plt()
    rs = list(results) if isinstance(results, (list, tuple)) else [results]
    fig, axes = plt.subplots(len(rs), 2, figsize=(10, 3.9 * len(rs) + 0.9), squeeze=False)
    roman = ("i", "ii", "iii", "iv", "v", "vi", "vii", "viii", "ix", "x", "xi", "xii")
    for k, r in enumerate(rs):
        names = list(r.state_names)
        co = coordinate or names[0]
        kind = style.model_kind(r, kind)
        lab = (f"({roman[2 * k]}) ", f"({roman[2 * k + 1]}) ") if len(rs) > 1 and 2 * k + 1 < len(roman) else ("", "")
        _phase_axes(r, axes[k, 0], axes[k, 1], co, kind, physical)
        what = axes[k, 0].get_title()
        axes[k, 0].set_title("")  # the row header goes on the left title instead of the centred one
        axes[k, 0].set_title(_phase_title(r, kind) + "\n" + lab[0] + what, fontsize=9, loc="left", pad=24)
        axes[k, 1].set_title(lab[1] + axes[k, 1].get_title(), fontsize=9, pad=24)
    if title:
        fig.suptitle(title, fontsize=11)
    leg = style.legend_below(fig, style.handles_of(*axes.ravel()), ncol=3)
    style.fit_legend_below(fig, leg)
    return fig


def plot_phase(result, path, *, coordinate: str | None = None, title: str | None = None, kind: str | None = None,
               physical: bool = False):
    """plot_phase(result, path, *, coordinate=None, title=None, kind=None, physical=False) -> path

    ``phase_figure`` of one PhaseResult saved as PNG or SVG; returns the path.
    """
    return _save(phase_figure(result, coordinate=coordinate, title=title, kind=kind, physical=physical), path)


def plot_phase_grid(results, path, *, coordinate: str | None = None, title: str | None = None,
                    kind: str | None = None, physical: bool = False):
    """plot_phase_grid(results, path, *, coordinate=None, title=None, kind=None, physical=False) -> path

    ``phase_figure`` of several PhaseResults (one row each, Fig. 6 layout) saved; returns the path.
    """
    return _save(phase_figure(list(results), coordinate=coordinate, title=title, kind=kind, physical=physical), path)


def _velocity(result, i):
    n = len(result.state_names)
    m = result.settings["samples_per_period"]
    return result.trajectory[m - 1 :: m, n + i]


def lyapunov_figure(result, *, title: str | None = None):
    """lyapunov_figure(result, *, title=None) -> Figure: the running Lyapunov estimates of a
    LyapunovResult against the renormalisation interval (the convergence of the twin-run average),
    with the classification band ±tol shaded."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4))
    h = np.asarray(result.history)
    for j in range(h.shape[1] if h.ndim == 2 else 0):
        ax.plot(np.arange(1, len(h) + 1), h[:, j], lw=0.9, label=f"λ{j + 1} = {result.state_exponents[j]:.3g}")
    ax.axhspan(-result.tol, result.tol, color="0.85", zorder=0, label=f"±tol = {result.tol:g} (classification band)")
    ax.set_xlabel("renormalisation interval (forcing periods)")
    ax.set_ylabel("running estimate of λ (nondimensional)")
    ax.set_title(title or f"Lyapunov spectrum: {result.classification}", fontsize=10)
    ax.legend(fontsize=7, loc="best")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def plot_lyapunov(result, path, *, title: str | None = None):
    """plot_lyapunov(result, path, *, title=None) -> path: ``lyapunov_figure`` saved."""
    return _save(lyapunov_figure(result, title=title), path)


def _unit_text(unit: str | None) -> str:
    if unit is None:
        return ""
    return " (nondimensional)" if unit in ("1", "") else f" ({unit})"


def parameters_changed(result) -> dict:
    """The parameters of a result (``result.parameters``, the values set) that differ from the
    FMU's defaults, in the order given."""
    from pysweep.metadata import parameter_defaults

    defaults = parameter_defaults(result.fmu_path)
    return {k: v for k, v in (result.parameters or {}).items() if defaults.get(k) != v}


def simulation_title(result) -> str:
    """"<model name>: <parameters set away from their defaults> (<interface>)"."""
    from pysweep.metadata import model_info

    name = model_info(result.fmu_path)[2] or result.fmu_path.stem
    changed = ", ".join(f"{k} = {v:.4g}" for k, v in parameters_changed(result).items())
    return f"{name}{': ' + changed if changed else ' (default parameters)'}; {result.fmi_type}"


def simulation_figure(result, *, variables: list[str] | None = None, title: str | None = None):
    """simulation_figure(result, *, variables=None, title=None) -> Figure: one panel per recorded
    variable of a SimulationResult against time, each axis with the unit the FMU declares
    (nondimensional where it declares "1"), titled with the model name and the parameters set
    away from their defaults."""
    from pysweep.metadata import declared_units, model_info

    declared = declared_units(result.fmu_path)
    _, descriptions, _, dimensional, _ = model_info(result.fmu_path)
    plt = _plt()
    names = variables or list(result.values)
    fig, axes = plt.subplots(len(names), 1, sharex=True, figsize=(8, 1.6 * len(names) + 1), squeeze=False)
    for ax, name in zip(axes[:, 0], names):
        ax.plot(result.time, result.values[name], lw=0.7)
        ax.set_ylabel(f"{name}{_unit_text(declared.get(name))}", fontsize=8)
        if descriptions.get(name):
            ax.set_title(descriptions[name], fontsize=7, loc="left")
        ax.grid(alpha=0.3)
    time_unit = "s" if dimensional else ("1" if declared else None)
    axes[-1, 0].set_xlabel(f"time{_unit_text(time_unit)}")
    fig.suptitle(title or simulation_title(result), fontsize=9)
    fig.tight_layout()
    return fig


def plot_simulation(result, path, *, variables: list[str] | None = None, title: str | None = None):
    """plot_simulation(result, path, *, variables=None, title=None) -> path: ``simulation_figure`` saved."""
    return _save(simulation_figure(result, variables=variables, title=title), path, dpi=120)

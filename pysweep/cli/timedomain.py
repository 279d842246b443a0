"""``pysweep bifurcation | jumps | lyapunov | phase``: argument parsing only; the work is done by
pysweep.sweep, pysweep.jumps, pysweep.lyapunov and pysweep.plots.timedomain."""
from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from pysweep.build import build_fmu
from pysweep.cli.common import (
    add_interface_arguments,
    add_model_arguments,
    interface_options,
    nonnegative_float,
    parse_assignments,
    parse_grid,
)
from pysweep.errors import InputError, UnknownNameError
from pysweep.jumps import sweep_jumps
from pysweep.lyapunov import lyapunov_spectrum
from pysweep.plots.timedomain import plot_bifurcation, plot_phase_grid
from pysweep.results import write_dataset
from pysweep.sweep import bifurcation, phase_portrait, sweep, sweeps_to_dataset
from pysweep.system import FMUSystem


def _open_system(args):

    if args.fmu:
        path = args.fmu
    else:

        path = build_fmu(args.model, mo_path=args.mo).path
    params = parse_assignments(args.set)
    return FMUSystem(path, parameters=params, tolerance=args.tolerance, **interface_options(args))


def _check_outputs(args):
    for name in ("out", "figure"):
        p = getattr(args, name, None)
        if p is None:
            continue
        suffix = Path(p).suffix.lower()
        allowed = (".nc", ".zarr") if name == "out" else (".png", ".svg")
        if suffix not in allowed:
            raise InputError(f"--{name} {p!r} has an unknown suffix", value=p,
                             rule=f"--{name} ends in {' or '.join(allowed)}", fix=f"e.g. --{name} result{allowed[0]}")


def _common(p, *, periods=100, spp=16):
    add_model_arguments(p)
    add_interface_arguments(p)
    p.add_argument("--omega", type=float, default=None, help="forcing frequency (default: the FMU's Omega/omega)")
    p.add_argument("--n-transient", type=int, default=300, help="transient periods discarded per point (300)")
    p.add_argument("--t-transient", type=nonnegative_float, default=None, help="transient time (overrides --n-transient)")
    p.add_argument("--n-periods", type=int, default=periods, help=f"recorded periods ({periods})")
    p.add_argument("--samples-per-period", type=int, default=spp, help=f"communication points per period ({spp})")
    p.add_argument("--tolerance", type=float, default=1e-8, help="FMU integrator tolerance (1e-8)")
    p.add_argument("--out", default=None, help="results file: .nc (NetCDF) or .zarr")
    p.add_argument("--figure", default=None, help="figure file: .png or .svg")
    p.add_argument("--json", action="store_true", help="print a machine-readable summary")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def _sweep_args(p):
    p.add_argument("--parameter", default="F", help="the swept parameter (F)")
    p.add_argument("--grid", default="0:500:251", help="start:stop:count (0:500:251)")
    p.add_argument("--direction", default="both", choices=("forward", "backward", "both"))
    p.add_argument("--coordinate", action="append", default=None, help="state whose extrema are recorded (xa)")
    p.add_argument("--lyapunov", action="store_true", help="Lyapunov spectrum at every point")
    p.add_argument("--lyapunov-periods", type=int, default=1000,
                   help="averaging periods per point (1000; 300 calls tori at F = 228-326 chaotic: λ1 ≈ 0.0025 > tol)")
    p.add_argument("--period-check", default="floquet", choices=("floquet", "direct"),
                   help="stroboscopic period: repetition + Floquet check by shooting (floquet), or repetition only")
    p.add_argument("--poincare", action="store_true", help="draw the stroboscopic Poincaré points in the figure")
    p.add_argument("--title", default=None, help="figure title (default: model, parameter, Ω)")


def add_parser(sub) -> None:
    p = sub.add_parser("bifurcation", help="forward/backward sweep: extrema, Poincaré points[, Lyapunov]")
    _common(p)
    _sweep_args(p)
    p.set_defaults(func=cmd_bifurcation)

    p = sub.add_parser("jumps", help="jump and periodicity-change locations along sweeps")
    _common(p)
    _sweep_args(p)
    p.add_argument("--rel-jump", type=float, default=0.2, help="relative amplitude change that is a jump (0.2)")
    p.add_argument("--trend-factor", type=float, default=5.0, help="multiple of the median step change (5)")
    p.set_defaults(func=cmd_jumps)

    p = sub.add_parser("lyapunov", help="Lyapunov spectrum by twin runs at one parameter point")
    _common(p, periods=1000)
    p.add_argument("--approach", default="forward", choices=("forward", "rest"),
                   help="reach F by a forward sweep from rest (default) or start at rest")
    p.add_argument("--dt", type=float, default=None, help="renormalisation interval (one period)")
    p.add_argument("--d0", type=float, default=1e-6, help="relative twin separation (1e-6)")
    p.add_argument("--tol", type=float, default=2e-3, help="classification tolerance (2e-3)")
    p.add_argument("--period", type=float, default=None, help="sampling period of an autonomous system")
    p.set_defaults(func=cmd_lyapunov)

    p = sub.add_parser("phase", help="phase portrait and Poincaré map after the transient")
    _common(p, periods=200, spp=64)
    p.add_argument("--approach", default="forward", choices=("forward", "rest"),
                   help="reach the point by a forward sweep from rest (default) or start at rest")
    p.add_argument("--parameter", default="F", help="the parameter --values sets (F)")
    p.add_argument("--values", default=None,
                   help="comma-separated values of --parameter, one figure row each (e.g. 100,300,7900 for Fig. 6)")
    p.add_argument("--lyapunov", action="store_true", help="classify by the Lyapunov spectrum")
    p.add_argument("--lyapunov-periods", type=int, default=1000, help="averaging periods (1000)")
    p.add_argument("--title", default=None, help="figure title")
    p.set_defaults(func=cmd_phase)


def _emit(args, summary: dict, text: str):
    if args.json:
        print(json.dumps(summary, default=float))
    else:
        print(text)


def _run_sweeps(args):

    _check_outputs(args)
    values = parse_grid(args.grid, "--grid")
    system = _open_system(args)
    lyap = dict(n_periods=args.lyapunov_periods) if args.lyapunov else None
    checkpoint = None
    if args.out:
        p = Path(args.out)
        checkpoint = p.with_name(f"{p.stem}.partial{p.suffix}")
    t0 = time.perf_counter()
    res = bifurcation(system, values, args.parameter, direction=args.direction, omega=args.omega,
                      t_transient=args.t_transient, n_transient=args.n_transient, n_periods=args.n_periods,
                      samples_per_period=args.samples_per_period, coordinates=args.coordinate,
                      period_check=args.period_check, lyapunov=lyap, checkpoint=checkpoint,
                      progress=not args.no_progress)
    return system, res, checkpoint, time.perf_counter() - t0


def _write_sweeps(args, res, checkpoint):
    if not args.out:
        return None

    write_dataset(sweeps_to_dataset(res), args.out)
    if checkpoint is not None:  # the per-direction checkpoints are superseded
        import shutil

        for d in res:
            c = checkpoint.with_name(f"{checkpoint.stem}.{d}{checkpoint.suffix}") if len(res) > 1 else checkpoint
            if c.is_dir():
                shutil.rmtree(c, ignore_errors=True)
            else:
                c.unlink(missing_ok=True)
    return args.out


def _figure_title(args, system, what: str) -> str:
    if getattr(args, "title", None):
        return args.title
    name = system.model_description.modelName
    om = args.omega
    if om is None:
        om = next((system.parameter_value(n) for n in ("Omega", "omega") if n in system.parameter_names), None)
    sets = ", ".join(f"{k} = {v:g}" for k, v in parse_assignments(args.set).items() if k not in ("F", "Omega"))
    return f"{name}: {what}" + (f", Ω = {om:g}" if om is not None else "") + (f" ({sets})" if sets else "")


def cmd_bifurcation(args):

    system, res, cp, wall = _run_sweeps(args)
    jumps = {d: sweep_jumps(r) for d, r in res.items()}
    out = _write_sweeps(args, res, cp)
    if args.figure:

        what = f"bifurcation diagram in {args.parameter}" + (" with Lyapunov spectra" if args.lyapunov else "")
        plot_bifurcation(res, args.figure, jumps=jumps, show_poincare=args.poincare,
                         title=_figure_title(args, system, what))
    summary = {"command": "bifurcation", "parameter": args.parameter, "wall_time": wall, "out": out,
               "figure": args.figure, "fmu": str(system.fmu_path),
               "directions": {d: {"status": r.status, "message": r.message, "n_done": r.n_done,
                                  "n_points": len(r.values), "first_jump": jumps[d].first,
                                  "second_jump": jumps[d].second,
                                  "events": [(e.kind, e.location) for e in jumps[d].jumps],
                                  "classes": None if r.lyapunov_class is None else
                                  {c: int(np.sum(np.asarray(r.lyapunov_class) == c))
                                   for c in ("periodic", "quasi-periodic", "chaotic", "failed")}}
                              for d, r in res.items()}}
    text = "\n".join(f"{d}: {r.status}, {r.n_done}/{len(r.values)} points, jumps at "
                     f"{jumps[d].first}, {jumps[d].second}" for d, r in res.items())
    _emit(args, summary, text + f"\n{wall:.2f} s" + (f"; results in {out}" if out else ""))
    return 0 if all(r.success for r in res.values()) else 1


def cmd_jumps(args):

    system, res, cp, wall = _run_sweeps(args)
    jumps = {d: sweep_jumps(r, rel_jump=args.rel_jump, trend_factor=args.trend_factor) for d, r in res.items()}
    out = _write_sweeps(args, res, cp)
    if args.figure:

        plot_bifurcation(res, args.figure, jumps=jumps, show_poincare=args.poincare,
                         title=_figure_title(args, system, f"jumps in {args.parameter}"))
    summary = {"command": "jumps", "wall_time": wall, "out": out,
               "directions": {d: j.summary() for d, j in jumps.items()}}
    lines = []
    for d, j in jumps.items():
        lines.append(f"{d}: first jump {j.first}, second jump {j.second}")
        lines += [f"  {e.kind:22s} {args.parameter} in ({e.before:g}, {e.after:g}) "
                  f"amplitude {e.amplitude_before:.4g} -> {e.amplitude_after:.4g}" for e in j.jumps]
    _emit(args, summary, "\n".join(lines))
    return 0 if all(r.success for r in res.values()) else 1


def _reach_state(args, system):

    F = system.parameter_value("F") if "F" in system.parameter_names else None
    if args.approach == "forward" and F is not None and F > 0:
        pre = sweep(system, np.linspace(0, F, 51), "F", omega=args.omega, n_transient=args.n_transient,
                    n_periods=1, progress=not args.no_progress)
        if not pre.success:
            raise InputError(f"the approach sweep failed: {pre.message}", value=F)
        system.set_parameters(F=F)
        return pre.transient_state[-1], 0
    return None, args.n_transient


def cmd_lyapunov(args):

    _check_outputs(args)
    if args.figure:
        raise InputError("lyapunov writes no figure", value=args.figure, rule="--figure is for bifurcation/phase",
                         fix="drop --figure (use bifurcation --lyapunov for Figs. 4-5)")
    system = _open_system(args)
    state, ntr = _reach_state(args, system)
    r = lyapunov_spectrum(system, state=state, omega=args.omega, period=args.period,
                          t_transient=args.t_transient if ntr else None, n_transient=ntr,
                          n_periods=args.n_periods, dt=args.dt, d0=args.d0, tol=args.tol,
                          progress=not args.no_progress)
    if args.out:

        write_dataset(r.to_dataset(), args.out)
    summary = dict(r.summary(), command="lyapunov", out=args.out, parameters=system.parameters)
    spread = " ".join(f"{v:.1e}" for v in r.spread)
    text = (f"exponents {np.array2string(r.exponents, precision=5)}\nspread    [{spread}]\n"
            f"class {r.classification} ({r.status}); {r.wall_time:.2f} s")
    _emit(args, summary, text)
    return 0 if r.success else 1


def _parse_values(text: str | None):
    if text is None:
        return None
    try:
        vals = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise InputError(f"--values {text!r} is not a comma-separated list of numbers", value=text,
                         rule="v1,v2,... (e.g. 100,300,7900)", fix="--values 100,300,7900") from None
    if not vals:
        raise InputError("--values is empty", value=text, rule="at least one value", fix="--values 100")
    return vals


def cmd_phase(args):

    _check_outputs(args)
    values = _parse_values(args.values)
    system = _open_system(args)
    if values is None:
        F = system.parameter_value(args.parameter) if args.parameter in system.parameter_names else None
        values = [F]
    elif args.parameter not in system.parameter_names:

        raise UnknownNameError(args.parameter, "parameter", list(system.parameter_names))
    results = []
    for v in values:
        results.append(phase_portrait(system, v, args.omega, parameter=args.parameter, approach=args.approach,
                                      n_transient=args.n_transient, n_periods=args.n_periods,
                                      samples_per_period=args.samples_per_period,
                                      lyapunov={"n_periods": args.lyapunov_periods} if args.lyapunov else None))
    outs = []
    if args.out:

        p = Path(args.out)
        for v, r in zip(values, results):
            target = p if len(values) == 1 else p.with_name(f"{p.stem}.{args.parameter}={v:g}{p.suffix}")
            outs.append(str(write_dataset(r.to_dataset(), target)))
    if args.figure:

        what = "phase portraits and Poincaré maps" + (" after a forward sweep" if args.approach == "forward" else "")
        plot_phase_grid(results, args.figure, title=_figure_title(args, system, what))
    items = [{args.parameter: v, "classification": r.classification, "stroboscopic_period": r.period,
              "floquet_multiplier": None if not np.isfinite(r.multiplier) else float(r.multiplier),
              "exponents": None if r.lyapunov is None else [float(x) for x in r.lyapunov.exponents],
              "status": r.status, "message": r.message} for v, r in zip(values, results)]
    summary = {"command": "phase", "out": outs or None, "figure": args.figure, "points": items}
    if len(items) == 1:  # the single-point form of earlier versions
        summary.update({k: items[0][k] for k in ("classification", "stroboscopic_period", "exponents", "status")})
    text = "\n".join(f"{args.parameter} = {v:g}: {r.classification}; stroboscopic period {r.period}"
                     for v, r in zip(values, results))
    _emit(args, summary, text)
    return 0 if all(r.success for r in results) else 1

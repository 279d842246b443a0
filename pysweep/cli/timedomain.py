"""``pysweep bifurcation | jumps | lyapunov | phase``: argument parsing only; the work is done by
pysweep.timedomain.sweep, pysweep.timedomain.jumps, pysweep.timedomain.lyapunov and pysweep.plots.timedomain."""
from __future__ import annotations

import math
import shutil
import time
from pathlib import Path

from pysweep.cli.budget import add_budget_argument, check_budget, samples_bytes, sweep_bytes
from pysweep.cli.common import (
    add_fmi_arguments,
    add_lyapunov_method_argument,
    add_model_arguments,
    add_output_arguments,
    add_transient_rtol_argument,
    check_outputs,
    emit,
    fmt,
    forcing_frequency,
    interval,
    nonnegative_float,
    nonnegative_int,
    open_the_system,
    paper_model,
    parse_assignments,
    parse_grid,
    physical_axes,
    positive_float,
    positive_int,
    show_progress,
)
from pysweep.errors import InputError, UnknownNameError

# the analyses are imported by the commands, after their arguments are checked


def _common(p, command: str, *, periods: int = 100, spp: int = 16) -> None:
    add_model_arguments(p)
    add_fmi_arguments(p)
    p.add_argument("--n-transient", type=nonnegative_int, default=300,
                   help="transient periods discarded per point (default 300)")
    p.add_argument("--t-transient", type=nonnegative_float, default=None,
                   help="transient time, rounded up to whole periods (overrides --n-transient)")
    add_transient_rtol_argument(p)
    p.add_argument("--n-periods", type=positive_int, default=periods, help=f"recorded periods (default {periods})")
    p.add_argument("--samples-per-period", type=positive_int, default=spp,
                   help=f"communication points per forcing period (default {spp})")
    add_output_arguments(p, command)
    add_budget_argument(p)


def _grid_arguments(p, *, default_F: str | None) -> None:
    what = "the values" if default_F is None else "the grid"
    p.add_argument("--F", default=None, metavar="GRID",
                   help=f"{what} of F: start:stop:count or v1,v2,..."
                   + (f" (default {default_F})" if default_F else " (default: one point at the FMU's or --set F)"))
    p.add_argument("--Omega", default=None, metavar="GRID", help=f"{what} of Omega instead of F: start:stop:count or v1,v2,... (Omega > 0)")
    p.add_argument("--vary", default=None, metavar="NAME=GRID",
                   help=f"{what} of another parameter instead, e.g. --vary krnl2=1e-8:3e-8:21")


def _sweep_args(p) -> None:
    _grid_arguments(p, default_F="0:500:251")
    p.add_argument("--direction", default="both", choices=("forward", "backward", "both"),
                   help="sweep direction; both: the backward sweep starts where the forward one ends (default)")
    p.add_argument("--coordinate", action="append", default=None,
                   help="state whose extrema are recorded (default xa or the first state; repeatable)")
    p.add_argument("--lyapunov", action="store_true", help="Lyapunov spectrum at every point")
    p.add_argument("--lyapunov-periods", type=positive_int, default=1000,
                   help="averaging periods per point (default 1000; 300 calls tori at F = 228-326 chaotic)")
    add_lyapunov_method_argument(p)
    p.add_argument("--workers", type=positive_int, default=1,
                   help="local worker processes for the points' Lyapunov spectra (default 1)")
    p.add_argument("--period-check", default="floquet", choices=("floquet", "direct"),
                   help="stroboscopic period: repetition + Floquet check by shooting (floquet, default), "
                   "or repetition only (direct)")
    p.add_argument("--poincare", action="store_true", help="draw the stroboscopic Poincaré points in the figure")
    p.add_argument("--title", default=None, help="figure title (default: model, parameter, Ω)")


def add_parser(sub) -> None:
    p = sub.add_parser("bifurcation", help="forward/backward sweep: extrema, Poincaré points[, Lyapunov]")
    _common(p, "bifurcation")
    _sweep_args(p)
    p.set_defaults(func=cmd_bifurcation)

    p = sub.add_parser("jumps", help="jump and periodicity-change locations along sweeps")
    _common(p, "jumps")
    _sweep_args(p)
    p.add_argument("--rel-jump", type=positive_float, default=0.2,
                   help="relative amplitude change that is a jump (default 0.2)")
    p.add_argument("--trend-factor", type=positive_float, default=5.0,
                   help="multiple of the median step change that is a jump (default 5)")
    p.add_argument("--refine-tolerance", type=nonnegative_float, default=None, metavar="WIDTH",
                   help="bracket width each event is located to by bisection with state hand-off "
                   "(default: grid step/16, for F at most 0.5; 0: the grid step only)")
    p.set_defaults(func=cmd_jumps)

    p = sub.add_parser("lyapunov", help="Lyapunov spectrum by twin runs at one parameter point")
    _common(p, "lyapunov", periods=1000)
    p.add_argument("--max-periods", type=positive_int, default=None,
                   help="averaging budget: while the class is undecided by the exponents' uncertainty the run goes "
                   "on (doubling) up to this many periods (default max(--n-periods, 8000); = --n-periods: never)")
    p.add_argument("--approach", default="forward", choices=("forward", "rest"),
                   help="reach F by a forward sweep from rest (default) or start at rest")
    p.add_argument("--dt", type=positive_float, default=None, help="renormalisation interval (default one period)")
    p.add_argument("--d0", type=positive_float, default=None,
                   help="relative twin separation (default 100 x --tolerance: 1e-6)")
    p.add_argument("--tol", type=positive_float, default=2e-3, help="classification tolerance on λ1 (default 2e-3)")
    p.add_argument("--period", type=positive_float, default=None,
                   help="sampling period of an autonomous system: required for one (e.g. its cycle's return time); "
                   "a forced one uses 2π/Ω")
    p.set_defaults(func=cmd_lyapunov)

    p = sub.add_parser("phase", help="phase portrait and Poincaré map after the transient")
    _common(p, "phase", periods=200, spp=64)
    _grid_arguments(p, default_F=None)
    p.add_argument("--approach", default="forward", choices=("forward", "rest"),
                   help="reach the point by a forward sweep from rest (default) or start at rest")
    p.add_argument("--lyapunov", action="store_true", help="classify by the Lyapunov spectrum")
    p.add_argument("--lyapunov-periods", type=positive_int, default=1000, help="averaging periods (default 1000)")
    p.add_argument("--title", default=None, help="figure title")
    p.set_defaults(func=cmd_phase)


# ------------------------------------------------------------------------------ helpers
def _swept(args, *, required: bool):
    """(parameter, values) of --F / --Omega / --vary (one of them), or (None, None)."""
    given = [(n, getattr(args, n)) for n in ("F", "Omega") if getattr(args, n, None) is not None]
    if getattr(args, "vary", None) is not None:
        name, sep, grid = args.vary.partition("=")
        if not sep or not name.strip():
            raise InputError(f"--vary {args.vary!r} is not NAME=GRID", value=args.vary,
                             rule="--vary NAME=start:stop:count or NAME=v1,v2,...", fix="e.g. --vary krnl2=1e-8:3e-8:21")
        given.append((name.strip(), grid))
    if len(given) > 1:
        raise InputError(f"{len(given)} swept variables ({', '.join(n for n, _ in given)})", value=given,
                         rule="one of --F, --Omega, --vary per run", fix="keep one; set the others with --set")
    if not given:
        if not required:
            return None, None
        given = [("F", "0:500:251")]
    name, text = given[0]
    label = f"--{name}" if name in ("F", "Omega") else f"--vary {name}="
    sets = parse_assignments(args.set)
    if name in sets:
        raise InputError(f"--set {name}={fmt(sets[name])} beside the swept {label.rstrip('=')}", value=sets[name],
                         rule="a swept parameter takes its values from its grid, not from --set",
                         fix=f"drop --set {name}=... (or sweep another parameter)")
    return name, parse_grid(text, label, positive=name == "Omega")  # the model's own frequency: _prepare


def _open_system(args):
    """The FMU, or the composed system of --ssp, with its forcing frequency: declared by the model
    or --forcing-frequency; a model that declares none runs only where a period is given
    (``lyapunov --period``), else one line names the flag."""
    system = open_the_system(args)
    if system.omega_name is None and not hasattr(args, "period"):  # lyapunov: --period, or its own message
        forcing_frequency(args, None, system.parameter_names)  # raises: the flag is missing
    return system


def _omega(system, swept: str | None):
    """The forcing frequency, resolved (so that it is in the settings), unless it is swept."""
    name = system.omega_name
    if name is None or name == swept:
        return None
    value = system.parameter_value(name)
    if not (math.isfinite(value) and value > 0):
        raise InputError(f"{name} = {value!r} is not > 0", value=value, rule=f"{name} > 0 (T = 2π/{name})",
                         fix=f"--set {name}=1.6903")
    return value


def _figure_title(args, system, what: str, omega, swept: str | None = None) -> str:
    """"<model>: <what>, F = .., Ω = .. (<other parameters set>)": the forcing that is not swept,
    then every other --set."""
    if getattr(args, "title", None):
        return args.title
    amplitude = system.amplitude_name or ("F" if "F" in system.parameter_names else None)
    frequency = "Ω" if system.omega_name in (None, "Omega") else system.omega_name
    forcing = ([f"{amplitude} = {fmt(system.parameter_value(amplitude))}"]
               if amplitude is not None and swept != amplitude else [])
    forcing += [f"{frequency} = {fmt(omega)}"] if omega is not None else []
    sets = ", ".join(f"{k} = {fmt(v)}" for k, v in parse_assignments(args.set).items()
                     if k not in ("F", "Omega", amplitude, system.omega_name, swept))
    return (f"{system.info.model_name}: {what}" + "".join(f", {f}" for f in forcing)
            + (f" ({sets})" if sets else ""))


def _prepare(args, *, required_grid: bool):
    """Everything checked before any computation: outputs, numbers, grid, FMU, names."""
    check_outputs(args)
    parse_assignments(args.set)
    parameter, values = _swept(args, required=required_grid)
    _check_size(args, values, n_states=1)  # before the FMU: a lower bound
    system = _open_system(args)
    parameter = _declared_axis(system, parameter)
    if parameter is not None and parameter not in system.parameter_names:
        raise UnknownNameError(parameter, "parameter", list(system.parameter_names))
    if parameter is not None and parameter == system.omega_name and values is not None and not (values > 0).all():
        raise InputError(f"the grid of the forcing frequency {parameter} has values <= 0", value=values.tolist(),
                         rule=f"{parameter} > 0 (the forcing period is 2 pi/{parameter})", fix=f"e.g. --vary {parameter}=1.4:2:61")
    omega = _omega(system, parameter)
    _check_size(args, values, n_states=len(system.state_names), omega=omega)
    return system, parameter, values, omega


def _declared_axis(system, parameter: str | None) -> str | None:
    """--F and --Omega name the forcing amplitude and frequency, as on ``chart`` and ``stability``:
    an FMU without a parameter called F (Omega) sweeps the one it declares as such."""
    declared = {"F": system.amplitude_name, "Omega": system.omega_name}.get(parameter)
    if parameter in ("F", "Omega") and parameter not in system.parameter_names and declared is not None:
        return declared
    return parameter


def _check_size(args, values, *, n_states: int, omega=None) -> None:
    """--budget against what the command keeps: the sweeps' records, the phase portraits' samples,
    the Lyapunov history."""
    n_values = 1 if values is None else len(values)
    if args.command in ("bifurcation", "jumps"):
        directions = 2 if args.direction == "both" else 1
        size = sweep_bytes(n_values, directions, args.n_periods, args.samples_per_period, n_states)
        what = f"{'the sweeps' if directions == 2 else 'the sweep'} of {n_values} points"
    elif args.command == "phase":
        size = samples_bytes(n_values * args.n_periods * args.samples_per_period * 2, n_states)
        what = f"{n_values} phase portraits"
    else:  # lyapunov: the running estimate at every renormalisation interval, up to the budget
        period = args.period or (2 * math.pi / omega if omega else None)
        per_period = period / args.dt if args.dt and period else 1.0
        budget = max(args.n_periods, args.max_periods or 8000)
        size = samples_bytes(budget * max(1.0, per_period), n_states)
        what = "the Lyapunov spectrum"
    check_budget(args, size, what)


def _run_sweeps(args):
    system, parameter, values, omega = _prepare(args, required_grid=True)
    from pysweep.timedomain.sweep import bifurcation

    lyap = dict(n_periods=args.lyapunov_periods, method=args.lyapunov_method) if args.lyapunov else None
    p = Path(args.out)
    checkpoint = p.with_name(f"{p.stem}.partial{p.suffix}")
    t0 = time.perf_counter()
    res = bifurcation(system, values, parameter, direction=args.direction, omega=omega,
                      t_transient=args.t_transient, n_transient=args.n_transient,
                      transient_rtol=args.transient_rtol, n_periods=args.n_periods,
                      samples_per_period=args.samples_per_period, coordinates=args.coordinate,
                      period_check=args.period_check, lyapunov=lyap, checkpoint=checkpoint,
                      progress=show_progress(args), workers=args.workers)
    return system, parameter, omega, res, checkpoint, time.perf_counter() - t0


def _write_sweeps(args, res, checkpoint) -> str:
    from pysweep.results import write_dataset
    from pysweep.timedomain.sweep import sweeps_to_dataset

    out = str(write_dataset(sweeps_to_dataset(res), args.out))
    for d in res:  # the per-direction checkpoints are superseded
        c = checkpoint.with_name(f"{checkpoint.stem}.{d}{checkpoint.suffix}") if len(res) > 1 else checkpoint
        if c.is_dir():
            shutil.rmtree(c, ignore_errors=True)
        else:
            c.unlink(missing_ok=True)
    return out


def _period_text(k) -> str:
    """The stroboscopic period in words (0 means no period was found)."""
    if not k:
        return "not periodic (its Poincaré points do not repeat)"
    return "period-1 orbit (repeats every forcing period)" if k == 1 else f"period-{k} orbit (repeats every {k} forcing periods)"


def _paths_text(*paths) -> str:
    return "\n".join(str(p) for p in paths if p)


# ------------------------------------------------------------------------------ commands
def cmd_bifurcation(args):
    system, parameter, omega, res, cp, wall = _run_sweeps(args)
    import numpy as np

    from pysweep.plots.timedomain import plot_bifurcation
    from pysweep.timedomain.jumps import sweep_jumps

    jumps = {d: sweep_jumps(r) for d, r in res.items()}
    out = _write_sweeps(args, res, cp)
    what = f"bifurcation diagram in {parameter}" + (" with Lyapunov spectra" if args.lyapunov else "")
    fig = str(plot_bifurcation(res, args.figure, jumps=jumps, show_poincare=args.poincare,
                               title=_figure_title(args, system, what, omega, parameter), physical=physical_axes(args)))
    summary = {"command": "bifurcation", "parameter": parameter, "Omega": omega, "wall_time": round(wall, 2),
               "out": out, "figure": fig, "fmu": str(system.fmu_path),
               "directions": {d: {"status": r.status, "message": r.message, "n_done": r.n_done,
                                  "n_points": len(r.values), "first_jump": jumps[d].first,
                                  "second_jump": jumps[d].second,
                                  "events": [(e.kind, e.location) for e in jumps[d].jumps],
                                  "classes": None if r.lyapunov_class is None else
                                  {**{c: int(np.sum(np.asarray(r.lyapunov_class) == c))
                                      for c in ("periodic", "quasi-periodic", "chaotic", "failed")},
                                   "undecided": int(np.sum(np.char.startswith(np.asarray(r.lyapunov_class, str),
                                                                              "undecided")))}}
                              for d, r in res.items()}}
    text = "\n".join(f"{d}: {r.status}, {r.n_done}/{len(r.values)} points, jumps at {parameter} = "
                     f"{fmt(jumps[d].first)}, {fmt(jumps[d].second)}" for d, r in res.items())
    emit(args, summary, f"{text}\n{fmt(wall, 3)} s\n{_paths_text(out, fig)}")
    return 0 if all(r.success for r in res.values()) else 1


def cmd_jumps(args):
    system, parameter, omega, res, cp, wall = _run_sweeps(args)
    from pysweep.app.defaults import refine_tolerance_cap
    from pysweep.charts.refine import refine_jumps
    from pysweep.plots.timedomain import plot_bifurcation
    from pysweep.timedomain.jumps import sweep_jumps

    if args.refine_tolerance == 0:
        jumps = {d: sweep_jumps(r, rel_jump=args.rel_jump, trend_factor=args.trend_factor) for d, r in res.items()}
    else:
        cap = refine_tolerance_cap(parameter)  # the paper's F: at most 0.5 (the application's default)
        jumps = {d: refine_jumps(system, r, tolerance=args.refine_tolerance, tolerance_cap=cap, rel_jump=args.rel_jump,
                                 trend_factor=args.trend_factor) for d, r in res.items()}
    out = _write_sweeps(args, res, cp)
    fig = str(plot_bifurcation(res, args.figure, jumps=jumps, show_poincare=args.poincare,
                               title=_figure_title(args, system, f"jumps in {parameter}", omega, parameter),
                               physical=physical_axes(args)))
    summary = {"command": "jumps", "parameter": parameter, "Omega": omega, "wall_time": round(wall, 2),
               "out": out, "figure": fig, "directions": {d: j.summary() for d, j in jumps.items()}}
    lines = []
    for d, j in jumps.items():
        lines.append(f"{d}: first jump {fmt(j.first)}, second jump {fmt(j.second)}")
        lines += [f"  {e.kind:22s} {parameter} in {interval(e.before, e.after)} "
                  f"amplitude {fmt(e.amplitude_before)} -> {fmt(e.amplitude_after)}" for e in j.jumps]
    emit(args, summary, "\n".join(lines) + f"\n{_paths_text(out, fig)}")
    return 0 if all(r.success for r in res.values()) else 1


def _reach_state(args, system, omega):
    import numpy as np

    from pysweep.timedomain.sweep import sweep

    F = system.parameter_value("F") if "F" in system.parameter_names else None
    if args.approach == "forward" and F is not None and F > 0:
        pre = sweep(system, np.linspace(0, F, 51), "F", omega=omega, n_transient=args.n_transient,
                    transient_rtol=args.transient_rtol, n_periods=1, progress=show_progress(args))
        if not pre.success:
            raise InputError(f"the approach sweep failed: {pre.message}", value=F)
        system.set_parameters(F=F)
        return pre.transient_state[-1], 0
    return None, args.n_transient


def cmd_lyapunov(args):
    system, _, _, omega = _prepare(args, required_grid=False)
    from pysweep.plots.timedomain import plot_lyapunov
    from pysweep.results import Status, write_dataset
    from pysweep.timedomain.lyapunov import lyapunov_spectrum

    if args.period is not None:
        omega = None
    if omega is None and args.period is None and args.dt is None:
        raise InputError("the FMU has no forcing frequency and no --period was given", value=None,
                         rule="an autonomous system's spectrum needs its sampling period (e.g. the return time of "
                         "its cycle); there is no default", fix="--period T (e.g. --period 1), or "
                         "--forcing-frequency NAME for a forced FMU")
    if args.max_periods is not None and args.max_periods < args.n_periods:
        raise InputError(f"--max-periods {args.max_periods} is below --n-periods {args.n_periods}",
                         value=args.max_periods, rule="the averaging budget is at least the averaging length",
                         fix=f"--max-periods {args.n_periods} (never lengthen) or more")
    state, ntr = _reach_state(args, system, omega)
    r = lyapunov_spectrum(system, state=state, omega=omega, period=args.period,
                          t_transient=args.t_transient if ntr else None, n_transient=ntr,
                          n_periods=args.n_periods, max_periods=args.max_periods, dt=args.dt, d0=args.d0,
                          tol=args.tol, progress=show_progress(args))
    decided = r.status == Status.OK
    out = str(write_dataset(r.to_dataset(), args.out))
    what = f"Lyapunov spectrum: {r.classification}" if decided else f"Lyapunov spectrum: not converged ({r.classification})"
    fig = str(plot_lyapunov(r, args.figure, title=_figure_title(args, system, what, omega)))
    summary = dict(r.summary(), command="lyapunov", Omega=omega, out=out, figure=fig, parameters=system.parameters,
                   approach=args.approach, approach_transient_rtol=args.transient_rtol if ntr == 0 else None,
                   interface=system.interface, interface_reason=system.interface_reason,
                   converged=decided, d0=r.settings.get("d0"), max_periods=r.settings.get("max_periods"))
    unc = r.uncertainty if r.uncertainty is not None else r.spread
    spectrum = ", ".join(f"{fmt(v, 3)} ± {fmt(u, 2)}" for v, u in zip(r.exponents, unc))
    parts = "; ".join(f"{k} {fmt(float(max(v)), 2)}" for k, v in r.uncertainty_parts.items())
    averaged = f"{fmt(r.settings.get('n_periods_averaged'), 6)} periods averaged (budget {r.settings.get('max_periods')})"
    if decided:
        verdict = f"class {r.classification}; {averaged}"
    elif r.success:  # undecided after the budget: no class is printed
        verdict = f"not converged: {r.classification} ({r.status}); {averaged}; {r.message}"
    else:
        verdict = f"failed ({r.status}): {r.message}"
    text = (f"exponents [{spectrum}]\nuncertainty (95 %, largest part of each kind): {parts}\n"
            f"{verdict}; {fmt(r.wall_time, 3)} s\n"
            f"interface {system.interface} ({system.interface_reason})\n{_paths_text(out, fig)}")
    emit(args, summary, text)
    return 0 if decided else 1


def cmd_phase(args):
    system, parameter, values, omega = _prepare(args, required_grid=False)
    from pysweep.plots.timedomain import plot_phase_grid
    from pysweep.results import write_dataset
    from pysweep.timedomain.sweep import phase_portrait

    if parameter is None:
        parameter = "F" if "F" in system.parameter_names else None
        values = [system.parameter_value(parameter) if parameter else None]
    results = []
    for v in values:
        # a frequency is phase_portrait's omega (its approach sweeps the amplitude F, not Ω from 0)
        at = dict(F=None, omega=v, parameter="F") if parameter == system.omega_name else \
            dict(F=v, omega=omega, parameter=parameter or "F")
        results.append(phase_portrait(system, **at, approach=args.approach, n_transient=args.n_transient,
                                      transient_rtol=args.transient_rtol, n_periods=args.n_periods,
                                      samples_per_period=args.samples_per_period,
                                      lyapunov={"n_periods": args.lyapunov_periods} if args.lyapunov else None))
    p = Path(args.out)
    outs = []
    for v, r in zip(values, results):
        target = p if len(values) == 1 else p.with_name(f"{p.stem}.{parameter}={fmt(v, 6)}{p.suffix}")
        outs.append(str(write_dataset(r.to_dataset(), target)))
    what = "phase portraits and Poincaré maps" + (" after a forward sweep" if args.approach == "forward" else "")
    fig = str(plot_phase_grid(results, args.figure, title=_figure_title(args, system, what, omega, parameter),
                              coordinate="xa" if paper_model(args) else None, physical=physical_axes(args)))
    items = [{parameter: v, "classification": r.classification, "stroboscopic_period": r.period,
              "floquet_multiplier": r.multiplier,
              "exponents": None if r.lyapunov is None else list(r.lyapunov.exponents),
              "status": r.status, "message": r.message} for v, r in zip(values, results)]
    summary = {"command": "phase", "parameter": parameter, "Omega": omega, "out": outs, "figure": fig, "points": items}
    if len(items) == 1:  # the single-point form
        summary.update({k: items[0][k] for k in ("classification", "stroboscopic_period", "exponents", "status")})
    text = "\n".join(f"{parameter} = {fmt(v)}: {r.classification}; {_period_text(r.period)}" for v, r in zip(values, results))
    emit(args, summary, f"{text}\n{_paths_text(*outs, fig)}")
    return 0 if all(r.success for r in results) else 1

"""``pysweep frf`` and ``pysweep stability``: harmonic balance frequency response (Fig. 2) and the
F–Ω stability chart (Fig. 3). Argument parsing only; the work is in ``pysweep.hbm``."""
from __future__ import annotations

from pathlib import Path

from pysweep.cli.budget import add_budget_argument, check_budget, stability_chart_bytes, sweep_bytes
from pysweep.cli.common import (
    add_forcing_frequency_argument,
    add_model_arguments,
    add_output_arguments,
    add_ssp_argument,
    add_transient_rtol_argument,
    check_outputs,
    emit,
    fmt,
    fmu_path,
    forcing_frequency,
    model_name,
    nonnegative_int,
    paper_model,
    parse_assignments,
    parse_grid,
    physical_axes,
    positive_int,
    show_progress,
)
from pysweep.errors import InputError

# the harmonic balance and its plots are imported by the commands, after their arguments are checked

DEFAULT_F = 100.0


def _harmonics(text):
    if text == "auto":
        return text
    try:
        h = int(text)
    except ValueError:
        h = 0
    if not 1 <= h <= 50:
        import argparse

        raise argparse.ArgumentTypeError(f"{text!r} is not 'auto' or a whole number of harmonics in 1..50")
    return h


def add_parser(sub) -> None:
    p = sub.add_parser("frf", help="HBM frequency response with stability, over a time-domain FMU sweep")
    add_model_arguments(p, fmu=False)
    p.add_argument("--fmu", default=None,
                   help="an FMU with Model Exchange: the harmonic balance runs on its derivatives and the "
                   "time-domain sweeps on the FMU (default: the equations generated from --model/--mo)")
    add_ssp_argument(p)
    add_forcing_frequency_argument(p)
    p.add_argument("--Omega", default="0.5:2.5:81", metavar="GRID",
                   help="Ω range start:stop:count; count = time-domain sweep points (default 0.5:2.5:81, "
                   "both resonances of Fig. 2); F is set by --set F=... (default 100)")
    p.add_argument("--n-harmonics", type=_harmonics, default="auto",
                   help="H, or 'auto' (convergence check over 1,3,5,7,9; default)")
    p.add_argument("--compare-h1", action="store_true", help="also draw the paper's H = 1")
    p.add_argument("--state", default=None, help="plotted state (default xa, the hand-arm system)")
    p.add_argument("--stability", default="monodromy", choices=["monodromy", "hill", "both", "none"],
                   help="Floquet multipliers by the monodromy matrix (default), Hill's method, both, or none")
    p.add_argument("--no-sweep", action="store_true", help="skip the time-domain FMU sweep overlay")
    p.add_argument("--n-transient", type=nonnegative_int, default=300,
                   help="transient periods per time-domain sweep point (default 300)")
    add_transient_rtol_argument(p)
    p.add_argument("--n-periods", type=positive_int, default=20,
                   help="recorded periods per time-domain sweep point (default 20)")
    add_output_arguments(p, "frf")
    add_budget_argument(p)
    p.set_defaults(func=run_frf)

    s = sub.add_parser("stability", help="F–Ω chart of the dominant Floquet multiplier (HBM)")
    add_model_arguments(s, fmu=False)
    s.add_argument("--fmu", default=None,
                   help="an FMU with Model Exchange: the chart is computed from its derivatives (slow: one "
                   "point at a time) instead of the equations generated from --model/--mo")
    add_ssp_argument(s)
    add_forcing_frequency_argument(s)
    s.add_argument("--F", default="0:500:1000", metavar="GRID", help="F grid start:stop:count (default 0:500:1000)")
    s.add_argument("--Omega", default="1.4:2.0:500", metavar="GRID", help="Ω grid start:stop:count (default 1.4:2.0:500; Ω > 0)")
    s.add_argument("--n-harmonics", type=positive_int, default=1, help="H (default 1, the paper's)")
    s.add_argument("--n-steps", type=positive_int, default=48, help="RK4 steps per period of the monodromy (default 48)")
    s.add_argument("--stability", default="monodromy", choices=["monodromy", "hill"],
                   help="Floquet multipliers by the monodromy matrix (default, the paper's) or Hill's "
                   "method (consistent with the HBM's folds; misses the Neimark-Sacker loss at H = 1)")
    s.add_argument("--threads", type=positive_int, default=None,
                   help="threads of the compiled batch loops (default: one per CPU; the chart does not depend on it)")
    s.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="a Dask scheduler address (tcp://host:port): the Ω columns in blocks there (the same chart)")
    add_output_arguments(s, "stability")
    add_budget_argument(s)
    s.set_defaults(func=run_stability)


def _functions(args):
    # --fmu: the harmonic balance runs on that FMU's Model Exchange interface (checked: exit 2);
    # --ssp: on the composed system's derivatives (pysweep.equations.composedfunctions)
    from pysweep.equations.modelfunctions import ModelFunctions, fmu_functions

    if getattr(args, "ssp", None) is not None:
        from pysweep.equations.composedfunctions import composed_functions

        return composed_functions(args.ssp)
    if args.fmu is not None:
        return fmu_functions(args.fmu)
    return ModelFunctions.from_name(model_name(args), args.mo)


def _resolved(mf, sets: dict, axes: tuple) -> dict:
    """Every settable parameter's value (the model's default unless --set), the axes left out."""
    out = {n: float(mf.defaults[n]) for n in getattr(mf, "settable_names", ()) if n in mf.defaults and n not in axes}
    out.update({k: v for k, v in sets.items() if k not in axes})
    return out


def _frequency(args, mf, sets: dict) -> str:
    """The forcing frequency (--forcing-frequency or the model's declaration): the axis --Omega
    gives, so never also a --set."""
    name = forcing_frequency(args, getattr(mf, "forcing_frequency", None), mf.parameter_names)
    if name in sets:
        raise InputError(f"--set {name}={fmt(sets[name])} but {name} is the axis --Omega gives", value=sets[name],
                         rule="the forcing frequency takes its values from --Omega", fix=f"drop --set {name}=...")
    return name


def _fmu_for_provenance(args):
    # the HBM works on the model's equations; the FMU built from the same model identifies them
    return fmu_path(args)


def _frf_amplitude(args, mf, sets) -> float:
    """The forcing amplitude of the response: --set F=... or --set NAME=... of the model's declared
    amplitude; else the paper's F = 100 on its own models, a user's model its own value."""
    name = mf.forcing_amplitude
    if "F" in sets or (name is not None and name in sets):
        return float(sets["F"] if "F" in sets else sets[name])
    if paper_model(args) or name is None:
        return DEFAULT_F
    return float(mf.defaults.get(name, DEFAULT_F))


def run_frf(args) -> int:
    check_outputs(args)
    sets = parse_assignments(args.set)
    grid = parse_grid(args.Omega, "--Omega", positive=True)
    if "Omega" in sets:
        raise InputError(f"--set Omega={fmt(sets['Omega'])} but Omega is the swept axis", value=sets["Omega"],
                         rule="the frequency response sweeps Omega over --Omega", fix="drop --set Omega=...")
    if not args.no_sweep:
        check_budget(args, sweep_bytes(len(grid), 2, args.n_periods, 16, 1), "the time-domain sweeps")
    import numpy as np

    from pysweep.hbm.frf import frf_analysis
    from pysweep.metadata import describe
    from pysweep.plots.hbm import plot_frf
    from pysweep.plots.style import fmu_kind
    from pysweep.results import write_dataset
    from pysweep.timedomain.sweep import sweeps_to_dataset

    fmu = _fmu_for_provenance(args)  # first: a bad --fmu is refused (check_fmu) before anything is built
    mf = _functions(args)
    frequency = _frequency(args, mf, sets)
    F = _frf_amplitude(args, mf, sets)
    params = _resolved(mf, sets, ("F", "Omega", frequency, mf.forcing_amplitude))
    res = frf_analysis(mf, F=F, omega_grid=grid, parameters=params, n_harmonics=args.n_harmonics, forcing_frequency=frequency,
                       compare_h1=args.compare_h1, state=args.state, stability=args.stability, fmu=str(fmu),
                       model=model_name(args), sweep=not args.no_sweep, n_transient=args.n_transient,
                       transient_rtol=args.transient_rtol,
                       n_periods=args.n_periods, progress=show_progress(args))
    branches, sweeps, check = list(res.branches), res.sweeps, res.harmonics_check
    info = {}
    if check is not None:
        info["harmonics_check"] = {"chosen": check.n_harmonics, "message": check.message,
                                   "amplitude_change": check.amplitude_change, "multiplier_change": check.multiplier_change}
    ds = branches[0].to_dataset()
    ds.attrs["F"] = F
    out = str(write_dataset(describe(ds, fmu), args.out))
    failed = []
    if sweeps:
        p = Path(args.out)
        sw_path = p.with_name(p.stem + ".sweeps" + p.suffix)
        info["sweeps_output"] = str(write_dataset(sweeps_to_dataset(sweeps), sw_path))
        info["sweep_points"] = int(len(grid))
        info["sweeps_not_period1"] = {d: int(np.sum(r.period[r.done] != 1)) for d, r in sweeps.items()}
        info["sweeps"] = {d: {"status": r.status, "n_done": r.n_done, "message": r.message} for d, r in sweeps.items()}
        info["sweeps_status"] = {d: r.status for d, r in sweeps.items()}
        failed = [f"{d} sweep {r.status} ({r.n_done}/{len(r.values)} points)" for d, r in sweeps.items() if not r.success]
    fig = str(plot_frf(branches, args.figure, sweeps=sweeps, kind=fmu_kind(fmu), physical=physical_axes(args)))
    summary = dict(branches[0].summary(), command="frf", F=F, out=out, figure=fig, **info,
                   analysis_status=res.status, analysis_message=res.message)
    b = branches[0]
    amp = mf.forcing_amplitude or "F"
    lines = [f"{amp} = {fmt(F)}, H = {b.n_harmonics}: {len(b.values)} points over Ω {fmt(grid.min())} to {fmt(grid.max())}, "
             f"max amplitude {fmt(np.max(b.amplitude))}, {len(b.folds)} folds; {b.message}"]
    if not res.success and not failed:
        failed.append(res.message)
    lines += failed + [p for p in (out, info.get("sweeps_output"), fig) if p]
    emit(args, summary, "\n".join(lines))
    return 0 if b.success and res.success and not failed else 1


def run_stability(args) -> int:
    check_outputs(args)
    sets = parse_assignments(args.set)
    F = parse_grid(args.F, "--F")
    Omega = parse_grid(args.Omega, "--Omega", positive=True)
    for axis in ("F", "Omega"):
        if axis in sets:
            raise InputError(f"--set {axis}={fmt(sets[axis])} but {axis} is an axis of the chart", value=sets[axis],
                             rule="the chart's grids give F and Omega", fix=f"drop --set {axis}=...")
    check_budget(args, stability_chart_bytes(len(F), len(Omega), args.n_harmonics), "the stability chart")
    if args.scheduler is not None:
        from pysweep.runner.execution import check_execution

        check_execution(scheduler=args.scheduler)  # before anything is built or written
    from pysweep.charts.stability_chart import ModelSource, stability_chart
    from pysweep.metadata import describe
    from pysweep.plots.hbm import plot_stability_chart
    from pysweep.plots.style import fmu_kind
    from pysweep.results import write_dataset

    fmu = _fmu_for_provenance(args)  # first: a bad --fmu is refused (check_fmu) before anything is built
    mf = _functions(args)
    frequency = _frequency(args, mf, sets)
    check_budget(args, stability_chart_bytes(len(F), len(Omega), args.n_harmonics, len(mf.state_names)),
                 "the stability chart")
    # on a scheduler the workers rebuild the model from where it came from
    source = mf if args.scheduler is None else (
        ModelSource(fmu=str(Path(args.fmu).resolve())) if args.fmu is not None else
        ModelSource(name=model_name(args), mo=None if args.mo is None else str(Path(args.mo).resolve())))
    chart = stability_chart(source, F=F, Omega=Omega, n_harmonics=args.n_harmonics,
                            parameters=_resolved(mf, sets, ("F", "Omega", frequency)), n_steps=args.n_steps,
                            forcing_frequency=frequency,
                            stability=args.stability, progress=show_progress(args), threads=args.threads,
                            scheduler=args.scheduler)
    out = str(write_dataset(describe(chart.to_dataset(), fmu), args.out))
    fig = str(plot_stability_chart(chart, args.figure, kind=fmu_kind(fmu), physical=physical_axes(args),
                                   forcing_frequency=frequency))
    summary = dict(chart.summary(), command="stability", out=out, figure=fig)
    emit(args, summary, f"no stable periodic solution on {summary['no_stable_fraction']:.1%} of the chart, first boundary F = "
                        f"{fmt(summary['boundary_min_F'])}; {chart.message}\n{out}\n{fig}")
    return 0 if chart.success else 1

"""pysweep chart / study: Lyapunov charts and absorber parametric studies."""
from __future__ import annotations

from pathlib import Path

from pysweep.cli.budget import add_budget_argument, chart_bytes, check_budget
from pysweep.cli.common import (
    add_fmi_arguments,
    add_lyapunov_method_argument,
    add_model_arguments,
    add_output_arguments,
    add_transient_rtol_argument,
    check_outputs,
    check_writable,
    emit,
    fmi_keywords,
    fmt,
    fmu_path,
    nonnegative_int,
    parse_assignments,
    parse_grid,
    physical_axes,
    positive_float,
    positive_int,
    show_progress,
)
from pysweep.errors import InputError

# the charts are imported by the commands, after their arguments are checked


def _chart_arguments(p, command: str) -> None:
    add_model_arguments(p)
    add_fmi_arguments(p)
    p.add_argument("--Omega", default="1.4:2:60", metavar="GRID",
                   help="Ω grid start:stop:count or v1,v2,... (default 1.4:2:60; Ω > 0)")
    p.add_argument("--F", default="0:500:50", metavar="GRID",
                   help="F grid start:stop:count or v1,v2,... (default 0:500:50)")
    p.add_argument("--n-transient", type=nonnegative_int, default=300, help="transient periods per point (default 300)")
    add_transient_rtol_argument(p)
    p.add_argument("--n-periods", type=positive_int, default=50, help="recorded periods per point (default 50)")
    p.add_argument("--n-lyapunov", type=positive_int, default=1000,
                   help="Lyapunov averaging periods per point (default 1000)")
    p.add_argument("--n-exponents", type=positive_int, default=2, help="leading Lyapunov exponents per point (default 2)")
    add_lyapunov_method_argument(p)
    p.add_argument("--workers", type=positive_int, default=1, help="local worker processes (default 1)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="a Dask scheduler address (tcp://host:port): run the columns there")
    p.add_argument("--fresh", action="store_true", help="discard an existing store and start over")
    add_output_arguments(p, command, folder=True, figure=command == "chart")
    add_budget_argument(p)


def add_parser(sub) -> None:
    p = sub.add_parser("chart", help="safe/unsafe Lyapunov chart over an F-Omega grid (Fig. 7)")
    _chart_arguments(p, "chart")
    p.add_argument("--store", default=None, help="Zarr store, resumable (default OUT/chart.zarr)")
    p.set_defaults(func=run_chart)

    s = sub.add_parser("study", help="Lyapunov charts and bifurcation diagrams for several values of "
                       "an absorber parameter (Figs. 8-10)")
    _chart_arguments(s, "study")
    s.add_argument("--vary", required=True, metavar="NAME=VALUES",
                   help="the parameter studied and its values, e.g. --vary krnl2=1.3e-8,1.9e-8,2.7e-8")
    s.add_argument("--bifurcation-Omega", type=positive_float, default=None,
                   help="Ω of the bifurcation diagrams and jump points (default: no diagrams)")
    s.add_argument("--bifurcation-F", default="0:500:251", metavar="GRID", help="F grid of the diagrams (default 0:500:251)")
    s.add_argument("--format", default="png", choices=["png", "svg", "pdf"], help="figure format (default png)")
    s.set_defaults(func=run_study)


def _check_fresh(store: Path, fresh: bool) -> None:
    # --fresh deletes the store: only ever a folder that is a Zarr store
    if fresh and store.exists() and not any((store / m).exists() for m in (".zgroup", "zarr.json")):
        raise InputError(f"--fresh would delete {str(store)!r}, which is not a results store", value=str(store),
                         rule="--fresh discards a Zarr store written by pysweep", fix="choose another --store")


def _common(args, n_charts: int = 1) -> dict:
    omegas = parse_grid(args.Omega, "--Omega", positive=True)
    F_values = parse_grid(args.F, "--F")
    check_budget(args, chart_bytes(len(F_values), len(omegas), n_charts),
                 f"{n_charts} chart{'s' if n_charts > 1 else ''} of {len(F_values)} x {len(omegas)} points")
    from pysweep.runner.execution import check_execution

    check_execution(workers=args.workers, scheduler=args.scheduler)  # before any store is touched
    fmu = fmu_path(args)
    return dict(fmu=fmu, omegas=omegas, F_values=F_values, n_transient=args.n_transient,
                transient_rtol=args.transient_rtol, n_periods=args.n_periods, n_lyapunov=args.n_lyapunov,
                tolerance=args.tolerance, n_exponents=args.n_exponents,
                lyapunov_method=args.lyapunov_method, workers=args.workers, scheduler=args.scheduler,
                fresh=args.fresh, progress=show_progress(args))


def run_chart(args) -> int:
    out = Path(args.out)
    store = Path(args.store) if args.store else out / "chart.zarr"
    args.store = str(store)
    check_outputs(args, folder=True)
    _check_fresh(store, args.fresh)
    parameters = parse_assignments(args.set)
    common = _common(args)
    from pysweep.charts.lyapunov_chart import lyapunov_chart
    from pysweep.plots.charts import plot_lyapunov_chart

    chart = lyapunov_chart(**common, parameters=parameters, store=store, **fmi_keywords(args, lyapunov_chart))
    fig = plot_lyapunov_chart(chart, args.figure, physical=physical_axes(args))
    summary = {**chart.summary(), "command": "chart", "figure": str(fig), "store": str(chart.store)}
    lines = [f"{d}: unsafe area {fmt(summary[d]['unsafe_area'])}, first onset F = {fmt(summary[d]['min_onset_F'])}"
             for d in ("forward", "backward") if d in summary]
    emit(args, summary, "\n".join(lines + [str(fig), str(chart.store)]))
    return 0 if chart.success else 1


def run_study(args) -> int:
    name, sep, text = args.vary.partition("=")
    if not sep or not name.strip():
        raise InputError(f"--vary {args.vary!r} is not NAME=VALUES", value=args.vary,
                         rule="--vary NAME=v1,v2,... or NAME=start:stop:count", fix="e.g. --vary krnl2=1.3e-8,2.7e-8")
    values = parse_grid(text, f"--vary {name.strip()}=")
    out = Path(args.out)
    check_outputs(args, folder=True)
    check_writable(out / "stores", "--out", directory=True)
    _check_fresh(out / "stores", False)
    bif_F = parse_grid(args.bifurcation_F, "--bifurcation-F")
    common = _common(args, n_charts=len(values))
    from pysweep.app.studies import parametric_study

    study = parametric_study(name.strip(), values, **common, parameters=parse_assignments(args.set),
                             store_dir=out / "stores", out_dir=out, bifurcation_omega=args.bifurcation_Omega,
                             bifurcation_F=bif_F, figure_format=args.format, physical_axes=physical_axes(args),
                             **fmi_keywords(args, parametric_study))
    emit(args, {**study.summary(), "command": "study", "out": str(out)},
         "\n".join([study.table_markdown()] + [str(f) for f in study.figures]))
    return 0 if study.success else 1

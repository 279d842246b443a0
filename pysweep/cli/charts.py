"""pysweep chart / study: Lyapunov charts and absorber parametric studies."""
from __future__ import annotations

import json
from pathlib import Path

from pysweep.build import build_fmu
from pysweep.cli.common import add_interface_arguments, add_model_arguments, interface_options, parse_assignments, parse_grid
from pysweep.errors import InputError
from pysweep.execution import check_execution
from pysweep.lyapunov_chart import lyapunov_chart
from pysweep.plots.charts import plot_lyapunov_chart
from pysweep.studies import parametric_study


def _chart_arguments(p) -> None:
    add_model_arguments(p)
    add_interface_arguments(p)
    p.add_argument("--omega", default="1.4:2:60", help="Ω grid start:stop:count (default 1.4:2:60)")
    p.add_argument("--F", default="0:500:50", help="F grid start:stop:count (default 0:500:50)")
    p.add_argument("--n-transient", type=int, default=300, help="transient periods per point")
    p.add_argument("--n-periods", type=int, default=50, help="recorded periods per point")
    p.add_argument("--n-lyapunov", type=int, default=1000, help="Lyapunov averaging periods per point")
    p.add_argument("--tolerance", type=float, default=1e-8)
    p.add_argument("--n-exponents", type=int, default=2, help="leading Lyapunov exponents per point (default 2)")
    p.add_argument("--lyapunov-method", default="floquet", choices=["floquet", "twin"],
                   help="floquet: exact Floquet exponents where shooting verified a stable periodic orbit, "
                   "twin runs elsewhere (default); twin: twin runs at every point")
    p.add_argument("--workers", type=int, default=1, help="local worker processes (default 1)")
    p.add_argument("--scheduler", default=None, help="a Dask scheduler address: run the columns there")
    p.add_argument("--fresh", action="store_true", help="discard an existing store and start over")
    p.add_argument("--out", default="results/chart", help="folder for figures")
    p.add_argument("--format", default="png", choices=["png", "svg"])
    p.add_argument("--json", action="store_true", help="print a machine-readable summary")
    p.add_argument("--no-progress", action="store_true")


def add_parser(sub) -> None:
    p = sub.add_parser("chart", help="safe/unsafe Lyapunov chart over an F-Omega grid (Fig. 7)")
    _chart_arguments(p)
    p.add_argument("--store", default=None, help="Zarr store (default OUT/chart.zarr): resumable")
    p.set_defaults(func=run_chart)

    s = sub.add_parser("study", help="Lyapunov charts and bifurcation diagrams for several values of "
                       "an absorber parameter (Figs. 8-10)")
    _chart_arguments(s)
    s.add_argument("--parameter", required=True, help="the parameter studied, e.g. krnl2")
    s.add_argument("--values", required=True, help="comma-separated values, e.g. 1.3e-8,1.9e-8,2.7e-8")
    s.add_argument("--bifurcation-omega", type=float, default=None,
                   help="Ω of the bifurcation diagrams and jump points (default: no diagrams)")
    s.add_argument("--bifurcation-F", default="0:500:251", help="F grid of the diagrams")
    s.set_defaults(func=run_study)


def _common(args) -> dict:
    check_execution(workers=args.workers, scheduler=args.scheduler)  # before any store is touched
    fmu = args.fmu or build_fmu(args.model, mo_path=args.mo).path
    return dict(fmu=fmu, omegas=parse_grid(args.omega, "--omega"), F_values=parse_grid(args.F, "--F"),
                n_transient=args.n_transient, n_periods=args.n_periods, n_lyapunov=args.n_lyapunov,
                tolerance=args.tolerance, n_exponents=args.n_exponents, lyapunov_method=args.lyapunov_method,
                workers=args.workers, scheduler=args.scheduler, fresh=args.fresh,
                progress=not args.no_progress, **interface_options(args))


def run_chart(args) -> int:

    out = Path(args.out)
    chart = lyapunov_chart(**_common(args), parameters=parse_assignments(args.set),
                           store=args.store or out / "chart.zarr")
    fig = plot_lyapunov_chart(chart, out / f"lyapunov_chart.{args.format}")
    summary = {**chart.summary(), "figure": str(fig), "store": str(chart.store)}
    if args.json:
        print(json.dumps(summary, indent=1))
    else:
        for d in ("forward", "backward"):
            print(f"{d}: unsafe area {summary[d]['unsafe_area']:.4g}, first onset F {summary[d]['min_onset_F']}")
        print(f"{fig}\n{chart.store}")
    return 0 if chart.success else 1


def run_study(args) -> int:

    try:
        values = [float(v) for v in args.values.split(",") if v.strip()]
    except ValueError:

        raise InputError(f"--values {args.values!r} is not a comma-separated list of numbers",
                         value=args.values, fix="e.g. --values 1.3e-8,1.9e-8,2.7e-8") from None
    common = _common(args)
    study = parametric_study(args.parameter, values, **common, parameters=parse_assignments(args.set),
                             store_dir=Path(args.out) / "stores", out_dir=Path(args.out),
                             bifurcation_omega=args.bifurcation_omega,
                             bifurcation_F=parse_grid(args.bifurcation_F, "--bifurcation-F"),
                             figure_format=args.format)
    if args.json:
        print(json.dumps(study.summary(), indent=1))
    else:
        print(study.table_markdown())
        for f in study.figures:
            print(f)
    return 0 if study.success else 1

"""``pysweep frf`` and ``pysweep stability``: harmonic balance frequency response (Fig. 2) and the
F–Ω stability chart (Fig. 3). Argument parsing only; the work is in ``pysweep.hbm``."""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from pysweep.cli.common import add_model_arguments, parse_assignments, parse_grid
from pysweep.errors import InputError
from pysweep.hbm.frf import frf_analysis
from pysweep.hbm.stability_chart import stability_chart
from pysweep.modelfunctions import ModelFunctions, fmu_functions
from pysweep.plots.hbm import plot_frf, plot_stability_chart
from pysweep.results import write_dataset
from pysweep.sweep import sweeps_to_dataset


def _harmonics(text):
    return text if text == "auto" else int(text)


def add_parser(sub) -> None:
    p = sub.add_parser("frf", help="HBM frequency response with stability, over a time-domain FMU sweep")
    add_model_arguments(p)
    p.add_argument("--F", type=float, default=None,
                   help="forcing amplitude F (default 100; --set F=... is the same)")
    p.add_argument("--omega", default="1.4:2.0:61",
                   help="Ω range start:stop:count (count = time-domain sweep points; default 1.4:2.0:61)")
    p.add_argument("--n-harmonics", type=_harmonics, default="auto",
                   help="H, or 'auto' (convergence check over 1,3,5,7,9; default)")
    p.add_argument("--compare-h1", action="store_true", help="also draw the paper's H = 1")
    p.add_argument("--state", default=None, help="plotted state (default xa, the hand-arm system)")
    p.add_argument("--stability", default="monodromy", choices=["monodromy", "hill", "both", "none"])
    p.add_argument("--no-sweep", action="store_true", help="skip the time-domain FMU sweep overlay")
    p.add_argument("--n-transient", type=int, default=300)
    p.add_argument("--n-periods", type=int, default=20)
    p.add_argument("--output", default="results/frf.nc",
                   help=".nc or .zarr (the time-domain sweeps go next to it as NAME.sweeps.nc)")
    p.add_argument("--plot", default=None, help="figure (default next to --output, .png)")
    p.add_argument("--json", action="store_true", help="print a JSON summary")
    p.set_defaults(func=run_frf)

    s = sub.add_parser("stability", help="F–Ω chart of the dominant Floquet multiplier (HBM)")
    add_model_arguments(s)
    s.add_argument("--F", default="0:500:1000", help="F grid start:stop:count (default 0:500:1000)")
    s.add_argument("--omega", default="1.4:2.0:500", help="Ω grid (default 1.4:2.0:500)")
    s.add_argument("--n-harmonics", type=int, default=1, help="H (default 1, the paper's)")
    s.add_argument("--n-steps", type=int, default=48, help="RK4 steps per period of the monodromy")
    s.add_argument("--stability", default="monodromy", choices=["monodromy", "hill"],
                   help="Floquet multipliers by the monodromy matrix (default, the paper's) or Hill's "
                   "method (consistent with the HBM's folds; misses the Neimark-Sacker loss at H = 1)")
    s.add_argument("--output", default="results/stability.nc")
    s.add_argument("--plot", default=None)
    s.add_argument("--json", action="store_true")
    s.set_defaults(func=run_stability)


def _functions(args):
    # --fmu: the harmonic balance runs on that FMU's Model Exchange interface (checked: exit 2)
    if args.fmu is not None:
        return fmu_functions(args.fmu)
    return ModelFunctions.from_name(args.model, args.mo)


def run_frf(args) -> int:



    mf = _functions(args)
    params = parse_assignments(args.set)
    if args.F is not None and "F" in params and params["F"] != args.F:
        raise InputError(f"--F {args.F:g} and --set F={params['F']:g} disagree", value=[args.F, params["F"]],
                         rule="the forcing amplitude is given once", fix="drop one of --F / --set F=")
    args.F = args.F if args.F is not None else params.pop("F", 100.0)
    params.pop("F", None)
    grid = parse_grid(args.omega, "--omega")
    res = frf_analysis(mf, F=args.F, omega_grid=grid, parameters=params, n_harmonics=args.n_harmonics,
                       compare_h1=args.compare_h1, state=args.state, stability=args.stability, fmu=args.fmu,
                       model=args.model, sweep=not args.no_sweep, n_transient=args.n_transient,
                       n_periods=args.n_periods, progress=True)
    branches, sweeps, check = list(res.branches), res.sweeps, res.harmonics_check
    info = {}
    if check is not None:
        info["harmonics_check"] = {"chosen": check.n_harmonics, "message": check.message,
                                   "amplitude_change": check.amplitude_change.tolist(),
                                   "multiplier_change": check.multiplier_change.tolist()}
    out = write_dataset(branches[0].to_dataset(), args.output)
    if sweeps:

        sw_path = Path(args.output).with_name(Path(args.output).stem + ".sweeps" + Path(args.output).suffix)
        info["sweeps_output"] = str(write_dataset(sweeps_to_dataset(sweeps), sw_path))
        info["sweep_points"] = int(len(grid))
        info["sweeps_not_period1"] = {d: int(np.sum(r.period != 1)) for d, r in sweeps.items()}
        info["sweeps_status"] = {d: r.status for d, r in sweeps.items()}
    fig = plot_frf(branches, args.plot or Path(args.output).with_suffix(".png"), sweeps=sweeps)
    if args.json:
        print(json.dumps(dict(branches[0].summary(), F=args.F, output=str(out), figure=str(fig), **info,
                              analysis_status=res.status, analysis_message=res.message), indent=1))
    else:
        print(f"{out}\n{fig}")
        if not res.success:
            print(f"pysweep frf: {res.message}", file=sys.stderr)
    return 0 if res.success else 1


def run_stability(args) -> int:

    mf = _functions(args)
    chart = stability_chart(mf, F=parse_grid(args.F, "--F"), Omega=parse_grid(args.omega, "--omega"),
                            n_harmonics=args.n_harmonics, parameters=parse_assignments(args.set),
                            n_steps=args.n_steps, stability=args.stability, progress=True)
    out = write_dataset(chart.to_dataset(), args.output)
    fig = plot_stability_chart(chart, args.plot or Path(args.output).with_suffix(".png"))
    if args.json:
        print(json.dumps(dict(chart.summary(), output=str(out), figure=str(fig)), indent=1, default=float))
    else:
        print(f"{out}\n{fig}")
    return 0 if chart.success else 1

"""``pysweep optimise``: absorber design search (onset F, unsafe area, a_hw) within bounds and a mass
budget: single-objective DE runs, the NSGA-II Pareto front, every front design re-checked in the
time domain. Argument parsing only; the work is in ``pysweep.optimise``."""
from __future__ import annotations

import json
from pathlib import Path

from pysweep.cli.common import parse_grid
from pysweep.errors import InputError
from pysweep.optimise import DEFAULT_BOUNDS, OBJECTIVES, DesignSettings, optimise_absorber, plot_front


def add_parser(sub) -> None:
    p = sub.add_parser("optimise", help="absorber design optimisation (Pareto front of onset F, unsafe "
                       "area, a_hw) with time-domain checks; resumable")
    p.add_argument("--F", default="0:500:21", help="chart F grid start:stop:count (default 0:500:21)")
    p.add_argument("--Omega", dest="Omega", default="1.4:2.0:9", help="chart Ω grid start:stop:count (default 1.4:2.0:9)")
    p.add_argument("--n-harmonics", type=int, default=3, help="H of the stability chart (default 3)")
    p.add_argument("--operating-point", default="100,1.6903", help="F,Ω where a_hw is minimised")
    p.add_argument("--mass-budget", type=float, default=0.03, help="m_N/m1 budget (nominal design 0.0194)")
    p.add_argument("--bound", action="append", metavar="NAME=LO:HI",
                   help="bounds of a design variable (repeatable; default " +
                   ", ".join(f"{k}={a:g}:{b:g}" for k, (a, b) in DEFAULT_BOUNDS.items()) + ")")
    p.add_argument("--objectives", default=",".join(OBJECTIVES), help="single-objective runs (default all three)")
    p.add_argument("--no-pareto", action="store_true", help="skip the NSGA-II front search")
    p.add_argument("--maxiter", type=int, default=3, help="DE generations per objective (default 3)")
    p.add_argument("--popsize", type=int, default=3, help="DE population per variable (default 3)")
    p.add_argument("--generations", type=int, default=4, help="NSGA-II generations (default 4)")
    p.add_argument("--population", type=int, default=12, help="NSGA-II population (default 12)")
    p.add_argument("--seed", type=int, default=1, help="random seed of the optimisers (default 1)")
    p.add_argument("--workers", type=int, default=1, help="local processes for the evaluations")
    p.add_argument("--scheduler", default=None, help="Dask scheduler address")
    p.add_argument("--store", default=None, help="design store (default OUT/designs.jsonl): resumable")
    p.add_argument("--fresh", action="store_true", help="discard the store and start over")
    p.add_argument("--out", default="results/optimise", help="folder of the table, store and figure")
    p.add_argument("--figure", default=None, help="figure path (default OUT/front.png)")
    p.add_argument("--json", action="store_true", help="print a machine-readable summary")
    p.set_defaults(func=run_optimise)


def _bounds(items):
    bounds = dict(DEFAULT_BOUNDS)
    for item in items or []:
        name, sep, rng = item.partition("=")
        lo, sep2, hi = rng.partition(":")
        try:
            if not sep or not sep2:
                raise ValueError
            bounds[name.strip()] = (float(lo), float(hi))
        except ValueError:
            raise InputError(f"--bound {item!r} is not NAME=LO:HI", value=item, rule="NAME=LO:HI with numbers",
                             fix="e.g. --bound zeta3=0.004:0.03") from None
    return tuple(bounds.items())


def run_optimise(args) -> int:
    g = lambda t, n: parse_grid(t, n)  # noqa: E731
    F, Om = g(args.F, "--F"), g(args.Omega, "--Omega")
    try:
        op = tuple(float(v) for v in args.operating_point.split(","))
        if len(op) != 2:
            raise ValueError
    except ValueError:
        raise InputError(f"--operating-point {args.operating_point!r} is not F,Omega", value=args.operating_point,
                         rule="two numbers separated by a comma", fix="e.g. --operating-point 100,1.6903") from None
    s = DesignSettings(F=(float(F[0]), float(F[-1]), len(F)), Omega=(float(Om[0]), float(Om[-1]), len(Om)),
                       n_harmonics=args.n_harmonics, operating_point=op, mass_budget=args.mass_budget,
                       bounds=_bounds(args.bound))
    out = Path(args.out)
    objectives = tuple(o.strip() for o in args.objectives.split(",") if o.strip())
    res = optimise_absorber(s, store=args.store or out / "designs.jsonl", fresh=args.fresh, objectives=objectives,
                            pareto=not args.no_pareto, seed=args.seed, maxiter=args.maxiter, popsize=args.popsize,
                            pareto_generations=args.generations, pareto_population=args.population,
                            workers=args.workers, scheduler=args.scheduler)
    fig = plot_front(res, args.figure or out / "front.png")
    table = out / "designs.md"
    tmp = table.with_name(".designs.md.tmp")
    tmp.write_text(res.table_markdown() + "\n")
    tmp.replace(table)
    summary = dict(res.summary(), figure=str(fig), table_file=str(table))
    if args.json:
        print(json.dumps(summary, indent=1, default=float))
    else:
        print(res.table_markdown())
        print(f"{res.n_evaluated} designs evaluated, {res.n_resumed} resumed from the store; "
              f"front of {len(res.front)} designs, time-domain checks "
              f"{'all agree' if summary['front_checked'] else 'DISAGREE for some (see the table)'}")
        print(f"{fig}\n{table}")
    return 0 if res.success else 1

"""``pysweep optimise``: absorber design search (onset F, unsafe area, a_hw at the handle) within
bounds and a mass budget: single-objective DE runs, the NSGA-II Pareto front, every reported
design re-checked in the time domain over all Ω columns. Argument parsing only; the work is in
``pysweep.app.optimise``."""
from __future__ import annotations

import argparse
from pathlib import Path

from pysweep.cli.common import check_writable, emit, grid_option, parse_grid
from pysweep.errors import InputError

# the defaults of pysweep.app.optimise (not imported here: the command line is parsed before anything heavy)
DEFAULT_BOUNDS = {"krnl2": (0.5e-8, 5.0e-8), "zeta3": (0.004, 0.03), "alpha": (10.0, 40.0),
                  "inerter_fraction": (0.0, 0.8)}
OBJECTIVES = ("onset", "area", "a_hw")


def whole_number(text: str) -> int:
    """argparse type: a whole number, also written 1e9 (its range is checked by the API, which
    says what a run of that size would cost)."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if not (v == v and abs(v) != float("inf")) or v != int(v):
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number")
    return int(v)


def add_parser(sub) -> None:
    p = sub.add_parser("optimise", help="absorber design optimisation (Pareto front of onset F, unsafe "
                       "area, a_hw at the handle) with time-domain checks; resumable")
    p.add_argument("--F", type=grid_option, default="0:500:21",
                   help="chart F grid start:stop:count (default 0:500:21)")
    p.add_argument("--Omega", dest="Omega", type=grid_option, default="1.4:2.0:9",
                   help="chart Ω grid start:stop:count (default 1.4:2.0:9)")
    p.add_argument("--onset-F-max", type=float, default=2500.0,
                   help="the onset F is searched up to this F, beyond the chart (default 2500; reported as > it)")
    p.add_argument("--n-harmonics", type=whole_number, default=5, help="H of the stability chart (default 5)")
    p.add_argument("--operating-point", default="100,1.6903", help="F,Ω where a_hw at the handle is minimised")
    p.add_argument("--mass-budget", type=float, default=0.03, help="m_N/m1 budget (nominal design 0.0194)")
    p.add_argument("--bound", action="append", metavar="NAME=LO:HI",
                   help="bounds of a design variable (repeatable; default " +
                   ", ".join(f"{k}={a:g}:{b:g}" for k, (a, b) in DEFAULT_BOUNDS.items()) + ")")
    p.add_argument("--objectives", default=",".join(OBJECTIVES), help="single-objective runs (default all three)")
    p.add_argument("--no-pareto", action="store_true", help="skip the NSGA-II front search")
    p.add_argument("--maxiter", type=whole_number, default=3, help="DE generations per objective (default 3)")
    p.add_argument("--popsize", type=whole_number, default=3, help="DE population per variable (default 3)")
    p.add_argument("--generations", type=whole_number, default=4, help="NSGA-II generations (default 4)")
    p.add_argument("--population", type=whole_number, default=12, help="NSGA-II population (default 12)")
    p.add_argument("--evaluation-budget", type=whole_number, default=100_000,
                   help="refuse a run planned to need more design evaluations (default 100000)")
    p.add_argument("--seed", type=whole_number, default=1, help="random seed of the optimisers (default 1)")
    p.add_argument("--workers", type=whole_number, default=1, help="local processes for the evaluations")
    p.add_argument("--scheduler", default=None, help="Dask scheduler address")
    p.add_argument("--store", default=None, help="design store, .jsonl (default OUT/designs.jsonl): resumable")
    p.add_argument("--fresh", action="store_true", help="discard the design store and start over "
                   "(only ever a pysweep design store)")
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


def _operating_point(text: str) -> tuple:
    try:
        op = tuple(float(v) for v in text.split(","))
        if len(op) != 2:
            raise ValueError
    except ValueError:
        raise InputError(f"--operating-point {text!r} is not F,Omega", value=text,
                         rule="two numbers separated by a comma", fix="e.g. --operating-point 100,1.6903") from None
    return op


def run_optimise(args) -> int:
    F, Om = parse_grid(args.F, "--F"), parse_grid(args.Omega, "--Omega", positive=True)
    out = Path(args.out)
    store = Path(args.store) if args.store else out / "designs.jsonl"
    figure = Path(args.figure) if args.figure else out / "front.png"
    check_writable(out, "--out", directory=True)
    check_writable(store, "--store", suffixes=(".jsonl",))
    check_writable(figure, "--figure", suffixes=(".png", ".svg", ".pdf"))
    from pysweep.app.design_settings import DesignSettings, check_run  # light: the arguments first

    s = DesignSettings(F=(float(F[0]), float(F[-1]), len(F)), Omega=(float(Om[0]), float(Om[-1]), len(Om)),
                       n_harmonics=args.n_harmonics, operating_point=_operating_point(args.operating_point),
                       mass_budget=args.mass_budget, onset_F_max=args.onset_F_max, bounds=_bounds(args.bound))
    objectives = tuple(o.strip() for o in args.objectives.split(",") if o.strip())
    check_run(s, objectives=objectives, seed=args.seed, maxiter=args.maxiter, popsize=args.popsize,
              pareto=not args.no_pareto, pareto_generations=args.generations, pareto_population=args.population,
              workers=args.workers, scheduler=args.scheduler, evaluation_budget=args.evaluation_budget)
    from pysweep.app.optimise import optimise_absorber, plot_front
    res = optimise_absorber(s, store=store, fresh=args.fresh, objectives=objectives,
                            pareto=not args.no_pareto, seed=args.seed, maxiter=args.maxiter, popsize=args.popsize,
                            pareto_generations=args.generations, pareto_population=args.population,
                            workers=args.workers, scheduler=args.scheduler, evaluation_budget=args.evaluation_budget)
    fig = plot_front(res, figure)
    table = out / "designs.md"
    tmp = table.with_name(".designs.md.tmp")
    tmp.write_text(res.table_markdown() + "\n")
    tmp.replace(table)
    summary = dict(res.summary(), figure=str(fig), table_file=str(table), store=str(store))
    lines = [res.table_markdown(),
             f"{res.n_evaluated} designs evaluated, {res.n_resumed} resumed from the store"
             + (f" ({len(res.store_rejected)} stored records dropped and recomputed: {res.store_rejected[0]}"
                + (" …" if len(res.store_rejected) > 1 else "") + ")" if res.store_rejected else "")
             + f"; front of {len(res.front)} designs ({summary['n_front_onset_capped']} with onset "
             f"> {s.onset_F_max:g}), time-domain checks over all Ω columns "
             + ("all agree" if summary["front_checked"] else "DISAGREE (see the table)")
             + (f"; {len(res.contradicted)} designs contradicted by their own check are off the front"
                if res.contradicted else ""),
             str(fig), str(table)]
    emit(args, summary, "\n".join(lines))
    return 0 if res.success else 1

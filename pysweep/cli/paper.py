"""pysweep paper: every analysis of Alabi, Gupta & Barry (2023), Figs. 2-10, and a report."""
from __future__ import annotations

import json

from pysweep.paper import reproduce_paper


def add_parser(sub) -> None:
    p = sub.add_parser("paper", help="reproduce Figs. 2-10 of the paper into a folder with a Markdown and an HTML report")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--quick", dest="mode", action="store_const", const="quick",
                      help="coarse grids, a few minutes on two cores (default)")
    mode.add_argument("--full", dest="mode", action="store_const", const="full", help="the paper's resolution")
    p.set_defaults(mode="quick")
    p.add_argument("--out", default="results/paper")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--format", default="png", choices=["png", "svg"])
    p.add_argument("--only", nargs="*", default=None,
                   choices=["frf", "stability", "bifurcation", "phase", "chart", "studies"])
    p.add_argument("--fresh", action="store_true", help="discard stored charts and start over")
    p.add_argument("--reference", default=None,
                   help="summary.json (or folder) of another run, e.g. the full mode, quoted where verdicts differ")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=run)


def run(args) -> int:

    result = reproduce_paper(args.out, mode=args.mode, workers=args.workers, fmt=args.format,
                             only=tuple(args.only) if args.only else None, progress=not args.json,
                             fresh=args.fresh, reference=args.reference)
    if args.json:
        print(json.dumps(result.summary(), indent=1, default=float))
    else:
        for c in result.checks:
            print(f"[{c.outcome:>7}] {c.figure}: {c.statement} ({c.evidence})")
        print(f"report: {result.report} and {result.html} (self-contained)")
    return 0 if result.success else 1

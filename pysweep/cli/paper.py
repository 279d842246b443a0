"""pysweep paper: every analysis of Alabi, Gupta & Barry (2023), Figs. 2-10, and a report."""
from __future__ import annotations

import contextlib
import sys

from pysweep.cli.common import add_transient_rtol_argument, check_outputs, emit, positive_int, show_progress

# the paper is imported by the command, after its arguments are checked


def add_parser(sub) -> None:
    p = sub.add_parser("paper", help="reproduce Figs. 2-10 of the paper into a folder with a Markdown and an HTML report")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--quick", dest="mode", action="store_const", const="quick",
                      help="coarse grids, a few minutes on two cores (default)")
    mode.add_argument("--full", dest="mode", action="store_const", const="full", help="the paper's resolution")
    p.set_defaults(mode="quick")
    p.add_argument("--out", default=None, help="folder of the report, figures and data (default results/paper; "
                   "--full: results/paper-full, so that the full run's charts never meet the quick run's stores)")
    p.add_argument("--workers", type=positive_int, default=2,
                   help="local worker processes (default 2; 1: every part in turn in this process)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="a Dask scheduler address (tcp://host:port): the whole run as one task graph there")
    p.add_argument("--format", default="png", choices=["png", "svg", "pdf"], help="figure format (default png)")
    p.add_argument("--only", nargs="*", default=None,
                   choices=["frf", "stability", "bifurcation", "phase", "chart", "studies", "exposure"],
                   help="run only these parts (default: all)")
    p.add_argument("--fresh", action="store_true", help="discard stored charts and start over")
    p.add_argument("--reference", default=None,
                   help="summary.json (or folder) of another run, e.g. the full mode, quoted where verdicts differ")
    add_transient_rtol_argument(p)
    p.add_argument("--json", action="store_true", help="print the summary as JSON on stdout")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def default_out(mode: str) -> str:
    """Each mode its own folder: the full run's charts never meet the quick run's stores."""
    return "results/paper-full" if mode == "full" else "results/paper"


def run(args) -> int:
    if args.out is None:
        args.out = default_out(args.mode)
    check_outputs(args, folder=True)
    if args.scheduler is not None:
        from pysweep.runner.execution import check_execution

        check_execution(workers=args.workers, scheduler=args.scheduler)  # before anything is written
    from pysweep.app.paper import reproduce_paper

    # the analyses report their timings with print(): keep stdout for the result
    with contextlib.redirect_stdout(sys.stderr):
        result = reproduce_paper(args.out, mode=args.mode, workers=args.workers, fmt=args.format,
                                 only=tuple(args.only) if args.only else None, progress=show_progress(args),
                                 fresh=args.fresh, reference=args.reference, transient_rtol=args.transient_rtol,
                                 scheduler=args.scheduler)
    text = [f"[{c.outcome:>7}] {c.figure}: {c.statement} ({c.evidence})" for c in result.checks]
    emit(args, result.summary(), "\n".join(text + [f"report: {result.report} and {result.html} (self-contained)"]))
    return 0 if result.success else 1

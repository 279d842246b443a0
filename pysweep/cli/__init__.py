"""The ``pysweep`` command line: argument parsing only; every command calls the public API.

Each module in ``COMMAND_MODULES`` defines ``add_parser(subparsers)`` registering its commands
with ``set_defaults(func=...)``.
"""
from __future__ import annotations

import argparse
import importlib
import sys

from pysweep._version import __version__
from pysweep.errors import PysweepError

COMMAND_MODULES = (
    "pysweep.cli.build",
    "pysweep.cli.simulate",
    "pysweep.cli.timedomain",
    "pysweep.cli.hbm",
    "pysweep.cli.charts",
    "pysweep.cli.paper",
    "pysweep.cli.exposure",
    "pysweep.cli.optimise",
)


def make_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="pysweep", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"pysweep {__version__}",
                        help="print the version and exit")
    sub = parser.add_subparsers(dest="command", required=True)
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name == name:  # that command family is not part of this build yet
                continue
            raise
        module.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:

    args = make_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except PysweepError as exc:
        print(f"pysweep {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"pysweep {args.command}: interrupted; results written so far are kept", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())

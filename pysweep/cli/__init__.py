"""The ``pysweep`` command line: argument parsing only; every command calls the public API.

Each module in ``COMMAND_MODULES`` defines ``add_parser(subparsers)`` registering its commands
with ``set_defaults(func=...)``; ``COMMANDS`` lists them with their one-line help, so that
``pysweep --version``, ``pysweep --help`` and one command's parser import nothing else (no numpy,
no FMPy: ``tests/cli/test_startup.py``). ``make_parser`` adds ``--quiet``, ``--verbose``,
``--debug`` and ``--no-progress`` to every command. ``main`` turns the project's errors and the
predictable OS errors into one line ``pysweep CMD: error: ...`` on stderr (exit 2 for bad input, 1
for a failed analysis; a traceback only with ``--debug``); stdout carries only the result.
"""
from __future__ import annotations

import argparse
import importlib
import logging
import re
import sys

from pysweep._version import __version__
from pysweep.errors import FMICallError, PysweepError

COMMAND_MODULES = (
    "pysweep.cli.build",
    "pysweep.cli.simulate",
    "pysweep.cli.timedomain",
    "pysweep.cli.hbm",
    "pysweep.cli.charts",
    "pysweep.cli.paper",
    "pysweep.cli.export",
    "pysweep.cli.exposure",
    "pysweep.cli.optimise",
    "pysweep.cli.compose",
)
# the commands each module registers, with the help line of `pysweep --help` (checked against the
# modules by tests/cli/test_startup.py); a module missing here is imported to find its commands
COMMANDS = {
    "pysweep.cli.build": {"build": "build the FMU of a model (prints the path of each FMU)"},
    "pysweep.cli.simulate": {"simulate": "one time simulation of an FMU"},
    "pysweep.cli.timedomain": {
        "bifurcation": "forward/backward sweep: extrema, Poincaré points[, Lyapunov]",
        "jumps": "jump and periodicity-change locations along sweeps",
        "lyapunov": "Lyapunov spectrum by twin runs at one parameter point",
        "phase": "phase portrait and Poincaré map after the transient"},
    "pysweep.cli.hbm": {
        "frf": "HBM frequency response with stability, over a time-domain FMU sweep",
        "stability": "F–Ω chart of the dominant Floquet multiplier (HBM)"},
    "pysweep.cli.charts": {
        "chart": "safe/unsafe Lyapunov chart over an F-Omega grid (Fig. 7)",
        "study": "Lyapunov charts and bifurcation diagrams for several values of an absorber parameter (Figs. 8-10)"},
    "pysweep.cli.paper": {
        "paper": "reproduce Figs. 2-10 of the paper into a folder with a Markdown and an HTML report"},
    "pysweep.cli.export": {"export": "lay out an FMU with a reference result in the FMI cross-check layout"},
    "pysweep.cli.exposure": {
        "exposure": "ISO 5349-1 exposure at the handle (a_hw, A(8), time to 2.5/5 m/s²), with and without the absorber"},
    "pysweep.cli.optimise": {
        "optimise": "absorber design optimisation (Pareto front of onset F, unsafe area, a_hw at the handle) with "
                    "time-domain checks; resumable"},
    "pysweep.cli.compose": {
        "compose": "write the system as connected component FMUs in an SSP file (.ssp)"},
}
DESCRIPTION = ("Nonlinear-vibration analysis of lumped models exchanged as FMUs: parameter sweeps, Poincaré maps, "
               "Lyapunov spectra and charts, harmonic-balance frequency responses and Floquet stability charts.")
EPILOG = "Run `pysweep COMMAND --help` for the options of a command (README: \"Using it\")."

log = logging.getLogger("pysweep")


class Parser(argparse.ArgumentParser):
    """argparse with a one-line error (no usage block) naming the command, and no abbreviations
    (``--output`` must not silently become ``--output-interval``)."""

    def __init__(self, *args, **kwargs):
        kwargs["allow_abbrev"] = False
        super().__init__(*args, **kwargs)

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def configure_logging(verbosity: int) -> None:
    """--quiet (-1): errors only; default (0): warnings; --verbose (1): info; twice: debug. The
    stages of a long command (``pysweep.stages``: one line each, with its time) are shown unless
    --quiet, on a terminal or not."""
    level = {-1: logging.ERROR, 0: logging.WARNING, 1: logging.INFO}.get(verbosity, logging.DEBUG)
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("pysweep: %(levelname)s: %(message)s"))
    log.handlers[:] = [handler]
    log.setLevel(level)
    log.propagate = False
    stages = logging.getLogger("pysweep.stages")
    stage_handler = logging.StreamHandler(sys.stderr)
    stage_handler.setFormatter(logging.Formatter("pysweep %(message)s"))
    stages.handlers[:] = [stage_handler]
    stages.setLevel(logging.INFO if verbosity >= 0 else logging.ERROR)
    stages.propagate = False


def _add_shared_flags(parser: argparse.ArgumentParser) -> None:
    have = {s for a in parser._actions for s in a.option_strings}
    group = parser.add_argument_group("output and diagnostics")
    if "--no-progress" not in have:
        group.add_argument("--no-progress", action="store_true", help="no progress bar")
    if "--quiet" not in have:
        group.add_argument("-q", "--quiet", dest="verbosity", action="store_const", const=-1, default=0,
                           help="log errors only (stderr)")
    if "--verbose" not in have:
        group.add_argument("-v", "--verbose", dest="verbosity", action="count",
                           help="log progress messages (stderr); twice for debug messages")
    if "--debug" not in have:
        group.add_argument("--debug", action="store_true", help="show the traceback of an error")


def _registering(command: str | None) -> list[str]:
    """The modules to import for ``command`` (None: all of them)."""
    if command is None:
        return list(COMMAND_MODULES)
    unlisted = [m for m in COMMAND_MODULES if m not in COMMANDS]  # a module COMMANDS does not list yet
    return [m for m in COMMAND_MODULES if command in COMMANDS.get(m, ())] or unlisted


def make_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser of every command (``command=None``), or with only ``command``'s module imported
    (the other commands are listed with their help line, enough for ``pysweep --help``)."""
    parser = Parser(prog="pysweep", description=DESCRIPTION, epilog=EPILOG)
    parser.add_argument("--version", action="version", version=f"pysweep {__version__}",
                        help="print the version and exit")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser, metavar="COMMAND")
    for name in _registering(command):
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name == name:  # that command family is not part of this build yet
                continue
            raise
        module.add_parser(sub)
    real = dict(sub.choices)
    for p in real.values():
        _add_shared_flags(p)
    for commands in COMMANDS.values():  # listed, not loaded: parsed only after its module is imported
        for name, help_line in commands.items():
            if name not in sub.choices:
                sub.add_parser(name, help=help_line, add_help=False)
    parser.commands = real if command is None else sub.choices  # name -> subparser
    return parser


def _command_in(argv: list[str]) -> str | None:
    # the global options take no value, so the first word that is not an option is the command
    return next((a for a in argv if not a.startswith("-")), None)


_NEGATIVE = re.compile(r"^-(\d|\.\d)")


def _join_negative_values(argv: list[str]) -> list[str]:
    # argparse takes "-1:1:3" for an option; "--Omega -1:1:3" becomes "--Omega=-1:1:3"
    out: list[str] = []
    for item in argv:
        if out and out[-1].startswith("--") and "=" not in out[-1] and _NEGATIVE.match(item):
            out[-1] = f"{out[-1]}={item}"
        else:
            out.append(item)
    return out


def _repeated_option(command: argparse.ArgumentParser, argv: list[str]) -> str | None:
    """The first option that takes one value and is given twice (argparse keeps the last one
    silently; a repeatable option says so by its append action), or None."""
    seen = set()
    for token in argv:
        if not token.startswith("--"):
            continue
        flag = token.split("=", 1)[0]
        matches = [o for o in command._option_string_actions if o == flag] or \
            [o for o in command._option_string_actions if o.startswith(flag)]  # argparse's abbreviations
        if len(matches) != 1:
            continue
        action = command._option_string_actions[matches[0]]
        if type(action) is argparse._StoreAction:
            if action.dest in seen:
                return matches[0]
            seen.add(action.dest)
    return None


def _one_line(exc: BaseException) -> str:
    if isinstance(exc, PysweepError):
        text = str(exc)
    elif isinstance(exc, OSError):
        what = f" {exc.filename!r}" if exc.filename else ""
        text = f"{exc.strerror or exc}{':' + what if what else ''}"
    elif isinstance(exc, UnicodeDecodeError):
        text = f"a file is not UTF-8 text ({exc.reason} at byte {exc.start})"
    else:
        text = f"{type(exc).__name__}: {exc}"
    return "; ".join(part.strip() for part in text.splitlines() if part.strip())


def main(argv: list[str] | None = None) -> int:
    argv = _join_negative_values(list(sys.argv[1:] if argv is None else argv))
    parser = make_parser(_command_in(argv) or "")
    try:
        args, extra = parser.parse_known_args(argv)
        if extra:
            parser.commands[args.command].error(f"unrecognized arguments: {' '.join(extra)}")
        repeated = _repeated_option(parser.commands[args.command], argv)
        if repeated is not None:
            parser.commands[args.command].error(f"{repeated} is given twice (give it once; the repeatable "
                                                "options say so in --help)")
    except SystemExit as exc:  # --help, --version, or a usage error already reported in one line
        return int(exc.code or 0)
    import traceback
    import zipfile

    configure_logging(args.verbosity or 0)
    prog = f"pysweep {args.command}"
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print(f"{prog}: interrupted; results written so far are kept", file=sys.stderr)
        return 130
    except (PysweepError, OSError, UnicodeDecodeError, zipfile.BadZipFile, MemoryError) as exc:
        # a failed FMI call during an analysis is a failed analysis (1); everything else here is
        # input the command could not use (2): a bad value, a bad file, a path it cannot write
        code = 1 if isinstance(exc, (FMICallError, MemoryError)) else 2
        if args.debug:
            traceback.print_exc()
        print(f"{prog}: error: {_one_line(exc)}", file=sys.stderr)
        return code
    except Exception as exc:  # a bug or an unforeseen failure: still one line unless --debug
        if args.debug:
            raise
        print(f"{prog}: error: {_one_line(exc)} (an unexpected failure: rerun with --debug for the traceback)",
              file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())

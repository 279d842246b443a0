"""The vocabulary every command shares, written once (README "Using it"):

- ``--out`` (data file, or a folder for commands that write several) and ``--figure``, both with
  defaults under ``results/<command>/``; checked (suffix, writable) before any computation;
- grids ``start:stop:count`` (or ``v1,v2,...``) under the name of the swept variable (``--F``,
  ``--Omega``), single values through ``--set NAME=VALUE``; every number finite;
- ``--interface co-simulation|model-exchange`` and ``--states NAME,...`` on the time-domain
  commands, passed to the API only when given; ``--ssp FILE`` there (and on ``frf``,
  ``stability``, ``exposure``) instead of one FMU: a system of component FMUs;
- ``--json`` (strict JSON: NaN/inf become null), ``--no-progress``; the CLI adds ``--quiet``,
  ``--verbose`` and ``--debug`` to every command (``pysweep.cli.make_parser``).
"""
from __future__ import annotations

import argparse
import inspect
import json
import logging
import math
import numbers
import os
import sys
import tempfile
from pathlib import Path

from pysweep.errors import InputError

# numpy, FMPy and the build are imported inside the functions that need them: a command's parser
# and its argument checks run before any of them is loaded (tests/cli/test_startup.py)

RESULTS = Path("results")
MAX_GRID_POINTS = 100_000  # a grid is computed point by point: more is a typo, not a study
MAX_COUNT = 10_000_000  # periods, samples, steps: beyond this the arrays do not fit in memory
MAX_TOLERANCE = 0.1  # what the FMI 2.0 glue accepts, (0, 0.1]: a larger relative tolerance is no accuracy
MODEL_NAMES = ("nondimensional", "dimensional", "no-absorber", "no-absorber-dimensional", "linear", "duffing",
               "lorenz")  # pysweep.toolchain.MODELS, without importing the build (tests/cli/test_startup.py)
DATA_SUFFIXES = (".nc", ".zarr")
FIGURE_SUFFIXES = (".png", ".svg", ".pdf")
INTERFACES = {"co-simulation": "CoSimulation", "model-exchange": "ModelExchange"}
log = logging.getLogger("pysweep.cli")


# ---------------------------------------------------------------------------------- numbers
def fmt(x, digits: int = 4) -> str:
    """A number for a message: ``digits`` significant digits, ``none`` for a missing value."""
    if x is None:
        return "none"
    if isinstance(x, numbers.Integral) and not isinstance(x, bool):  # numpy's integers included
        return str(int(x))
    x = float(x)
    return f"{x:.{digits}g}" if math.isfinite(x) else str(x)


def interval(a, b, digits: int = 4) -> str:
    """``(lo, hi)`` whatever the sweep direction."""
    lo, hi = sorted((float(a), float(b)))
    return f"({fmt(lo, digits)}, {fmt(hi, digits)})"


def _number(text: str, what: str) -> float:
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise InputError(f"{what} {text!r} is not a number", value=text, rule="a real number",
                         fix=f"e.g. {what} 1.5") from None
    if not math.isfinite(value):
        raise InputError(f"{what} {text!r} is not finite", value=text, rule="numbers are finite",
                         fix=f"give a finite value to {what}")
    return value


def _argtype(check):
    """An argparse type from a checker that raises InputError (argparse reports it as one line)."""
    def convert(text):
        try:
            return check(text)
        except InputError as exc:
            raise argparse.ArgumentTypeError(exc.message + (f"; rule: {exc.rule}" if exc.rule else "")) from None
    convert.__name__ = check.__name__
    return convert


def _finite(text):
    return _number(text, "value")


def _positive(text):
    v = _number(text, "value")
    if not v > 0:
        raise InputError(f"{text!r} is not > 0", value=text, rule="a positive number")
    return v


def _nonnegative(text):
    v = _number(text, "value")
    if not v >= 0:
        raise InputError(f"{text!r} is negative", value=text, rule="a number >= 0")
    return v


def _count(text, minimum):
    try:
        v = int(text)
    except ValueError:
        raise InputError(f"{text!r} is not a whole number", value=text, rule="a whole number") from None
    if not minimum <= v <= MAX_COUNT:
        raise InputError(f"{text!r} is out of range", value=text, rule=f"{minimum} <= n <= {MAX_COUNT}")
    return v


def _tolerance(text):
    v = _number(text, "value")
    if not 0 < v <= MAX_TOLERANCE:
        raise InputError(f"{text!r} is not a relative tolerance in (0, {MAX_TOLERANCE:g}]", value=text,
                         rule=f"0 < tolerance <= {MAX_TOLERANCE:g}", fix="e.g. --tolerance 1e-8")
    return v


finite_float = _argtype(_finite)
positive_float = _argtype(_positive)
nonnegative_float = _argtype(_nonnegative)
positive_int = _argtype(lambda t: _count(t, 1))
nonnegative_int = _argtype(lambda t: _count(t, 0))
positive_int.__name__, nonnegative_int.__name__ = "positive_int", "nonnegative_int"
tolerance_float = _argtype(_tolerance)


def parse_assignments(items: list[str] | None, what: str = "--set") -> dict[str, float]:
    """``NAME=VALUE`` items -> {name: finite float}."""
    out: dict[str, float] = {}
    for item in items or []:
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or not name:
            raise InputError(f"{what} {item!r} is not of the form NAME=VALUE", value=item,
                             rule="NAME=VALUE, e.g. krnl2=2.7e-8", fix=f"write {what} NAME=VALUE")
        try:
            v = float(value)
        except ValueError:
            raise InputError(f"{what} {item!r}: {value!r} is not a number", value=value,
                             rule="the value is a real number", fix=f"e.g. {what} {name}=1.5") from None
        if not math.isfinite(v):
            raise InputError(f"{what} {item!r}: the value is not finite", value=value,
                             rule="parameters and start values are finite", fix=f"e.g. {what} {name}=1.5")
        if name in out and out[name] != v:
            raise InputError(f"{what} {name} is given twice ({out[name]:g} and {v:g})", value=item,
                             rule="one value per name", fix=f"keep one {what} {name}=...")
        out[name] = v
    return out


def parse_grid(text: str, name: str = "--F", *, positive: bool = False):
    """``start:stop:count`` (count points, both ends included) or ``v1,v2,...`` (or one value) ->
    a numpy array.

    Every value finite; 1 <= count <= MAX_GRID_POINTS; with ``positive`` every value > 0."""
    import numpy as np

    text = str(text).strip()
    example = f"{name} 0:500:251" if name == "--F" else f"{name} 1.4:2:61"
    if text.count(":") == 2:
        a, b, c = text.split(":")
        start, stop = _number(a, name), _number(b, name)
        try:
            count = float(c)
        except ValueError:
            count = None
        if count is None or count != int(count):
            raise InputError(f"{name} {text!r}: the count {c!r} is not a whole number", value=text,
                             rule="start:stop:count with a whole count", fix=f"e.g. {example}")
        if not 1 <= count <= MAX_GRID_POINTS:
            raise InputError(f"{name} {text!r} has {count:.0f} points", value=text,
                             rule=f"1 <= count <= {MAX_GRID_POINTS}", fix=f"e.g. {example}")
        if count > 1 and start == stop:
            raise InputError(f"{name} {text!r} repeats one value {int(count)} times", value=text,
                             rule="start != stop when count > 1", fix=f"e.g. {example}")
        values = np.linspace(start, stop, int(count))
    elif ":" in text:
        raise InputError(f"{name} {text!r} is not start:stop:count", value=text,
                         rule="start:stop:count, or v1,v2,...", fix=f"e.g. {example}")
    else:
        parts = text.split(",")
        if not text:
            raise InputError(f"{name} is empty", value=text, rule="start:stop:count, or v1,v2,...",
                             fix=f"e.g. {example}")
        if not all(p.strip() for p in parts):  # "1,,2" or "1,": a value left out, not dropped silently
            raise InputError(f"{name} {text!r} has an empty item", value=text, rule="v1,v2,... with a number each",
                             fix=f"e.g. {example}")
        if len(parts) > MAX_GRID_POINTS:
            raise InputError(f"{name} has {len(parts)} values", value=len(parts), rule=f"at most {MAX_GRID_POINTS}")
        values = np.array([_number(p.strip(), name) for p in parts])
    if positive and not np.all(values > 0):
        raise InputError(f"{name} {text!r} has values <= 0", value=text,
                         rule=f"{name.lstrip('-')} > 0 (the forcing period is 2 pi/{name.lstrip('-')})",
                         fix=f"e.g. {example}")
    return values


def grid_option(text: str) -> str:
    """argparse type of a grid: checked later with its name (``parse_grid``); kept as text."""
    return text


def states_option(text: str) -> list[str]:
    names = [s.strip() for s in text.split(",") if s.strip()]
    if not names:
        raise argparse.ArgumentTypeError(f"{text!r} names no state; e.g. --states xH,vH")
    return names


# ---------------------------------------------------------------------------------- arguments
def add_model_arguments(parser: argparse.ArgumentParser, *, fmu: bool = True) -> None:
    """--model, --mo, --set (and --fmu): the model of a command, as in every earlier version."""
    parser.add_argument("--model", default=None,
                        help=f"a shipped model ({', '.join(MODEL_NAMES)}) "
                        "or a Modelica class name inside --mo (default nondimensional; with --mo FILE.mo the "
                        "class the file is named after)")
    parser.add_argument("--mo", default=None, help="a .mo file of your own (its class: the file's name, or --model)")
    if fmu:
        parser.add_argument("--fmu", default=None, help="use this FMU instead of building one")
    parser.add_argument("--set", action="append", metavar="NAME=VALUE",
                        help="set a parameter to one value (repeatable), e.g. --set F=300")


def add_lyapunov_method_argument(parser: argparse.ArgumentParser) -> None:
    """``--lyapunov-method``: how the points' spectra are computed (``pysweep.timedomain.sweep.LYAPUNOV_METHODS``)."""
    parser.add_argument("--lyapunov-method", default="variational", choices=["variational", "floquet", "twin"],
                        help="variational (default): exact Floquet exponents where shooting verified a stable "
                        "periodic orbit, the compiled variational equations elsewhere (averaged longer where the "
                        "class is undecided), twin runs where the motion changed while averaged; floquet: Floquet "
                        "exponents, twin runs elsewhere; twin: twin runs everywhere")


def add_transient_rtol_argument(parser: argparse.ArgumentParser) -> None:
    """``--transient-rtol``: a sweep point's transient ends once it has settled (``sweep``'s keyword)."""
    has_n_transient = any("--n-transient" in a.option_strings for a in parser._actions)
    parser.add_argument("--transient-rtol", type=nonnegative_float, default=1e-9, metavar="RTOL",
                        help="end a point's transient early, at a whole period, once its stroboscopic states "
                        "repeat (period <= 16) to this relative tolerance (default 1e-9; 0: run every "
                        + ("--n-transient period)" if has_n_transient else "transient period in full)"))


def add_ssp_argument(parser: argparse.ArgumentParser, help: str | None = None) -> None:
    """--ssp: the system is an SSP of component FMUs (``pysweep compose``) instead of one FMU."""
    parser.add_argument("--ssp", default=None, metavar="FILE.ssp",
                        help=help or "a system of connected component FMUs (an SSP file, e.g. from pysweep compose) "
                        "instead of one FMU: the components' Model Exchange interfaces integrated as one ODE; "
                        "parameters as Component.name or name alone where unambiguous")


def add_fmi_arguments(parser: argparse.ArgumentParser) -> None:
    """--interface, --states, --tolerance (and --ssp): how a time-domain command steps the FMU."""
    add_ssp_argument(parser)
    parser.add_argument("--interface", choices=tuple(INTERFACES), default=None,
                        help="FMI interface that is stepped (default: co-simulation for pysweep FMUs, model exchange "
                        "with pysweep's integrator for others; the choice is stated in the result)")
    parser.add_argument("--states", type=states_option, default=None, metavar="NAME,...",
                        help="the continuous states, in order (default: those the FMU lists)")
    parser.add_argument("--tolerance", type=tolerance_float, default=1e-8,
                        help=f"relative tolerance of the FMU's integrator, in (0, {MAX_TOLERANCE:g}] (default 1e-8)")
    add_forcing_frequency_argument(parser)


def add_forcing_frequency_argument(parser: argparse.ArgumentParser) -> None:
    """--forcing-frequency NAME: the forcing-frequency parameter, for any model (one flag, every command)."""
    parser.add_argument("--forcing-frequency", default=None, metavar="NAME",
                        help="the forcing-frequency parameter (default: the one the model declares by its "
                        "description; required for a model that declares none)")


def forcing_frequency(args, declared: str | None, names) -> str:
    """The forcing-frequency parameter of a command: --forcing-frequency (a parameter of the model),
    else the one the model declares; one InputError naming the flag if neither."""
    from pysweep.errors import UnknownNameError

    given = getattr(args, "forcing_frequency", None)
    if given is not None:
        if given not in names:
            raise UnknownNameError(given, "parameter", list(names))
        return given
    if declared is None:
        raise InputError("the model declares no forcing frequency and no --forcing-frequency was given", value=None,
                         rule="a forced model's frequency is the parameter described as its 'forcing frequency', "
                         "or the one named", fix="--forcing-frequency NAME (e.g. --forcing-frequency w)")
    return declared


def add_output_arguments(parser: argparse.ArgumentParser, command: str, *, data: str = ".nc",
                         figure: bool = True, folder: bool = False) -> None:
    """--out (file or folder), --figure, --json, --no-progress."""
    default = RESULTS / command if folder else RESULTS / command / f"{command}{data}"
    parser.add_argument("--out", default=str(default),
                        help=f"{'folder' if folder else 'data file (.nc or .zarr)'} (default {default})")
    if figure:
        fig = RESULTS / command / f"{command}.png"
        where = f"OUT/{command}.png" if folder else "next to --out, .png"
        parser.add_argument("--figure", default=None,
                            help=f"figure file: .png, .svg or .pdf (default {where}: {fig})")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON on stdout")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def show_progress(args) -> bool:
    """Progress bars only when asked for and when stderr (where tqdm draws) is a terminal."""
    return not getattr(args, "no_progress", False) and not getattr(args, "quiet", False) and sys.stderr.isatty()


# ---------------------------------------------------------------------------------- paths
def check_writable(path, what: str, *, directory: bool = False, suffixes=None) -> Path:
    """Refuse (InputError) an output path that cannot be written, without creating anything:
    a wrong suffix, an existing path of the other kind (file vs folder), or a nearest existing
    ancestor that is not a writable folder (probed with a temporary file, since root passes
    ``os.access``)."""
    p = Path(path)
    if suffixes is not None and p.suffix.lower() not in suffixes:
        raise InputError(f"{what} {str(p)!r} has an unknown suffix", value=str(p),
                         rule=f"{what} ends in {' or '.join(suffixes)}", fix=f"e.g. {what} result{suffixes[0]}")
    if p.exists():
        is_dir_kind = directory or p.suffix.lower() == ".zarr"
        if p.suffix.lower() == ".zarr" and p.is_dir() and any(p.iterdir()) and not any(
                (p / m).exists() for m in (".zgroup", ".zattrs", "zarr.json")):
            raise InputError(f"{what} {str(p)!r} is a folder that is not a Zarr store", value=str(p),
                             rule=f"{what} replaces only a Zarr store", fix=f"choose another {what}")
        if p.is_dir() and not is_dir_kind:
            raise InputError(f"{what} {str(p)!r} is a folder", value=str(p), rule=f"{what} names a file",
                             fix=f"e.g. {what} {p / ('result' + (suffixes or ('.nc',))[0])}")
        if not p.is_dir() and is_dir_kind:
            raise InputError(f"{what} {str(p)!r} is a file", value=str(p), rule=f"{what} names a folder",
                             fix=f"choose another {what}")
    ancestor = p if p.is_dir() else p.parent
    while not ancestor.exists():
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise InputError(f"{what} {str(p)!r} cannot be created: {str(ancestor)!r} is a file", value=str(p),
                         rule=f"{what} lies in a folder you can write", fix=f"choose another {what}")
    try:
        fd, probe = tempfile.mkstemp(dir=ancestor, prefix=".pysweep-probe-")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise InputError(f"{what} {str(p)!r} is not writable ({exc.strerror} in {str(ancestor)!r})",
                         value=str(p), rule=f"{what} lies in a folder you can write",
                         fix=f"choose another {what}") from None
    if p.is_file() and not os.access(p, os.W_OK):
        raise InputError(f"{what} {str(p)!r} is read-only", value=str(p), rule=f"{what} can be replaced",
                         fix=f"choose another {what}")
    return p


def check_outputs(args, *, out_suffixes=DATA_SUFFIXES, folder: bool = False) -> None:
    """Check --out / --figure / --store of a command before it computes anything; an unset
    --figure goes next to --out (``OUT.png``, or ``OUT/<command>.png`` for a folder)."""
    if hasattr(args, "figure") and args.figure is None and getattr(args, "out", None) is not None:
        out = Path(args.out)
        args.figure = str(out / f"{args.command}.png" if folder else out.with_suffix(".png"))
    if getattr(args, "out", None) is not None:
        check_writable(args.out, "--out", directory=folder, suffixes=None if folder else out_suffixes)
    if getattr(args, "figure", None) is not None:
        check_writable(args.figure, "--figure", suffixes=FIGURE_SUFFIXES)
    if getattr(args, "store", None) is not None:
        check_writable(args.store, "--store", directory=True, suffixes=(".zarr",))


# ---------------------------------------------------------------------------------- FMUs
def check_fmu(path) -> Path:
    """Refuse (InputError) an --fmu that pysweep cannot load, before any computation: missing, a
    folder, not a zip, no or unreadable modelDescription.xml, no binary for this platform."""
    from pysweep.fmi.check import check_fmu as check

    return check(path, what="--fmu")


def check_mo(path) -> Path:
    """Refuse (InputError) a --mo that is missing, not UTF-8 text, or a folder that is not a
    Modelica library (a library root or package folder is accepted with --model Package.Class)."""
    p = Path(path)
    if p.is_dir() and ((p / "package.mo").is_file() or any(p.glob("*/package.mo"))):
        return p  # resolved (and its class file located) by pysweep.toolchain.resolve_model
    if not p.is_file():
        raise InputError(f"--mo {str(p)!r} {'is a folder' if p.is_dir() else 'does not exist'}", value=str(p),
                         rule="--mo names a Modelica .mo file or a library folder (with package.mo)",
                         fix="give the path of the .mo file, or a library root with --model Package.Class")
    try:
        p.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(f"--mo {str(p)!r} is not UTF-8 text (byte {exc.start})", value=str(p),
                         rule="Modelica files are UTF-8", fix="save the file as UTF-8") from None
    return p


def check_ssp(path) -> Path:
    """Refuse (InputError) an --ssp that pysweep cannot run, before any computation: missing, not an
    SSP 1.0 file, or a system that breaks a rule (a missing FMU, unit-mismatched ports, an
    unconnected input, an algebraic loop, ...; ``pysweep.fmi.ssp.check_system``)."""
    p = Path(path)
    if not p.is_file() or p.suffix.lower() != ".ssp":
        what = "does not exist" if not p.exists() else "is not a file" if not p.is_file() else "does not end in .ssp"
        raise InputError(f"--ssp {str(p)!r} {what}", value=str(p), rule="--ssp names an .ssp file",
                         fix="write one with pysweep compose --out FILE.ssp")
    from pysweep.fmi.composed_base import SSPFile

    SSPFile.open(p)  # read and checked: the system's first broken rule, in one line
    return p


def model_name(args) -> str | None:
    """--model, else the application's default model (``pysweep.app.defaults.MODEL``; the library
    has none), or None with --mo (the library then takes the class the file is named after)."""
    from pysweep.app.defaults import MODEL

    return args.model or (None if getattr(args, "mo", None) else MODEL)


#: the shipped models of the paper (``pysweep build --model``): their phase figures plot the hand-arm
#: displacement xa, the paper's choice
PAPER_MODELS = ("nondimensional", "dimensional", "no-absorber", "no-absorber-dimensional")
#: those in the paper's scaled form, where Table 1's physical axes (ω = Ω ω_1, x = y x_0) apply
PAPER_SCALED_MODELS = ("nondimensional", "no-absorber")


def paper_model(args) -> str | None:
    """The shipped model of the paper a command runs (--model or the default; no --fmu, --mo or
    --ssp), else None: a user's model, whose figures take their units and names from the model."""
    if not hasattr(args, "model") or any(getattr(args, f, None) for f in ("fmu", "mo", "ssp")):
        return None
    name = model_name(args)
    return name if name in PAPER_MODELS else None


def physical_axes(args) -> bool:
    """Whether a command's figures get Table 1's physical axes (``physical=`` of ``pysweep.plots``):
    for the paper's scaled models only."""
    return paper_model(args) in PAPER_SCALED_MODELS


def fmu_path(args) -> Path:
    """The model file of a command: --ssp (checked), --fmu (checked) or the --model/--mo build
    (cached)."""
    if getattr(args, "ssp", None):
        given = [f for f in ("fmu", "mo") if getattr(args, f, None)]
        if given:
            raise InputError(f"--ssp and --{given[0]} both name the system", value=args.ssp,
                             rule="the system is one FMU (--fmu, --model/--mo) or one SSP (--ssp)",
                             fix=f"drop --{given[0]} or --ssp")
        return check_ssp(args.ssp)
    if getattr(args, "fmu", None):
        path = check_fmu(args.fmu)
    else:
        if getattr(args, "mo", None):
            check_mo(args.mo)
        from pysweep.toolchain import build_fmu

        built = build_fmu(model_name(args), mo_path=args.mo)
        path = Path(built.path)
        log.info("FMU of %s: %s (%s)", built.model, path, "reused" if built.reused else "built")
    return path


def open_the_system(args, **keywords):
    """The system of a time-domain command: the FMU of --fmu/--model/--mo (``FMUSystem``) or the
    composed system of --ssp (``pysweep.fmi.composed``), with --set, --tolerance and the FMI
    keywords the user gave (``pysweep.fmi.system.open_system``)."""
    from pysweep.fmi.system import open_system

    return open_system(fmu_path(args), parameters=parse_assignments(getattr(args, "set", None)),
                       tolerance=getattr(args, "tolerance", 1e-8), **fmi_keywords(args, open_system), **keywords)


def _accepts(fn, name: str) -> bool:
    params = inspect.signature(fn).parameters
    return name in params or any(p.kind is p.VAR_KEYWORD for p in params.values())


def fmi_keywords(args, fn) -> dict:
    """``interface=`` / ``states=`` for ``fn`` when the user gave them (and only then). Refused
    clearly when this version of ``fn`` does not take them."""
    kw = {}
    if getattr(args, "interface", None) is not None:
        kw["interface"] = args.interface
    if getattr(args, "states", None) is not None:
        kw["states"] = args.states
    if getattr(args, "forcing_frequency", None) is not None:
        kw["forcing_frequency"] = args.forcing_frequency
    for name in list(kw):
        if not _accepts(fn, name):
            if name == "states" and _accepts(fn, "state_names"):
                kw["state_names"] = kw.pop("states")
            elif name == "forcing_frequency" and _accepts(fn, "omega_name"):
                kw["omega_name"] = kw.pop("forcing_frequency")
            elif name == "interface" and kw[name] == "co-simulation":
                kw.pop(name)  # the default of every time-domain analysis
            else:
                raise InputError(f"--{name} {kw[name]!r} is not supported by {fn.__qualname__} in this version",
                                 value=kw[name], rule=f"--{name} needs the {name}= keyword of the API",
                                 fix=f"drop --{name}")
    return kw


# ---------------------------------------------------------------------------------- output
def _clean(obj):
    """JSON-ready: numpy scalars/arrays to Python, NaN/inf to None (strict JSON), paths to str."""
    import numpy as np

    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _clean(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) else None  # full precision: JSON is for machines
    if isinstance(obj, (str, type(None))):
        return obj
    return str(obj)


def emit(args, summary: dict, text: str) -> None:
    """The result on stdout: strict JSON with --json, else the text (nothing else goes to stdout)."""
    log.info("done: %s", ", ".join(f"{k} {v}" for k, v in summary.items() if k in ("out", "figure", "store")))
    if getattr(args, "json", False):
        print(json.dumps(_clean(summary), indent=1, allow_nan=False))
    else:
        print(text)

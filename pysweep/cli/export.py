"""pysweep export: an FMU with its reference result, options file and README, in the FMI
cross-check layout (pysweep.build.export)."""
from __future__ import annotations

from pysweep.build.export import export_fmu
from pysweep.cli.common import emit, parse_assignments


def add_parser(sub) -> None:
    p = sub.add_parser("export", help="lay out an FMU with a reference result in the FMI cross-check layout")
    p.add_argument("--model", default="nondimensional",
                   help="short name (nondimensional, dimensional, linear, duffing, lorenz) or class name")
    p.add_argument("--mo", default=None, help="a .mo file, or a library root with --model Package.Class")
    p.add_argument("--out", default="results/export", help="folder that receives fmus/<version>/<type>/... "
                   "(default: results/export)")
    p.add_argument("--fmi-version", type=int, default=2, choices=[2, 3], help="FMI version of the FMU (default 2)")
    p.add_argument("--interface", default="co-simulation", choices=["co-simulation", "model-exchange"],
                   help="reference from the FMU's co-simulation (its own integrator, default) or model exchange")
    p.add_argument("--set", action="append", metavar="NAME=VALUE", help="parameter value for the reference run")
    p.add_argument("--input", action="append", metavar="NAME=VALUE", help="constant input value (e.g. Fext=10)")
    p.add_argument("--stop-time", type=float, default=None, help="default: the model's DefaultExperiment")
    p.add_argument("--step-size", type=float, default=None, help="output step (default: the DefaultExperiment's)")
    p.add_argument("--tolerance", type=float, default=None, help="relative tolerance (default: the DefaultExperiment's)")
    p.add_argument("--cache-dir", default=None, help="FMU cache folder (default: the user cache)")
    p.add_argument("--json", action="store_true", help="print the exported folder as JSON on stdout")
    p.set_defaults(func=run)


def run(args) -> int:
    r = export_fmu(args.model, args.out, mo_path=args.mo, fmi_version=args.fmi_version,
                   fmi_type={"co-simulation": "cs", "model-exchange": "me"}[args.interface],
                   parameters=parse_assignments(args.set), inputs=parse_assignments(args.input, "--input"),
                   stop_time=args.stop_time, step_size=args.step_size, tolerance=args.tolerance,
                   cache_dir=args.cache_dir)
    emit(args, {"command": "export", "out": str(r.directory)}, str(r.directory))
    return 0

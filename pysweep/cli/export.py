"""pysweep export: an FMU with its reference result, options file and README, in the FMI
cross-check layout (pysweep.toolchain.export)."""
from __future__ import annotations

from pysweep.app.defaults import MODEL
from pysweep.cli.budget import add_budget_argument, check_budget, table_bytes
from pysweep.cli.common import MODEL_NAMES, check_mo, emit, model_name, parse_assignments, positive_float, tolerance_float


def add_parser(sub) -> None:
    p = sub.add_parser("export", help="lay out an FMU with a reference result in the FMI cross-check layout")
    p.add_argument("--model", default=None,
                   help=f"short name ({', '.join(MODEL_NAMES)}) or class name (default {MODEL}; with --mo "
                   "FILE.mo the class the file is named after)")
    p.add_argument("--mo", default=None, help="a .mo file, or a library root with --model Package.Class")
    p.add_argument("--out", default="results/export", help="folder that receives fmus/<version>/<type>/... "
                   "(default: results/export)")
    p.add_argument("--fmi-version", type=int, default=2, choices=[2, 3], help="FMI version of the FMU (default 2)")
    p.add_argument("--interface", default="co-simulation", choices=["co-simulation", "model-exchange"],
                   help="reference from the FMU's co-simulation (its own integrator, default) or model exchange")
    p.add_argument("--set", action="append", metavar="NAME=VALUE", help="parameter value for the reference run")
    p.add_argument("--input", action="append", metavar="NAME=VALUE", help="constant input value (e.g. Fext=10)")
    p.add_argument("--stop-time", type=positive_float, default=None,
                   help="end of the reference run (default: the model's DefaultExperiment)")
    p.add_argument("--step-size", type=positive_float, default=None, help="output step (default: the DefaultExperiment's)")
    p.add_argument("--tolerance", type=tolerance_float, default=None,
                   help="relative tolerance, in (0, 0.1] (default: the DefaultExperiment's)")
    p.add_argument("--cache-dir", default=None, help="FMU cache folder (default: the user cache)")
    p.add_argument("--json", action="store_true", help="print the exported folder as JSON on stdout")
    add_budget_argument(p)
    p.set_defaults(func=run)


def run(args) -> int:
    parameters, inputs = parse_assignments(args.set), parse_assignments(args.input, "--input")
    if args.mo is not None:
        check_mo(args.mo)
    if args.stop_time is not None and args.step_size is not None:  # before the build; the export checks again
        check_budget(args, table_bytes(args.stop_time / args.step_size, 2, csv=True), "the reference result")
    from pysweep.toolchain.export import export_fmu

    r = export_fmu(model_name(args), args.out, mo_path=args.mo, fmi_version=args.fmi_version,
                   fmi_type={"co-simulation": "cs", "model-exchange": "me"}[args.interface],
                   parameters=parameters, inputs=inputs, stop_time=args.stop_time, step_size=args.step_size,
                   tolerance=args.tolerance, cache_dir=args.cache_dir, budget=args.budget)
    emit(args, {"command": "export", "out": str(r.directory)}, str(r.directory))
    return 0

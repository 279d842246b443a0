"""pysweep build: compile Modelica models to FMUs (or reuse the cached ones)."""
from __future__ import annotations

from pysweep.cli.common import MODEL_NAMES, check_mo, check_writable, emit


def add_parser(sub) -> None:
    p = sub.add_parser("build", help="build the FMU of a model (prints the path of each FMU)")
    p.add_argument("--model", action="append", default=None,
                   help=f"short name ({', '.join(MODEL_NAMES)}), a class name, "
                   "or 'all' (default: all shipped models); repeatable")
    p.add_argument("--mo", default=None, help="a .mo file of your own (then --model is its class name)")
    p.add_argument("--backend", default="rumoca", choices=["rumoca", "openmodelica"],
                   help="Modelica front end: rumoca (default, pinned) or OpenModelica's buildModelFMU")
    p.add_argument("--force", action="store_true", help="rebuild even if cached")
    p.add_argument("--fmi-version", type=int, default=2, choices=[2, 3], help="FMI version of the FMU (default 2)")
    p.add_argument("--cache-dir", default=None,
                   help="folder of the FMU cache (default $PYSWEEP_CACHE_DIR or ~/.cache/pysweep/fmus)")
    p.add_argument("--json", action="store_true", help="print the FMUs as JSON on stdout")
    p.set_defaults(func=run)


def run(args) -> int:
    if args.cache_dir is not None:
        check_writable(args.cache_dir, "--cache-dir", directory=True)
    if args.mo is not None:
        check_mo(args.mo)
    names = args.model or ([None] if args.mo else ["all"])
    from pysweep.toolchain import MODELS, build_fmu  # after the arguments are checked

    if "all" in names:
        names = list(MODELS)
    built = [build_fmu(name, mo_path=args.mo, cache_dir=args.cache_dir, backend=args.backend, force=args.force,
                       fmi_version=args.fmi_version)
             for name in names]
    emit(args, {"command": "build", "fmus": [{"path": str(b.path), "reused": b.reused, "model": b.model}
                                             for b in built]},
         "\n".join(f"{b.path}\t{'reused' if b.reused else 'built'}\t{b.model}" for b in built))
    return 0

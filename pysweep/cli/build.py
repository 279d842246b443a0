"""pysweep build: compile Modelica models to FMUs (or reuse the cached ones)."""
from __future__ import annotations

from pysweep import build_fmu
from pysweep.build import MODELS


def add_parser(sub) -> None:
    p = sub.add_parser("build", help="build the FMU of a model (prints the path of each FMU)")
    p.add_argument("--model", action="append", default=None,
                   help="short name (nondimensional, dimensional, linear, duffing, lorenz), a class name, "
                   "or 'all' (default: all shipped models); repeatable")
    p.add_argument("--mo", default=None, help="a .mo file of your own (then --model is its class name)")
    p.add_argument("--backend", default="rumoca", choices=["rumoca", "openmodelica"])
    p.add_argument("--force", action="store_true", help="rebuild even if cached")
    p.add_argument("--cache-dir", default=None)
    p.add_argument("--fmi-version", type=int, default=2, choices=[2, 3], help="FMI version of the FMU (default 2)")
    p.set_defaults(func=run)


def run(args) -> int:

    names = args.model or ([None] if args.mo else ["all"])
    if "all" in names:
        names = list(MODELS)
    for name in names:
        built = build_fmu(name, mo_path=args.mo, cache_dir=args.cache_dir, backend=args.backend, force=args.force,
                           fmi_version=args.fmi_version)
        print(f"{built.path}\t{'reused' if built.reused else 'built'}\t{built.model}")
    return 0

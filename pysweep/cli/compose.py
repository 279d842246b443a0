"""pysweep compose: the machine, hand-arm system and absorber as connected component FMUs in an
SSP 1.0 file (pysweep.fmi.ssp)."""
from __future__ import annotations

from pysweep.cli.common import emit, parse_assignments, positive_float


def add_parser(sub) -> None:
    p = sub.add_parser("compose", help="write the system as connected component FMUs in an SSP file (.ssp)")
    p.add_argument("--form", default="nondimensional", choices=["nondimensional", "dimensional"],
                   help="the shipped components' form: nondimensional (the analyses' scaled model, default) or "
                   "dimensional (SI units)")
    p.add_argument("--machine", default=None, metavar="FILE.fmu",
                   help="an FMI 2.0 co-simulation FMU to use as the machine (inputs Fha, FN, Fext; outputs xH, vH)")
    p.add_argument("--hand-arm", default=None, metavar="FILE.fmu",
                   help="an FMU to use as the hand-arm system (inputs xH, vH; output Fha)")
    group = p.add_mutually_exclusive_group()
    group.add_argument("--absorber", default=None, metavar="FILE.fmu",
                       help="an FMU to use as the absorber (inputs xH, vH; output FN, the force the machine "
                       "transmits into it)")
    group.add_argument("--no-absorber", action="store_true", help="leave the absorber out (the machine's FN is 0)")
    p.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="a value in the parameter set, as Component.name or name alone where one component has it "
                   "(repeatable), e.g. --set F=300 --set Absorber.krnl2=2.7e-8")
    p.add_argument("--step-size", type=positive_float, default=None,
                   help="macro step suggested to fixed-step masters (default: the machine's output step)")
    p.add_argument("--cache-dir", default=None, help="FMU cache folder (default: the user cache)")
    p.add_argument("--out", default="results/compose/system.ssp", help="the .ssp file (default: results/compose/system.ssp)")
    p.add_argument("--json", action="store_true", help="print the result as one JSON document")
    p.set_defaults(func=run)


def run(args) -> int:
    from pathlib import Path

    from pysweep.cli.common import check_writable

    parameters = parse_assignments(args.set)
    out = check_writable(args.out, "--out", suffixes=(".ssp",))
    from pysweep.app.compose import compose
    from pysweep.fmi.ssp import write_ssp  # after the arguments are checked

    system = compose(form=args.form, machine=args.machine, hand_arm=args.hand_arm, absorber=args.absorber,
                     with_absorber=not args.no_absorber, parameters=parameters, step_size=args.step_size,
                     cache_dir=args.cache_dir)
    path = write_ssp(system, out)
    summary = {"command": "compose", "out": str(path), "system": system.name,
               "components": {c.name: c.description for c in system.components},
               "connections": [f"{c.start} -> {c.end}" for c in system.connections],
               "parameter_set": system.parameter_sets[0].name, "step_size": system.step_size}
    lines = [f"{system.name}: {', '.join(c.name for c in system.components)}, {len(system.connections)} connections, "
             f"parameter set {system.parameter_sets[0].name!r}, macro step {system.step_size:g}",
             *[f"  {c.name}: {c.description}" for c in system.components], str(Path(path))]
    emit(args, summary, "\n".join(lines))
    return 0

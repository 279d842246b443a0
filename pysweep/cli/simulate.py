"""pysweep simulate: one time simulation, written as CSV/NetCDF/Zarr, with a plot."""
from __future__ import annotations

from pathlib import Path

from pysweep import build_fmu, simulate
from pysweep.cli.common import add_model_arguments, parse_assignments
from pysweep.simulate import plot_simulation


def add_parser(sub) -> None:
    p = sub.add_parser("simulate", help="one time simulation of an FMU")
    add_model_arguments(p)
    p.add_argument("--start", action="append", metavar="STATE=VALUE", help="start value of a state (repeatable)")
    p.add_argument("--stop-time", type=float, default=200.0)
    p.add_argument("--output-interval", type=float, default=None)
    p.add_argument("--tolerance", type=float, default=1e-8)
    p.add_argument("--fmi-type", default="CoSimulation", choices=["CoSimulation", "ModelExchange"])
    p.add_argument("--variables", nargs="*", default=None, help="variables to record (default: the states)")
    p.add_argument("--output", default="results/simulation.nc", help="result file: .csv, .nc or .zarr")
    p.add_argument("--plot", default=None, help="figure file (default: next to --output, .png)")
    p.set_defaults(func=run)


def run(args) -> int:

    fmu = args.fmu or build_fmu(args.model, mo_path=args.mo).path
    result = simulate(fmu, stop_time=args.stop_time, parameters=parse_assignments(args.set),
                      start_values=parse_assignments(args.start, "--start"), output=args.variables,
                      output_interval=args.output_interval, tolerance=args.tolerance, fmi_type=args.fmi_type)
    out = result.write(args.output)
    fig = plot_simulation(result, args.plot or Path(args.output).with_suffix(".png"))
    print(f"{out}\n{fig}")
    return 0

"""pysweep simulate: one time simulation, written as CSV/NetCDF/Zarr, with a plot."""
from __future__ import annotations

import os
from pathlib import Path

from pysweep.cli.budget import add_budget_argument, check_budget, table_bytes
from pysweep.cli.common import (
    add_fmi_arguments,
    add_model_arguments,
    add_output_arguments,
    check_outputs,
    emit,
    fmt,
    fmu_path,
    parse_assignments,
    positive_float,
)
from pysweep.errors import InputError


def add_parser(sub) -> None:
    p = sub.add_parser("simulate", help="one time simulation of an FMU")
    add_model_arguments(p)
    add_fmi_arguments(p)
    p.add_argument("--start", action="append", metavar="STATE=VALUE", help="start value of a state (repeatable)")
    p.add_argument("--stop-time", type=positive_float, default=200.0, help="end of the simulation (default 200)")
    p.add_argument("--output-interval", type=positive_float, default=None,
                   help="time between recorded samples (default: stop time / 2000)")
    p.add_argument("--input", action="append", metavar="NAME=SIGNAL",
                   help="drive an input: NAME=FILE.csv (time, then the column NAME), NAME=FILE.csv:COLUMN, or an "
                   "expression of t, e.g. \"Fext=100*sin(1.6903*t)\" (repeatable; pysweep.timedomain.inputs)")
    p.add_argument("--variables", nargs="*", default=None,
                   help="other variables to record besides the states (--states, or every state of the FMU; "
                   "default: the states only)")
    add_output_arguments(p, "simulate")
    add_budget_argument(p)
    p.set_defaults(func=run)


def _write(result, out: str) -> str:
    from pysweep.results import write_dataset

    path = Path(out)
    if path.suffix.lower() != ".csv":
        return str(write_dataset(result.to_dataset(), path))
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp.csv")  # atomic: a reader never sees half a file
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        result.write(tmp)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return str(path)


def _recorded(args, fmu) -> list[str] | None:
    """The recorded variables: the states (--states, or the FMU's) and then --variables; None for
    the API's default (the states)."""
    if not args.variables:
        return list(args.states) if args.states else None
    from pysweep.fmi.check import read_info

    states = list(args.states or read_info(fmu).states)
    return states + [v for v in args.variables if v not in states]


def _n_samples(args) -> int:
    """Samples the run records (capped far above any budget: a tiny interval makes the ratio inf)."""
    interval = args.output_interval or args.stop_time / 2000
    return int(min(args.stop_time / interval, 1e18)) + 2


def run(args) -> int:
    check_outputs(args, out_suffixes=(".csv", ".nc", ".zarr"))
    parameters, starts = parse_assignments(args.set), parse_assignments(args.start, "--start")
    if args.variables is not None and not args.variables:
        raise InputError("--variables names nothing", value=args.variables, rule="at least one variable",
                         fix="drop --variables (the states are recorded)")
    csv = Path(args.out).suffix.lower() == ".csv"
    n_columns = 1 + max(1, len(args.states or ()) + len(args.variables or ()))
    check_budget(args, table_bytes(_n_samples(args), n_columns, csv=csv), "the simulation")  # a lower bound
    from pysweep.timedomain.inputs import parse_inputs

    signals = parse_inputs(args.input)  # before the FMU is built: a bad signal fails fast
    fmu = fmu_path(args)  # checked (--fmu, --ssp) or built, before the analysis is imported
    from pysweep.app.simulate import simulate
    from pysweep.fmi.check import read_info
    from pysweep.plots.timedomain import plot_simulation

    if args.forcing_frequency is not None and args.forcing_frequency not in read_info(fmu).parameters:
        from pysweep.errors import UnknownNameError

        raise UnknownNameError(args.forcing_frequency, "parameter", list(read_info(fmu).parameters))
    output = _recorded(args, fmu)
    n_columns = 1 + len(output if output is not None else read_info(fmu).states)
    check_budget(args, table_bytes(_n_samples(args), n_columns, csv=csv), "the simulation")
    result = simulate(fmu, stop_time=args.stop_time, parameters=parameters, start_values=starts, output=output,
                      output_interval=args.output_interval, tolerance=args.tolerance,
                      interface=args.interface, inputs=signals)
    out = _write(result, args.out)
    fig = str(plot_simulation(result, args.figure))
    t_end = float(result.time[-1]) if len(result.time) else None
    success, message = result.success, result.message
    if success and (t_end is None or t_end < args.stop_time - 1e-9 * max(1.0, abs(args.stop_time))):
        # the FMU gave up early (fmi2Discard) but the record reads like a finished run
        success, message = False, f"the FMU stopped at t = {fmt(t_end, 6)} before the stop time {fmt(args.stop_time, 6)}"
    summary = {"command": "simulate", "success": success, "status": result.status if success else 1,
               "message": message, "n_samples": int(len(result.time)), "t_end": t_end,
               "parameters": result.parameters, "interface": result.settings.get("interface", args.interface),
               "variables": list(result.values), "out": out, "figure": fig}
    emit(args, summary, f"{message}: t = 0 to {fmt(t_end, 6)}, {len(result.time)} samples\n{out}\n{fig}")
    return 0 if success else 1

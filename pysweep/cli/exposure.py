"""``pysweep exposure``: ISO 5349-1 vibration exposure at the handle (a_hw, A(8), daily time to the
EU action/limit values; the hand-arm mass as a secondary value) at one operating point or over an
F–Ω grid, with and without the absorber. Argument parsing only; the work is in ``pysweep.app.exposure``."""
from __future__ import annotations

from pysweep.cli.common import (
    add_output_arguments,
    add_ssp_argument,
    check_outputs,
    check_ssp,
    emit,
    finite_float,
    grid_option,
    nonnegative_float,
    parse_assignments,
    parse_grid,
    positive_int,
    show_progress,
)
from pysweep.errors import InputError

# the analysis (and the execution, ISO 5349-1 and results modules) are imported by the command,
# after its arguments are checked (tests/cli/test_startup.py)

DEFAULT_POINT = {"F": 100.0, "Omega": 1.6903}


def add_parser(sub) -> None:
    p = sub.add_parser("exposure", help="ISO 5349-1 exposure at the handle (a_hw, A(8), time to 2.5/5 m/s²), "
                       "with and without the absorber")
    p.add_argument("--F", type=grid_option, default=None,
                   help="F grid start:stop:count or v1,v2,... (one value: --set F=VALUE; default 100)")
    p.add_argument("--Omega", dest="Omega", type=grid_option, default=None,
                   help="Ω grid start:stop:count or v1,v2,... (one value: --set Omega=VALUE; default 1.6903)")
    p.add_argument("--force-N", type=nonnegative_float, default=None,
                   help="physical force amplitude (N) instead of F (needs --f-hz)")
    p.add_argument("--f-hz", type=finite_float, default=None, help="physical frequency (Hz) instead of Ω")
    p.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="set a parameter (applied to each model that has it; repeatable); F and Omega too")
    p.add_argument("--hours", type=finite_float, default=8.0, help="daily exposure time in hours, 0-24 (default 8)")
    p.add_argument("--axis-factor", type=finite_float, default=1.0,
                   help="a_hv = factor × a_hw of the one modelled axis (1.0-1.7; default 1.0)")
    p.add_argument("--n-harmonics", type=positive_int, default=7, help="H of the HBM (default 7)")
    p.add_argument("--method", default="auto", choices=["auto", "hbm", "time-domain"],
                   help="HBM where the point is a verified stable periodic orbit and the time domain elsewhere "
                   "(auto, default), or one of them everywhere")
    p.add_argument("--no-baseline", action="store_true", help="only the model with the absorber")
    add_ssp_argument(p, help="the system with the absorber as an SSP of component FMUs (e.g. pysweep compose "
                     "--absorber another team's FMU): HBM on its derivatives, time domain on its Model Exchange "
                     "composition, the handle being the machine's xH, vH; the baseline stays the shipped no-absorber "
                     "model")
    p.add_argument("--workers", type=positive_int, default=1, help="processes for the time-domain columns")
    p.add_argument("--scheduler", default=None, help="Dask scheduler address")
    add_output_arguments(p, "exposure")
    p.set_defaults(func=run_exposure)


def _axis(args, name: str, given: dict):
    """The F or Ω values: the grid option, or --set NAME=VALUE, or the default point (not both)."""
    import numpy as np

    text = getattr(args, name)
    if text is not None and name in given:
        raise InputError(f"{name} is given twice (--{name} {text} and --set {name}={given[name]:g})", value=text,
                         rule=f"a grid is --{name} start:stop:count, one value --set {name}=VALUE", fix="keep one of them")
    if text is not None:
        return parse_grid(text, f"--{name}", positive=name == "Omega")
    value = given.pop(name, DEFAULT_POINT[name])
    if name == "Omega" and not value > 0:
        raise InputError(f"--set Omega={value:g}", value=value, rule="Omega > 0", fix="e.g. --set Omega=1.6903")
    return np.array([float(value)])


def _operating_grid(args, given: dict):
    import numpy as np

    if (args.force_N is None) != (args.f_hz is None):
        raise InputError("--force-N and --f-hz go together", value=[args.force_N, args.f_hz],
                         rule="a physical operating point is a force amplitude (N) and a frequency (Hz)",
                         fix="pass both, or use --F and --Omega")
    if args.force_N is not None:
        if args.F is not None or args.Omega is not None or "F" in given or "Omega" in given:
            raise InputError("--force-N/--f-hz and F/Omega both given", value=[args.force_N, args.f_hz],
                             rule="the operating point is given once", fix="drop --F/--Omega/--set F=/--set Omega=")
        if not args.f_hz > 0:
            raise InputError(f"--f-hz {args.f_hz}", value=args.f_hz, rule="frequency > 0 Hz", fix="e.g. --f-hz 110")
        from pysweep.app.exposure import NOMINAL

        return (np.array([float(NOMINAL.F_of(args.force_N, args.f_hz))]),
                np.array([float(NOMINAL.Omega_of(args.f_hz))]))
    return _axis(args, "F", given), _axis(args, "Omega", given)


def run_exposure(args) -> int:
    import numpy as np

    from pysweep.app.iso5349 import check_hours, format_duration, vibration_total_value  # light: numpy only

    given = parse_assignments(args.set)
    F, Om = _operating_grid(args, given)
    check_hours(args.hours)
    vibration_total_value(1.0, args.axis_factor)  # checks the factor
    grid = F.size * Om.size > 1  # a single point has no map to draw: its figure is not written
    check_outputs(args)
    from pysweep.results import write_dataset
    from pysweep.runner.execution import check_execution

    check_execution(workers=args.workers, scheduler=args.scheduler)
    from pysweep.app.exposure import compare_absorber, comparison_dataset, plot_exposure, point_from_map, ratio

    with_absorber = str(check_ssp(args.ssp)) if args.ssp else "nondimensional"
    models = (with_absorber,) if args.no_baseline else (with_absorber, "no-absorber")
    maps = compare_absorber(F=F, Omega=Om, parameters=given, models=models, n_harmonics=args.n_harmonics,
                            method=args.method, workers=args.workers, scheduler=args.scheduler,
                            progress=grid and show_progress(args))
    if args.no_baseline:
        maps = {"absorber": maps["absorber"]}
    path = write_dataset(comparison_dataset(maps, hours=args.hours, axis_factor=args.axis_factor), args.out)
    summary = {"out": str(path), "measured_at": "handle (machine body H, the ISO 5349-1 measuring point)"}
    lines = []
    if not grid:
        for label, m in maps.items():
            pt = point_from_map(m, hours=args.hours, axis_factor=args.axis_factor)
            summary[label] = pt.summary()
            lines.append(f"{label}: {pt.text()}")
        if len(maps) == 2:
            r = float(ratio(maps)[0, 0])
            summary["ratio_with_without"] = r
            lines.append(f"ratio with/without the absorber (handle a_hw): {r:.4g} — the absorber "
                         + ("makes it worse" if r > 1 else "lowers it" if r < 1 else "changes nothing"))
    else:
        for label, m in maps.items():
            a, hours = m.a_hw(), m.exposure(hours=args.hours, axis_factor=args.axis_factor)["hours_to_action"]
            summary[label] = {"a_hw_min": float(np.nanmin(a)), "a_hw_max": float(np.nanmax(a)),
                              "a_hw_uncertainty_max": float(np.nanmax(m.uncertainty())),
                              "hours_to_action_min": float(np.nanmin(hours)),
                              "points_hbm": int(np.sum(m.method == 0)), "points_time_domain": int(np.sum(m.method == 1)),
                              "success": m.success, "message": m.message}
            v = summary[label]
            lines.append(f"{label}: handle a_hw {v['a_hw_min']:.4g}-{v['a_hw_max']:.4g} m/s² (uncertainty ≤ "
                         f"{100 * v['a_hw_uncertainty_max']:.2g} %), 2.5 m/s² reached in as little as "
                         f"{format_duration(v['hours_to_action_min'])} a day ({v['points_hbm']} HBM, "
                         f"{v['points_time_domain']} time-domain points) {v['message']}")
        if len(maps) == 2:
            r = ratio(maps)
            summary["ratio_with_without"] = {"min": float(np.nanmin(r)), "max": float(np.nanmax(r)),
                                             "points_worse": int(np.sum(r > 1)), "points_better": int(np.sum(r < 1))}
            v = summary["ratio_with_without"]
            lines.append(f"ratio with/without the absorber (handle a_hw): {v['min']:.4g}-{v['max']:.4g}; the absorber "
                         f"makes it worse at {v['points_worse']} of {r.size} points")
        summary["figure"] = str(plot_exposure(maps, args.figure, hours=args.hours, axis_factor=args.axis_factor))
    emit(args, summary, "\n".join(lines + [summary["out"]] + ([summary["figure"]] if "figure" in summary else [])))
    return 0 if all(m.success for m in maps.values()) else 1


"""``pysweep exposure``: ISO 5349-1 vibration exposure of the operator's hand (a_hw, A(8), hours to
the EU action/limit values) at one operating point or over an F–Ω grid, with and without the
absorber. Argument parsing only; the work is in ``pysweep.exposure``."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from pysweep.cli.common import parse_assignments, parse_grid
from pysweep.errors import InputError
from pysweep.exposure import BODIES, NOMINAL, compare_absorber, comparison_dataset, plot_exposure, point_from_map
from pysweep.results import write_dataset


def add_parser(sub) -> None:
    p = sub.add_parser("exposure", help="ISO 5349-1 hand-arm exposure (a_hw, A(8), time to 2.5/5 m/s²), "
                       "with and without the absorber")
    p.add_argument("--F", default="100", help="F: one value or a grid start:stop:count (default 100)")
    p.add_argument("--Omega", dest="Omega", default="1.6903",
                   help="Ω: one value or a grid start:stop:count (default 1.6903)")
    p.add_argument("--force-N", type=float, default=None,
                   help="physical force amplitude (N) instead of --F (needs --f-hz)")
    p.add_argument("--f-hz", type=float, default=None, help="physical frequency (Hz) instead of --Omega")
    p.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="set a parameter (applied to each model that has it; repeatable)")
    p.add_argument("--body", default="hand", choices=list(BODIES),
                   help="hand (hand-arm mass, default) or machine (the handle: ISO 5349's location)")
    p.add_argument("--hours", type=float, default=8.0, help="daily trigger time in hours (default 8)")
    p.add_argument("--axis-factor", type=float, default=1.0,
                   help="a_hv = factor × a_hw of the one modelled axis (1.0-1.7; default 1.0)")
    p.add_argument("--n-harmonics", type=int, default=7, help="H of the HBM (default 7)")
    p.add_argument("--method", default="auto", choices=["auto", "hbm", "time-domain"],
                   help="HBM where the point is a verified stable periodic orbit and the time domain elsewhere "
                   "(auto, default), or one of them everywhere")
    p.add_argument("--no-baseline", action="store_true", help="only the model with the absorber")
    p.add_argument("--workers", type=int, default=1, help="processes for the time-domain columns")
    p.add_argument("--scheduler", default=None, help="Dask scheduler address")
    p.add_argument("--out", default="results/exposure", help="folder of the dataset and figure")
    p.add_argument("--figure", default=None, help="figure path (default OUT/exposure.png, grids only)")
    p.add_argument("--json", action="store_true", help="print a machine-readable summary")
    p.set_defaults(func=run_exposure)


def _operating_grid(args):
    if (args.force_N is None) != (args.f_hz is None):
        raise InputError("--force-N and --f-hz go together", value=[args.force_N, args.f_hz],
                         rule="a physical operating point is a force amplitude (N) and a frequency (Hz)",
                         fix="pass both, or use --F and --Omega")
    if args.force_N is not None:
        if not (args.f_hz > 0 and args.force_N >= 0 and math.isfinite(args.force_N)):
            raise InputError(f"--force-N {args.force_N} / --f-hz {args.f_hz}", value=[args.force_N, args.f_hz],
                             rule="force ≥ 0 N, frequency > 0 Hz", fix="e.g. --force-N 3000 --f-hz 110")
        return np.array([float(NOMINAL.F_of(args.force_N, args.f_hz))]), np.array([float(NOMINAL.Omega_of(args.f_hz))])
    return parse_grid(args.F, "--F"), parse_grid(args.Omega, "--Omega")


def run_exposure(args) -> int:
    F, Om = _operating_grid(args)
    if not (args.hours >= 0 and math.isfinite(args.hours)):
        raise InputError(f"--hours {args.hours}", value=args.hours, rule="a daily time ≥ 0 h", fix="e.g. --hours 2")
    models = ("nondimensional",) if args.no_baseline else ("nondimensional", "no-absorber")
    maps = compare_absorber(F=F, Omega=Om, parameters=parse_assignments(args.set), models=models,
                            n_harmonics=args.n_harmonics, method=args.method, workers=args.workers,
                            scheduler=args.scheduler, progress=F.size * Om.size > 1)
    if args.no_baseline:
        maps = {"absorber": maps["absorber"]}
    out = Path(args.out)
    ds = comparison_dataset(maps, hours=args.hours, axis_factor=args.axis_factor)
    path = write_dataset(ds, out / "exposure.nc")
    summary = {"dataset": str(path)}
    if F.size * Om.size == 1:
        for label, m in maps.items():
            summary[label] = point_from_map(m, body=args.body, hours=args.hours, axis_factor=args.axis_factor).summary()
    else:
        for label, m in maps.items():
            a = m.a_hw(args.body)
            summary[label] = {"a_hw_min": float(np.nanmin(a)), "a_hw_max": float(np.nanmax(a)),
                              "points_hbm": int(np.sum(m.method == 0)), "points_time_domain": int(np.sum(m.method == 1)),
                              "success": m.success, "message": m.message}
        summary["figure"] = str(plot_exposure(maps, args.figure or out / "exposure.png", body=args.body,
                                              hours=args.hours, axis_factor=args.axis_factor))
    if args.json:
        print(json.dumps(summary, indent=1, default=float))
    else:
        for label, v in summary.items():
            if isinstance(v, dict) and "a_hw_hand" in v:
                print(f"{label}: a_hw {args.body} {v['a_hw_' + args.body]:.4g} m/s² ({v['method']}), "
                      f"A(8) {v['A8']:.4g} m/s² for {args.hours:g} h, to 2.5 m/s² in {v['hours_to_action']:.4g} h, "
                      f"to 5 m/s² in {v['hours_to_limit']:.4g} h  [f = {v['f_hz']:.1f} Hz, force {v['force_N']:.0f} N]")
            elif isinstance(v, dict):
                print(f"{label}: a_hw {args.body} {v['a_hw_min']:.4g}-{v['a_hw_max']:.4g} m/s² "
                      f"({v['points_hbm']} HBM, {v['points_time_domain']} time-domain points) {v['message']}")
            else:
                print(v)
    return 0 if all(m.success for m in maps.values()) else 1

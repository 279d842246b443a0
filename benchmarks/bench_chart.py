"""Issue 5 benchmark: the Lyapunov chart (Fig. 7), both directions, 300 transient + 1000 exponent
periods per point (the paper's settings), run with 1 and with 2 local worker processes in one run.

By default it times a sample of the 60 x 50 chart (--columns Ω columns of the full grid, all 50
F values each) and extrapolates the full chart's wall time; --full runs the whole 60 x 50 chart
with 2 workers. Also prints the per-point cost against a plain sweep point (300 + 50 periods, no
Lyapunov spectrum) measured in the same run.

Run: .venv/bin/python benchmarks/bench_chart.py [--columns 4] [--full]
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

SETTINGS = dict(n_transient=300, n_periods=50, n_lyapunov=1000)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--columns", type=int, default=4)
    ap.add_argument("--full", action="store_true")
    args = ap.parse_args()
    from pysweep.build import build_fmu
    from pysweep.lyapunov_chart import lyapunov_chart
    from pysweep.sweep import bifurcation
    from pysweep.system import FMUSystem

    fmu = build_fmu("nondimensional").path
    omegas_full = np.linspace(1.4, 2.0, 60)
    F = np.linspace(0, 500, 50)
    n_points_full = 2 * len(omegas_full) * len(F)

    with FMUSystem(fmu) as system:  # the plain sweep cost per point, same grid, no spectra
        system.set_parameters(Omega=1.6903)
        t0 = time.perf_counter()
        bifurcation(system, F, "F", direction="both", omega=1.6903, n_transient=300, n_periods=50)
        sweep_point = (time.perf_counter() - t0) / (2 * len(F))

    if args.full:
        t0 = time.perf_counter()
        chart = lyapunov_chart(fmu, omegas=omegas_full, F_values=F, workers=2, **SETTINGS)
        wall = time.perf_counter() - t0
        print(f"full 60 x 50 chart, both directions, 2 workers: {wall:.1f} s ({chart.message})")
        print(f"  per point {2 * wall / n_points_full * 1e3:.1f} ms of worker time; "
              f"plain sweep point {sweep_point * 1e3:.1f} ms")
        return
    omegas = omegas_full[np.linspace(0, 59, args.columns).round().astype(int)]
    n_points = 2 * len(omegas) * len(F)
    print(f"sample: {len(omegas)} Ω columns x {len(F)} F, both directions ({n_points} points), "
          f"{SETTINGS['n_transient']} transient + {SETTINGS['n_lyapunov']} Lyapunov periods")
    for method in ("floquet", "twin"):
        times = {}
        for workers in (1, 2):
            t0 = time.perf_counter()
            chart = lyapunov_chart(fmu, omegas=omegas, F_values=F, workers=workers, lyapunov_method=method,
                                   **SETTINGS)
            times[workers] = time.perf_counter() - t0
            assert chart.success, chart.message
        per_point = times[1] / n_points
        eff = times[1] / (2 * times[2])
        periodic = float((chart.dataset["classification"].values == 0).mean())
        print(f" lyapunov_method={method} ({periodic:.0%} of the points periodic)")
        print(f"  1 worker : {times[1]:7.1f} s   ({per_point * 1e3:.1f} ms per point)")
        print(f"  2 workers: {times[2]:7.1f} s   (scaling efficiency {eff:.2f})")
        print(f"  a chart point costs {per_point / sweep_point:.1f} plain sweep points "
              f"({sweep_point * 1e3:.2f} ms: 300 + 50 periods, no spectrum)")
        full = per_point * n_points_full / (2 * eff)
        print(f"  extrapolated full 60 x 50 chart on 2 workers: {full:.0f} s (target 300 s)")


if __name__ == "__main__":
    main()

"""Benchmark: the Lyapunov chart (Fig. 7), both directions, 300 transient + 50 recorded + 1000
exponent periods per point (the paper's settings), on 2 worker processes, in one run:

1. fast path, the defaults: ``lyapunov_method="variational"`` — Floquet exponents at verified
   periodic points, the compiled variational equations (``pysweep.timedomain.variational``) where their class
   is clear, the compiled twin-run loop near the class thresholds — and settled transients
   (``transient_rtol=1e-9``: a point's transient ends once its stroboscopic states repeat);
2. the same with every transient period run (``transient_rtol=0``);
3. ``lyapunov_method="floquet"``: Floquet exponents at verified periodic points, the compiled
   twin-run loop (``pysweep.fmi.native``) everywhere else, every transient period run;
4. reference path: the "floquet" chart with every loop driven from Python (``PYSWEEP_NO_NATIVE=1``),
   every transient period run;
5. per-point SciPy baseline: ``solve_ivp`` (DOP853, rtol = atol = 1e-8) on the Python right-hand
   side of the model (``tests.oracles``): 350 periods of trajectory per point and, at unsafe
   points, 1000 periods of the variational equations (two exponents); timed on one point and
   extrapolated with the chart's share of unsafe points.

By default it times ``--columns`` Ω columns of the 60 x 50 grid (all 50 F values each) and
extrapolates to the full chart; ``--full`` runs the whole 60 x 50 chart on both paths (issue 14
goal: ≤ 100 s on 2 workers).

Run: PYTHONPATH=. .venv/bin/python benchmarks/bench_chart.py [--columns 6] [--full]
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

SETTINGS = dict(n_transient=300, n_periods=50, n_lyapunov=1000)


def _chart(fmu, omegas, F, native: bool, method: str = "floquet", transient_rtol: float = 0.0):
    from pysweep.charts.lyapunov_chart import lyapunov_chart

    if not native:
        os.environ["PYSWEEP_NO_NATIVE"] = "1"
    try:
        t0 = time.perf_counter()
        chart = lyapunov_chart(fmu, omegas=omegas, F_values=F, workers=2, lyapunov_method=method,
                               transient_rtol=transient_rtol, **SETTINGS)
        return time.perf_counter() - t0, chart
    finally:
        os.environ.pop("PYSWEEP_NO_NATIVE", None)


def scipy_point(F, omega, unsafe: bool) -> float:
    """Seconds for one chart point by SciPy: transient + recording, and the spectrum if unsafe."""
    from scipy.integrate import solve_ivp

    from benchmarks.bench_lyapunov import scipy_spectrum
    from tests.oracles import NOMINAL, nvai_rhs

    p = dict(NOMINAL, F=F, Omega=omega)
    T = 2 * math.pi / omega
    t0 = time.perf_counter()
    sol = solve_ivp(lambda t, y: nvai_rhs(t, y, p), (0, 350 * T), np.zeros(6), method="DOP853", rtol=1e-8,
                    atol=1e-8, t_eval=T * (300 + np.arange(0, 50 * 16 + 1) / 16))
    t_traj = time.perf_counter() - t0
    if not unsafe:
        return t_traj
    n = 50
    t0 = time.perf_counter()
    scipy_spectrum(sol.y[:, -1], p, omega, n, 2)
    return t_traj + (time.perf_counter() - t0) * 1000 / n


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--columns", type=int, default=6)
    ap.add_argument("--full", action="store_true")
    args = ap.parse_args()
    from pysweep.toolchain import build_fmu

    fmu = build_fmu("nondimensional").path
    omegas_full = np.linspace(1.4, 2.0, 60)
    F = np.linspace(0, 500, 50)
    n_full = 2 * len(omegas_full) * len(F)
    omegas = omegas_full if args.full else omegas_full[np.linspace(0, 59, args.columns).round().astype(int)]
    scale = 1.0 if args.full else len(omegas_full) / len(omegas)
    t_set, settled = _chart(fmu, omegas, F, True, "variational", 1e-9)
    t_var, var = _chart(fmu, omegas, F, True, "variational")
    t_fast, fast = _chart(fmu, omegas, F, True)
    t_ref, ref = _chart(fmu, omegas, F, False)
    cf, cr = fast.dataset["classification"].values, ref.dataset["classification"].values
    cv = var.dataset["classification"].values
    cs = settled.dataset["classification"].values
    unsafe = float(np.isin(cf, (1, 2)).mean())
    t_sp_safe, t_sp_unsafe = scipy_point(100.0, 1.6903, False), scipy_point(300.0, 1.6903, True)
    t_sp = n_full * ((1 - unsafe) * t_sp_safe + unsafe * t_sp_unsafe) / 2  # two processes
    lf, lr = fast.dataset["lambda_max"].values, ref.dataset["lambda_max"].values
    both = np.isfinite(lf) & np.isfinite(lr)
    summary = {
        "grid": f"{len(omegas)} of 60 Omega columns x {len(F)} F, both directions" + ("" if args.full else
                                                                                     ", extrapolated to 60 x 50"),
        "default_settled_transients_s": t_set * scale, "variational_s": t_var * scale,
        "floquet_twin_s": t_fast * scale, "reference_s": t_ref * scale,
        "ratio_variational_over_settled": t_var / t_set, "ratio_reference_over_settled": t_ref / t_set,
        "scipy_per_point_s_extrapolated": t_sp,
        "ratio_floquet_over_variational": t_fast / t_var, "ratio_reference_over_variational": t_ref / t_var,
        "ratio_reference_over_floquet": t_ref / t_fast, "ratio_scipy_over_variational": t_sp / (t_var * scale),
        "goal_s": 100, "unsafe_share": unsafe, "points": int(cf.size),
        "classes_identical": bool(np.array_equal(cf, cr) and np.array_equal(cv, cr)),
        "n_class_differences": {"settled_vs_reference": int(np.sum(cs != cr)),
                                "floquet_vs_reference": int(np.sum(cf != cr)),
                                "variational_vs_reference": int(np.sum(cv != cr))},
        "max_abs_lambda_max_difference": float(np.max(np.abs(lf[both] - lr[both]))) if both.any() else None,
        "scipy_point_s": {"periodic": t_sp_safe, "unsafe": t_sp_unsafe},
        "ms_per_point": {"settled": 2 * t_set / cf.size * 1e3, "variational": 2 * t_var / cf.size * 1e3,
                         "floquet": 2 * t_fast / cf.size * 1e3},
        "settled_transient_periods_mean": float(settled.dataset["transient_periods"].values.mean()),
    }
    print(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()

"""Benchmark: one Lyapunov spectrum of the HIM–HAS–NVAI FMU at F = 300, Ω = 1.6903 (300 transient +
1000 averaging periods, renormalised every period, tolerance 1e-8), against the cost of a single
trajectory of the same length (one doStep per period). Ideal ratio ≈ the number of runs (N + 1 = 7
twin + base runs, each re-initialised every period).

Usage: PYTHONPATH=. .venv/bin/python benchmarks/bench_lyapunov.py
"""
from __future__ import annotations

import json
import math
import time

import numpy as np


def main():
    from pysweep.build import build_fmu
    from pysweep.lyapunov import TwinRuns, lyapunov_spectrum
    from pysweep.system import FMUSystem

    omega, n_tr, n_avg = 1.6903, 300, 1000
    s = FMUSystem(build_fmu("nondimensional").path, parameters=dict(F=300.0, Omega=omega))
    T = 2 * math.pi / omega
    twins = TwinRuns(s)
    best_l, res = float("inf"), None
    for _ in range(3):
        t0 = time.perf_counter()
        res = lyapunov_spectrum(twins, state=np.zeros(6), omega=omega, n_transient=n_tr, n_periods=n_avg)
        best_l = min(best_l, time.perf_counter() - t0)
    best_1 = float("inf")
    for _ in range(3):
        s.reinit(np.zeros(6), 0.0)
        t0 = time.perf_counter()
        for k in range(1, n_tr + n_avg + 1):
            s.advance_to(k * T)
        best_1 = min(best_1, time.perf_counter() - t0)
    summary = {"lyapunov_s": best_l, "single_trajectory_s": best_1, "ratio": best_l / best_1,
               "runs": len(twins.twins) + 1, "exponents": res.exponents.tolist(), "spread": res.spread.tolist(),
               "classification": res.classification, "doSteps": res.n_steps, "reinits": res.n_reinits}
    print(json.dumps(summary, indent=1))
    return summary


if __name__ == "__main__":
    main()

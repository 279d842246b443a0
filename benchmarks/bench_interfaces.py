"""Benchmark: the two interfaces of the same FMI 2.0 FMU (HIM–HAS–NVAI, F = 300, Ω = 1.6903,
tolerance 1e-8, 200 periods recorded at 16 points per period): the FMU's own DP5(4) through
doStep (co-simulation) against pysweep's DOP853 on the FMU's derivatives (model exchange), and
the FMI 3.0 ME FMU of the same model made by CasADi. Prints wall times, right-hand-side
evaluations, the cost per evaluation, and the largest difference between the recordings.

Usage: PYTHONPATH=. .venv/bin/python benchmarks/bench_interfaces.py
"""
from __future__ import annotations

import json
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


def main():
    from pysweep.fmi.system import FMUSystem
    from pysweep.toolchain import build_fmu
    from tests.casadi_fmus import nvai_fmu

    omega, n_periods, m = 1.6903, 200, 16
    T = 2 * math.pi / omega
    times = T * np.arange(1, n_periods * m + 1) / m
    ours = build_fmu("nondimensional").path
    with tempfile.TemporaryDirectory() as tmp:
        casadi = nvai_fmu(Path(tmp))
        runs = {"fmi2 co-simulation": (ours, "co-simulation"), "fmi2 model-exchange": (ours, "model-exchange"),
                "fmi3 model-exchange (CasADi)": (casadi, "model-exchange")}
        out, summary = {}, {}
        for name, (path, iface) in runs.items():
            with FMUSystem(path, interface=iface, parameters={"F": 300.0, "Omega": omega}) as s:
                best = float("inf")
                for _ in range(3):
                    s.reinit()
                    buf = np.empty((len(times), 12))
                    n0 = s._ode.n_rhs if iface == "model-exchange" else 0
                    t0 = time.perf_counter()
                    s.record(times, buf)
                    best = min(best, time.perf_counter() - t0)
                    n_rhs = (s._ode.n_rhs - n0) if iface == "model-exchange" else None
                out[name] = buf
                summary[name] = {"s": best, "rhs_calls": n_rhs,
                                 "us_per_rhs": None if not n_rhs else 1e6 * best / n_rhs}
        ref = out["fmi2 co-simulation"]
        peak = np.max(np.abs(ref[:, :6]))
        for name in runs:
            summary[name]["max_state_diff_over_peak_vs_cs"] = float(np.max(np.abs(out[name][:, :6] - ref[:, :6])) / peak)
            summary[name]["ratio_to_cs"] = summary[name]["s"] / summary["fmi2 co-simulation"]["s"]
    print(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()

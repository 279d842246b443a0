"""Issue 2 benchmark: 1000 forcing periods of the nondimensional model (F = 300, Omega = 1.6903,
tolerance 1e-8), one stroboscopic sample per period, three ways in one run:

  fmu    the CS FMU driven from Python (FMPy FMU2Slave: one doStep + getReal per period)
  c      the same compiled right-hand side and DP5(4) integrator driven by a small C program
  scipy  scipy.integrate.solve_ivp(DOP853) on the same model functions
         (``pysweep.equations.modelfunctions.ModelFunctions``: the compiled model's CasADi graph as NumPy),
         with t_eval at the period ends

Prints times and the ratios fmu/c (target <= 1.5) and scipy/fmu (target >= 50).
Run: .venv/bin/python benchmarks/bench_fmu.py
"""
from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from benchmarks.common import best_of, build_c_driver, run_c_driver  # noqa: E402

N_PERIODS = 1000
TOL = 1e-8
F, OMEGA = 300.0, 1.6903


def main() -> None:
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    from pysweep.equations.modelfunctions import ModelFunctions
    from pysweep.toolchain import build_fmu

    fmu = build_fmu("nondimensional").path
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    period = 2 * math.pi / OMEGA
    slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(fmu)), modelIdentifier=md.coSimulation.modelIdentifier)
    slave.instantiate()
    states = [vr[n] for n in ("xH", "vH", "xa", "va", "xN", "vN")]

    def run_fmu():
        slave.reset()
        slave.setReal([vr["F"], vr["Omega"]], [F, OMEGA])
        slave.setupExperiment(tolerance=TOL, startTime=0.0)
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        do_step, get_real = slave.doStep, slave.getReal
        t = 0.0
        for k in range(N_PERIODS):
            t_next = (k + 1) * period
            do_step(t, t_next - t)
            t = t_next
            x = get_real(states)
        run_fmu.final = x

    t_fmu = best_of(run_fmu)

    exe = build_c_driver(fmu)
    param_index = {v.name: v.valueReference - 12 for v in md.modelVariables if v.valueReference >= 12}
    c_runs = [run_c_driver(exe, TOL, {param_index["F"]: F, param_index["Omega"]: OMEGA}, period, N_PERIODS)
              for _ in range(3)]
    t_c = min(r[0] for r in c_runs)
    x_c = c_runs[0][1]

    mf = ModelFunctions.from_name("nondimensional")
    p = mf.parameter_vector({"F": F, "Omega": OMEGA})
    from scipy.integrate import solve_ivp

    def rhs(t, x):
        return mf.rhs(t, x, p)

    n_scipy = 100  # periods actually run by SciPy (scaled to 1000 below; it is slow)
    t0 = time.perf_counter()
    solve_ivp(rhs, (0, n_scipy * period), np.zeros(6), method="DOP853", rtol=TOL, atol=TOL,
                    t_eval=period * np.arange(1, n_scipy + 1))
    t_scipy = (time.perf_counter() - t0) * N_PERIODS / n_scipy

    agree = np.max(np.abs(np.array(run_fmu.final) - np.array(x_c)))
    print(f"1000 periods, tol {TOL:g}, F={F}, Omega={OMEGA}")
    print(f"  FMU (FMPy CS, doStep per period): {t_fmu * 1e3:8.1f} ms")
    print(f"  C driver (same rhs + DP5(4)):     {t_c * 1e3:8.1f} ms   (final states agree to {agree:.1e})")
    print(f"  SciPy solve_ivp DOP853:           {t_scipy * 1e3:8.1f} ms   (timed on {n_scipy} periods, scaled)")
    print(f"  ratio FMU / C     = {t_fmu / t_c:6.2f}   (target <= 1.5)")
    print(f"  ratio SciPy / FMU = {t_scipy / t_fmu:6.1f}   (target >= 50)")


if __name__ == "__main__":
    main()

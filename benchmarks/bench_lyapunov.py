"""Benchmark: one Lyapunov spectrum of the HIM–HAS–NVAI FMU at F = 300, Ω = 1.6903 (quasi-periodic;
300 transient + 1000 averaging periods, renormalised every period, tolerance 1e-8), in one run:

1. fast path: twin runs with the compiled Benettin loop (``pysweep.fmi.native.twin_loop``);
2. reference path: the same twin runs driven from Python (``PYSWEEP_NO_NATIVE=1``);
3. variational path: the same spectrum from the variational equations compiled from the FMU's
   Modelica sources (``pysweep.timedomain.variational``, the FMU's Dormand–Prince, one run of N(k+1) equations;
   ``lyapunov_method="variational"`` uses it where the class is clear);
4. a single trajectory of the same length (one doStep per period): the ideal ratio of 1. and 2.
   to it is the number of runs (k + 1), each re-initialised every period;
5. SciPy baseline: the same spectrum from the variational equations (``solve_ivp`` DOP853,
   rtol = atol = 1e-8, re-orthonormalised every period) on the Python right-hand side of the
   model (``tests.oracles``), timed over ``--scipy-periods`` periods and extrapolated.

Printed for the full spectrum (k = 6) and for the charts' two leading exponents (k = 2): times,
ratios, exponents and their agreement.

Usage: PYTHONPATH=. .venv/bin/python benchmarks/bench_lyapunov.py [--scipy-periods 100]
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


def _best(fn, repeats=3):
    best, out = float("inf"), None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def scipy_spectrum(x0, p, omega, n_periods, k):
    """λ₁..λ_k from the variational equations integrated by SciPy (QR every period)."""
    from scipy.integrate import solve_ivp

    from tests.oracles import nvai_jacobian, nvai_rhs

    T = 2 * math.pi / omega
    N = len(x0)

    def fun(t, y):
        x = y[:N]
        V = y[N:].reshape(N, k)
        return np.concatenate([nvai_rhs(t, x, p), (nvai_jacobian(t, x, p) @ V).ravel()])

    x, Q, logs = np.asarray(x0, float), np.eye(N)[:, :k], np.zeros(k)
    for j in range(n_periods):
        sol = solve_ivp(fun, (j * T, (j + 1) * T), np.concatenate([x, Q.ravel()]), method="DOP853", rtol=1e-8,
                        atol=1e-8)
        y = sol.y[:, -1]
        x = y[:N]
        Q, R = np.linalg.qr(y[N:].reshape(N, k))
        logs += np.log(np.abs(np.diag(R)))
    return logs / (n_periods * T)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--scipy-periods", type=int, default=100)
    args = ap.parse_args()
    from pysweep.fmi.system import FMUSystem
    from pysweep.timedomain.lyapunov import TwinRuns, lyapunov_spectrum
    from pysweep.timedomain.variational import kernel_for, variational_spectrum
    from pysweep.toolchain import build_fmu
    from tests.oracles import NOMINAL

    omega, n_tr, n_avg = 1.6903, 300, 1000
    s = FMUSystem(build_fmu("nondimensional").path, parameters=dict(F=300.0, Omega=omega))
    T = 2 * math.pi / omega
    s.reinit(np.zeros(6), 0.0)
    s.advance_to(n_tr * T, max_step=1000 * T)
    x_tr = s.state
    best_1, _ = _best(lambda: [s.reinit(np.zeros(6), 0.0), *[s.advance_to(k * T) for k in range(1, n_tr + n_avg + 1)]])
    summary = {"single_trajectory_s": best_1}
    for k in (6, 2):
        twins = TwinRuns(s, n_twins=k)
        run = lambda: lyapunov_spectrum(twins, state=np.zeros(6), omega=omega, n_transient=n_tr,  # noqa: E731
                                        n_periods=n_avg, n_exponents=k)
        t_fast, fast = _best(run)
        os.environ["PYSWEEP_NO_NATIVE"] = "1"
        try:
            t_ref, ref = _best(run)
        finally:
            del os.environ["PYSWEEP_NO_NATIVE"]
        binding, message = kernel_for(s.fmu_path, s.file.sha256, k)
        if binding is None:
            raise SystemExit(f"no variational kernel: {message}")
        t_var, var = _best(lambda: variational_spectrum(s, binding, state=x_tr, omega=omega, n_periods=n_avg,
                                                       n_exponents=k))
        t_var += best_1 * n_tr / (n_tr + n_avg)  # the same transient as the twin runs'
        twins.close()
        p = dict(NOMINAL, F=300.0, Omega=omega)
        t0 = time.perf_counter()
        lam_sp = scipy_spectrum(x_tr, p, omega, args.scipy_periods, k)
        t_sp = (time.perf_counter() - t0) * (n_avg / args.scipy_periods) + best_1 * n_tr / (n_tr + n_avg)
        summary[f"k={k}"] = {
            "fast_native_s": t_fast, "reference_python_s": t_ref, "scipy_variational_s_extrapolated": t_sp,
            "ratio_reference_over_fast": t_ref / t_fast, "ratio_scipy_over_fast": t_sp / t_fast,
            "ratio_fast_over_single_trajectory": t_fast / best_1, "ideal_ratio": k + 1,
            "variational_s": t_var, "ratio_fast_over_variational": t_fast / t_var,
            "exponents_variational": var.exponents.tolist(),
            "max_abs_difference_variational": float(np.max(np.abs(fast.exponents - var.exponents))),
            "exponents_fast": fast.exponents.tolist(), "exponents_reference": ref.exponents.tolist(),
            "max_abs_difference": float(np.max(np.abs(fast.exponents - ref.exponents))),
            "spread": fast.spread.tolist(), "classification": [fast.classification, ref.classification],
            f"scipy_exponents_{args.scipy_periods}_periods": lam_sp.tolist()}
    print(json.dumps(summary, indent=1))
    return summary


if __name__ == "__main__":
    main()

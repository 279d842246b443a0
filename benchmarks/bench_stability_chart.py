"""Benchmark: the full 1000 (F) × 500 (Ω) HBM stability chart, F ∈ [0, 500], Ω ∈ [1.4, 2], H = 1
(target < 60 s on 2 cores), against a straightforward per-point SciPy approach (fsolve on the HBM
residual + solve_ivp monodromy) timed on a sample of points in the same run and extrapolated.

    .venv/bin/python benchmarks/bench_stability_chart.py [--nF 1000 --nO 500 --sample 40 --json out.json]
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def per_point_scipy(mf, F_values, Omega, n_harmonics=1):
    """fsolve at each F (warm start from the previous one) + solve_ivp (RK45, rtol 1e-8) monodromy."""
    from scipy.integrate import solve_ivp
    from scipy.optimize import fsolve

    from pysweep.hbm.fourier import evaluate
    from pysweep.hbm.residual import HBMProblem

    prob = HBMProblem(mf, n_harmonics)
    n = prob.n_states
    X = np.zeros(prob.size)
    mods = []
    for F in F_values:
        p = mf.parameter_vector({"F": F, "Omega": Omega})
        X = fsolve(lambda y: prob.residual(y, p), X, xtol=1e-10)
        Xc = prob.unflatten(X)

        def var(t, y):
            x = evaluate(Xc, np.array([Omega * t]))[0]
            return (mf.jac_x(t, x, p) @ y.reshape(n, n)).ravel()

        Phi = solve_ivp(var, (0, 2 * np.pi / Omega), np.eye(n).ravel(), rtol=1e-8, atol=1e-10).y[:, -1]
        mods.append(np.max(np.abs(np.linalg.eigvals(Phi.reshape(n, n)))))
    return np.array(mods)


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--nF", type=int, default=1000)
    ap.add_argument("--nO", type=int, default=500)
    ap.add_argument("--sample", type=int, default=40, help="points timed with the per-point approach")
    ap.add_argument("--n-steps", type=int, default=48)
    ap.add_argument("--json", default=None)
    a = ap.parse_args(argv)
    from pysweep.hbm.charts import stability_chart
    from pysweep.modelfunctions import ModelFunctions

    mf = ModelFunctions.from_name("nondimensional")
    F = np.linspace(0, 500, a.nF)
    Om = np.linspace(1.4, 2.0, a.nO)
    t0 = time.perf_counter()
    chart = stability_chart(mf, F=F, Omega=Om, n_harmonics=1, n_steps=a.n_steps)
    t_vec = time.perf_counter() - t0
    # per-point baseline on a sample: a few F values (warm-started) at 4 Ω columns
    cols = np.linspace(0, a.nO - 1, 4).astype(int)
    per_col = max(1, a.sample // len(cols))
    t0 = time.perf_counter()
    diffs = []
    for j in cols:
        Fi = np.linspace(0, 150, per_col)  # below the first instabilities: the same (unique) branch
        mods = per_point_scipy(mf, Fi, Om[j])
        ref = np.interp(Fi, F, chart.dominant[:, j])
        diffs.append(np.max(np.abs(mods - ref)))
    t_pp = (time.perf_counter() - t0) / (per_col * len(cols))
    t_pp_total = t_pp * a.nF * a.nO
    out = {"grid": [a.nF, a.nO], "n_harmonics": 1, "n_steps": a.n_steps, "chart_seconds": t_vec,
           "timings": chart.timings, "per_point_seconds": t_pp, "per_point_extrapolated_seconds": t_pp_total,
           "speedup": t_pp_total / t_vec, "max_dominant_difference_on_sample": float(max(diffs)),
           "summary": chart.summary()}
    print(json.dumps(out, indent=1, default=float))
    if a.json:
        Path(a.json).write_text(json.dumps(out, indent=1, default=float))


if __name__ == "__main__":
    main()

"""Benchmark: the full 1000 (F) × 500 (Ω) HBM stability chart, F ∈ [0, 500], Ω ∈ [1.4, 2]
(issue 14 goals: ≤ 10 s at H = 1, ≤ 20 s at H = 3, all branches), in one run on three paths:

* fast path: ``stability_chart(kernel="compiled")`` — C kernels generated from the model
  (:mod:`pysweep.hbm.kernels`), compiled once and cached (the compile time is reported apart);
* reference path: ``stability_chart(kernel="numpy")`` — the NumPy implementation;
* per-point SciPy baseline: timed on sample points and extrapolated to the whole grid.

Printed: the three times, the ratios reference/fast and baseline/fast, the phase timings of
each path, and the agreement of fast and reference (points whose classes differ, max |Δ|μ_dom||,
max |Δ boundary|).

The per-point baseline solves the same problem as the chart: at each grid F of an Ω column, from
F = 0 upwards, ``scipy.optimize.fsolve`` on the same HBM residual (analytic Jacobian) started from
the previous grid point's solution (natural continuation along the grid, as a per-point user would
do; the chart's branch from rest), then ``solve_ivp`` (RK45, rtol 1e-8) on the variational
equation for the monodromy at the sample points. Sample points are restricted to F below the first
point where the chart finds more than one periodic solution on the column, so the solution is
unique and both sides compute it; each fsolve's convergence flag and residual are checked and
reported.

Extrapolated per-point cost = nF·nΩ·(mean fsolve time + mean monodromy time).

    .venv/bin/python benchmarks/bench_stability_chart.py [--nF 1000 --nO 500 --H 1 --sample 40 --json out.json]
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def per_point_scipy(mf, F_grid, Omega, sample_idx, n_harmonics=1):
    """Natural continuation along ``F_grid`` with fsolve (warm start, analytic Jacobian) up to the
    last sample index; RK45 monodromy at ``sample_idx``. Returns dict(mods, t_solve, n_solve,
    t_mono, n_mono, max_residual, n_not_converged)."""
    from scipy.integrate import solve_ivp
    from scipy.optimize import fsolve

    from pysweep.hbm.fourier import evaluate
    from pysweep.hbm.residual import HBMProblem

    prob = HBMProblem(mf, n_harmonics)
    n = prob.n_states
    X = np.zeros(prob.size)
    want = set(int(i) for i in sample_idx)
    mods = {}
    t_solve = t_mono = 0.0
    n_solve = n_bad = 0
    max_res = 0.0
    for i in range(int(max(sample_idx)) + 1):
        p = mf.parameter_vector({"F": F_grid[i], "Omega": Omega})
        t0 = time.perf_counter()
        X, info, ier, msg = fsolve(lambda y: prob.residual(y, p), X, fprime=lambda y: prob.jacobian(y, p),
                                   xtol=1e-12, full_output=True)
        t_solve += time.perf_counter() - t0
        n_solve += 1
        res = float(np.max(np.abs(info["fvec"])))
        max_res = max(max_res, res)
        n_bad += int(ier != 1 and res > 1e-8)
        if i not in want:
            continue
        Xc = prob.unflatten(X)

        def var(t, y):
            x = evaluate(Xc, np.array([Omega * t]))[0]
            return (mf.jac_x(t, x, p) @ y.reshape(n, n)).ravel()

        t0 = time.perf_counter()
        Phi = solve_ivp(var, (0, 2 * np.pi / Omega), np.eye(n).ravel(), rtol=1e-8, atol=1e-10).y[:, -1]
        mods[i] = np.max(np.abs(np.linalg.eigvals(Phi.reshape(n, n))))
        t_mono += time.perf_counter() - t0
    return dict(mods=np.array([mods[i] for i in sample_idx]), t_solve=t_solve, n_solve=n_solve,
                t_mono=t_mono, n_mono=len(sample_idx), max_residual=max_res, n_not_converged=n_bad)


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--nF", type=int, default=1000)
    ap.add_argument("--nO", type=int, default=500)
    ap.add_argument("--H", type=int, default=1, help="harmonics (1: the paper's; 3: converged)")
    ap.add_argument("--sample", type=int, default=40, help="points timed with the per-point approach")
    ap.add_argument("--n-steps", type=int, default=48)
    ap.add_argument("--skip-reference", action="store_true", help="fast path and baseline only")
    ap.add_argument("--json", default=None)
    a = ap.parse_args(argv)
    from pysweep.charts.stability_chart import stability_chart
    from pysweep.equations.modelfunctions import ModelFunctions
    from pysweep.hbm.kernels import compiled_hbm
    from pysweep.hbm.residual import HBMProblem

    mf = ModelFunctions.from_name("nondimensional")
    F = np.linspace(0, 500, a.nF)
    Om = np.linspace(1.4, 2.0, a.nO)
    kw = dict(F=F, Omega=Om, n_harmonics=a.H, n_steps=a.n_steps)
    t0 = time.perf_counter()
    kern, note = compiled_hbm(HBMProblem(mf, a.H), "F", a.n_steps)  # build or reuse: not timed below
    t_build = time.perf_counter() - t0
    if kern is None:
        raise SystemExit(f"no fast path here: {note}")
    t0 = time.perf_counter()
    chart = stability_chart(mf, kernel="compiled", **kw)
    t_fast = time.perf_counter() - t0
    ref = None
    if not a.skip_reference:
        t0 = time.perf_counter()
        ref = stability_chart(mf, kernel="numpy", **kw)
        t_ref = time.perf_counter() - t0
    # per-point baseline on a sample: 4 Ω columns, points spread over the unique-solution range
    cols = np.linspace(0, a.nO - 1, 4).astype(int)
    per_col = max(1, a.sample // len(cols))
    t_solve = t_mono = 0.0
    n_solve = n_mono = n_bad = 0
    max_res = 0.0
    diffs, where = [], []
    for j in cols:
        multi = np.nonzero(chart.n_solutions[:, j] != 1)[0]
        i_max = (multi[0] if multi.size else a.nF) - 1
        idx = np.unique(np.linspace(0, i_max, per_col).astype(int))
        r = per_point_scipy(mf, F, Om[j], idx, n_harmonics=a.H)
        t_solve += r["t_solve"]
        n_solve += r["n_solve"]
        t_mono += r["t_mono"]
        n_mono += r["n_mono"]
        n_bad += r["n_not_converged"]
        max_res = max(max_res, r["max_residual"])
        d = np.abs(r["mods"] - chart.dominant[idx, j])
        diffs.append(float(d.max()))
        where.append({"Omega": float(Om[j]), "F_max_sampled": float(F[idx[-1]]),
                      "max_difference": float(d.max()), "at_F": float(F[idx[np.argmax(d)]])})
    t_pp = t_solve / n_solve + t_mono / n_mono
    t_pp_total = t_pp * a.nF * a.nO
    out = {"grid": [a.nF, a.nO], "n_harmonics": a.H, "n_steps": a.n_steps,
           "kernel": note, "kernel_build_or_load_seconds": t_build,
           "fast_seconds": t_fast, "fast_timings": chart.timings}
    if ref is not None:
        classes = ("n_solutions", "n_stable", "bifurcation", "sweep_bifurcation", "column_status")
        out.update(reference_seconds=t_ref, reference_timings=ref.timings,
                   ratio_reference_over_fast=t_ref / t_fast,
                   fast_vs_reference={
                       "class_points_differing": {c: int(np.sum(getattr(chart, c) != getattr(ref, c)))
                                                  for c in classes},
                       "max_dominant_difference": float(np.nanmax(np.abs(chart.dominant - ref.dominant))),
                       "dominant_nan_pattern_equal": bool(np.array_equal(np.isnan(chart.dominant),
                                                                         np.isnan(ref.dominant))),
                       "max_boundary_difference": float(np.nanmax(np.abs(chart.boundary - ref.boundary),
                                                                  initial=0.0)),
                       "max_sweep_boundary_difference": float(np.nanmax(np.abs(chart.sweep_boundary
                                                                               - ref.sweep_boundary),
                                                                        initial=0.0))})
    out.update(per_point_seconds=t_pp, per_point_fsolve_seconds=t_solve / n_solve,
               per_point_monodromy_seconds=t_mono / n_mono, per_point_extrapolated_seconds=t_pp_total,
               ratio_per_point_over_fast=t_pp_total / t_fast,
               baseline_fsolve_calls=n_solve, baseline_monodromies=n_mono,
               baseline_not_converged=n_bad, baseline_max_residual=max_res,
               max_dominant_difference_on_sample=float(max(diffs)), sample_columns=where,
               load_average=list(os.getloadavg()), summary=chart.summary())
    print(json.dumps(out, indent=1, default=float))
    if a.json:
        Path(a.json).write_text(json.dumps(out, indent=1, default=float))


if __name__ == "__main__":
    main()

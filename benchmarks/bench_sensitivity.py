"""Benchmark: settled transients (``transient_rtol``, the default 1e-9) against the full transient
(``transient_rtol=0``, the reference path), on one 60 × 50 Lyapunov chart of the paper, both
directions, and how reproducible the reference chart is itself.

In one run, side by side on the same workers:

* the reference chart (every point runs all ``n_transient`` periods);
* the fast chart (a point's transient ends once its stroboscopic states repeat to 1e-9);
* the reference chart again, with the start state of every sweep point multiplied by
  (1 + ε·u), u uniform in [-1, 1] per state, ε = 1e-12 by default, for each seed: a
  rounding-level change of the state handed from point to point, as ending a settled transient
  early makes one (by up to about transient_rtol: ``pysweep.app.paper.HANDOFF_CHANGE`` states it).

It prints the wall times and their ratio, the points whose class differs from the reference
chart for the fast and the perturbed charts, and the Ω columns they lie in. Where the perturbed
reference differs from the reference too, the reference's class is not a function of the chart's
settings to rounding (a coexisting attractor reached through transient chaos); a fast chart
that differs only there is as equal to the reference as the reference is to itself.

The perturbation is applied by wrapping ``FMUSystem.reinit`` for the calls that ``sweep`` makes
(this script only; the package has no such hook).

Run: PYTHONPATH=. .venv/bin/python benchmarks/bench_sensitivity.py [--parameters '{"alpha": 17.5}']
     [--seeds 1,2] [--eps 1e-12] [--columns 0:60]
"""
from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


_RNG = {}


def _perturb_sweep_starts() -> None:
    """Worker initialiser: every start state ``sweep`` passes to ``reinit`` gets its relative
    perturbation, drawn from the generator of the column being computed (``_RNG``)."""
    from pysweep.fmi import system as system_module

    original = system_module.FMUSystem.reinit

    def reinit(self, state=None, t=0.0):
        rng = _RNG.get("rng")
        if rng is not None and state is not None and sys._getframe(1).f_code.co_name == "_sweep":
            state = np.asarray(state, float) * (1 + _RNG["eps"] * rng.uniform(-1, 1, len(state)))
        return original(self, state, t)

    system_module.FMUSystem.reinit = reinit


def _column(task):
    from pysweep.charts.lyapunov_chart import chart_column, column_task

    item, seed, eps, index = task
    _RNG.update(rng=np.random.default_rng([seed, index]) if eps else None, eps=eps)  # per column: reproducible
    return chart_column(column_task(**item))


def _chart(items, seed: int, eps: float, rtol: float, workers: int):
    tasks = [(dict(it, sweep=dict(it["sweep"], transient_rtol=rtol)), seed, eps, i) for i, it in enumerate(items)]
    t0 = time.perf_counter()
    with mp.get_context("spawn").Pool(workers, initializer=_perturb_sweep_starts) as pool:
        outs = pool.map(_column, tasks, chunksize=1)
    wall = time.perf_counter() - t0
    codes = np.array([[o[d].code for o in outs] for d in ("forward", "backward")])
    n = len(items[0]["F_values"])
    periods = np.array([[np.zeros(n) if o[d].transient_periods is None else o[d].transient_periods for o in outs]
                        for d in ("forward", "backward")])
    return codes, periods, wall


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--parameters", default="{}", help="JSON object of parameter values (default: nominal)")
    ap.add_argument("--seeds", default="1,2", help="seeds of the perturbed reference charts (default 1,2)")
    ap.add_argument("--eps", type=float, default=1e-12, help="relative perturbation (default 1e-12)")
    ap.add_argument("--columns", default="0:60", help="Ω columns start:stop of the 60 (default all)")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()

    from pysweep.provenance import file_sha256
    from pysweep.toolchain import build_fmu

    fmu = str(build_fmu("nondimensional").path)
    lo, hi = (int(v) for v in args.columns.split(":"))
    omegas = np.linspace(1.4, 2.0, 60)[lo:hi]
    F = np.linspace(0, 500, 50)
    params = json.loads(args.parameters)
    items = [dict(fmu=fmu, fmu_sha256=file_sha256(fmu), tolerance=1e-8, parameters=params, omega_name="Omega",
                  omega=float(o), F_values=F.tolist(), parameter="F",
                  lyapunov={"n_periods": 1000, "n_exponents": 2, "method": "variational", "hyperchaos": False},
                  sweep={"n_transient": 300, "n_periods": 50}) for o in omegas]
    ref, ref_tp, t_ref = _chart(items, 0, 0.0, 0.0, args.workers)
    fast, fast_tp, t_fast = _chart(items, 0, 0.0, 1e-9, args.workers)
    perturbed = {int(s): _chart(items, int(s), args.eps, 0.0, args.workers) for s in args.seeds.split(",")}

    def where(codes):
        d = np.argwhere(codes != ref)
        return int(len(d)), sorted({round(float(omegas[c]), 4) for c in d[:, 1]})

    sensitive = np.zeros(ref.shape, bool)
    for codes, _, _ in perturbed.values():
        sensitive |= codes != ref
    n_fast, cols_fast = where(fast)
    fast_cols = {c for c in np.argwhere(fast != ref)[:, 1]}
    sens_cols = {c for c in np.argwhere(sensitive)[:, 1]}
    out = {
        "chart": {"parameters": params, "omegas": [float(omegas[0]), float(omegas[-1]), len(omegas)], "F": [0, 500, 50]},
        "wall_s": {"reference (transient_rtol=0)": round(t_ref, 1), "fast (transient_rtol=1e-9)": round(t_fast, 1),
                   "ratio": round(t_ref / t_fast, 2)},
        "transient_periods_mean": {"reference": float(ref_tp.mean()), "fast": round(float(fast_tp.mean()), 1),
                                   "fast_settled_fraction": round(float((fast_tp < 300).mean()), 3)},
        "fast_vs_reference": {"points_differing": n_fast, "of": int(ref.size), "Omega_columns": cols_fast},
        "perturbed_reference_vs_reference": {f"seed {s} eps {args.eps:g}": dict(zip(("points_differing", "Omega_columns"),
                                                                                 where(c)))
                                             for s, (c, _, _) in perturbed.items()},
        "fast_differences_in_columns_where_a_perturbed_reference_differs": int(
            sum(((fast != ref)[:, c]).sum() for c in fast_cols & sens_cols)),
    }
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())

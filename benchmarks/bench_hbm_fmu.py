"""Benchmark: harmonic balance on an FMU (``frf --fmu`` / ``stability --fmu``: ``FMUModelFunctions``)
against the generated-kernel path (the model's own generated functions and compiled kernels), with
the FMU's right-hand sides and Jacobians evaluated in one compiled call per batch
(``pysweep.fmi.me_batch``) and point by point from Python (the reference path,
``PYSWEEP_NO_NATIVE=1``). Prints CPU seconds, the ratios to the generated path and the largest
differences of the results.

Cases: the NVAI frequency response at F = 100, Ω 1.55 … 1.75, H = 3 (``tests/hbm/test_fmu_path.py``'s)
and a small NVAI stability chart (F 0 … 500 × Ω 1.4 … 2, 12 × 6, H = 1, one thread: the FMU path has one).

Usage: PYTHONPATH=. .venv/bin/python benchmarks/bench_hbm_fmu.py. Timings on a loaded machine are
indicative only.
"""
from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


def _timed(fn):
    c0 = time.process_time()
    out = fn()
    return out, time.process_time() - c0


def _fmu_functions(generated):
    from pysweep.equations.modelfunctions import FMUModelFunctions
    from pysweep.toolchain import build_fmu

    return FMUModelFunctions(build_fmu("nondimensional").path, parameter_names=generated.parameter_names,
                             settable_names=generated.settable_names)


def _three(run, generated):
    """run(functions) on the generated functions, the FMU batched, the FMU point by point."""
    gen, t_gen = _timed(lambda: run(generated))
    fm = _fmu_functions(generated)
    fast, t_fast = _timed(lambda: run(fm))
    calls = fm.n_calls
    fm.close()
    os.environ["PYSWEEP_NO_NATIVE"] = "1"
    try:
        fm = _fmu_functions(generated)
        ref, t_ref = _timed(lambda: run(fm))
        fm.close()
    finally:
        os.environ.pop("PYSWEEP_NO_NATIVE")
    times = {"generated_cpu_s": round(t_gen, 3), "fmu_batched_cpu_s": round(t_fast, 3),
             "fmu_point_by_point_cpu_s": round(t_ref, 3), "fmu_rhs_calls": calls,
             "ratio_batched_to_generated": round(t_fast / t_gen, 2),
             "ratio_point_by_point_to_generated": round(t_ref / t_gen, 1),
             "ratio_point_by_point_to_batched": round(t_ref / t_fast, 1)}
    return gen, fast, ref, times


def main():
    from pysweep.charts.stability_chart import stability_chart
    from pysweep.equations.modelfunctions import ModelFunctions
    from pysweep.hbm.frf import frequency_response

    generated = ModelFunctions.from_name("nondimensional")
    out = {"load_1min": os.getloadavg()[0]}

    def frf(fns):
        return frequency_response(fns, F=100.0, omega_range=(1.55, 1.75), n_harmonics=3)

    gen, fast, ref, times = _three(frf, generated)
    order = np.argsort(gen.values)
    out["frf nvai F=100 H=3"] = {
        **times, "points": len(fast.values),
        "batched_equals_point_by_point": bool(np.array_equal(fast.amplitude, ref.amplitude)
                                              and np.array_equal(fast.values, ref.values)),
        "max_rel_amplitude_diff_fmu_vs_generated_interpolated": float(np.max(
            np.abs(fast.amplitude - np.interp(fast.values, gen.values[order], gen.amplitude[order]))
            / fast.amplitude)),
        "max_omega_diff_fmu_vs_generated": float(np.max(np.abs(fast.values - gen.values)))
        if len(fast.values) == len(gen.values) else None}
    print("frf done", file=sys.stderr, flush=True)

    def chart(fns):
        return stability_chart(fns, F=np.linspace(0, 500, 12), Omega=np.linspace(1.4, 2.0, 6), threads=1)

    gen, fast, ref, times = _three(chart, generated)
    out["stability nvai 12 x 6 H=1"] = {
        **times, "kernel_generated": gen.settings.get("kernel"),
        "batched_equals_point_by_point": bool(np.array_equal(fast.dominant, ref.dominant, equal_nan=True)),
        "classes_equal_fmu_vs_generated": bool(np.array_equal(fast.n_solutions, gen.n_solutions)
                                               and np.array_equal(fast.n_stable, gen.n_stable)),
        "max_dominant_multiplier_diff_fmu_vs_generated": float(np.nanmax(np.abs(fast.dominant - gen.dominant)))}
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()

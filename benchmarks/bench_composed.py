"""Benchmark: the composed SSP system against the monolithic FMU (issue 23 phase 2, issue 26 goal 1),
and the co-simulation master's cost per macro step.

Part 1, one run, side by side, CPU seconds (user + sys) and wall seconds: issue 26's sweep (51
points in F at Omega = 1.6903, 300 transient + 100 recorded periods each at 16 samples per period,
``transient_rtol=0``, forward) on

- the composed system of machine + hand-arm + absorber (``pysweep compose``), its components'
  Model Exchange interfaces in the compiled DOP853 loop with the copy schedule written out
  (``pysweep.fmi.composed``, ``pysweep.fmi.me_native.composed_source``), the units fused from their
  sources into one library with the loop (``pysweep.fmi.fused``, what pysweep runs) and through
  their binaries (``PYSWEEP_NO_FUSED=1``), and on its reference path (``PYSWEEP_NO_NATIVE=1``, scipy's DOP853
  from Python; ~170x slower, so on the first ``--reference-points`` points only, against the
  compiled path on the same points);
- the monolithic FMU through its co-simulation (its own DP5(4) in ``doStep``, the default
  interface of pysweep's FMUs) and through Model Exchange (the compiled loop);

with the ratios composed / monolithic (goal: <= 1.5x) and the largest amplitude difference
between the composed system and the monolithic FMU through ME.

Part 2: the co-simulation master (``pysweep.fmi.composed_cs``) over 100 time units at macro steps
0.01 and 0.005, extrapolation orders 0, 1, 2: CPU microseconds per macro step (three ``doStep``s,
the exchange in feedthrough order, the input derivatives), beside FMPy's and libcosim's SSP runners
(wall time per macro step; libcosim in a child process: its start-up is included).

The same comparison by instruction count, which load does not change, with the cost of every FMI
call type: ``benchmarks/bench_composed_instructions.py``.

Usage: PYTHONPATH=. .venv/bin/python benchmarks/bench_composed.py [--points 51] [--quick] [--repeat 5]
(``--quick``: 11 points of 60 + 20 periods; every sweep runs ``--repeat`` times round robin and its
CPU time is the median). Timings on a loaded machine are indicative only:
the output records the load average, and the lead re-measures on a quiet machine.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

OMEGA = 1.6903


def _timed(fn):
    c0, w0 = time.process_time(), time.perf_counter()
    out = fn()
    return out, time.process_time() - c0, time.perf_counter() - w0


def _sweep(make, values, kw, env=None):
    """One sweep's result and row; ``env``: variables set for it (e.g. PYSWEEP_NO_NATIVE)."""
    from pysweep.timedomain.sweep import bifurcation

    os.environ.update(env or {})
    try:
        with make() as s:
            s.advance_to(1e-3)  # instances made, compiled loops built and loaded before the clock starts
            s.reinit()
            r, cpu, wall = _timed(lambda: bifurcation(s, values, "F", omega=OMEGA, direction="forward", **kw)["forward"])
            # the Model Exchange integrator's right-hand sides (its counter; none through co-simulation): the
            # composed system and the monolithic FMU take the same steps, so the ratio is the cost of one
            n_rhs = getattr(getattr(s, "_ode", None), "n_rhs", None)
            return r, {"cpu_s": round(cpu, 3), "wall_s": round(wall, 3), "integrator": s.settings.get("integrator"),
                       "rhs_evaluations": n_rhs, "ns_cpu_per_rhs": round(1e9 * cpu / n_rhs, 1) if n_rhs else None}
    finally:
        for name in env or {}:
            os.environ.pop(name, None)


def sweeps(ssp, points: int, kw: dict, reference_points: int, repeat: int = 1) -> dict:
    from pysweep.fmi.composed import ComposedSystem
    from pysweep.fmi.system import FMUSystem
    from pysweep.toolchain import build_fmu

    mono = build_fmu("nondimensional").path
    values = np.linspace(0, 500, points)
    cases = {"composed ME (compiled loop, units fused from their sources)": (lambda: ComposedSystem(ssp), values, None),
             "composed ME (compiled loop + copy schedule, units through their binaries)": (
                 lambda: ComposedSystem(ssp), values, {"PYSWEEP_NO_FUSED": "1"}),
             "monolithic FMU, co-simulation (its DP5(4))": (lambda: FMUSystem(mono), values, None),
             "monolithic FMU, ME (compiled loop)": (lambda: FMUSystem(mono, interface="model-exchange"), values, None),
             # the reference path is ~170x slower: on the first points only, against the compiled path there
             "composed ME, compiled, first points": (lambda: ComposedSystem(ssp), values[:reference_points], None),
             "composed ME, reference path (scipy DOP853), first points": (
                 lambda: ComposedSystem(ssp), values[:reference_points], {"PYSWEEP_NO_NATIVE": "1"})}
    rows, results, samples = {}, {}, {name: [] for name in cases}
    for k in range(repeat):  # round robin: a drift of the host's speed falls on every case alike
        for name, (make, grid, env) in cases.items():
            if k and env and "PYSWEEP_NO_NATIVE" in env:  # the reference path once (~16 s a run)
                continue
            results[name], row = _sweep(make, grid, kw, env)
            samples[name].append(row["cpu_s"])
            rows[name] = {**row, "cpu_s": float(np.median(samples[name])), "cpu_s_min": min(samples[name]),
                          "cpu_s_runs": samples[name]}
            print(f"{name}: {row['cpu_s']} CPU-s", file=sys.stderr, flush=True)
    for row in rows.values():
        if row["rhs_evaluations"]:
            row["ns_cpu_per_rhs"] = round(1e9 * row["cpu_s"] / row["rhs_evaluations"], 1)
    c, binaries, cs, me, c_few, ref = (rows[k]["cpu_s"] for k in cases)
    a = np.asarray(results["composed ME (compiled loop, units fused from their sources)"].amplitude)
    a_binaries = np.asarray(results["composed ME (compiled loop + copy schedule, units through their binaries)"].amplitude)
    b = np.asarray(results["monolithic FMU, ME (compiled loop)"].amplitude)
    nz = b != 0
    return {"runs": rows, "reference_points": reference_points,
            "ratio_cpu_composed_to_monolithic_cs": round(c / cs, 2),
            "ratio_cpu_composed_to_monolithic_me": round(c / me, 2),
            "ratio_cpu_composed_binaries_to_monolithic_me": round(binaries / me, 2),
            "ratio_cpu_composed_reference_to_compiled": round(ref / c_few, 1),
            "fused_amplitudes_equal_binaries_bit_for_bit": bool(np.array_equal(a, a_binaries)),
            "max_relative_amplitude_diff_composed_vs_monolithic_me": float(np.max(np.abs(a - b)[nz] / np.abs(b[nz])))}


def master_costs(ssp, stop: float) -> dict:
    from pysweep.fmi.composed_cs import CoSimulatedSystem
    from pysweep.fmi.ssp.masters import run_fmpy, run_libcosim

    out = {}
    for h in (0.01, 0.005):
        for p in (0, 1, 2):
            with CoSimulatedSystem(ssp, macro_step=h, extrapolation=p) as s:
                _, cpu, wall = _timed(lambda s=s: s.advance_to(stop))
                out[f"pysweep master h={h:g} p={p}"] = {"us_per_macro_step_cpu": round(1e6 * cpu / s.n_macro_steps, 1),
                                                        "us_per_macro_step_wall": round(1e6 * wall / s.n_macro_steps, 1)}
        for name, run in (("FMPy", run_fmpy), ("libcosim (child process, start-up included)", run_libcosim)):
            _, _, wall = _timed(lambda run=run: run(ssp, stop_time=stop, step_size=h, variables=["Machine.xH"]))
            out[f"{name} h={h:g}"] = {"us_per_macro_step_wall": round(1e6 * wall / round(stop / h), 1)}
        print(f"master costs at h = {h:g} done", file=sys.stderr, flush=True)
    return out


def main(argv=None):
    from pysweep.app.compose import compose
    from pysweep.fmi.ssp import write_ssp

    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--points", type=int, default=51)
    p.add_argument("--quick", action="store_true", help="11 points of 60 + 20 periods; masters over 20 time units")
    p.add_argument("--reference-points", type=int, default=6, help="points of the reference path (default 6)")
    p.add_argument("--repeat", type=int, default=5, help="runs of every sweep, round robin; the CPU times are their "
                   "medians (default 5: this host's speed drifts by tens of per cent within minutes)")
    a = p.parse_args(argv)
    points, kw = (11, dict(n_transient=60, n_periods=20)) if a.quick else (a.points, dict(n_transient=300,
                                                                                             n_periods=100))
    kw["transient_rtol"] = 0
    out = {"load_1min_before": os.getloadavg()[0], "cpus": os.cpu_count(), "points": points, **kw}
    with tempfile.TemporaryDirectory() as tmp:
        ssp = write_ssp(compose(), Path(tmp) / "system.ssp")
        out["sweep (forward)"] = sweeps(ssp, points, kw, min(a.reference_points, points), max(a.repeat, 1))
        out["co-simulation masters"] = master_costs(ssp, 20.0 if a.quick else 100.0)
    out["load_1min_after"] = os.getloadavg()[0]
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()

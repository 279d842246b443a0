"""Benchmark: Model Exchange at compiled speed (issue 26, goal 1). One run prints, for each FMU, the
same sweep stepped through its co-simulation (the FMU's own solver, ``doStep``), through Model
Exchange with the compiled DOP853 loop (``pysweep.fmi.me_native``) and with the reference path
(scipy's DOP853 from Python, ``PYSWEEP_NO_NATIVE=1``), as CPU seconds (user + sys) and wall
seconds, with the ratios ME / CS and reference / compiled, the largest amplitude difference
between the two ME paths, and at every point where they differ by more than 1e-9 the compiled path's
own amplitude change when that point's hand-off state changes by 1e-14 (what rounding alone does
there). Then a
twin-run Lyapunov spectrum on each path of the NVAI FMU.

FMUs: pysweep's FMI 2.0 NVAI FMU (CS: its DP5(4) in doStep, compiled recording loop), the
hand-written foreign FMI 2.0 Van der Pol FMU (CS: fixed-step forward Euler, h = 0.01; swept in mu
with a sampling period of 1), pysweep's FMI 3.0 NVAI FMU (CS: doStep from Python per sample).

The sweep is issue 26's: 51 points, 300 transient + 100 recorded periods each at 16 samples per
period (``transient_rtol=0``: every transient period runs), forward. Instances are made and the
compiled loops built before the clock starts (start-up subtracted).

Usage: PYTHONPATH=. .venv/bin/python benchmarks/bench_model_exchange.py [--points 51] [--quick]
(``--quick``: 11 points of 60 + 20 periods). Timings on a loaded machine are indicative only.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

PATHS = (("cs", "co-simulation", None), ("me", "model-exchange", None), ("ref", "model-exchange", "1"))


def _cpu() -> float:
    return time.process_time()  # user + sys of this process (no worker processes here), fine-grained


def _timed(fn):
    c0, w0 = _cpu(), time.perf_counter()
    out = fn()
    return out, _cpu() - c0, time.perf_counter() - w0


def _with_env(value, fn):
    if value:
        os.environ["PYSWEEP_NO_NATIVE"] = value
    try:
        return fn()
    finally:
        os.environ.pop("PYSWEEP_NO_NATIVE", None)


def sweep_case(fmu, parameter, values, fixed, sweep_kw):
    from pysweep.fmi.system import FMUSystem
    from pysweep.timedomain.sweep import bifurcation

    rows, results = {}, {}
    for name, interface, env in PATHS:
        def run(interface=interface):
            with FMUSystem(fmu, interface=interface, parameters=fixed) as s:
                s.advance_to(1e-3)  # the compiled loops are built and loaded before the clock starts
                s.reinit()
                n0 = s._ode.n_rhs if interface == "model-exchange" else 0
                r, cpu, wall = _timed(lambda: bifurcation(s, values, parameter, direction="forward",
                                                          **sweep_kw)["forward"])
                n_rhs = s._ode.n_rhs - n0 if interface == "model-exchange" else None
                return r, cpu, wall, n_rhs, s.settings.get("integrator")
        r, cpu, wall, n_rhs, integrator = _with_env(env, run)
        results[name] = r
        rows[name] = {"cpu_s": round(cpu, 3), "wall_s": round(wall, 3), "rhs_calls": n_rhs,
                      "us_per_rhs": None if not n_rhs else round(1e6 * cpu / n_rhs, 4), "integrator": integrator}
    cs, me, ref = (rows[k]["cpu_s"] for k in ("cs", "me", "ref"))
    amp = float(np.nanmax(np.abs(results["me"].amplitude - results["ref"].amplitude)))
    return {"runs": rows, "ratio_cpu_compiled_me_to_cs": round(me / cs, 3),
            "ratio_cpu_reference_me_to_cs": round(ref / cs, 2), "ratio_cpu_reference_to_compiled": round(ref / me, 1),
            "max_amplitude_diff_compiled_vs_reference": amp,
            "stroboscopic_periods_equal": bool(np.array_equal(results["me"].period, results["ref"].period)),
            **_rounding_envelope(fmu, parameter, values, fixed, sweep_kw, results)}


def _rounding_envelope(fmu, parameter, values, fixed, sweep_kw, results) -> dict:
    """Point by point, the compiled path's own amplitude change when the point's hand-off state
    changes by 1e-14 (relative): where the two ME paths differ by more than 1e-9, is it by what
    rounding alone does there?"""
    from pysweep.fmi.system import FMUSystem
    from pysweep.timedomain.sweep import bifurcation

    me, ref = results["me"], results["ref"]
    diff = np.nanmax(np.abs(me.amplitude - ref.amplitude), axis=1)
    rows = []
    with FMUSystem(fmu, interface="model-exchange", parameters=fixed) as s:
        for i in np.flatnonzero(diff > 1e-9):
            x0 = me.final_state[i - 1] if i else s.default_state
            x0 = x0 * (1 + 1e-14) + 1e-14
            r = bifurcation(s, [values[i]], parameter, direction="forward", initial_state=x0, **sweep_kw)["forward"]
            rows.append({"value": float(values[i]), "diff_compiled_vs_reference": float(diff[i]),
                         "compiled_change_under_1e-14": float(np.nanmax(np.abs(r.amplitude[0] - me.amplitude[i])))})
    return {"points_differing_above_1e-9": rows}


def lyapunov_case(fmu, n_periods):
    from pysweep.fmi.system import FMUSystem
    from pysweep.timedomain.lyapunov import lyapunov_spectrum

    rows = {}
    for name, interface, env in PATHS:
        def run(interface=interface):
            with FMUSystem(fmu, interface=interface, parameters={"F": 300.0, "Omega": 1.6903}) as s:
                r, cpu, wall = _timed(lambda: lyapunov_spectrum(s, n_transient=50, n_periods=n_periods,
                                                                n_exponents=2))
                return r, cpu, wall
        r, cpu, wall = _with_env(env, run)
        rows[name] = {"cpu_s": round(cpu, 3), "wall_s": round(wall, 3), "class": r.classification,
                      "exponents": [round(float(v), 6) for v in r.exponents]}
    rows["ratio_cpu_compiled_me_to_cs"] = round(rows["me"]["cpu_s"] / rows["cs"]["cpu_s"], 3)
    rows["ratio_cpu_reference_to_compiled"] = round(rows["ref"]["cpu_s"] / rows["me"]["cpu_s"], 1)
    return rows


def main(argv=None):
    from pysweep.toolchain import build_fmu
    from tests.vanderpol_fmu import build_vanderpol_fmu

    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--points", type=int, default=51)
    p.add_argument("--quick", action="store_true", help="11 points of 60 + 20 periods")
    a = p.parse_args(argv)
    points, kw = (11, dict(n_transient=60, n_periods=20)) if a.quick else (a.points, dict(n_transient=300,
                                                                                             n_periods=100))
    kw["transient_rtol"] = 0
    omega = 1.6903
    out = {"load_1min": os.getloadavg()[0], "cpus": os.cpu_count(), "points": points, **kw}
    with tempfile.TemporaryDirectory() as tmp:
        cases = {
            "nvai fmi2 (pysweep)": (build_fmu("nondimensional").path, "F", np.linspace(0, 500, points),
                                    {"Omega": omega}, {}),
            "van der pol fmi2 (foreign, hand-written)": (build_vanderpol_fmu(Path(tmp)), "mu",
                                                         np.linspace(0.5, 2.0, points), {}, {"period": 1.0}),
            "nvai fmi3 (pysweep)": (build_fmu("nondimensional", fmi_version=3).path, "F",
                                    np.linspace(0, 500, points), {"Omega": omega}, {}),
        }
        for name, (fmu, par, values, fixed, extra) in cases.items():
            out[name] = sweep_case(fmu, par, values, fixed, {**kw, **extra})
            print(f"{name}: compiled ME / CS = {out[name]['ratio_cpu_compiled_me_to_cs']}, reference ME / CS = "
                  f"{out[name]['ratio_cpu_reference_me_to_cs']} (CPU)", file=sys.stderr, flush=True)
        out["lyapunov nvai fmi2, F = 300 (twin runs, 2 exponents)"] = lyapunov_case(
            build_fmu("nondimensional").path, 100 if a.quick else 400)
    out["period_s"] = 2 * math.pi / omega
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()

"""Cost of the absorber optimisation on this machine (2 cores): one design evaluation (stability
chart to the onset search cap + exposure point, default DesignSettings: F 0:500:21, Ω 1.4:2:9, H = 5), a whole small run
(3 single-objective DE runs + NSGA-II + time-domain checks of every reported design) on 2 worker processes,
and resumption after a kill -9 of the ``pysweep optimise`` process.

Run: .venv/bin/python benchmarks/bench_optimise.py [--maxiter 1 --popsize 2 --generations 2]
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from pysweep.app.optimise import NOMINAL_DESIGN, DesignSettings, DesignTask, evaluate_design, optimise_absorber


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--maxiter", type=int, default=1)
    ap.add_argument("--popsize", type=int, default=2)
    ap.add_argument("--generations", type=int, default=2)
    ap.add_argument("--population", type=int, default=8)
    ap.add_argument("--kill-after", type=float, default=120.0)
    a = ap.parse_args()
    s = DesignSettings()
    evaluate_design(DesignTask(NOMINAL_DESIGN, s.to_json()))  # compile the model functions once
    times = []
    for i in range(3):
        d = dict(NOMINAL_DESIGN, zeta3=0.0083 + 0.001 * i)
        t = time.perf_counter()
        evaluate_design(DesignTask(d, s.to_json()))
        times.append(time.perf_counter() - t)
    print(f"one design evaluation: {min(times):.2f} s (min of 3; {', '.join(f'{x:.2f}' for x in times)})")
    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        res = optimise_absorber(s, store=Path(tmp) / "cli_ref" / "designs.jsonl", maxiter=a.maxiter, popsize=a.popsize,
                                pareto_generations=a.generations, pareto_population=a.population, workers=2)
        wall = time.perf_counter() - t
        print(f"whole run on 2 workers: {wall:.1f} s, {res.n_evaluated} designs "
              f"({wall / max(res.n_evaluated, 1):.2f} s per design), front {len(res.front)}, "
              f"checks agree: {res.summary()['front_checked']}; timings {json.dumps({k: round(v, 1) for k, v in res.timings.items()})}")
        # kill -9 part-way through the CLI, then resume
        out = Path(tmp) / "cli"
        cmd = [sys.executable, "-m", "pysweep", "optimise", "--out", str(out), "--maxiter", str(a.maxiter),
               "--popsize", str(a.popsize), "--generations", str(a.generations), "--population", str(a.population),
               "--workers", "2", "--json"]
        p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
        time.sleep(a.kill_after)
        os.killpg(p.pid, signal.SIGKILL)
        p.wait()
        n_before = sum(1 for _ in open(out / "designs.jsonl")) - 1
        t = time.perf_counter()
        r = subprocess.run(cmd, capture_output=True, text=True)
        summ = json.loads(r.stdout)
        keys = lambda p: {json.loads(x)["key"] for x in open(p).read().split("\n")[1:] if x.strip()}  # noqa: E731
        same = keys(out / "designs.jsonl") == keys(Path(tmp) / "cli_ref" / "designs.jsonl")
        print(f"killed after {a.kill_after:.0f} s with {n_before} designs stored; resumed run: "
              f"{summ['n_resumed']} resumed, {summ['n_evaluated']} evaluated, {time.perf_counter() - t:.1f} s, "
              f"exit {r.returncode}, front {summ['n_front']} (uninterrupted run: {len(res.front)}); "
              f"the same designs as the uninterrupted run: {same}; same table: "
              f"{sorted(json.dumps(r, default=float) for r in summ['table']) == sorted(json.dumps(r, default=float) for r in res.table())}")
        for x, y in zip(summ["table"], json.loads(json.dumps(res.table(), default=float))):
            if x != y:
                print("resumed:      ", {k: v for k, v in x.items() if y.get(k) != v})
                print("uninterrupted:", {k: v for k, v in y.items() if x.get(k) != v})


if __name__ == "__main__":
    main()

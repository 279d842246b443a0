"""Benchmark: ``pysweep paper`` as one task graph (issue 26 goal 2).

1. **Scheduler overhead per task**: no-op tasks through ``pysweep.runner.execution.task_graph`` on the
   local process pool and on a Dask ``LocalCluster`` of the same size: many in flight (the cost of
   one task when the executor is kept busy) and one after the other (the round trip a dependent
   task waits).
2. **Critical path**: a real paper run (``--mode quick`` by default, or ``full``) records every task
   (its duration on its worker) and every stretch of client code with their dependencies
   (``reproduce_paper(trace=...)``); from it: the longest path, the total work and the client's
   total, and the lower bound of the run's time on 8, 64 and 512 workers, max(longest path,
   work / N, client total), as a table; the longest path's largest steps and the longest tasks.
3. **Dask against local**: the same paper on a ``LocalCluster`` of 2 workers and on 2 local
   processes, side by side: wall and CPU seconds (user + sys, children included; each run in a
   fresh interpreter) and their ratio.

Every time here is measured on a shared machine unless said otherwise: ratios in one run only.

Run: PYTHONPATH=. .venv/bin/python benchmarks/bench_dask.py [--mode quick|full] [--out results/bench-dask]
     [--trace FILE (read a recorded run instead of running one)] [--no-compare] [--no-overhead]
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

WORKERS = (8, 64, 512)


def _noop(x):
    return x


def overhead(n_tasks: int = 400, n_chain: int = 40, workers: int = 2) -> dict:
    """Seconds per no-op task: {executor: {"in_flight": s, "chained": s}}."""
    from distributed import LocalCluster

    from pysweep.runner.execution import call, run_columns, task_graph

    out = {}
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        for name, scheduler in (("local processes", None), ("Dask LocalCluster", cluster.scheduler_address)):
            with task_graph(workers, scheduler):
                run_columns(_noop, [(i, i) for i in range(4 * workers)], on_result=lambda i, v: None)  # warm up
                t0 = time.perf_counter()
                run_columns(_noop, [(i, i) for i in range(n_tasks)], on_result=lambda i, v: None)
                in_flight = (time.perf_counter() - t0) / n_tasks
                t0 = time.perf_counter()
                for i in range(n_chain):
                    call(_noop, i)
                chained = (time.perf_counter() - t0) / n_chain
            out[name] = {"in_flight": in_flight, "chained": chained}
    return out


def _run_paper(out: Path, mode: str, workers: int, dask: bool, trace: Path | None) -> dict:
    """One paper run in a fresh interpreter: wall and CPU seconds (children included)."""
    code = f"""
import sys
sys.path.insert(0, {str(Path(__file__).resolve().parent.parent)!r})
from pysweep.app.paper import reproduce_paper
if __name__ == "__main__":
    scheduler = None
    if {dask!r}:
        from distributed import LocalCluster
        cluster = LocalCluster(n_workers={workers}, threads_per_worker=1, processes=True, dashboard_address=None)
        scheduler = cluster.scheduler_address
    reproduce_paper({str(out)!r}, mode={mode!r}, workers={workers}, scheduler=scheduler, progress=False,
                    fresh=True, trace={None if trace is None else str(trace)!r})
    if scheduler is not None:
        cluster.close()
"""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise SystemExit(f"the paper run failed:\n{proc.stderr[-3000:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return {"wall_s": wall, "cpu_s": cpu}


def _table(cp: dict) -> str:
    lines = ["| workers N | work / N (s) | longest path (s) | client code (s) | lower bound (s) | limited by |",
             "|---|---|---|---|---|---|"]
    for n, bound in cp["bounds_s"].items():
        what = max((cp["longest_path_s"], "the longest path"), (cp["work_s"] / n, "work / N"),
                   (cp["client_s"], "the client's own code"))[1]
        lines.append(f"| {n} | {cp['work_s'] / n:.1f} | {cp['longest_path_s']:.1f} | {cp['client_s']:.1f} | "
                     f"{bound:.1f} | {what} |")
    return "\n".join(lines)


def describe_trace(trace: dict) -> dict:
    from pysweep.runner.execution import critical_path

    nodes = trace["nodes"]
    cp = critical_path(nodes, WORKERS)
    by_id = {n["id"]: n for n in nodes}
    steps = sorted((by_id[i] for i in cp["path"]), key=lambda n: -float(n["duration"] or 0))[:8]
    tasks = sorted((n for n in nodes if n["kind"] == "task"), key=lambda n: -float(n["duration"] or 0))[:8]
    clients: dict = {}
    for n in nodes:
        if n["kind"] == "client":
            part = n["thread"].split("/")[1] if "/" in n["thread"] else n["thread"]
            clients[part] = clients.get(part, 0.0) + float(n["duration"] or 0)
    return {"critical_path": {k: v for k, v in cp.items() if k != "path"},
            "path_steps": [(n["kind"], n["name"], n["thread"], round(n["duration"], 2)) for n in steps],
            "longest_tasks": [(n["name"], n["thread"], round(n["duration"], 2)) for n in tasks],
            "client_by_part": {k: round(v, 1) for k, v in sorted(clients.items(), key=lambda kv: -kv[1])},
            "table": _table(cp)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--mode", default="quick", choices=["quick", "full"])
    ap.add_argument("--out", default="results/bench-dask")
    ap.add_argument("--trace", default=None, help="a recorded run's trace (JSON) to read instead of running one")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--no-compare", action="store_true", help="skip the Dask-against-local runs")
    ap.add_argument("--no-overhead", action="store_true", help="skip the no-op task measurement")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    report: dict = {"mode": args.mode, "measured": "on a shared machine (other work running): ratios only"}
    if not args.no_overhead:
        report["overhead_per_task_s"] = overhead(workers=args.workers)
        for name, o in report["overhead_per_task_s"].items():
            print(f"overhead per no-op task, {name}: {1e3 * o['in_flight']:.2f} ms in flight, "
                  f"{1e3 * o['chained']:.2f} ms one after the other")
    runs = {}
    trace_path = Path(args.trace) if args.trace else out / f"trace-{args.mode}-local.json"
    if not args.trace:
        runs["local"] = _run_paper(out / "local", args.mode, args.workers, False, trace_path)
    if not args.no_compare:
        runs["dask"] = _run_paper(out / "dask", args.mode, args.workers, True, out / f"trace-{args.mode}-dask.json")
    if runs:
        report["runs"] = runs
        for name, r in runs.items():
            print(f"paper --{args.mode} on {args.workers} {'Dask LocalCluster workers' if name == 'dask' else 'local processes'}:"
                  f" {r['wall_s']:.1f} s wall, {r['cpu_s']:.1f} CPU-s")
        if len(runs) == 2:
            report["dask_over_local"] = {k: runs["dask"][k] / runs["local"][k] for k in ("wall_s", "cpu_s")}
            print(f"Dask / local: wall {report['dask_over_local']['wall_s']:.2f}x, "
                  f"CPU {report['dask_over_local']['cpu_s']:.2f}x (measured under load; re-measure on a quiet machine)")
    info = describe_trace(json.loads(trace_path.read_text()))
    report["trace"] = {k: v for k, v in info.items() if k != "table"}
    cp = info["critical_path"]
    print(f"\nrecorded run ({trace_path}): {cp['tasks']} tasks, {cp['work_s']:.1f} s of task work, "
          f"{cp['client_s']:.1f} s of client code, longest path {cp['longest_path_s']:.1f} s")
    print(info["table"])
    print("largest steps of the longest path:", *[f"  {k} {n} [{t}] {d} s" for k, n, t, d in info["path_steps"]], sep="\n")
    print("longest tasks:", *[f"  {n} [{t}] {d} s" for n, t, d in info["longest_tasks"]], sep="\n")
    print("client code by part (s):", info["client_by_part"])
    (out / f"bench_dask-{args.mode}.json").write_text(json.dumps(report, indent=1, default=str))
    return 0


if __name__ == "__main__":
    os.environ.setdefault("PYTHONHASHSEED", "0")
    sys.exit(main())

"""Benchmark: ``pysweep paper`` (issue 14 goal: ``--full`` ≤ 10 minutes on 2 cores), with its
profile (seconds per part and per sub-part: each stability chart, bifurcation diagram, Lyapunov
chart, the studies' bifurcation diagrams, the design search), and, given another run's output
folder (``--compare``, e.g. a run of the previous code), the comparison the issue asks for:

* the same class at every point of every Lyapunov chart (Fig. 7 and the nine study charts);
* jumps of the bifurcation diagrams (Figs. 4, 5, 8–10) within one grid step;
* unsafe areas and onsets equal;
* the same verdict for every statement of the paper;

and both profiles side by side.

Run: PYTHONPATH=. .venv/bin/python benchmarks/bench_paper.py [--mode full] [--out results/bench-paper]
     [--compare results/paper-full-before] [--only-compare] [--transient-rtol 0] [--reference-chart]

The run's CPU seconds (user + sys of this process and its worker processes) are printed beside its
wall time. ``--reference-chart`` first runs the independent compiled Lyapunov chart of
``bench_reference_chart.py`` (20 Ω × 50 F, 2 processes) and prints the ratio of the paper's CPU
seconds to the reference's (issue 26 goal 3: ≤ 2.5 for ``--mode full``); ``bench_reference_chart.py
--paper-full`` measures the same ratio with the paper in a fresh interpreter, beside the class
comparison of the two charts.

``--transient-rtol 0`` runs the reference path of the sweeps (every transient period); a run with
the default compared with one with 0 shows what ending settled transients early changes.
"""
from __future__ import annotations

import argparse
import json
import resource
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


def _charts(folder: Path) -> dict:
    """Chart name -> classification array (direction, Ω, F) of a paper run's stores."""
    import xarray as xr

    from pysweep.app.paper import STUDIES

    out = {}
    fig7 = folder / "data" / "fig7_chart.zarr"
    if fig7.exists():
        with xr.open_zarr(fig7) as ds:
            out["fig7"] = ds["classification"].values
    for name, values, _, _ in STUDIES:
        for v in values:
            p = folder / "data" / "stores" / f"{name}={v:g}.zarr"
            if p.exists():
                with xr.open_zarr(p) as ds:
                    out[f"{name}={v:g}"] = ds["classification"].values
            elif "fig7" in out:  # reused: the nominal value's chart is Fig. 7's
                out[f"{name}={v:g}"] = out["fig7"]
    return out


def _jumps(numbers: dict) -> dict:
    """(figure, direction or value/direction, key) -> jump F, from a summary's numbers."""
    out = {}
    for fig in ("fig4", "fig5"):
        for d in ("forward", "backward"):
            e = numbers.get(fig, {}).get(d, {})
            for key in ("first_jump", "second_jump", "first_jump_down", "first_unsafe_F"):
                out[(fig, d, key)] = e.get(key)
    for fig in ("fig8", "fig9", "fig10"):
        for row in numbers.get(fig, {}).get("table", []):
            name = numbers[fig]["parameter"]
            for key, val in row.items():
                if key != name:
                    out[(fig, f"{name}={row[name]:g}", key)] = val
    return out


def compare(a_dir: Path, b_dir: Path) -> dict:
    a, b = (json.loads((d / "summary.json").read_text()) for d in (a_dir, b_dir))
    ca, cb = _charts(a_dir), _charts(b_dir)
    charts = {}
    for k in sorted(set(ca) & set(cb)):
        same = ca[k].shape == cb[k].shape and bool(np.array_equal(ca[k], cb[k]))
        charts[k] = "identical" if same else f"{int(np.sum(ca[k] != cb[k]))} of {ca[k].size} points differ"
    ja, jb = _jumps(a["numbers"]), _jumps(b["numbers"])
    steps = {"fig4": a["numbers"].get("fig4", {}).get("dF"), "fig5": a["numbers"].get("fig5", {}).get("dF")}
    for fig in ("fig8", "fig9", "fig10"):
        steps[fig] = a["numbers"].get(fig, {}).get("dF_jumps")
    jumps = {}
    for key in sorted(set(ja) & set(jb), key=str):
        x, y = ja[key], jb[key]
        if x is None or y is None or isinstance(x, list):
            ok = x == y
        else:
            step = steps.get(key[0]) or 0.0
            ok = abs(float(x) - float(y)) <= (step if "unsafe" not in key[2] and "area" not in key[2] else 0) + 1e-9
        if not ok:
            jumps[" ".join(map(str, key))] = [x, y]
    va = {(c["figure"], c["statement"]): c["outcome"] for c in a["checks"]}
    vb = {(c["figure"], c["statement"]): c["outcome"] for c in b["checks"]}
    verdicts = {f"{k[0]}: {k[1]}": [va[k], vb[k]] for k in va if k in vb and va[k] != vb[k]}
    return {"charts": charts, "jump_or_area_differences_beyond_one_step": jumps,
            "verdict_differences": verdicts, "timings_s": [a.get("timings_s"), b.get("timings_s")],
            "profile_s": [a.get("profile_s"), b.get("profile_s")]}


def machine_probe_ms() -> float:
    """Best of 5 of a fixed single-core job (300 forcing periods of the shipped FMU at Ω = 1.9,
    F = 300): printed before and after a run, since these machines' speed drifts (the same job
    measured 10.3 ms and 15.6 ms half an hour apart), so that two runs can be set side by side."""
    import math

    from pysweep.fmi.system import FMUSystem
    from pysweep.toolchain import build_fmu

    with FMUSystem(build_fmu("nondimensional").path) as s:
        s.set_parameters(Omega=1.9, F=300.0)
        best = math.inf
        for _ in range(5):
            s.reinit(None, 0.0)
            t0 = time.perf_counter()
            s.advance_to(300 * 2 * math.pi / 1.9)
            best = min(best, time.perf_counter() - t0)
    return round(best * 1e3, 2)


def cpu_seconds() -> float:
    """User + sys of this process and its reaped children (the worker pools are shut down, and
    their processes reaped, when a run ends)."""
    own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def reference_chart_cpu(jobs: int) -> dict:
    """The independent compiled chart of ``bench_reference_chart.py`` (20 x 50): its CPU and wall seconds."""
    import tempfile

    from benchmarks.bench_reference_chart import compile_reference, reference_chart

    _, cpu, wall = reference_chart(compile_reference(Path(tempfile.mkdtemp(prefix="pysweep-refchart-"))), 20, 50, jobs)
    return {"cpu_s": round(cpu, 2), "wall_s": round(wall, 2)}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--mode", default="full", choices=("quick", "full"))
    ap.add_argument("--out", default="results/bench-paper")
    ap.add_argument("--compare", help="another run's output folder")
    ap.add_argument("--only-compare", action="store_true", help="do not run; compare --out with --compare")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--transient-rtol", type=float, default=1e-9,
                    help="the sweeps' transient_rtol (default 1e-9; 0: every transient period, the reference path)")
    ap.add_argument("--reference-chart", action="store_true",
                    help="also run the independent compiled chart (bench_reference_chart.py) and print the CPU ratio")
    args = ap.parse_args()
    out = Path(args.out)
    if not args.only_compare:
        from pysweep.app.paper import reproduce_paper

        reference = reference_chart_cpu(args.workers) if args.reference_chart else None
        probe = [machine_probe_ms()]
        t0, c0 = time.perf_counter(), cpu_seconds()
        res = reproduce_paper(out, mode=args.mode, workers=args.workers, progress=False, fresh=True,
                              transient_rtol=args.transient_rtol)
        wall, cpu = time.perf_counter() - t0, cpu_seconds() - c0
        probe.append(machine_probe_ms())
        summary = json.loads((out / "summary.json").read_text())
        ratio = {} if reference is None else {"reference_chart": reference,
                                              "ratio_cpu_over_reference_chart_cpu": round(cpu / reference["cpu_s"], 3),
                                              "goal_cpu_ratio": 2.5 if args.mode == "full" else None}
        print(json.dumps({"mode": args.mode, "wall_s": round(wall, 1), "cpu_s": round(cpu, 1), **ratio,
                          "goal_s": 600 if args.mode == "full" else None,
                          "machine_probe_ms_before_after": probe,
                          "timings_s": summary["timings_s"], "profile_s": summary.get("profile_s"),
                          "verdicts": {o: sum(c.outcome == o for c in res.checks)
                                       for o in ("yes", "tie", "no", "missing")}}, indent=1))
    if args.compare:
        print(json.dumps({"compared_with": args.compare, **compare(out, Path(args.compare))}, indent=1))


if __name__ == "__main__":
    main()

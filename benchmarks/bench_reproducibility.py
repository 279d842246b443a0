"""Benchmark: is every chart point where the fast path differs from the reference path a point whose
reference class is itself decided by rounding? Point by point, on the Lyapunov charts of two
``pysweep paper --full`` runs: one with the reference path (``--transient-rtol 0``, every transient
period) and one with the fast path (the default, settled transients).

For every point whose class differs between the two runs, this script re-runs the reference path
of that point's Ω column (both sweep directions, exactly the stored chart's settings) with every
sweep point's start state multiplied by (1 + ε·u), u uniform in [-1, 1] per state (ε = 1e-9 by
default, the fast path's settle tolerance: the size of the change it makes; a fresh seed per
run), until a perturbed reference gives the fast run's class at that
point or ``--seeds`` runs are spent. A point is then

* **reproduced**: some perturbed reference gives the fast run's class there: the fast class is one
  the reference path itself reaches under a rounding-level change of its hand-off states;
* **not reproduced**: no perturbed reference gave it (listed with the classes seen).

The first ``--area-seeds`` perturbed runs re-run every differing column, so that the unsafe area of
the whole perturbed chart (those columns from one run) can be set beside the two runs' areas.
For each such column it also gives the unsafe area (Ω·F area of quasi-periodic or chaotic cells,
``ChartResult.unsafe_area``) of the whole chart with that column taken from each perturbed run: the
spread the reference's own area has under rounding, beside the fast run's area.

Exit status: 0 if every difference is reproduced, 1 if not (or if the sanity check fails), 2 for
bad arguments (folders without chart stores, a reference run that is not the reference path,
another FMU, other grids, an unknown ``--charts`` name).

Sanity check: the first differing column of each chart is also re-run with ε = 0 and must equal
the stored reference column bit for bit (else the comparison is not of like with like, and the
script exits 1).

The perturbation wraps ``FMUSystem.reinit`` for the calls ``sweep`` makes (as
``bench_sensitivity.py``; this script only, the package has no such hook).

Run: PYTHONPATH=. .venv/bin/python benchmarks/bench_reproducibility.py --reference DIR --fast DIR
     [--seeds 32] [--eps 1e-9] [--workers 2] [--out results/bench-reproducibility.json]
"""
from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import sys
import time
import zlib
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmarks.bench_sensitivity import _perturb_sweep_starts  # noqa: E402

DIRECTIONS = ("forward", "backward")
CLASS_NAMES = {-1: "failed", 0: "periodic", 1: "quasi-periodic", 2: "chaotic"}


def _column(task):
    from benchmarks import bench_sensitivity
    from pysweep.charts.lyapunov_chart import chart_column, column_task

    key, item, seed, eps = task
    bench_sensitivity._RNG.update(rng=np.random.default_rng(seed) if eps else None, eps=eps)
    out = chart_column(column_task(**item))
    return key, np.array([out[d].code for d in DIRECTIONS])


def _stores(folder: Path) -> dict:
    """Chart name -> store path of a paper run (Fig. 7 and the study charts it computed)."""
    out = {}
    fig7 = folder / "data" / "fig7_chart.zarr"
    if fig7.exists():
        out["fig7"] = fig7
    for p in sorted((folder / "data" / "stores").glob("*.zarr")):
        out[p.stem] = p
    return out


def _load(path: Path):
    import xarray as xr

    with xr.open_zarr(path) as ds:
        return (ds["classification"].values.astype(int), json.loads(ds.attrs["settings"]),
                ds["Omega"].values, ds["F"].values)


def _unsafe_area(codes, omegas, F) -> float:
    d_om = (omegas[-1] - omegas[0]) / (len(omegas) - 1) if len(omegas) > 1 else 1.0  # as ChartResult.unsafe_area
    d_F = (F[-1] - F[0]) / (len(F) - 1) if len(F) > 1 else 1.0
    return float(((codes == 1) | (codes == 2)).sum() * d_om * d_F)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reference", required=True, type=Path, help="paper --full run with --transient-rtol 0")
    ap.add_argument("--fast", required=True, type=Path, help="paper --full run with the default (fast) path")
    ap.add_argument("--seeds", type=int, default=32, help="perturbed reference runs per column at most (default 32)")
    ap.add_argument("--eps", type=float, default=1e-9,
                    help="relative perturbation (default 1e-9, the settle tolerance of the fast path)")
    ap.add_argument("--area-seeds", type=int, default=2,
                    help="the first seeds re-run every differing column, for whole-chart areas (default 2)")
    ap.add_argument("--charts", default=None, help="comma-separated chart names (default all: fig7, alpha=17.5, ...)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=None, help="also write the result here (JSON)")
    args = ap.parse_args()

    from pysweep.provenance import file_sha256
    from pysweep.toolchain import build_fmu

    fmu = str(build_fmu("nondimensional").path)
    sha = file_sha256(fmu)
    ref_stores, fast_stores = _stores(args.reference), _stores(args.fast)
    charts = {}
    names = sorted(set(ref_stores) & set(fast_stores))
    if not names:
        print(f"no Lyapunov chart stores in both {args.reference} and {args.fast} (data/fig7_chart.zarr, "
              "data/stores/*.zarr of a paper --full run)", file=sys.stderr)
        return 2
    if args.charts:
        unknown = sorted(set(args.charts.split(",")) - set(names))
        if unknown:
            print(f"--charts {','.join(unknown)}: not in both runs (they have {', '.join(names)})", file=sys.stderr)
            return 2
        names = args.charts.split(",")
    for name in names:
        ref, settings, omegas, F = _load(ref_stores[name])
        fast, fast_settings, _, _ = _load(fast_stores[name])
        if settings["fmu_sha256"] != sha:
            print(f"{name}: the reference was made with another FMU ({settings['fmu_sha256'][:12]}, "
                  f"this one {sha[:12]}): rebuild or re-run", file=sys.stderr)
            return 2
        if settings["sweep"].get("transient_rtol", 0) not in (0, 0.0, None):
            print(f"{name}: {args.reference} is not a reference run (transient_rtol = "
                  f"{settings['sweep']['transient_rtol']}): run paper with --transient-rtol 0", file=sys.stderr)
            return 2
        other = {k for k in set(settings) | set(fast_settings) if k != "sweep" and settings.get(k) != fast_settings.get(k)}
        other |= {f"sweep.{k}" for k in set(settings["sweep"]) | set(fast_settings["sweep"])
                  if k != "transient_rtol" and settings["sweep"].get(k) != fast_settings["sweep"].get(k)}
        if ref.shape != fast.shape or other:
            print(f"{name}: the two runs differ in more than the transients ({', '.join(sorted(other)) or 'grids'}): "
                  "compare two paper --full runs of one FMU and settings", file=sys.stderr)
            return 2
        if not fast_settings["sweep"].get("transient_rtol"):
            print(f"{name}: {args.fast} is a reference run too (transient_rtol = 0): pass the fast run as --fast",
                  file=sys.stderr)
            return 2
        items = {}
        for i in sorted({int(c) for c in np.argwhere(ref != fast)[:, 1]}):
            items[i] = dict(fmu=fmu, fmu_sha256=sha, interface=settings["interface"], states=settings["states"],
                            tolerance=settings["tolerance"], parameters=settings["parameters"],
                            parameter=settings["parameter"], omega_name=settings["omega_name"],
                            omega=float(settings["omegas"][i]), F_values=[float(f) for f in settings["F_values"]],
                            lyapunov=settings["lyapunov"], sweep=dict(settings["sweep"], transient_rtol=0.0))
        charts[name] = dict(ref=ref, fast=fast, omegas=omegas, F=F, items=items,
                            seen={i: [] for i in items}, fast_rtol=fast_settings["sweep"].get("transient_rtol"))

    t0 = time.perf_counter()
    ctx = mp.get_context("spawn")
    with ctx.Pool(args.workers, initializer=_perturb_sweep_starts) as pool:
        sanity = [((name, i, "sanity"), c["items"][i], 0, 0.0) for name, c in charts.items() if c["items"]
                  for i in [min(c["items"])]]
        problems = []
        for (name, i, _), codes in pool.imap_unordered(_column, sanity):
            if not np.array_equal(codes, charts[name]["ref"][:, i]):
                problems.append(f"{name} column {i}: the unperturbed re-run differs from the stored reference "
                                f"at {int((codes != charts[name]['ref'][:, i]).sum())} points")
        if problems:
            print("\n".join(problems), file=sys.stderr)
            return 1
        for s in range(1, args.seeds + 1):
            tasks = []
            for name, c in charts.items():
                for i, item in c["items"].items():
                    diff = c["ref"][:, i] != c["fast"][:, i]
                    got = np.zeros_like(diff)
                    for codes in c["seen"][i]:
                        got |= codes == c["fast"][:, i]
                    if s <= args.area_seeds or (diff & ~got).any():
                        tasks.append(((name, i, s), item, [s, zlib.crc32(name.encode()), i], args.eps))
            if not tasks:
                break
            for (name, i, _), codes in pool.imap_unordered(_column, tasks):
                charts[name]["seen"][i].append(codes)
            print(f"[reproducibility] seed {s}: {len(tasks)} columns, {time.perf_counter() - t0:.0f} s", flush=True)

    report = {"eps": args.eps, "fast_transient_rtol": sorted({str(c["fast_rtol"]) for c in charts.values()}),
              "max_seeds": args.seeds, "wall_s": round(time.perf_counter() - t0, 1), "charts": {}}
    all_ok = True
    for name, c in charts.items():
        ref, fast, omegas, F = c["ref"], c["fast"], c["omegas"], c["F"]
        not_reproduced, n_fragile, n_diff, columns = [], 0, 0, {}
        areas = {d: [] for d in DIRECTIONS}
        for i in c["items"]:
            runs = c["seen"][i]
            for d_idx, j in np.argwhere(ref[:, i] != fast[:, i]):
                n_diff += 1
                classes = [int(r[d_idx, j]) for r in runs]
                if any(k != ref[d_idx, i, j] for k in classes):
                    n_fragile += 1
                if fast[d_idx, i, j] not in classes:
                    not_reproduced.append(dict(direction=DIRECTIONS[d_idx], Omega=round(float(omegas[i]), 5),
                                               F=round(float(F[j]), 4), reference=CLASS_NAMES[int(ref[d_idx, i, j])],
                                               fast=CLASS_NAMES[int(fast[d_idx, i, j])],
                                               perturbed=[CLASS_NAMES[k] for k in classes]))
            columns[f"{omegas[i]:.5g}"] = len(runs)
            for r in runs:
                for d_idx, d in enumerate(DIRECTIONS):
                    codes = ref[d_idx].copy()
                    codes[i] = r[d_idx]
                    areas[d].append(_unsafe_area(codes, omegas, F) - _unsafe_area(ref[d_idx], omegas, F))
        whole = {d: [] for d in DIRECTIONS}  # the chart with every re-run column from one seed
        for s in range(min(args.area_seeds, args.seeds)):
            codes = ref.copy()
            for i in c["items"]:
                codes[:, i] = c["seen"][i][s]
            for k, d in enumerate(DIRECTIONS):
                whole[d].append(round(_unsafe_area(codes[k], omegas, F), 3))
        all_ok &= not not_reproduced
        report["charts"][name] = {
            "points_differing": n_diff, "of": int(ref.size),
            "reproduced_by_a_perturbed_reference": n_diff - len(not_reproduced),
            "where_a_perturbed_reference_differs_from_the_reference": n_fragile,
            "not_reproduced": not_reproduced,
            "perturbed_runs_per_column": columns,
            "unsafe_area": {d: {"reference": round(_unsafe_area(ref[k], omegas, F), 3),
                                "fast": round(_unsafe_area(fast[k], omegas, F), 3),
                                "one_perturbed_column_changes_it_by": [round(min(areas[d]), 3), round(max(areas[d]), 3)]
                                if areas[d] else None,
                                "perturbed_charts": whole[d] if c["items"] else []}
                            for k, d in enumerate(DIRECTIONS)},
        }
    report["every_difference_reproduced"] = bool(all_ok)
    text = json.dumps(report, indent=1)
    print(text)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text)
    return 0 if all_ok else 1


if __name__ == "__main__":
    sys.exit(main())

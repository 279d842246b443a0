"""Benchmark: pysweep against an independent compiled Lyapunov chart (issue 26 goal 3: ``paper
--full`` ≤ 2.5× the CPU time of the independent compiled chart, side by side).

The reference, ``benchmarks/reference_chart.c``, is compiled here with the system ``cc -O2``. It
shares no code with pysweep (no generated model code, no FMU glue, nothing of ``fmu/``): the
right-hand side and its Jacobian are written by hand from ``modelica/NVAI/MODEL.md`` with the values
of ``HIMHASNVAINondimensional.mo``. Method: Benettin's algorithm on the variational equations for
the two largest exponents, Gram–Schmidt once per forcing period, a hand-written Dormand–Prince
5(4) with rtol = atol = 1e-8 on all 18 components; per point 300 transient periods and 1000
Lyapunov periods, the state after the first 50 of them (pysweep's 50 recorded periods) handed on;
each Ω column a forward sweep in F from rest and a backward sweep from its end; class by the point
rule on λ1 with tol = 2e-3 (pysweep's ``DEFAULT_TOL``): chaotic above, periodic below −tol,
quasi-periodic between. Its grid is the issue's, 20 Ω in [1.4, 2] × 50 F in [0, 500] (the paper
chart's ranges), on 2 worker processes (fork) taking columns from a shared counter.

In one run, each subject in a fresh process, CPU seconds = user + sys of that process and all its
children (``RUSAGE_CHILDREN``), wall beside it:

1. the reference chart (its compile and a Jacobian self-test are not timed);
2. pysweep's own chart on the same grid with the paper's chart settings (``paper.MODES["full"]``:
   300 transient, 50 recorded, 1000 Lyapunov periods, ``lyapunov_method="variational"``, settled
   transients) on 2 workers, after a warm-up run that builds or loads the FMU and the compiled
   kernels (build caches only: no result is cached);
3. with ``--paper-full``: ``pysweep paper --full --fresh`` into a new temporary folder (every
   chart store lives in that folder, so all the work is done; only the FMU and kernel build
   caches are shared).

It prints the ratios pysweep_chart_cpu / reference_cpu (and paper_full_cpu / reference_cpu, the
goal ≤ 2.5), the class comparison point by point per direction (pysweep's undecided cells are
counted apart: agreeing when the reference's class is one of those they name), the reference's own
sensitivity at every differing point (the issue's criterion: its Ω column re-run with every point's
start state changed by 1e-9 relative, up to ``--seeds`` seeds, until it gives pysweep's class
there; not timed), and the exponents at two points from rest (300 + 1000 periods) by the reference, by pysweep's
``lyapunov_spectrum`` (twin runs) and, at the periodic point F = 100, Ω = 1.6903 (λ1 ≈ −0.1338 in
the repository's tests), the Floquet exponent of a SciPy monodromy matrix (DOP853, 1e-12).

Run: PYTHONPATH=. .venv/bin/python benchmarks/bench_reference_chart.py [--paper-full] [--jobs 2]
     [--Omega 20] [--F 50]
The default (no ``--paper-full``) takes a few minutes on 2 cores.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

HERE = Path(__file__).resolve().parent
SOURCE = HERE / "reference_chart.c"
OMEGA_RANGE, F_RANGE = (1.4, 2.0), (0.0, 500.0)
RTOL = 1e-8
#: pysweep's chart classes (``pysweep.charts.lyapunov_chart.CODES``) -> the classes they allow
#: (0 periodic, 1 quasi-periodic, 2 chaotic); 3-5 are its undecided cells
ALLOWED = {0: {0}, 1: {1}, 2: {2}, 3: {1, 2}, 4: {0, 1}, 5: {0, 1, 2}}
NAMES = {-1: "failed", 0: "periodic", 1: "quasi-periodic", 2: "chaotic", 3: "undecided (qp or chaotic)",
         4: "undecided (periodic or qp)", 5: "undecided (any)"}
CHECK_POINTS = ((100.0, 1.6903), (300.0, 1.6903))  # (F, Ω), from rest

PYSWEEP_CHART = r"""
import json, sys, time
import numpy as np
from pysweep.app.paper import LYAPUNOV_METHOD, MODES
from pysweep.charts.lyapunov_chart import lyapunov_chart
from pysweep.toolchain import build_fmu
a = json.loads(sys.argv[1])
s = MODES["full"]
t0 = time.perf_counter()
c = lyapunov_chart(build_fmu("nondimensional").path, omegas=np.linspace(*a["omega"], a["n_omega"]),
                   F_values=np.linspace(*a["F"], a["n_F"]), n_transient=s["chart_transient"],
                   n_periods=s["chart_periods"], n_lyapunov=s["chart_lyap"], lyapunov_method=LYAPUNOV_METHOD,
                   workers=a["workers"], store=None)
ds = c.dataset
np.savez(a["out"], classification=ds["classification"].values, lambda_max=ds["lambda_max"].values,
         wall=time.perf_counter() - t0, success=c.success)
"""


def timed(cmd: list, **kwargs) -> tuple[subprocess.CompletedProcess, float, float]:
    """Run ``cmd`` to its end: (the completed process, CPU seconds of it and its children, wall)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, **kwargs)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    if proc.returncode != 0:
        raise SystemExit(f"{cmd[0]} {cmd[1] if len(cmd) > 1 else ''} failed ({proc.returncode}): "
                         f"{(proc.stderr or proc.stdout)[-2000:]}")
    return proc, cpu, wall


def compile_reference(work: Path) -> Path:
    exe = work / "reference_chart"
    subprocess.run(["cc", "-O2", "-std=gnu99", "-Wall", "-Wextra", "-Werror", "-o", str(exe), str(SOURCE), "-lm"],
                   check=True)
    return exe


def parse_points(text: str, n_omega: int, n_F: int) -> dict:
    """The reference's "P" lines as arrays (direction, Ω, F) and its "T" line."""
    shape = (2, n_omega, n_F)
    out = {k: np.full(shape, np.nan) for k in ("lambda1", "lambda2", "half1", "steps")}
    out["classification"] = np.full(shape, -1, int)
    totals = None
    for line in text.splitlines():
        f = line.split()
        if f and f[0] == "P":
            d, j, i = int(f[1]), int(f[2]), int(f[3])
            out["classification"][d, j, i] = int(f[6])
            for k, v in zip(("lambda1", "lambda2", "half1", "steps"), f[7:11]):
                out[k][d, j, i] = float(v)
        elif f and f[0] == "T":
            totals = {"cpu_s_own_count": float(f[1]), "wall_s_own_count": float(f[2]), "steps": int(f[3])}
    out["totals"] = totals
    return out


def reference_chart(exe: Path, n_omega: int, n_F: int, jobs: int) -> tuple[dict, float, float]:
    args = [str(exe), "chart", *map(repr, OMEGA_RANGE), str(n_omega), *map(repr, F_RANGE), str(n_F),
            "300", "50", "1000", repr(RTOL), "2e-3", str(jobs)]
    proc, cpu, wall = timed(args)
    return parse_points(proc.stdout, n_omega, n_F), cpu, wall


def pysweep_chart(n_omega: int, n_F: int, workers: int, work: Path) -> tuple[dict, float, float]:
    """pysweep's chart in a fresh interpreter (after an untimed warm-up of the build caches)."""
    env = {**os.environ, "PYTHONPATH": str(HERE.parent)}
    warm = dict(omega=OMEGA_RANGE, n_omega=1, F=F_RANGE, n_F=2, workers=1, out=str(work / "warm.npz"))
    timed([sys.executable, "-c", PYSWEEP_CHART, json.dumps(warm)], env=env)
    spec = dict(omega=OMEGA_RANGE, n_omega=n_omega, F=F_RANGE, n_F=n_F, workers=workers, out=str(work / "chart.npz"))
    _, cpu, wall = timed([sys.executable, "-c", PYSWEEP_CHART, json.dumps(spec)], env=env)
    with np.load(work / "chart.npz") as z:
        return {k: z[k] for k in z.files}, cpu, wall


PAPER_FULL = """
import sys
from pysweep.app.paper import reproduce_paper
if __name__ == "__main__":
    out, workers = sys.argv[1], int(sys.argv[2])
    reproduce_paper(out, mode="full", workers=workers, progress=False, fresh=True, trace=out + "-trace.json")
"""


def paper_full(workers: int) -> tuple[float, float, str, dict]:
    """``pysweep paper --full --fresh`` (its API call, with the task trace recorded) into a new
    temporary folder: (CPU s, wall s, folder, seconds of task work per part of the paper)."""
    out = Path(tempfile.mkdtemp(prefix="pysweep-paper-full-"))
    env = {**os.environ, "PYTHONPATH": str(HERE.parent)}
    _, cpu, wall = timed([sys.executable, "-c", PAPER_FULL, str(out / "paper"), str(workers)], env=env)
    work: dict = {}
    for n in json.loads((out / "paper-trace.json").read_text())["nodes"]:
        part = n["thread"].split("/")[1] if n["thread"].count("/") else n["thread"]
        key = f"{part} ({n['kind']})"
        work[key] = work.get(key, 0.0) + float(n["duration"] or 0)
    return cpu, wall, str(out / "paper"), {k: round(v, 1) for k, v in sorted(work.items(), key=lambda kv: -kv[1])}


def compare_classes(ref: dict, ps: dict, omegas, F) -> dict:
    """Per direction: the counts of agreeing and disagreeing points, pysweep's undecided cells apart,
    and the disagreeing points themselves."""
    rc, pc = ref["classification"], np.asarray(ps["classification"], int)
    out = {}
    for d, name in enumerate(("forward", "backward")):
        counts = dict(agree=0, disagree=0, undecided_compatible=0, undecided_incompatible=0, failed=0,
                      disagree_within_reference_uncertainty=0)
        points = []
        for j in range(rc.shape[1]):
            for i in range(rc.shape[2]):
                r, p = int(rc[d, j, i]), int(pc[d, j, i])
                if r < 0 or p < 0:
                    counts["failed"] += 1
                    continue
                if p in (0, 1, 2):
                    if r == p:
                        counts["agree"] += 1
                        continue
                    counts["disagree"] += 1
                    lam, h = ref["lambda1"][d, j, i], ref["half1"][d, j, i]
                    near = any(abs(lam - s) <= h for s in (-2e-3, 2e-3))
                    counts["disagree_within_reference_uncertainty"] += int(near)
                else:
                    key = "undecided_compatible" if r in ALLOWED[p] else "undecided_incompatible"
                    counts[key] += 1
                    if key == "undecided_compatible":
                        continue
                points.append(dict(Omega=round(float(omegas[j]), 5), F=round(float(F[i]), 4), reference=NAMES[r],
                                   pysweep=NAMES[p], lambda1_reference=float(ref["lambda1"][d, j, i]),
                                   reference_halfwidth=float(ref["half1"][d, j, i]),
                                   lambda1_pysweep=float(ps["lambda_max"][d, j, i])))
        ru = np.isin(rc[d], (1, 2))
        pu = np.isin(pc[d], (1, 2, 3))
        counts["unsafe_cells"] = {"reference": int(ru.sum()), "pysweep_decided": int(pu.sum()),
                                  "pysweep_undecided_safe_or_unsafe": int(np.isin(pc[d], (4, 5)).sum())}
        out[name] = {**counts, "points": points}
    return out


def sensitivity(exe: Path, classes: dict, omegas, F, jobs: int, seeds: int, eps: float = 1e-9) -> dict:
    """The reference's own sensitivity at every point where the classes differ (the issue's
    criterion): the point's Ω column re-run with every point's start state multiplied by
    (1 + eps·u), u uniform in [-1, 1], for seeds 1, 2, ... until the reference gives pysweep's class
    there (for an undecided pysweep cell: one of the classes it names) or ``seeds`` runs are spent.
    Marks each listed point ``reproduced_by_seed`` (None if none did) and ``reference_classes_seen``."""
    pending = [(d, pt) for d, name in enumerate(("forward", "backward")) for pt in classes[name]["points"]]
    if not pending:
        return {"eps": eps, "points": 0, "reproduced": 0}
    index = {(d, pt["Omega"], pt["F"]): (int(np.argmin(abs(omegas - pt["Omega"]))), int(np.argmin(abs(F - pt["F"]))))
             for d, pt in pending}
    wanted = {name: code for code, name in NAMES.items()}
    for _, pt in pending:
        pt["reference_classes_seen"], pt["reproduced_by_seed"] = [pt["reference"]], None
    for seed in range(1, seeds + 1):
        todo = [(d, pt) for d, pt in pending if pt["reproduced_by_seed"] is None]
        if not todo:
            break
        cols = sorted({index[(d, pt["Omega"], pt["F"])][0] for d, pt in todo})
        args = [str(exe), "chart", *map(repr, OMEGA_RANGE), str(len(omegas)), *map(repr, F_RANGE), str(len(F)),
                "300", "50", "1000", repr(RTOL), "2e-3", str(jobs), repr(eps), str(seed), ",".join(map(str, cols))]
        got = parse_points(timed(args)[0].stdout, len(omegas), len(F))["classification"]
        for d, pt in todo:
            j, i = index[(d, pt["Omega"], pt["F"])]
            c = int(got[d, j, i])
            pt["reference_classes_seen"].append(NAMES[c])
            if c >= 0 and c in ALLOWED[wanted[pt["pysweep"]]]:
                pt["reproduced_by_seed"] = seed
    return {"eps": eps, "seeds": seeds, "points": len(pending),
            "reproduced": sum(pt["reproduced_by_seed"] is not None for _, pt in pending)}


def scipy_floquet(F: float, omega: float) -> float:
    """The largest Floquet exponent of the orbit reached from rest (300 periods): eigenvalues of
    the monodromy matrix by SciPy's DOP853 at 1e-12 on the oracle equations (``tests.oracles``)."""
    from scipy.integrate import solve_ivp

    from tests.oracles import NOMINAL, nvai_jacobian, nvai_rhs

    p, T = dict(NOMINAL, F=F, Omega=omega), 2 * math.pi / omega
    y0 = solve_ivp(lambda t, y: nvai_rhs(t, y, p), (0, 300 * T), np.zeros(6), method="DOP853", rtol=1e-11,
                   atol=1e-11).y[:, -1]

    def augmented(t, z):
        return np.concatenate([nvai_rhs(t, z[:6], p), (nvai_jacobian(t, z[:6], p) @ z[6:].reshape(6, 6)).ravel()])

    z = solve_ivp(augmented, (0, T), np.concatenate([y0, np.eye(6).ravel()]), method="DOP853", rtol=1e-12,
                  atol=1e-12).y[:, -1]
    return float(np.max(np.log(np.abs(np.linalg.eigvals(z[6:].reshape(6, 6))))) / T)


def exponent_checks(exe: Path) -> list:
    """λ1, λ2 at CHECK_POINTS from rest (300 + 1000 periods): reference, pysweep, SciPy Floquet."""
    from pysweep.fmi.system import FMUSystem
    from pysweep.timedomain.lyapunov import lyapunov_spectrum
    from pysweep.toolchain import build_fmu

    rows = []
    for F, omega in CHECK_POINTS:
        proc, cpu, _ = timed([str(exe), "point", repr(F), repr(omega), "300", "1000", repr(RTOL), "2e-3"])
        f = proc.stdout.split()
        with FMUSystem(build_fmu("nondimensional").path) as s:
            s.set_parameters(F=F, Omega=omega)
            r = lyapunov_spectrum(s, omega=omega, n_transient=300, n_periods=1000, max_periods=1000, n_exponents=2)
        pairs = list(zip(map(float, r.exponents), map(float, np.asarray(r.uncertainty, float))))
        zero = [k for k, (v, _) in enumerate(pairs) if v == 0.0]
        if zero:  # the forcing phase's exact 0 of the autonomous form
            pairs.pop(zero[0])
        (lam1, u1), lam2 = pairs[0], pairs[1][0] if len(pairs) > 1 else None
        row = {"F": F, "Omega": omega, "reference": {"lambda1": float(f[7]), "lambda2": float(f[8]),
                                                      "lambda1_halfwidth": float(f[9]), "class": NAMES[int(f[6])]},
               "pysweep_twin_runs": {"lambda1": lam1, "lambda2": lam2, "lambda1_uncertainty": u1,
                                     "class": r.classification}}
        row["lambda1_reference_minus_pysweep"] = float(f[7]) - lam1
        row["within_pysweep_uncertainty"] = abs(float(f[7]) - lam1) <= u1
        if int(f[6]) == 0:
            row["scipy_floquet_lambda1"] = exact = scipy_floquet(F, omega)
            row["lambda1_reference_minus_floquet"] = float(f[7]) - exact
            row["lambda1_pysweep_minus_floquet"] = lam1 - exact
        rows.append(row)
    return rows


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--paper-full", action="store_true", help="also run pysweep paper --full (about 8 min on 2 cores)")
    ap.add_argument("--jobs", type=int, default=2, help="processes of the reference and workers of pysweep (default 2)")
    ap.add_argument("--Omega", type=int, default=20, help="Ω grid points (default 20, the issue's)")
    ap.add_argument("--F", type=int, default=50, help="F grid points (default 50)")
    ap.add_argument("--seeds", type=int, default=4,
                    help="perturbed reference runs per differing point, at most (default 4; 0: none)")
    args = ap.parse_args()
    work = Path(tempfile.mkdtemp(prefix="pysweep-refchart-"))
    exe = compile_reference(work)
    selftest = subprocess.run([str(exe), "selftest"], capture_output=True, text=True)
    omegas, F = np.linspace(*OMEGA_RANGE, args.Omega), np.linspace(*F_RANGE, args.F)
    ref, ref_cpu, ref_wall = reference_chart(exe, args.Omega, args.F, args.jobs)
    ps, ps_cpu, ps_wall = pysweep_chart(args.Omega, args.F, args.jobs, work)
    summary = {
        "grid": f"{args.Omega} Omega in [1.4, 2] x {args.F} F in [0, 500], both directions, "
                "300 transient + 1000 Lyapunov periods per point (hand-off after 50)",
        "reference_selftest": selftest.stdout.strip(), "reference_selftest_ok": selftest.returncode == 0,
        "reference": {"cpu_s": round(ref_cpu, 2), "wall_s": round(ref_wall, 2), "processes": args.jobs,
                      **(ref["totals"] or {})},
        "pysweep_chart": {"cpu_s": round(ps_cpu, 2), "wall_s": round(ps_wall, 2), "workers": args.jobs,
                          "wall_s_chart_call": round(float(ps["wall"]), 2), "success": bool(ps["success"])},
        "ratio_pysweep_chart_cpu_over_reference_cpu": round(ps_cpu / ref_cpu, 3),
        "ratio_pysweep_chart_wall_over_reference_wall": round(ps_wall / ref_wall, 3),
        "classes": (classes := compare_classes(ref, ps, omegas, F)),
        "reference_sensitivity": sensitivity(exe, classes, omegas, F, args.jobs, args.seeds),
        "exponent_checks": exponent_checks(exe),
    }
    if args.paper_full:
        cpu, wall, folder, work = paper_full(args.jobs)
        summary["paper_full"] = {"cpu_s": round(cpu, 1), "wall_s": round(wall, 1), "out": folder,
                                 "seconds_of_work_by_part": work,
                                 "ratio_cpu_over_reference_cpu": round(cpu / ref_cpu, 3),
                                 "ratio_wall_over_reference_wall": round(wall / ref_wall, 3), "goal_cpu_ratio": 2.5}
    print(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()

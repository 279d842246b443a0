"""Benchmark: a forward+backward sweep of the HIM–HAS–NVAI FMU (Ω = 1.6903, 251 values of F in
[0, 500], 300 transient + 100 recorded periods, tolerance 1e-8), three ways, in one run:

1. pysweep (``pysweep.timedomain.sweep.bifurcation``: FMI calls through the system interface), with
   ``period_check="direct"`` for the like-for-like ratio (the C driver does no Floquet check), and
   again with the default ``"floquet"`` check to report what the check costs;
2. a C driver doing the same work with the FMU's own compiled right-hand side and DP5(4)
   integrator (compiled here from the FMU's sources/, without the FMI layer): per point re-init the
   integrator, one call for the transient, the same communication points while recording, the
   same quintic-Hermite extremum refinement of xa and the stroboscopic points;
3. SciPy ``solve_ivp(DOP853, rtol=atol=1e-8)`` on a Python right-hand side of the same model,
   doing the same per-point work (dense output for the recorded samples); it is run on
   ``--scipy-points`` points spread over the forward sweep, each from pysweep's hand-off state, and
   its time is scaled by pysweep's time on the same points to the whole sweep.

Wall-clock and CPU-time ratios are both printed: on a shared machine the CPU-time ratio is the
stable one.

Usage: PYTHONPATH=. .venv/bin/python benchmarks/bench_sweep.py [--points 251] [--scipy-points 4]
"""
from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from benchmarks.common import build_c_driver  # noqa: E402

C_MAIN = r"""
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <math.h>
#include <time.h>
#include "dopri5.h"
/* usage: sweep rtol iF iOmega Omega n_values values... n_transient n_periods m iq iv
   forward then backward sweep; prints seconds, the sum of the amplitudes and rhs calls */
static double pv(const double *c, int n, double s) { double r = c[n-1]; for (int i = n-2; i >= 0; --i) r = r*s + c[i]; return r; }
int main(int argc, char **argv) {
    int a = 1;
    double rtol = atof(argv[a++]); int iF = atoi(argv[a++]); int iW = atoi(argv[a++]);
    double W = atof(argv[a++]); int nv = atoi(argv[a++]);
    double *vals = malloc(sizeof(double) * nv);
    for (int i = 0; i < nv; ++i) vals[i] = atof(argv[a++]);
    int ntr = atoi(argv[a++]), np_ = atoi(argv[a++]), m = atoi(argv[a++]);
    int iq = atoi(argv[a++]), iv = atoi(argv[a++]);
    const int N = MODEL_N_STATES;
    double p[MODEL_PARAMS_ALLOC], x[MODEL_STATES_ALLOC];
    model_default_parameters(p); p[iW] = W; model_update_calculated(p); model_default_start(p, x);
    double T = 2 * M_PI / W;
    long M = (long)np_ * m;
    double *buf = malloc(sizeof(double) * (M + 1) * 2 * N), *tt = malloc(sizeof(double) * (M + 1));
    double *strobo = malloc(sizeof(double) * np_ * N), *ext = malloc(sizeof(double) * (M + 1));
    double amp_sum = 0; long n_rhs = 0;
    dopri5_ctx ctx;
    struct timespec t0, t1, c0, c1; clock_gettime(CLOCK_MONOTONIC, &t0); clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &c0);
    for (int dir = 0; dir < 2; ++dir) for (int ii = 0; ii < nv; ++ii) {
        int i = dir == 0 ? ii : nv - 1 - ii;
        p[iF] = vals[i]; model_update_calculated(p);
        dopri5_init(&ctx, rtol, rtol);             /* = fmi2Reset + initialisation */
        double t = 0.0;
        if (dopri5_integrate(&ctx, 0.0, ntr * T, x, p, &t) != DOPRI5_OK) return 1;
        double dx[MODEL_STATES_ALLOC]; model_derivatives(t, x, p, dx);
        memcpy(buf, x, sizeof(double) * N); memcpy(buf + N, dx, sizeof(double) * N); tt[0] = t;
        for (long k = 1; k <= M; ++k) {
            double tn = T * (ntr + (double)k / m);
            if (dopri5_integrate(&ctx, t, tn, x, p, &t) != DOPRI5_OK) return 1;
            double *row = buf + k * 2 * N;
            memcpy(row, x, sizeof(double) * N);
            if (ctx.k1_valid && ctx.t_k1 == t) memcpy(row + N, ctx.k1, sizeof(double) * N);
            else model_derivatives(t, x, p, row + N);
            tt[k] = tn;
        }
        for (int k = 0; k < np_; ++k) memcpy(strobo + k * N, buf + ((long)(k + 1) * m) * 2 * N, sizeof(double) * N);
        /* extrema of q = x[iq]: v = der(q), a = der(x[iv]); quintic Hermite + safeguarded Newton */
        int ne = 0; double qmax = -1e300, qmin = 1e300;
        for (long k = 0; k < M; ++k) {
            double *r0 = buf + k * 2 * N, *r1 = r0 + 2 * N;
            double v0 = r0[N + iq], v1 = r1[N + iq];
            if (!((v0 > 0 && v1 <= 0) || (v0 < 0 && v1 >= 0))) continue;
            double h = tt[k + 1] - tt[k], dq = r1[iq] - r0[iq], d0 = h * v0, d1 = h * v1;
            double s0 = h * h * r0[N + iv], s1 = h * h * r1[N + iv];
            double c[6] = {r0[iq], d0, 0.5 * s0, 10*dq - 6*d0 - 4*d1 - 1.5*s0 + 0.5*s1,
                           -15*dq + 8*d0 + 7*d1 + 1.5*s0 - s1, 6*dq - 3*d0 - 3*d1 - 0.5*s0 + 0.5*s1};
            double dc[5], ddc[4];
            for (int j = 1; j < 6; ++j) dc[j-1] = j * c[j];
            for (int j = 1; j < 5; ++j) ddc[j-1] = j * dc[j];
            double lo = 0, hi = 1, s = v0 / (v0 - v1);
            for (int it = 0; it < 40; ++it) {
                double f = pv(dc, 5, s);
                if ((f > 0) == (d0 > 0)) lo = s; else hi = s;
                double sn = s - f / pv(ddc, 4, s);
                if (!(sn > lo && sn < hi)) sn = 0.5 * (lo + hi);
                if (fabs(sn - s) <= 1e-15) { s = sn; break; }
                s = sn;
            }
            double q = pv(c, 6, s); ext[ne++] = q;
            if (v0 > 0) { if (q > qmax) qmax = q; } else { if (q < qmin) qmin = q; }
        }
        amp_sum += (ne ? 0.5 * (qmax - qmin) : 0) + 0 * strobo[0];
        n_rhs += ctx.n_rhs;
    }
    clock_gettime(CLOCK_MONOTONIC, &t1); clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &c1);
    printf("%.9g %.17g %ld %.9g\n", (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec), amp_sum,
           n_rhs, (double)(c1.tv_sec - c0.tv_sec) + 1e-9 * (double)(c1.tv_nsec - c0.tv_nsec));
    return 0;
}
"""


def build_driver(fmu_path: Path, work: Path) -> Path:
    return build_c_driver(fmu_path, work, C_MAIN, name="bench_sweep")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=251)
    ap.add_argument("--n-transient", type=int, default=300)
    ap.add_argument("--n-periods", type=int, default=100)
    ap.add_argument("--samples-per-period", type=int, default=16)
    ap.add_argument("--scipy-points", type=int, default=4)
    ap.add_argument("--tolerance", type=float, default=1e-8)
    args = ap.parse_args(argv)

    from pysweep.fmi.system import FMUSystem
    from pysweep.timedomain.sampling import find_extrema
    from pysweep.timedomain.sweep import bifurcation
    from pysweep.toolchain import build_fmu

    omega = 1.6903
    F = np.linspace(0, 500, args.points)
    fmu = build_fmu("nondimensional").path
    system = FMUSystem(fmu, tolerance=args.tolerance)
    kw = dict(omega=omega, n_transient=args.n_transient, n_periods=args.n_periods,
              samples_per_period=args.samples_per_period)
    t_py = cpu_py = float("inf")
    for _ in range(2):  # best of 2, as the C driver's best of 3: the machine may be shared
        t0, c0 = time.perf_counter(), time.process_time()
        res = bifurcation(system, F, "F", direction="both", period_check="direct", **kw)
        t_py, cpu_py = min(t_py, time.perf_counter() - t0), min(cpu_py, time.process_time() - c0)
    amp_py = sum(float(np.nansum(r.amplitude[:, 0])) for r in res.values())
    t0 = time.perf_counter()
    res_fl = bifurcation(system, F, "F", direction="both", **kw)
    t_py_floquet = time.perf_counter() - t0
    for d in res:  # the check changes only the period classification, never the trajectory
        assert np.array_equal(res[d].final_state, res_fl[d].final_state)
        assert np.array_equal(res[d].maxima, res_fl[d].maxima, equal_nan=True)

    n2 = 2 * system.n_states
    vr = {v.name: v.valueReference for v in system.model_description.modelVariables}
    iF, iW = vr["F"] - n2, vr["Omega"] - n2
    with tempfile.TemporaryDirectory(prefix="pysweep-bench-") as tmp:
        exe = build_driver(fmu, Path(tmp))
        cmd = [str(exe), repr(args.tolerance), str(iF), str(iW), repr(omega), str(len(F)), *map(repr, F.tolist()),
               str(args.n_transient), str(args.n_periods), str(args.samples_per_period), "2", "3"]
        best = None
        for _ in range(3):
            out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout.split()
            best = out if best is None or float(out[0]) < float(best[0]) else best
        t_c, amp_c, cpu_c = float(best[0]), float(best[1]), float(best[3])

    # SciPy: the same per-point work on the first points of the forward sweep
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
    from scipy.integrate import solve_ivp

    from tests.oracles import NOMINAL, nvai_rhs

    T = 2 * math.pi / omega
    m, ntr, nrec = args.samples_per_period, args.n_transient, args.n_periods
    fw = res["forward"]
    idx = np.linspace(1, len(F) - 1, args.scipy_points).round().astype(int)
    t_sp_pts, amp_sp = [], []
    for i in idx:  # same point, same start state (pysweep's hand-off), same work
        x = fw.final_state[i - 1]
        p = dict(NOMINAL, F=float(F[i]), Omega=omega)
        fun = lambda t, y: nvai_rhs(t, y, p)  # noqa: E731
        t0 = time.perf_counter()
        sol = solve_ivp(fun, (0, ntr * T), x, method="DOP853", rtol=args.tolerance, atol=args.tolerance)
        tt = T * (ntr + np.arange(0, nrec * m + 1) / m)
        sol = solve_ivp(fun, (tt[0], tt[-1]), sol.y[:, -1], method="DOP853", rtol=args.tolerance,
                        atol=args.tolerance, t_eval=tt)
        y = sol.y.T
        d = np.array([nvai_rhs(t, yy, p) for t, yy in zip(tt, y)])
        _, qe, kind = find_extrema(tt, y[:, 2], d[:, 2], d[:, 3])
        t_sp_pts.append(time.perf_counter() - t0)
        amp_sp.append(0.5 * (qe[kind > 0].max() - qe[kind < 0].min()) if qe.size else 0.0)
    t_py_pts = fw.wall_time[idx]
    t_sp_point = float(np.mean(t_sp_pts))
    t_sp = float(np.sum(t_sp_pts) / np.sum(t_py_pts) * t_py)
    summary = {
        "points": 2 * len(F), "pysweep_s": t_py, "pysweep_floquet_check_s": t_py_floquet,
        "floquet_check_cost": t_py_floquet / t_py - 1, "c_driver_s": t_c, "scipy_s_extrapolated": t_sp,
        "scipy_s_per_point": t_sp_point, "ratio_pysweep_over_c": t_py / t_c,
        "pysweep_cpu_s": cpu_py, "c_driver_cpu_s": cpu_c, "ratio_cpu_pysweep_over_c": cpu_py / cpu_c,
        "speedup_over_scipy": t_sp / t_py, "scipy_point_F": F[idx].tolist(),
        "scipy_point_s": t_sp_pts, "pysweep_point_s": t_py_pts.tolist(), "amplitude_sum_pysweep": amp_py, "amplitude_sum_c": amp_c,
        "scipy_amplitudes": amp_sp,
        "pysweep_amplitudes_same_points": fw.amplitude[idx, 0].tolist(),
        "doSteps": sum(r.n_steps for r in res.values()),
    }
    print(json.dumps(summary, indent=1))
    return summary


if __name__ == "__main__":
    main()

"""Shared pieces of the benchmarks: a C driver built from an FMU's own sources (the same compiled
right-hand side and integrator, no FMI layer: the physical limit on this machine)."""
from __future__ import annotations

import subprocess
import tempfile
import time
import zipfile
from pathlib import Path

C_DRIVER = r"""
#include <stdio.h>
#include <stdlib.h>
#include <math.h>
#include "dopri5.h"
/* usage: driver rtol n_params p... n_states x0... period n_periods samples_per_period
   prints the final state and the wall time of the integration loop */
#include <time.h>
int main(int argc, char **argv) {
    int a = 1;
    double rtol = atof(argv[a++]);
    double p[MODEL_PARAMS_ALLOC], x[MODEL_STATES_ALLOC];
    model_default_parameters(p);
    int np = atoi(argv[a++]);
    for (int i = 0; i < np; ++i) { int j = atoi(argv[a++]); p[j] = atof(argv[a++]); }
    model_update_calculated(p);
    model_default_start(p, x);
    double period = atof(argv[a++]);
    long n_periods = atol(argv[a++]);
    int per = atoi(argv[a++]);
    dopri5_ctx ctx; dopri5_init(&ctx, rtol, rtol);
    double t = 0.0, sink = 0.0;
    struct timespec t0, t1; clock_gettime(CLOCK_MONOTONIC, &t0);
    for (long k = 0; k < n_periods; ++k) {
        for (int s = 0; s < per; ++s) {
            double tn = (double)k * period + (double)(s + 1) * period / per;
            if (dopri5_integrate(&ctx, t, tn, x, p, &t) != DOPRI5_OK) { fprintf(stderr, "fail\n"); return 1; }
            sink += x[0];
        }
    }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    double secs = (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec);
    printf("%.17g", secs);
    for (int i = 0; i < MODEL_N_STATES; ++i) printf(" %.17g", x[i]);
    printf(" %ld %.3g\n", ctx.n_rhs, sink);
    return 0;
}
"""


def build_c_driver(fmu_path: str | Path, workdir: str | Path | None = None, main_source: str = C_DRIVER,
                   name: str = "driver") -> Path:
    """Compile a C ``main_source`` against the FMU's own sources/ (its model code and dopri5,
    without the FMI glue): the same right-hand side and integrator as the FMU, no FMI layer."""
    work = Path(workdir or tempfile.mkdtemp(prefix="pysweep-bench-"))
    with zipfile.ZipFile(fmu_path) as zf:
        for member in zf.namelist():
            if member.startswith("sources/"):
                zf.extract(member, work)
    src = work / "sources"
    (src / f"{name}_main.c").write_text(main_source)
    files = [f for f in ("model_rhs.c", "model_calc.c", "model_out.c", "model_glue.c", "dopri5.c", f"{name}_main.c")
             if (src / f).exists()]
    exe = work / name
    subprocess.run(["gcc", "-std=gnu99", "-O2", "-I", str(src), "-o", str(exe), *[str(src / f) for f in files], "-lm"],
                   check=True)
    return exe


def run_c_driver(exe: Path, rtol: float, params: dict[int, float], period: float, n_periods: int,
                 samples_per_period: int = 1) -> tuple[float, list[float], int]:
    args = [str(exe), repr(rtol), str(len(params))]
    for j, v in params.items():
        args += [str(j), repr(v)]
    args += [repr(period), str(n_periods), str(samples_per_period)]
    out = subprocess.run(args, capture_output=True, text=True, check=True).stdout.split()
    secs = float(out[0])
    n_rhs = int(out[-2])
    return secs, [float(v) for v in out[1:-2]], n_rhs


def best_of(fn, repeat: int = 3) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best

"""What the glue's registry of live handles costs: instructions per ``fmi2GetReal`` (and per
``fmi2DoStep``) counted by callgrind, which is immune to machine load, with the registry and
without it (the same FMU sources compiled with ``-DPYSWEEP_NO_HANDLE_REGISTRY``).

    python benchmarks/bench_glue_registry.py [--model nondimensional] [--calls 20000]

Three fmi2GetReal calls of the nondimensional NVAI model after a step: one state, the six states
(what twin runs read), the six states and four outputs (what recording reads). Prints the
instructions per call of each variant and the relative cost. Needs valgrind and gcc.
"""
from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import tempfile
import zipfile
from pathlib import Path

DRIVER = r"""
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include "fmi2FunctionTypes.h"
static void logger(fmi2ComponentEnvironment e, fmi2String n, fmi2Status s, fmi2String c, fmi2String m, ...)
{ (void)e; (void)n; (void)s; (void)c; fprintf(stderr, "%s\n", m); }
int main(int argc, char **argv)
{
    /* usage: driver lib.so guid what(getreal|dostep) n_vr n_calls */
    void *h = dlopen(argv[1], RTLD_NOW);
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2InstantiateTYPE *inst = (fmi2InstantiateTYPE *)dlsym(h, "fmi2Instantiate");
    fmi2SetupExperimentTYPE *setup = (fmi2SetupExperimentTYPE *)dlsym(h, "fmi2SetupExperiment");
    fmi2EnterInitializationModeTYPE *enter = (fmi2EnterInitializationModeTYPE *)dlsym(h, "fmi2EnterInitializationMode");
    fmi2ExitInitializationModeTYPE *exit_ = (fmi2ExitInitializationModeTYPE *)dlsym(h, "fmi2ExitInitializationMode");
    fmi2DoStepTYPE *step = (fmi2DoStepTYPE *)dlsym(h, "fmi2DoStep");
    fmi2GetRealTYPE *get = (fmi2GetRealTYPE *)dlsym(h, "fmi2GetReal");
    fmi2ValueReference vr[16] = {0, 1, 2, 3, 4, 5, 49, 50, 51, 52};
    double v[16], sink = 0.0, t = 0.0;
    int n_vr = atoi(argv[4]);
    long k, n = atol(argv[5]);
    fmi2Component c = inst("bench", fmi2CoSimulation, argv[2], "", &cb, fmi2False, fmi2False);
    if (!c || setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) || enter(c) || exit_(c)) return 1;
    step(c, 0.0, 0.01, fmi2True);
    t = 0.01;
    for (k = 0; k < n; k++) {
        if (argv[3][0] == 'g') {
            get(c, vr, (size_t)n_vr, v);
            sink += v[0];
        } else {
            step(c, t, 1e-3, fmi2True);
            t += 1e-3;
        }
    }
    printf("%g\n", sink);
    return 0;
}
"""

CFLAGS = ["-std=c99", "-O2", "-fPIC", "-shared", "-fvisibility=hidden", "-Wall", "-Wextra", "-Werror"]


def _instructions(exe: Path, lib: Path, guid: str, what: str, n_vr: int, calls: int, work: Path) -> float:
    """Instructions per call of fmi2GetReal/fmi2DoStep (inclusive), from callgrind's totals."""
    fn = "fmi2GetReal" if what == "getreal" else "fmi2DoStep"
    out = work / f"cg.{what}.{n_vr}.{lib.stem}"
    subprocess.run(["valgrind", "--tool=callgrind", f"--toggle-collect={fn}", f"--callgrind-out-file={out}",
                    str(exe), str(lib), guid, what, str(n_vr), str(calls)], check=True, capture_output=True)
    totals = re.search(r"^(?:totals|summary):\s+(\d+)", out.read_text(), re.M)
    return int(totals.group(1)) / calls


def main() -> None:
    from fmpy import read_model_description

    from pysweep.toolchain import build_fmu

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default="nondimensional")
    ap.add_argument("--calls", type=int, default=20000)
    args = ap.parse_args()
    if not shutil.which("valgrind"):
        raise SystemExit("valgrind is needed (apt-get install valgrind)")
    fmu = build_fmu(args.model).path
    guid = read_model_description(str(fmu)).guid
    work = Path(tempfile.mkdtemp(prefix="pysweep-registry-"))
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(work)
    src = work / "sources"
    c_files = [str(f) for f in sorted(src.glob("*.c"))]
    libs = {}
    for label, extra in (("with registry", []), ("without registry", ["-DPYSWEEP_NO_HANDLE_REGISTRY"])):
        lib = work / ("with.so" if extra == [] else "without.so")
        subprocess.run(["gcc", *CFLAGS, *extra, "-include", "pysweep_glibc.h", "-I", str(src), "-o", str(lib),
                        *c_files, "-lm"], check=True)
        libs[label] = lib
    exe = work / "driver"
    (work / "driver.c").write_text(DRIVER)
    subprocess.run(["gcc", "-O2", "-I", str(src), "-o", str(exe), str(work / "driver.c"), "-ldl"], check=True)
    print(f"{args.model}: instructions per call (callgrind, {args.calls} calls)")
    for what, n_vr, label in (("getreal", 1, "fmi2GetReal, 1 state"), ("getreal", 6, "fmi2GetReal, 6 states"),
                              ("getreal", 10, "fmi2GetReal, 6 states + 4 outputs"), ("dostep", 0, "fmi2DoStep(1e-3)")):
        counts = {k: _instructions(exe, lib, guid, what, n_vr, args.calls, work) for k, lib in libs.items()}
        a, b = counts["with registry"], counts["without registry"]
        print(f"  {label:36s} {a:9.1f} with, {b:9.1f} without: {a - b:+.1f} ({100 * (a - b) / b:+.1f} %)")
    shutil.rmtree(work)


if __name__ == "__main__":
    main()

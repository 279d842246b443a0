"""Instructions per right-hand side of the composed ME system and of the monolithic FMU, counted by
callgrind (immune to machine load), with the cost of every FMI call type.

    PYTHONPATH=. .venv/bin/python benchmarks/bench_composed_instructions.py [--time 20] [--keep DIR]

Both systems run in one small C program (no Python under valgrind): the compiled Model Exchange
loop of ``pysweep.fmi.me_native`` (its C source, unchanged) over the FMUs' shipped binaries,
instantiated and initialised as ``ComposedSystem`` / ``FMUSystem(interface="model-exchange")`` do
(the same parameter values, F = 200 at Omega = 1.6903), with the composed system's copy schedule
(``pysweep.fmi.composition.CopySchedule``). One ``pysweep_me_advance`` over ``--time`` from the
start state is counted (callgrind ``--toggle-collect``); the program checks that it ends in the
state ``ComposedSystem.advance`` / ``FMUSystem.advance`` reach (bit for bit), so the count is that of
the path pysweep runs. The composed system is counted twice: through the units' binaries, and as
pysweep runs it when it can, its units fused from their sources into one library with the loop
(``pysweep.fmi.fused``; the driver then instantiates the units from that library and counts its
loop). Prints, per right-hand side, the total, the integrator loop's own
instructions (the DOP853 arithmetic and the copy schedule) and each FMI function's inclusive cost
(the model evaluation inside it included), and the ratio composed / monolithic (issue 23's goal:
<= 1.5). Needs valgrind and gcc.
"""
from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path
from types import SimpleNamespace

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

PARAMETERS = {"F": 200.0, "Omega": 1.6903}
FUNCTIONS = ("fmi2SetTime", "fmi2SetContinuousStates", "fmi2GetDerivatives", "fmi2SetReal", "fmi2GetReal",
             "fmi2CompletedIntegratorStep")

DRIVER = r"""
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include "fmi2FunctionTypes.h"
#include "loop.c"
#include "plan.h"

static void logger(fmi2ComponentEnvironment e, fmi2String n, fmi2Status s, fmi2String c, fmi2String m, ...)
{ (void)e; (void)n; (void)s; (void)c; fprintf(stderr, "%s\n", m); }

/* a unit's function: its FMI name, under the unit's prefix in a fused library */
static void *unit_sym(void *h, size_t u, const char *name)
{
    char full[256];
    snprintf(full, sizeof full, "%s%s", PREFIX[u], name);
    return dlsym(h, full);
}
#define SYM(h, name) unit_sym(h, u, name)

typedef int (*advance_fn)(const pysweep_me_model *, pysweep_me_control *, double *, double, double, double *);
static advance_fn advance_of_run = pysweep_me_advance;  /* or the fused library's */

__attribute__((noinline)) int measured(const pysweep_me_model *m, pysweep_me_control *ctl, double *x, double t_end,
                                       double *w)
{
    return advance_of_run(m, ctl, x, 0.0, t_end, w);
}

int main(int argc, char **argv)
{
    static fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    pysweep_me_unit units[N_UNITS];
    pysweep_me_model model;
    pysweep_me_control ctl;
    double x[N_TOTAL], *w;
    double t_end = atof(argv[1]);
    size_t u, i;
    if (FUSED_LIB) {
        void *h = dlopen(FUSED_LIB, RTLD_NOW | RTLD_LOCAL);
        if (!h || !(*(void **)&advance_of_run = dlsym(h, "pysweep_me_advance"))) return 1;
    }
    for (u = 0; u < N_UNITS; u++) {
        void *h = dlopen(LIB[u], RTLD_NOW | RTLD_LOCAL);
        fmi2EventInfo ev;
        fmi2Component c;
        if (!h) { fprintf(stderr, "%s\n", dlerror()); return 1; }
        c = ((fmi2InstantiateTYPE *)SYM(h, "fmi2Instantiate"))(NAME[u], fmi2ModelExchange, GUID[u], "", &cb,
                                                                fmi2False, fmi2False);
        if (!c) return 2;
        if (((fmi2SetupExperimentTYPE *)SYM(h, "fmi2SetupExperiment"))(c, fmi2True, TOLERANCE, 0.0, fmi2False, 0.0)
            || (N_PAR[u] && ((fmi2SetRealTYPE *)SYM(h, "fmi2SetReal"))(c, PAR_VR[u], N_PAR[u], PAR_VAL[u]))
            || ((fmi2EnterInitializationModeTYPE *)SYM(h, "fmi2EnterInitializationMode"))(c)
            || ((fmi2ExitInitializationModeTYPE *)SYM(h, "fmi2ExitInitializationMode"))(c)) return 3;
        ev.newDiscreteStatesNeeded = fmi2True;
        while (ev.newDiscreteStatesNeeded)
            if (((fmi2NewDiscreteStatesTYPE *)SYM(h, "fmi2NewDiscreteStates"))(c, &ev)) return 4;
        if (((fmi2EnterContinuousTimeModeTYPE *)SYM(h, "fmi2EnterContinuousTimeMode"))(c)) return 5;
        if (((fmi2GetContinuousStatesTYPE *)SYM(h, "fmi2GetContinuousStates"))(c, x + OFFSET[u], N_X[u])) return 6;
        units[u].set_time = SYM(h, "fmi2SetTime");
        units[u].set_states = SYM(h, "fmi2SetContinuousStates");
        units[u].get_derivatives = SYM(h, "fmi2GetDerivatives");
        units[u].completed_step = SYM(h, "fmi2CompletedIntegratorStep");
        units[u].component = c;
        units[u].fmi3 = 0;
        units[u].offset = OFFSET[u];
        units[u].n = N_X[u];
        units[u].get_real = SYM(h, "fmi2GetReal");
        units[u].set_real = SYM(h, "fmi2SetReal");
    }
    model.units = units; model.n_units = N_UNITS; model.n = N_TOTAL;
    model.copies = N_COPIES ? COPIES : NULL; model.n_copies = N_COPIES; model.buffer = BUFFER;
    memset(&ctl, 0, sizeof(ctl));
    ctl.rtol = ctl.atol = TOLERANCE; ctl.h_min_relative = H_MIN_RELATIVE; ctl.max_steps = MAX_STEPS;
    w = calloc((WORK_ROWS + 1) * N_TOTAL, sizeof(double));
    if (measured(&model, &ctl, x, t_end, w)) { fprintf(stderr, "advance failed: %d\n", ctl.reason); return 7; }
    printf("%ld", ctl.n_rhs);
    for (i = 0; i < N_TOTAL; i++) printf(" %.17g", x[i]);
    printf("\n");
    return 0;
}
"""


def _c_array(ctype: str, name: str, values) -> str:
    vals = list(values) or [0]
    fmt = (lambda v: repr(float(v))) if "double" in ctype else (lambda v: str(int(v)))
    return f"static {ctype} {name}[{len(vals)}] = {{{', '.join(fmt(v) for v in vals)}}};\n"


def _plan(system, libs: list[Path], schedule, prefixes=None, fused: Path | None = None) -> str:
    """plan.h: the units (libraries, their functions' prefixes, GUIDs, parameter values, state slices),
    the copy schedule and the fused library whose loop runs (None: the driver's own)."""
    insts = system._insts if hasattr(system, "_insts") else [system._inst]
    units = system.composition.units if hasattr(system, "composition") else None
    out, offsets = [], [0]
    for inst in insts:
        offsets.append(offsets[-1] + inst.n_states)
    values = ([system._unit_values(i) for i in range(len(insts))] if units else
              [(system._pvr[:system._np], system._pval[:system._np])])
    for u, (vr, val) in enumerate(values):
        out.append(_c_array("const unsigned int", f"PAR_VR{u}", vr))
        out.append(_c_array("const double", f"PAR_VAL{u}", val))
    n = len(insts)
    out.append(f"#define N_UNITS {n}\n#define N_TOTAL {offsets[-1]}\n#define TOLERANCE {system.tolerance!r}\n")
    out.append(f"#define H_MIN_RELATIVE {H_MIN!r}\n#define MAX_STEPS {MAX!r}L\n")
    out.append(f"static const char *LIB[] = {{{', '.join(chr(34) + str(p) + chr(34) for p in libs)}}};\n")
    prefixes = prefixes or [""] * n
    out.append(f"static const char *PREFIX[] = {{{', '.join(chr(34) + p + chr(34) for p in prefixes)}}};\n")
    out.append(f"#define FUSED_LIB {chr(34) + str(fused) + chr(34) if fused else 'NULL'}\n")
    out.append(f"static const char *NAME[] = {{{', '.join(chr(34) + f'u{u}' + chr(34) for u in range(n))}}};\n")
    out.append(f"static const char *GUID[] = {{{', '.join(chr(34) + i.file.info.token + chr(34) for i in insts)}}};\n")
    out.append(f"static const unsigned int *PAR_VR[] = {{{', '.join(f'PAR_VR{u}' for u in range(n))}}};\n")
    out.append(f"static const double *PAR_VAL[] = {{{', '.join(f'PAR_VAL{u}' for u in range(n))}}};\n")
    out.append(_c_array("const size_t", "N_PAR", [len(v[0]) for v in values]))
    out.append(_c_array("const size_t", "OFFSET", offsets[:-1]))
    out.append(_c_array("const size_t", "N_X", [i.n_states for i in insts]))
    entries = []
    for k, op in enumerate(schedule.ops if schedule else []):
        m = len(op.vr)
        out.append(_c_array("const unsigned int", f"C{k}_VR", op.vr))
        out.append(_c_array("const size_t", f"C{k}_SLOT", op.slots))
        out.append(_c_array("const size_t", f"C{k}_STATE", op.states or [0] * m))
        out.append(_c_array("const double", f"C{k}_FACTOR", op.factor or [1.0] * m))
        out.append(_c_array("const double", f"C{k}_OFFSET", op.offset or [0.0] * m))
        out.append(_c_array("double", f"C{k}_VALUES", [0.0] * m))
        entries.append(f"{{{op.kind}, {op.unit}, {m}, C{k}_VR, C{k}_SLOT, C{k}_STATE, C{k}_FACTOR, C{k}_OFFSET, "
                       f"C{k}_VALUES}}")
    out.append(f"#define N_COPIES {len(entries)}\n")
    out.append(f"static pysweep_me_copy COPIES[] = {{{', '.join(entries) or '{0}'}}};\n")
    out.append(_c_array("double", "BUFFER", [0.0] * max(len(schedule.buffer) if schedule else 1, 1)))
    return "".join(out)


H_MIN = MAX = None


# --without-checks: what the glue's reliability checks cost, measured by compiling the FMUs' own
# sources with them cut out (never shipped). Each (file, text, replacement) must match the glue.
_ENTRY = ("glue_core.h", "    glue_instance *inst = (glue_instance *)c;\n#ifndef PYSWEEP_NO_HANDLE_REGISTRY\n    (void)fmi_version;",
          "    glue_instance *inst = (glue_instance *)c;\n    (void)mask; (void)type;\n    return inst; /* no checks */"
          "\n#ifndef PYSWEEP_NO_HANDLE_REGISTRY\n    (void)fmi_version;")
_CUTS = {"entry": [_ENTRY],  # the registry, the machine state, call tracing, the interface type
         "all": [_ENTRY,  # and the values: finite time, states, inputs; nx, NULL arrays
                 ("glue_core.c", "if (i >= (uint32_t)NU || !isfinite(value[k])) {", "if (i >= (uint32_t)NU) {"),
                 ("glue_core.c", "if (nvr && vr && value && set_inputs_only(", "if (set_inputs_only("),
                 ("glue_core.c", '    if (!isfinite(time)) return core_refuse(inst, fn, "time %g is not finite", time);\n',
                  ""),
                 ("glue_core.c", "if (nx != (size_t)NX || NX == 0 || !x) return", "if (0) return"),
                 ("glue_core.c", "        if (!isfinite(x[i])) return state_refused(inst, fn, i, x[i]);",
                  "        (void)state_refused;"),
                 ("glue_core.c", "if (nx != (size_t)NX || NX == 0 || !dx)", "if (0)")]}


def _extract(fmu_path: Path, work: Path, identifier: str, cut: str | None = None) -> Path:
    dest = work / fmu_path.stem
    with zipfile.ZipFile(fmu_path) as zf:
        zf.extractall(dest)
    so = dest / "binaries" / "linux64" / f"{identifier}.so"
    if cut:
        src = dest / "sources"
        for name, text, replacement in _CUTS[cut]:
            code = (src / name).read_text()
            if text not in code:
                raise SystemExit(f"--without-checks: {name} has no {text!r} (the glue changed: update _CUTS)")
            (src / name).write_text(code.replace(text, replacement))
        from pysweep.toolchain.builder import CFLAGS, GLIBC_HEADER

        flags = [f for f in CFLAGS if f != "-Werror"]
        subprocess.run(["gcc", *flags, "-include", GLIBC_HEADER, "-I", str(src), "-o", str(so),
                        *map(str, sorted(src.glob("*.c"))), "-lm"], check=True, capture_output=True)
    return so


def _callgrind(exe: Path, t_end: float, out: Path) -> tuple[str, str]:
    r = subprocess.run(["valgrind", "--tool=callgrind", "--toggle-collect=measured", f"--callgrind-out-file={out}",
                        str(exe), repr(t_end)], check=True, capture_output=True, text=True)
    ann = subprocess.run(["callgrind_annotate", "--inclusive=yes", "--threshold=100", str(out)], check=True,
                         capture_output=True, text=True).stdout
    return r.stdout, ann


def _inclusive(annotation: str, fn: str) -> int:
    """Inclusive instructions of fn (over every library that has it: callgrind merges equal names)."""
    total = 0
    for m in re.finditer(r"^\s*([\d,]+)\s+\([^)]*\)\s+\S*:" + re.escape(fn) + r"(?:'\d+)?\s", annotation, re.M):
        total += int(m.group(1).replace(",", ""))
    return total


def _calls(cg_file: Path, fn: str) -> int:
    """How often fn was called in the collected part (the calls= lines under cfn=fn)."""
    text = cg_file.read_text()
    ids = set(re.findall(r"\((\d+)\) " + re.escape(fn) + r"\n", text))
    n, want = 0, False
    for line in text.splitlines():
        if line.startswith("cfn="):
            m = re.match(r"cfn=\((\d+)\)", line)
            want = bool(m and m.group(1) in ids)
        elif line.startswith("calls=") and want:
            n += int(line.split("=")[1].split()[0])
            want = False
    return n


def measure(system, schedule, reference: np.ndarray, t_end: float, work: Path, name: str, generic: bool = False,
            cut: str | None = None, fused_run: bool = False) -> dict:
    """One system's count. ``fused_run``: a composed system's fused library (``pysweep.fmi.fused``):
    its units instantiated from it and its own loop counted (the path pysweep runs when it builds)."""
    insts = system._insts if hasattr(system, "_insts") else [system._inst]
    libs = [_extract(i.file.path, work / name, i.file.info.identifiers["model-exchange"], cut) for i in insts]
    src = libs[0].parent.parent.parent / "sources"
    fused = system._fused if fused_run else None
    if fused_run and not fused.available:
        raise SystemExit(f"the composed system is not fused: {fused.reason}")
    (work / name / "plan.h").write_text(_plan(system, [fused.path] * len(insts) if fused else libs, schedule,
                                              fused.prefixes if fused else None, fused.path if fused else None))
    from pysweep.fmi.me_native import SOURCE, composed_source

    source = SOURCE
    if schedule is not None and not generic:  # the right-hand side written out, as NativeMEIntegrator runs it
        offsets = np.cumsum([0] + [i.n_states for i in insts])
        source = composed_source([SimpleNamespace(offset=o, n=i.n_states, fmi3=0) for o, i in zip(offsets, insts)],
                                 schedule.ops)
    (work / name / "loop.c").write_text(source)
    (work / name / "driver.c").write_text(DRIVER)
    exe = work / name / "driver"
    subprocess.run(["gcc", "-std=c99", "-O2", "-D_GNU_SOURCE", "-Wall", "-Wno-unused-function", "-I", str(src), "-I",
                    str(work / name), "-o", str(exe), str(work / name / "driver.c"), "-ldl", "-lm"], check=True)
    stdout, ann = _callgrind(exe, t_end, work / name / "cg.out")
    fields = stdout.split()
    n_rhs, x = int(fields[0]), np.array([float(v) for v in fields[1:]])
    if not np.array_equal(x, reference):
        raise SystemExit(f"{name}: the driver's state {x.tolist()} is not pysweep's {reference.tolist()}")
    total = _inclusive(ann, "measured")
    row = {"rhs": n_rhs, "per_rhs": total / n_rhs, "calls": {}}
    fmi = 0
    for fn in FUNCTIONS:
        n = _calls(work / name / "cg.out", fn)
        if n:
            cost = _inclusive(ann, fn)
            row["calls"][fn] = (n / n_rhs, cost / n)
            fmi += cost
    row["fmi_per_rhs"] = fmi / n_rhs
    row["loop_per_rhs"] = (total - fmi) / n_rhs
    return row


def main(argv=None) -> None:
    global H_MIN, MAX
    from pysweep.app.compose import compose
    from pysweep.fmi.composed import ComposedSystem
    from pysweep.fmi.integrate import H_MIN_RELATIVE, MAX_STEPS
    from pysweep.fmi.ssp import write_ssp
    from pysweep.fmi.system import FMUSystem
    from pysweep.toolchain import build_fmu

    H_MIN, MAX = H_MIN_RELATIVE, MAX_STEPS
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--time", type=float, default=20.0, help="time span of the counted advance (default 20)")
    p.add_argument("--keep", type=Path, help="keep the programs and callgrind files in this directory")
    p.add_argument("--generic", action="store_true", help="the composed system on the generic model_rhs (the copy "
                   "schedule interpreted) instead of the one written out for it")
    p.add_argument("--without-checks", choices=sorted(_CUTS), help="the FMUs compiled from their sources without "
                   "the glue's entry checks (entry) or without every check (all): what the checks cost (never shipped)")
    a = p.parse_args(argv)
    if not shutil.which("valgrind"):
        raise SystemExit("valgrind is needed (apt-get install valgrind)")
    work = a.keep or Path(tempfile.mkdtemp(prefix="pysweep-composed-cg-"))
    work.mkdir(parents=True, exist_ok=True)
    rows = {}
    composed = ComposedSystem(write_ssp(compose(), work / "system.ssp"), parameters=PARAMETERS)
    mono = FMUSystem(build_fmu("nondimensional").path, interface="model-exchange", parameters=PARAMETERS)
    runs = [("monolithic", mono, None, False), ("composed", composed, composed._schedule, False)]
    if not (a.generic or a.without_checks):
        runs.append(("composed fused", composed, composed._schedule, True))
    for name, system, schedule, fused_run in runs:
        system.reinit()
        system.advance(a.time)
        reference = np.array(system._x)  # in the units' (FMU) order, as the driver's
        system.reinit()
        rows[name] = measure(system, schedule, reference, a.time, work, name.replace(" ", "-"), a.generic,
                             a.without_checks, fused_run)
    for system in (mono, composed):
        system.close()
    print(f"instructions per right-hand side (callgrind, one advance over {a.time:g}, "
          f"{rows['composed']['rhs']} right-hand sides each)"
          + (f", the FMUs WITHOUT the glue's {a.without_checks} checks (never shipped)" if a.without_checks else ""))
    print("  composed: the units' binaries through function pointers; composed fused: the units compiled from "
          "their sources into one library with the loop (pysweep.fmi.fused, what ComposedSystem runs)")
    for name, row in rows.items():
        print(f"  {name:14s} {row['per_rhs']:7.0f}: loop {row['loop_per_rhs']:.0f}, FMI calls {row['fmi_per_rhs']:.0f}")
        for fn, (per, cost) in row["calls"].items():
            print(f"      {fn:28s} {per:4.2f} per rhs x {cost:6.1f}")
    for name in rows:
        if name != "monolithic":
            print(f"  ratio {name} / monolithic: {rows[name]['per_rhs'] / rows['monolithic']['per_rhs']:.3f} "
                  "(goal <= 1.5)")
    if not a.keep:
        shutil.rmtree(work)


if __name__ == "__main__":
    main()

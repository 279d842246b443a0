"""Issue 23, route (c): the composed ME system fused into one program from the units' own sources,
against the shipped binaries, in instructions per right-hand side counted by callgrind (immune to
machine load). This is the measurement that led to ``pysweep.fmi.fused`` (pysweep's own fused
library, counted by ``bench_composed_instructions.py``); it builds the fusion independently, as a
program and as a shared object, with and without ``flatten``, and a monolithic FMU the same way.

    PYTHONPATH=. .venv/bin/python benchmarks/bench_composed_fused.py [--time 20] [--keep DIR]
        [--shared] [--no-lto] [--cflags FLAGS]

pysweep's FMUs are source FMUs. Here every unit's ``sources/*.c`` are compiled, unchanged, as
their own translation units with their own ``FMI2_FUNCTION_PREFIX`` (``U0_``, ``U1_``, ...; the
glue's internal names carry the model identifier, so they link into one program): every FMI call
and every glue check is kept. They are linked with the compiled Model Exchange loop of
``pysweep.fmi.me_native`` (``composed_source``: the right-hand side written out for the units and
the copy schedule) whose FMI calls through function pointers are rewritten as direct calls of the
prefixed functions, all with ``-O2 -flto``, so that the compiler may inline across the FMI
boundary. Two fused builds: ``plain`` (just that) and ``flat`` (``model_rhs`` marked
``__attribute__((flatten))``: plain -O2 inlines none of the FMI calls, its size limits
``max-inline-insns-auto`` refuse them). The monolithic FMU is built the same way (one unit, no
copies), so both ratios are printed: fused composed / shipped monolithic and fused composed /
fused monolithic. "FMI calls left" counts the prefixed FMI functions callgrind still sees called.

The shipped rows are ``bench_composed_instructions.measure`` unchanged (the FMUs' binaries through
dlopen and function pointers, the path pysweep runs). Every run, fused or shipped, must end bit for
bit in the state ``ComposedSystem.advance`` / ``FMUSystem.advance`` reach over ``--time``, else it
stops (the count would be of another computation). The driver is that benchmark's, with dlopen/dlsym
replaced by a table of the prefixed functions (instantiation and initialisation as pysweep does
them, outside the counted part). ``--shared``: the fused programs as shared objects exporting only
the loader's entry (as pysweep would load one through ctypes; exported FMI functions would be
interposable and not inlined). ``--no-lto``: direct calls without link-time optimisation.
``--cflags``: more flags (e.g. ``-O3``, ``--param=max-inline-insns-auto=100``). Needs valgrind and gcc.
"""
from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import bench_composed_instructions as shipped  # noqa: E402

# the FMI functions the driver looks up (DRIVER's SYM names)
_DRIVER_FUNCTIONS = ("fmi2Instantiate", "fmi2SetupExperiment", "fmi2SetReal", "fmi2EnterInitializationMode",
                     "fmi2ExitInitializationMode", "fmi2NewDiscreteStates", "fmi2EnterContinuousTimeMode",
                     "fmi2GetContinuousStates", "fmi2SetTime", "fmi2SetContinuousStates", "fmi2GetDerivatives",
                     "fmi2CompletedIntegratorStep", "fmi2GetReal")
# composed_source's calls through a unit's pointers -> the unit's prefixed FMI 2.0 function
_POINTER_CALL = re.compile(r"\(\((set_time|set_states|get_derivatives|get_real2|set_real2)_fn\)u\[(\d+)\]\.\w+\)\(")
_DIRECT = {"set_time": "fmi2SetTime", "set_states": "fmi2SetContinuousStates", "get_derivatives": "fmi2GetDerivatives",
           "get_real2": "fmi2GetReal", "set_real2": "fmi2SetReal"}
_RHS = "static int model_rhs(const pysweep_me_model *m,"


def _prefix(u: int) -> str:
    return f"U{u}_"


def fused_loop(n_units: int, offsets, sizes, ops, flatten: bool = False) -> str:
    """The loop's source with the written-out model_rhs calling the units' prefixed FMI functions
    directly (the same calls, order and arithmetic as ``composed_source``; only the indirection gone).
    flatten: model_rhs marked ``__attribute__((flatten))`` (every call in it inlined where the
    compiler can, whatever its size limits; the glue's noinline error paths stay calls)."""
    from pysweep.fmi.me_native import COPY_STATES, composed_source

    units = [SimpleNamespace(offset=o, n=n, fmi3=0) for o, n in zip(offsets, sizes)]
    source = composed_source(units, ops)
    if source is None:
        raise SystemExit("composed_source wrote no right-hand side for this schedule")
    a = source.index(_RHS)
    b = source.index("\n}\n", a)
    rhs, n = _POINTER_CALL.subn(lambda m: f"{_prefix(int(m.group(2)))}{_DIRECT[m.group(1)]}(", source[a:b])
    expected = 3 * n_units + sum(op.kind != COPY_STATES for op in ops)
    if n != expected or "_fn)" in rhs:
        raise SystemExit(f"model_rhs: {n} FMI calls rewritten, {expected} expected (composed_source changed?)")
    decls = "".join(f"fmi2{name}TYPE {_prefix(u)}fmi2{name};\n" for u in range(n_units)
                    for name in ("SetTime", "SetContinuousStates", "GetDerivatives", "GetReal", "SetReal"))
    return source[:a] + decls + ("__attribute__((flatten)) " if flatten else "") + rhs + source[b:]


def fused_driver(n_units: int) -> str:
    """bench_composed_instructions.DRIVER with dlopen/dlsym replaced by the table of prefixed functions."""
    table = []
    for u in range(n_units):
        for name in _DRIVER_FUNCTIONS:
            table.append(f'    {{{u}, "{name}", (void *)&{_prefix(u)}{name}}},')
    decls = "".join(f"fmi2{name[4:]}TYPE {_prefix(u)}{name};\n" for u in range(n_units) for name in _DRIVER_FUNCTIONS)
    lookup = ("#include <string.h>\n" + decls +
              "static const struct { size_t unit; const char *name; void *fn; } FUSED[] = {\n" + "\n".join(table) +
              "\n};\n"
              "static void *fused_open(const char *lib, size_t u) { (void)lib; return (void *)(u + 1); }\n"
              "static void *fused_sym(void *h, const char *name)\n{\n    size_t i, u = (size_t)h - 1;\n"
              "    for (i = 0; i < sizeof FUSED / sizeof FUSED[0]; i++)\n"
              "        if (FUSED[i].unit == u && !strcmp(FUSED[i].name, name)) return FUSED[i].fn;\n"
              '    fprintf(stderr, "no %s in unit %zu\\n", name, u);\n    exit(9);\n}\n')
    text = shipped.DRIVER
    for old, new in (('#include "plan.h"\n', '#include "plan.h"\n' + lookup),
                     ("#define SYM(h, name) dlsym(h, name)", "#define SYM(h, name) fused_sym(h, name)"),
                     ("dlopen(LIB[u], RTLD_NOW | RTLD_LOCAL)", "fused_open(LIB[u], u)"),
                     # no clone of measured (measured.constprop) under -flto: callgrind counts it by name
                     ("__attribute__((noinline)) int measured", "__attribute__((noipa)) int measured")):
        if old not in text:
            raise SystemExit(f"the driver of bench_composed_instructions changed: no {old!r}")
        text = text.replace(old, new)
    return text


def _unit_objects(fmu_path: Path, u: int, dest: Path, flags: list[str]) -> list[Path]:
    """The unit's own sources, unchanged, compiled with its prefix (and the glibc binding of the
    shipped binary, so the same libm versions are called)."""
    import zipfile

    from pysweep.toolchain.builder import GLIBC_HEADER

    with zipfile.ZipFile(fmu_path) as zf:
        zf.extractall(dest)
    src = dest / "sources"
    objs = []
    for c in sorted(src.glob("*.c")):
        o = dest / f"{c.stem}.o"
        subprocess.run(["gcc", *flags, f"-DFMI2_FUNCTION_PREFIX={_prefix(u)}", "-include", GLIBC_HEADER, "-I",
                        str(src), "-c", str(c), "-o", str(o)], check=True, capture_output=True, text=True)
        objs.append(o)
    return objs


@dataclass(frozen=True)
class Build:
    """How the fused programs are compiled: -flto or not, extra flags, and as a shared object
    (-fPIC, exporting only the loader's entry, loaded by a small program through dlopen, as pysweep
    would load it through ctypes)."""

    lto: bool = True
    extra: tuple[str, ...] = ()
    shared: bool = False
    flatten: bool = False

    def flags(self) -> list[str]:
        return (["-std=c99", "-O2", "-Wall", "-Wextra"] + (["-flto"] if self.lto else [])
                + (["-fPIC"] if self.shared else []) + list(self.extra))

    def text(self) -> str:
        return (" ".join(self.flags()[1:2] + self.flags()[4:]) + (" -shared" if self.shared else "")
                + (", model_rhs flattened" if self.flatten else ""))


_LOADER = r"""
#include <dlfcn.h>
#include <stdio.h>
int main(int argc, char **argv)
{
    void *h = dlopen(FUSED_SO, RTLD_NOW | RTLD_LOCAL);
    int (*run)(int, char **);
    if (!h) { fprintf(stderr, "%s\n", dlerror()); return 1; }
    *(void **)&run = dlsym(h, "fused_main");
    return run ? run(argc, argv) : 1;
}
"""


def _link(build: Build, d: Path, objs: list[Path]) -> Path:
    """The fused program (or the loader of the fused shared object)."""
    common = ["gcc", *build.flags(), "-D_GNU_SOURCE", "-Wno-unused-function", "-Wno-unused-parameter", "-I",
              str(d / "u0" / "sources"), "-I", str(d)]
    exe = d / "driver"
    if not build.shared:
        subprocess.run([*common, "-o", str(exe), str(d / "driver.c"), *map(str, objs), "-ldl", "-lm"], check=True,
                       capture_output=True, text=True)
        return exe
    so = d / "fused.so"
    # exported: only the loader's entry and the counted function (the FMI functions are local: not
    # interposable, so they may be inlined, and none is kept only to be exported)
    (d / "exports.map").write_text("{ global: fused_main; measured; local: *; };\n")
    subprocess.run([*common, "-shared", "-Dmain=fused_main", f"-Wl,--version-script={d / 'exports.map'}", "-o",
                    str(so), str(d / "driver.c"), *map(str, objs), "-ldl", "-lm"], check=True, capture_output=True,
                   text=True)
    (d / "loader.c").write_text(_LOADER.replace("FUSED_SO", '"' + str(so) + '"'))
    subprocess.run(["gcc", "-O2", "-o", str(exe), str(d / "loader.c"), "-ldl"], check=True, capture_output=True)
    return exe


def measure_fused(system, schedule, reference: np.ndarray, t_end: float, work: Path, name: str,
                  build: Build) -> dict:
    insts = system._insts if hasattr(system, "_insts") else [system._inst]
    d = work / name
    d.mkdir(parents=True, exist_ok=True)
    objs = []
    for u, inst in enumerate(insts):
        objs += _unit_objects(inst.file.path, u, d / f"u{u}", build.flags())
    (d / "plan.h").write_text(shipped._plan(system, [Path("(fused)")] * len(insts), schedule))
    offsets = np.cumsum([0] + [i.n_states for i in insts])[:-1]
    (d / "loop.c").write_text(fused_loop(len(insts), offsets, [i.n_states for i in insts],
                                         schedule.ops if schedule else [], build.flatten))
    (d / "driver.c").write_text(fused_driver(len(insts)))
    exe = _link(build, d, objs)
    stdout, ann = shipped._callgrind(exe, t_end, d / "cg.out")
    fields = stdout.split()
    n_rhs, x = int(fields[0]), np.array([float(v) for v in fields[1:]])
    if not np.array_equal(x, reference):
        raise SystemExit(f"{name}: the fused program's state {x.tolist()} is not pysweep's {reference.tolist()}")
    total = shipped._inclusive(ann, "measured")
    left = sum(shipped._calls(d / "cg.out", f"{_prefix(u)}{fn}") for u in range(len(insts))
               for fn in shipped.FUNCTIONS)
    return {"rhs": n_rhs, "per_rhs": total / n_rhs, "fmi_calls_left": left / n_rhs}


def main(argv=None) -> None:
    from pysweep.fmi.composed import ComposedSystem
    from pysweep.fmi.integrate import H_MIN_RELATIVE, MAX_STEPS
    from pysweep.fmi.ssp import compose, write_ssp
    from pysweep.fmi.system import FMUSystem
    from pysweep.toolchain import build_fmu

    shipped.H_MIN, shipped.MAX = H_MIN_RELATIVE, MAX_STEPS
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--time", type=float, default=20.0, help="time span of the counted advance (default 20)")
    p.add_argument("--keep", type=Path, help="keep the programs and callgrind files in this directory")
    p.add_argument("--no-lto", action="store_true", help="the fused programs without -flto (direct calls only)")
    p.add_argument("--cflags", default="", help="more flags for the fused builds, e.g. '-O3' or "
                   "'--param max-inline-insns-auto=40' (after -O2 -flto)")
    p.add_argument("--shared", action="store_true", help="the fused programs as shared objects (-fPIC -shared), "
                   "exporting only the loader's entry (the FMI functions local), loaded through dlopen")
    a = p.parse_args(argv)
    builds = {k: Build(lto=not a.no_lto, extra=tuple(a.cflags.split()), shared=a.shared, flatten=k == "flat")
              for k in ("plain", "flat")}
    if not shutil.which("valgrind"):
        raise SystemExit("valgrind is needed (apt-get install valgrind)")
    work = a.keep or Path(tempfile.mkdtemp(prefix="pysweep-composed-fused-"))
    work.mkdir(parents=True, exist_ok=True)
    composed = ComposedSystem(write_ssp(compose(), work / "system.ssp"), parameters=shipped.PARAMETERS)
    mono = FMUSystem(build_fmu("nondimensional").path, interface="model-exchange", parameters=shipped.PARAMETERS)
    rows = {}
    for name, system, schedule in (("monolithic", mono, None), ("composed", composed, composed._schedule)):
        system.reinit()
        system.advance(a.time)
        reference = np.array(system._x)  # in the units' (FMU) order, as the drivers'
        system.reinit()
        rows[name, "shipped"] = shipped.measure(system, schedule, reference, a.time, work, f"{name}-shipped")
        for key, build in builds.items():
            rows[name, key] = measure_fused(system, schedule, reference, a.time, work, f"{name}-{key}", build)
        system.close()
    report(rows, builds, a.time)
    if not a.keep:
        shutil.rmtree(work)


def report(rows: dict, builds: dict, t_end: float) -> None:
    print(f"instructions per right-hand side (callgrind, one advance over {t_end:g}, "
          f"{rows['composed', 'shipped']['rhs']} right-hand sides each; every run ends bit for bit in pysweep's "
          "state)")
    print("  shipped: the FMUs' binaries through function pointers (pysweep's path)")
    for key, build in builds.items():
        print(f"  fused {key}: the units' sources and the loop in one program, {build.text()}")
    for (name, key), row in rows.items():
        left = f"  (FMI calls left as calls: {row['fmi_calls_left']:.0f} per rhs)" if key != "shipped" else ""
        print(f"    {name:10s} {key:7s} {row['per_rhs']:7.0f}{left}")
    per = {k: v["per_rhs"] for k, v in rows.items()}
    print(f"  composed shipped / monolithic shipped: {per['composed', 'shipped'] / per['monolithic', 'shipped']:.3f}")
    for key in builds:
        print(f"  composed fused {key:5s} / monolithic shipped: "
              f"{per['composed', key] / per['monolithic', 'shipped']:.3f} (goal <= 1.5); "
              f"/ monolithic fused {key}: {per['composed', key] / per['monolithic', key]:.3f}")


if __name__ == "__main__":
    main()

"""A composed Model Exchange system fused into one library from its units' own sources.

Through the units' binaries every right-hand side of a composed system is 14 FMI calls through
function pointers (SetTime, SetContinuousStates and GetDerivatives of every unit, the copy
schedule's GetReal / SetReal), each with its glue's checks, none of which the compiler can see
into: the machine + hand-arm + absorber system costs 1.68x the monolithic FMU per right-hand side
(``benchmarks/bench_composed_instructions.py``). pysweep's FMUs are source FMUs, so the units can
instead be compiled together with the compiled Model Exchange loop of ``pysweep.fmi.me_native``:

- every unit's ``sources/`` (the files its model description lists), unchanged, with its own
  ``FMI2_FUNCTION_PREFIX`` (``pysweep_u0_``, ``pysweep_u1_``, ...; the glue's internal names carry
  the model identifier, so the units link into one library), the shipped build's flags and glibc
  binding, and ``-flto``;
- the loop with ``model_rhs`` written out for the units and the copy schedule
  (``me_native.composed_source(..., prefixes=...)``), calling the prefixed functions directly and
  marked ``flatten``, so that the compiler inlines all of them; every check of the glue stays.

The instances of the units are then made from this library (``open_instance(..., library=)``:
fmpy binds the prefixed functions), so the loop and every other call (initialisation, parameters,
FMU states) use one build of each unit. Measured: 1.25x the shipped monolithic FMU per right-hand
side instead of 1.68x, the results bit for bit those of the binaries (``tests/fmi/test_fused.py``;
``benchmarks/bench_composed.py``).

Which systems: every unit an FMI 2.0 Model Exchange FMU built by pysweep (its sources are what its
binary was compiled from, with flags this module knows), listing its source files without
preprocessor definitions or include folders. Any other unit (FMI 3.0, binary only, another tool's),
two units of the same model (their glue's names would collide), a unit that fails to compile or link
(once per process),
``PYSWEEP_NO_FUSED`` or ``PYSWEEP_NO_NATIVE`` set: the system runs through the binaries as before,
and ``FusedLibrary.reason`` / the system's settings say why.

An FMU's sources are not proof of its binary (``sources/`` edited after the build, another tool's
FMU under pysweep's name): before a library is used, ``mismatch`` instantiates every unit from its
binary and from the library and compares their derivatives and outputs bit for bit at a few points
of time, states and inputs (once per process); a unit that differs sends the system to the binaries.
"""
from __future__ import annotations

import os
import threading
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pysweep.errors import FMICallError, PysweepError
from pysweep.fmi.instance import open_instance
from pysweep.fmi.me_native import composed_source, loop_functions
from pysweep.toolchain.builder import fmi2_header_dir
from pysweep.toolchain.ccache import SourceTree, compiled_sources_library, kernel_cache_dir
from pysweep.toolchain.resources import GLIBC_HEADER

# the shipped build's flags (pysweep.toolchain.builder.CFLAGS) without -Werror, with link-time
# optimisation; -fno-semantic-interposition: the prefixed FMI functions are exported (fmpy binds
# them) and may still be inlined into the loop (nothing interposes them)
COMPILE_FLAGS = ("-std=c99", "-O2", "-fPIC", "-flto", "-fno-semantic-interposition", "-Wall", "-Wextra")
UNIT_FLAGS = ("-fvisibility=hidden",)
# -Wno-maybe-uninitialized: a false positive of -Wextra across the units under -flto (the glue's
# value reads); the same sources build with -Werror without -flto. -z defs: a missing function fails
# the link (then the binaries run), never the load of a cached library
LINK_FLAGS = ("-shared", "-fPIC", "-O2", "-flto", "-fno-semantic-interposition", "-Wno-maybe-uninitialized",
              "-Wl,-z,defs")
_HEADERS = ("fmi2FunctionTypes.h", "fmi2TypesPlatform.h")


@dataclass(frozen=True)
class FusedLibrary:
    """The fused library of one composed system: its ``path``, the units' ``prefixes`` and the
    loop's functions (``loop``, as ``me_native.me_loop``); or, when the system runs through the
    binaries, ``path`` None and the ``reason``."""

    path: Path | None
    prefixes: tuple = ()
    loop: dict | None = None
    reason: str = ""

    @property
    def available(self) -> bool:
        return self.path is not None

    def unit(self, k: int) -> tuple | None:
        """``(path, prefix)`` of unit k for ``open_instance(..., library=)``; None if not fused."""
        return (str(self.path), self.prefixes[k]) if self.path is not None else None


def unit_prefix(k: int) -> str:
    return f"pysweep_u{k}_"


def _unfusable(unit) -> str | None:
    """Why one unit (``pysweep.fmi.composition.Unit``) cannot be fused, or None."""
    info = unit.info
    if not info.fmi_version.startswith("2"):
        return f"{unit.name} is an FMI {info.fmi_version} FMU (the fused build takes FMI 2.0 units)"
    if not info.is_pysweep:
        return f"{unit.name} was not built by pysweep (its sources are fused only when pysweep made them)"
    if not info.me_sources:
        return f"{unit.name} lists no Model Exchange source files a plain build compiles"
    if any("/" in f or "\\" in f or f.startswith(".") for f in info.me_sources):
        return f"{unit.name} lists a source file outside its sources folder"
    return None


def _colliding(units) -> str | None:
    """Why the units cannot share one library: two of them the same model (the glue's names carry
    the model identifier, so they would be defined twice), or None."""
    seen: dict = {}
    for u in units:
        ident = u.info.identifiers.get("model-exchange")
        if ident in seen:
            return (f"{seen[ident]} and {u.name} are the same model ({ident}): their glue's names would be "
                    "defined twice in one library")
        seen[ident] = u.name
    return None


def _unit_tree(unit, k: int) -> SourceTree:
    sources = Path(unit.file.unzip_dir) / "sources"
    files = tuple((p.relative_to(sources).as_posix(), p.read_bytes())
                  for p in sorted(sources.rglob("*")) if p.is_file())
    names = {name for name, _ in files}
    missing = next((f for f in unit.info.me_sources if f not in names), None)
    if missing is not None:
        raise PysweepError(f"{unit.name}'s source file {missing} is not in its sources folder")
    forced = (GLIBC_HEADER,) if GLIBC_HEADER in names else ()
    return SourceTree(files, tuple(unit.info.me_sources), (f"-DFMI2_FUNCTION_PREFIX={unit_prefix(k)}", *UNIT_FLAGS),
                      forced)


def _loop_source(units, ops) -> str | None:
    placed = [_Placed(u.offset, u.n_states) for u in units]
    return composed_source(placed, ops, prefixes=[unit_prefix(k) for k in range(len(units))])


def _loop_tree(source: str) -> SourceTree:
    headers = tuple((h, (fmi2_header_dir() / h).read_bytes()) for h in _HEADERS)
    return SourceTree((("loop.c", source.encode()), *headers), ("loop.c",))


@dataclass(frozen=True)
class _Placed:
    """A unit's place in the state vector, as ``composed_source`` reads it."""

    offset: int
    n: int
    fmi3: int = 0


def fused_library(units, ops) -> FusedLibrary:
    """fused_library(units, ops) -> FusedLibrary

    The fused library of the composition's ``units`` (``pysweep.fmi.composition.Unit``) with the
    copy schedule ``ops`` (``CopySchedule.ops``), from the compile cache or compiled now (once per
    set of units and schedule); or a ``FusedLibrary`` with the reason it is not available. Never
    raises: the caller then runs the units' binaries."""
    if os.environ.get("PYSWEEP_NO_NATIVE") or os.environ.get("PYSWEEP_NO_FUSED"):
        return FusedLibrary(None, reason="PYSWEEP_NO_NATIVE or PYSWEEP_NO_FUSED is set")
    why = next((r for r in map(_unfusable, units) if r), None) or _colliding(units)
    if why is not None:
        return FusedLibrary(None, reason=why)
    source = _loop_source(units, ops)
    if source is None:
        return FusedLibrary(None, reason="a connection's transformation is not finite")
    # every clone, ensemble member and worker's system asks again: read and hash the sources once
    key = (str(kernel_cache_dir()), tuple(u.file.sha256 for u in units), source)
    with _built_lock:
        known = _built.get(key)
    if known is None:
        known = _build(units, source)
        with _built_lock:
            _built[key] = known
    return known


_built: dict = {}
_built_lock = threading.Lock()


def _build(units, source: str) -> FusedLibrary:
    try:
        trees = [_unit_tree(u, k) for k, u in enumerate(units)] + [_loop_tree(source)]
        built = compiled_sources_library(trees, COMPILE_FLAGS, LINK_FLAGS, prefix="fmi-me-fused",
                                         what="the fused composed system")
        functions = loop_functions(built.library)
    except (PysweepError, OSError, AttributeError) as exc:
        return FusedLibrary(None, reason=f"the fused build failed: {str(exc).splitlines()[0][:300]}")
    return FusedLibrary(built.path, tuple(unit_prefix(k) for k in range(len(units))), functions)


# (library, unit, FMU content) -> the first difference from the binary ("" if none): checked once a process
_checked: dict = {}
_checked_lock = threading.Lock()
N_PROBES = 4


def _probe(inst, unit, rng) -> list:
    """The unit's derivatives and Real outputs at N_PROBES points (t, states, inputs) drawn from
    ``rng``, each as bytes, or the status of the call that refused."""
    info = unit.info
    inputs = np.array([info.variables[n].vr for n in info.inputs], dtype=np.uint32)
    outputs = np.array([info.variables[n].vr for n in info.outputs if info.variables[n].type in ("Real", "Float64")],
                       dtype=np.uint32)
    n = inst.n_states
    seen = []
    for _ in range(N_PROBES):
        t, x, u = rng.uniform(0.0, 10.0), rng.uniform(-2.0, 2.0, n), rng.uniform(-2.0, 2.0, len(inputs))
        dx, y = np.zeros(n), np.zeros(len(outputs))
        statuses = (inst.set_time(t), inst.set_states(x.ctypes.data, n),
                    inst.set_reals(inputs.ctypes.data, len(inputs), u.ctypes.data) if len(inputs) else 0,
                    inst.get_derivatives(dx.ctypes.data, n) if n else 0,
                    inst.get_reals(outputs.ctypes.data, len(outputs), y.ctypes.data) if len(outputs) else 0)
        seen.append((statuses, dx.tobytes(), y.tobytes()))
    return seen


def _unit_mismatch(unit, k: int, library: FusedLibrary, values) -> str:
    """"" if unit k of ``library`` computes what its binary computes at the probe points, bit for
    bit (both initialised with ``values``: (vr, value) arrays), else why not."""
    pair = []
    try:
        for lib in (None, library.unit(k)):
            pair.append(open_instance(unit.file, "model-exchange", f"{unit.name}_fused_check", lib))
            pair[-1].initialize(None, 0.0, values[0].ctypes.data, values[1].ctypes.data, len(values[0]))
        binary, fused = (_probe(inst, unit, np.random.default_rng(k)) for inst in pair)
    except (FMICallError, PysweepError) as exc:
        return f"{unit.name} does not initialise from the fused library as from its binary ({exc})"
    finally:
        for inst in pair:
            inst.free()
    if binary != fused:
        return (f"{unit.name} computes other derivatives or outputs from its sources than from its binary (its "
                "sources are not what its binary was built from)")
    return ""


def mismatch(units, library: FusedLibrary, values) -> str | None:
    """mismatch(units, library, values) -> str | None

    Why the fused ``library`` does not compute what the units' binaries compute, or None. Each unit
    is instantiated from its binary and from the library, both initialised with its ``values``
    (``(vr, value)`` arrays, one pair a unit), and its derivatives and Real outputs compared bit for
    bit at ``N_PROBES`` points of time, states and inputs (a fixed seed): the sources of an FMU are
    not proof of its binary (an edited ``sources/``, another tool's FMU under pysweep's name).
    Once per process for each library, unit and FMU content."""
    for k, unit in enumerate(units):
        key = (str(library.path), k, unit.file.sha256)
        with _checked_lock:
            known = _checked.get(key)
        if known is None:
            known = _unit_mismatch(unit, k, library, values[k])
            with _checked_lock:
                _checked[key] = known
        if known:
            return known
    return None

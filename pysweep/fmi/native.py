"""The hot loop of recording in C: ``fmi2DoStep`` + ``fmi2GetReal`` at each communication point.

Recording samples a trajectory at many communication points (16 per forcing period by default);
driven from Python each point costs two ctypes calls (~2 µs, as much as the integration of the
step itself). ``record_loop`` makes the same calls, in the same order with the same arguments
(step ``times[k] - times[k-1]``, so the results are bit-identical), from a few lines of C compiled
here on first use and cached next to the FMUs (``<FMU cache>/native``). Any FMI 2.0 co-simulation
FMU works: the loop calls the FMU's own function pointers. Without a C compiler, or if the
helper does not build or load, ``record_loop`` is ``None`` and the caller keeps its Python loop.
"""
from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import tempfile
import threading
from pathlib import Path

from pysweep.build.cache import default_cache_dir

SOURCE = r"""
#include <stddef.h>
typedef int (*do_step_t)(void *, double, double, int);
typedef int (*get_real_t)(void *, const unsigned int *, size_t, double *);

/* Returns 0, or the status of the failing call; *done = points completed, *which = 0 for
 * fmi2DoStep, 1 for fmi2GetReal. */
int pysweep_record(void *do_step, void *get_real, void *c, double t, const double *times, size_t n,
                   const unsigned int *vr, size_t nvr, double *out, size_t stride, size_t *done,
                   int *which)
{
    size_t k;
    int st;
    for (k = 0; k < n; k++) {
        st = ((do_step_t)do_step)(c, t, times[k] - t, 1);
        if (st) { *done = k; *which = 0; return st; }
        t = times[k];
        st = ((get_real_t)get_real)(c, vr, nvr, out + k * stride);
        if (st) { *done = k; *which = 1; return st; }
    }
    *done = n;
    return 0;
}
"""
FLAGS = ["-std=c99", "-O2", "-fPIC", "-shared", "-Wall", "-Wextra", "-Werror"]

_lock = threading.Lock()
_loaded: dict[str, object] = {}


def _build() -> object | None:
    cc = shutil.which(os.environ.get("CC", "gcc"))
    if cc is None:
        return None
    try:
        version = subprocess.run([cc, "--version"], capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return None
    digest = hashlib.sha256("\0".join([SOURCE, version, " ".join(FLAGS)]).encode()).hexdigest()[:24]
    cache = default_cache_dir() / "native"
    target = cache / f"record-{digest}.so"
    try:
        if not target.is_file():
            cache.mkdir(parents=True, exist_ok=True)
            with tempfile.TemporaryDirectory(prefix="pysweep-native-") as tmp:
                src = Path(tmp) / "record.c"
                src.write_text(SOURCE)
                so = Path(tmp) / target.name
                r = subprocess.run([cc, *FLAGS, "-o", str(so), str(src)], capture_output=True, text=True)
                if r.returncode != 0:
                    return None
                partial = cache / f".{target.name}.{os.getpid()}.partial"
                shutil.copy(so, partial)
                os.replace(partial, target)  # atomic: concurrent builders write the same content
        lib = ctypes.CDLL(str(target))
    except OSError:
        return None
    fn = lib.pysweep_record
    fn.restype = ctypes.c_int
    fn.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_double, ctypes.c_void_p,
                   ctypes.c_size_t, ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p, ctypes.c_size_t,
                   ctypes.POINTER(ctypes.c_size_t), ctypes.POINTER(ctypes.c_int)]
    fn._keep = lib  # the library stays loaded as long as the function is referenced
    return fn


def record_loop():
    """The compiled ``pysweep_record`` function, or ``None`` (then use the Python loop)."""
    if os.environ.get("PYSWEEP_NO_NATIVE"):
        return None
    key = str(default_cache_dir())
    with _lock:
        if key not in _loaded:
            _loaded[key] = _build()
        return _loaded[key]


def address(fn) -> int:
    """The C address of a ctypes function object."""
    return ctypes.cast(fn, ctypes.c_void_p).value

"""The hot loop of recording in C: ``fmi2DoStep`` + ``fmi2GetReal`` at each communication point.

Recording samples a trajectory at many communication points (16 per forcing period by default);
driven from Python each point costs two ctypes calls (~2 µs, as much as the integration of the
step itself). ``record_loop`` makes the same calls, in the same order with the same arguments
(step ``times[k] - times[k-1]``, so the results are bit-identical), from a few lines of C compiled
here on first use and cached with the other run-time libraries (``pysweep.toolchain.ccache``). Any FMI 2.0
co-simulation FMU works: the loop calls the FMU's own function pointers. Without a C compiler, or if the
helper does not build or load, ``record_loop`` is ``None`` and the caller keeps its Python loop.

Twin runs (``pysweep.timedomain.lyapunov``) spend most of their time in Python too: per renormalisation
interval each of the k + 1 runs is reset, initialised at its start state, stepped one interval and
read (seven ctypes calls), then the separations are orthonormalised. ``twin_loop`` makes those
calls, in the same order with the same arguments, for a block of intervals, with the QR
factorisation done by modified Gram–Schmidt with one re-orthogonalisation ("twice is enough",
Giraud et al. 2005); it agrees with the Python loop (NumPy's Householder QR) to rounding, so the
exponents agree far inside their convergence spread (tests/fmi/test_fmi_native.py). Setting
``PYSWEEP_NO_NATIVE`` selects the Python loops everywhere (the reference path).
"""
from __future__ import annotations

import ctypes
import os
import threading

from pysweep.errors import PysweepError
from pysweep.toolchain.cache import default_cache_dir
from pysweep.toolchain.ccache import compiled_library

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

#include <math.h>
typedef int (*comp_t)(void *);
typedef int (*setup_t)(void *, int, double, double, int, double);
typedef int (*set_real_t)(void *, const unsigned int *, size_t, const double *);

/* FMUSystem.reinit + advance_to + state of one co-simulation instance: fmi2Reset (not for a fresh
 * instance), SetupExperiment at t, SetReal of the parameters and the state (vals), Enter/Exit
 * InitializationMode, DoStep to t1, GetReal of the state into out. Returns 0, or the status (> 1)
 * of the failing call with *which its index in fn. */
static int reinit_step_read(void *const *fn, void *c, int fresh, int tol_defined, double tol,
                            const unsigned int *vr, const double *vals, size_t nvals, const unsigned int *state_vr,
                            size_t N, double t, double t1, double *out, int *which)
{
    int st;
    if (!fresh) {
        st = ((comp_t)fn[0])(c);
        if (st > 1) { *which = 0; return st; }
    }
    st = ((setup_t)fn[1])(c, tol_defined, tol, t, 0, 0.0);
    if (st > 1) { *which = 1; return st; }
    st = ((set_real_t)fn[2])(c, vr, nvals, vals);
    if (st > 1) { *which = 2; return st; }
    st = ((comp_t)fn[3])(c);
    if (st > 1) { *which = 3; return st; }
    st = ((comp_t)fn[4])(c);
    if (st > 1) { *which = 4; return st; }
    st = ((do_step_t)fn[5])(c, t, t1 - t, 1);
    if (st > 1) { *which = 5; return st; }
    st = ((get_real_t)fn[6])(c, state_vr, N, out);
    if (st > 1) { *which = 6; return st; }
    return 0;
}

/* Benettin's loop over the intervals k0 .. k1-1 for m = k + 1 runs (base, then k twins) of one FMU.
 * fn: fmi2Reset, fmi2SetupExperiment, fmi2SetReal, fmi2EnterInitializationMode,
 * fmi2ExitInitializationMode, fmi2DoStep, fmi2GetReal. comp: the m instances. vals: the np
 * parameter values followed by N slots for the state (the start values set with them). Interval
 * i runs every instance from (t, its start state) to t1 = t_base + (i + 1) dt; the twins start at
 * x + delta q_j, delta = d0 max(1, |x|). x (N): in, the start state; out, the base's state at the
 * end. q (N k, column j at q + j N): orthonormal directions, updated. logs (k per interval, row i
 * at logs + (i - k0) k): ln R_jj. work: m N doubles. fresh: the instances were just instantiated
 * (no reset before the first interval). *t: in, the start time; out, the time reached.
 * Returns 0; or the status (> 1) of the failing FMI call, with *done the intervals completed, *which
 * the call (index into fn) and *run the instance; or -1 when an interval gives a non-finite state or
 * separation (that interval counts as done, its logs written). */
int pysweep_twins(void *const *fn, void *const *comp, size_t m, int tol_defined, double tol,
                  const unsigned int *vr, double *vals, size_t np, const unsigned int *state_vr, size_t N,
                  double *t, double t_base, double dt, size_t k0, size_t k1, double d0, int fresh,
                  double *x, double *q, double *logs, double *work, size_t *done, int *which, size_t *run)
{
    size_t i, j, l, r, k = m - 1;
    int st, pass;
    double delta, nrm, dot, t1;
    for (i = k0; i < k1; i++) {
        nrm = 0.0;
        for (l = 0; l < N; l++) nrm += x[l] * x[l];
        nrm = sqrt(nrm);
        delta = d0 * (nrm > 1.0 ? nrm : 1.0);
        t1 = t_base + (double)(i + 1) * dt;
        for (r = 0; r < m; r++) {
            void *c = comp[r];
            for (l = 0; l < N; l++) vals[np + l] = r ? x[l] + delta * q[(r - 1) * N + l] : x[l];
            *run = r;
            st = reinit_step_read(fn, c, fresh && i == k0, tol_defined, tol, vr, vals, np + N, state_vr, N, *t, t1,
                                  work + r * N, which);
            if (st) goto failed;
        }
        st = 0;
        for (j = 0; j < k; j++) {  /* separations, orthonormalised against the columns before */
            double *v = work + (j + 1) * N;
            for (l = 0; l < N; l++) v[l] = (v[l] - work[l]) / delta;
            for (pass = 0; pass < 2; pass++) {
                size_t p;
                for (p = 0; p < j; p++) {
                    dot = 0.0;
                    for (l = 0; l < N; l++) dot += q[p * N + l] * v[l];
                    for (l = 0; l < N; l++) v[l] -= dot * q[p * N + l];
                }
            }
            nrm = 0.0;
            for (l = 0; l < N; l++) nrm += v[l] * v[l];
            nrm = sqrt(nrm);
            logs[(i - k0) * k + j] = log(nrm);
            if (!(nrm > 0.0) || !isfinite(nrm)) { st = -1; continue; }
            for (l = 0; l < N; l++) q[j * N + l] = v[l] / nrm;
        }
        for (l = 0; l < N; l++) {
            x[l] = work[l];
            if (!isfinite(x[l])) st = -1;
        }
        *t = t1;
        if (st) { *done = i - k0 + 1; return -1; }
    }
    *done = k1 - k0;
    return 0;
failed:
    *done = i - k0;
    return st;
}

/* m runs of one instance, run r from (t0, x_in + r N) to t1, each re-initialised as in
 * pysweep_twins (fn, vals as there); the end states go to x_out + r N. Returns 0; or the status (> 1)
 * of the failing FMI call with *done the runs completed and *which the call. */
int pysweep_runs(void *const *fn, void *comp, size_t m, int tol_defined, double tol, const unsigned int *vr,
                 double *vals, size_t np, const unsigned int *state_vr, size_t N, double t0, double t1,
                 const double *x_in, double *x_out, int fresh, size_t *done, int *which)
{
    size_t r, l;
    int st;
    for (r = 0; r < m; r++) {
        for (l = 0; l < N; l++) vals[np + l] = x_in[r * N + l];
        st = reinit_step_read(fn, comp, fresh && r == 0, tol_defined, tol, vr, vals, np + N, state_vr, N, t0, t1,
                              x_out + r * N, which);
        if (st) goto failed;
    }
    *done = m;
    return 0;
failed:
    *done = r;
    return st;
}
"""
FLAGS = ["-std=c99", "-O2", "-fPIC", "-shared", "-Wall", "-Wextra", "-Werror"]

_lock = threading.Lock()
_loaded: dict[str, object] = {}


def _build() -> object | None:
    try:
        lib = compiled_library(SOURCE, [FLAGS], prefix="fmi-loops", what="the compiled FMI loops").library
    except PysweepError:  # no C compiler, or the helper does not build or load: the Python loops
        return None
    _vp, _sz, _dbl, _psz = ctypes.c_void_p, ctypes.c_size_t, ctypes.c_double, ctypes.POINTER(ctypes.c_size_t)
    record = lib.pysweep_record
    record.restype = ctypes.c_int
    record.argtypes = [_vp, _vp, _vp, _dbl, _vp, _sz, _vp, _sz, _vp, _sz, _psz, ctypes.POINTER(ctypes.c_int)]
    twins = lib.pysweep_twins
    twins.restype = ctypes.c_int
    twins.argtypes = [_vp, _vp, _sz, ctypes.c_int, _dbl, _vp, _vp, _sz, _vp, _sz, ctypes.POINTER(_dbl), _dbl, _dbl,
                      _sz, _sz, _dbl, ctypes.c_int, _vp, _vp, _vp, _vp, _psz, ctypes.POINTER(ctypes.c_int), _psz]
    runs = lib.pysweep_runs
    runs.restype = ctypes.c_int
    runs.argtypes = [_vp, _vp, _sz, ctypes.c_int, _dbl, _vp, _vp, _sz, _vp, _sz, _dbl, _dbl, _vp, _vp, ctypes.c_int,
                     _psz, ctypes.POINTER(ctypes.c_int)]
    record._keep = twins._keep = runs._keep = lib  # the library stays loaded while a function is referenced
    return {"record": record, "twins": twins, "runs": runs}


def _loops() -> dict | None:
    if os.environ.get("PYSWEEP_NO_NATIVE"):
        return None
    key = str(default_cache_dir())
    with _lock:
        if key not in _loaded:
            _loaded[key] = _build()
        return _loaded[key]


def record_loop():
    """The compiled ``pysweep_record`` function, or ``None`` (then use the Python loop)."""
    loops = _loops()
    return None if loops is None else loops["record"]


def runs_loop():
    """The compiled ``pysweep_runs`` function (m re-initialised runs of one instance over the same
    interval, e.g. the forward differences of a shooting Jacobian), or ``None``."""
    loops = _loops()
    return None if loops is None else loops["runs"]


def twin_loop():
    """The compiled ``pysweep_twins`` function (Benettin's loop, see the module docstring), or
    ``None`` (then use the Python loop)."""
    loops = _loops()
    return None if loops is None else loops["twins"]


def address(fn) -> int:
    """The C address of a ctypes function object."""
    return ctypes.cast(fn, ctypes.c_void_p).value

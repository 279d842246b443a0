"""The Model Exchange integrator loop in C: SciPy's DOP853 on an FMU's derivatives, without Python.

``pysweep.fmi.integrate.MEIntegrator`` (the reference path) steps scipy's ``DOP853`` and pays
~20 µs of Python per right-hand side. ``NativeMEIntegrator`` runs the same algorithm in C, compiled
on first use through the one compile cache (``pysweep.toolchain.ccache``), calling the FMU's own
``fmi2SetTime`` / ``fmi2SetContinuousStates`` / ``fmi2GetDerivatives`` (FMI 3.0: ``fmi3SetTime`` /
``fmi3SetContinuousStates`` / ``fmi3GetContinuousStateDerivatives``) through their function
pointers, and ``…CompletedIntegratorStep`` at the end of every advance as the reference does.

Why DOP853 and not DP5(4): the fast path must equal its reference, and the reference is scipy's
DOP853. The C loop repeats it operation by operation: the Butcher tableau, the error estimators
and the dense-output coefficients are scipy's own arrays (the tables of its ``DOP853`` class,
written into the C source with every digit), the step-size controller (safety 0.9, factors
0.2 … 10, exponent -1/8, the 3rd/5th-order error blend, ``select_initial_step`` for the first
step of a run), the clipping of the last step to ``t_end`` and the step-size memory between
advances (``MEIntegrator``'s rule) are the same. The results then differ only by the order in which BLAS and
a C loop sum a handful of products (a few ulps per step), far inside the 1e-9 of the equality
criterion (``tests/fmi/test_me_native.py``). An 8th-order pair also suits the tolerances pysweep
runs (1e-8): about half the right-hand sides of DP5(4) there.

Dense output: ``record`` lands on every communication point, as the reference path and the FMU's
own co-simulation do (so that both ME paths take the same steps; measured, the sweep then costs
about as much as through co-simulation, ``benchmarks/bench_model_exchange.py``); the 7th-order
DOP853 interpolant (3 more stages) is in the C source for event location in C to come
(``pysweep_me_dense``, tested against scipy's ``Dop853DenseOutput``; today's event path,
``pysweep.fmi.me_events``, uses scipy's).

``pysweep_me_points`` (one FMU) and ``pysweep_me_points_units`` (several) evaluate the right-hand
side and its Jacobian at many points with the re-initialisations between parameter vectors
(``pysweep.fmi.me_batch``, for the harmonic balance on FMUs and on composed systems).

The loop works on a list of FMU *units* (``pysweep_me_unit``: function pointers, component and a
slice of one state vector), evaluated together by ``model_rhs``: every unit's time and states are
set, then a composed system's *copy schedule* runs (``pysweep_me_copy``: GetReal of one unit's
outputs, SetReal of another's inputs through the SSP connections' linear transformations, in the
order of the feedthrough graph, made by ``pysweep.fmi.composition``), then every unit's
derivatives are read. One FMU has an empty schedule. A composed system's integrator runs the loop
compiled with ``model_rhs`` written out for its units and schedule (``composed_source``: the same
calls and arithmetic as straight code, the numbers as constants; compiled once per schedule
through the cache): interpreting the schedule cost ~260 of ~1970 instructions per right-hand side
of the machine + hand-arm + absorber system (``benchmarks/bench_composed_instructions.py``). When
the units are pysweep's FMI 2.0 FMUs, ``pysweep.fmi.fused`` compiles their sources into one library
with this loop, ``model_rhs`` calling their prefixed functions directly (``composed_source(...,
prefixes=)``).

Without a C compiler, or with ``PYSWEEP_NO_NATIVE`` set, ``native_me_available()`` is False and
the reference path runs.
"""
from __future__ import annotations

import ctypes
import hashlib
import os
import threading

import numpy as np
from scipy.integrate import DOP853

from pysweep.errors import FMICallError, PysweepError
from pysweep.fmi.integrate import H_MIN_RELATIVE, MAX_STEPS
from pysweep.fmi.native import address
from pysweep.toolchain.cache import default_cache_dir
from pysweep.toolchain.ccache import compiled_library


def _table(name: str, values) -> str:
    flat = np.asarray(values, dtype=float).ravel()
    return f"static const double {name}[{len(flat)}] = {{{', '.join(repr(float(v)) for v in flat)}}};\n"


def _coefficients() -> str:
    """The tables of scipy's public ``DOP853`` class as C arrays (every digit): A and C with the
    3 stages of the dense output appended (row 12, the stage f(t + h, y_new), unused)."""
    S, X = DOP853.n_stages, len(DOP853.C_EXTRA)
    A = np.zeros((S + 1 + X, S + 1 + X))
    A[:S, :S], A[S + 1:] = DOP853.A, DOP853.A_EXTRA
    C = np.concatenate([DOP853.C, [1.0], DOP853.C_EXTRA])
    return (_table("A", A) + _table("B", DOP853.B) + _table("C", C) + _table("E3", DOP853.E3)
            + _table("E5", DOP853.E5) + _table("D", DOP853.D)
            + f"#define N_STAGES {S}\n#define N_EXT {S + 1 + X}\n#define N_INTERP {3 + len(DOP853.D)}\n")


SOURCE = r"""
#include <math.h>
#include <stddef.h>
#include <string.h>
""" + _coefficients() + r"""
typedef int (*set_time_fn)(void *, double);
typedef int (*set_states_fn)(void *, const double *, size_t);
typedef int (*get_derivatives_fn)(void *, double *, size_t);
typedef int (*completed2_fn)(void *, int, int *, int *);
typedef int (*completed3_fn)(void *, _Bool, _Bool *, _Bool *);
typedef int (*get_real2_fn)(void *, const unsigned int *, size_t, double *);
typedef int (*get_float3_fn)(void *, const unsigned int *, size_t, double *, size_t);
typedef int (*set_real2_fn)(void *, const unsigned int *, size_t, const double *);
typedef int (*set_float3_fn)(void *, const unsigned int *, size_t, const double *, size_t);

/* One FMU instance of the loop: its functions, its component, its slice of the state vector;
 * get_real / set_real (fmi2GetReal / fmi2SetReal, fmi3GetFloat64 / fmi3SetFloat64) serve the copy
 * schedule of a composed system. */
typedef struct {
    void *set_time, *set_states, *get_derivatives, *completed_step;
    void *component;
    int fmi3;
    size_t offset, n;
    void *get_real, *set_real;
} pysweep_me_unit;

/* One entry of a composed system's copy schedule (kind): read n outputs of a unit into the slots of
 * the buffer (COPY_READ), take outputs that are states of their unit from the state vector
 * (COPY_STATES: x[state[i]], the value GetReal would return), or write the inputs of a unit from the
 * slots (COPY_WRITE), each value as factor * buffer[slot] + offset (SSP's linear transformation);
 * values: n doubles of scratch. */
typedef struct {
    int kind;
    size_t unit, n;
    const unsigned int *vr;
    const size_t *slot, *state;
    const double *factor, *offset;
    double *values;
} pysweep_me_copy;

enum { COPY_READ, COPY_WRITE, COPY_STATES };

/* What the loop integrates: the units, the length of the state vector and the copy schedule (the
 * outputs that feed inputs, in feedthrough order; none for one FMU) with its buffer. */
typedef struct {
    const pysweep_me_unit *units;
    size_t n_units, n;
    const pysweep_me_copy *copies;
    size_t n_copies;
    double *buffer;
} pysweep_me_model;

enum { ME_OK, ME_FMI, ME_TOO_SMALL, ME_H_MIN, ME_MAX_STEPS, ME_NONFINITE, ME_EVENT };
enum { CALL_SET_TIME, CALL_SET_STATES, CALL_GET_DERIVATIVES, CALL_COMPLETED };
enum { CALL_GET_OUTPUTS = 13, CALL_SET_INPUTS = 14 };

/* The run's settings, the step-size memory (h; 0 = none) and the counters (in), and on failure the
 * reason, the FMI status, the call and unit, the time and the step size (out). */
typedef struct {
    double rtol, atol, h_min_relative;
    long max_steps;
    double h;
    long n_rhs, n_steps, n_rejected;
    int reason, status, call, stage;
    size_t unit;
    double t_fail, h_fail;
} pysweep_me_control;

static int fmi_failed(pysweep_me_control *ctl, int status, int call, size_t unit, double t)
{
    ctl->reason = ME_FMI; ctl->status = status; ctl->call = call; ctl->unit = unit; ctl->t_fail = t;
    return -1;
}

/* <model_rhs> (composed_source replaces this part) */
/* The copy schedule of a composed system (pysweep.fmi.composition): outputs read and inputs
 * written in feedthrough order, after every unit has its time and states. (Every array is read
 * through a local pointer: the buffer is written between the reads, and without the locals the
 * compiler reloads every field of the entry after each store; a right-hand side runs it six times.) */
static int copy_schedule(const pysweep_me_model *m, pysweep_me_control *ctl, double t, const double *restrict x)
{
    double *restrict buffer = m->buffer;
    const pysweep_me_copy *c = m->copies, *const end = m->copies + m->n_copies;
    for (; c < end; c++) {
        const size_t n = c->n, *restrict slot = c->slot;
        double *restrict values = c->values;
        const pysweep_me_unit *p;
        size_t i;
        int st;
        if (c->kind == COPY_STATES) {
            const size_t *restrict state = c->state;
            for (i = 0; i < n; i++) buffer[slot[i]] = x[state[i]];
            continue;
        }
        p = m->units + c->unit;
        if (c->kind == COPY_READ) {
            st = p->fmi3 ? ((get_float3_fn)p->get_real)(p->component, c->vr, n, values, n)
                         : ((get_real2_fn)p->get_real)(p->component, c->vr, n, values);
            if (st > 1) return fmi_failed(ctl, st, CALL_GET_OUTPUTS, c->unit, t);
            for (i = 0; i < n; i++) buffer[slot[i]] = values[i];
        } else {
            const double *restrict factor = c->factor, *restrict offset = c->offset;
            for (i = 0; i < n; i++) values[i] = factor[i] * buffer[slot[i]] + offset[i];
            st = p->fmi3 ? ((set_float3_fn)p->set_real)(p->component, c->vr, n, values, n)
                         : ((set_real2_fn)p->set_real)(p->component, c->vr, n, values);
            if (st > 1) return fmi_failed(ctl, st, CALL_SET_INPUTS, c->unit, t);
        }
    }
    return 0;
}

/* dx = f(t, x) of all units: every unit's time and states, the copy schedule (none with one
 * unit), then every unit's derivatives. */
static int model_rhs(const pysweep_me_model *m, pysweep_me_control *ctl, double t, const double *x, double *dx)
{
    const pysweep_me_unit *const first = m->units, *const end = m->units + m->n_units, *p;
    int st;
    for (p = first; p < end; p++) {
        st = ((set_time_fn)p->set_time)(p->component, t);
        if (st > 1) return fmi_failed(ctl, st, CALL_SET_TIME, (size_t)(p - first), t);
        st = ((set_states_fn)p->set_states)(p->component, x + p->offset, p->n);
        if (st > 1) return fmi_failed(ctl, st, CALL_SET_STATES, (size_t)(p - first), t);
    }
    if (m->n_copies && copy_schedule(m, ctl, t, x)) return -1;
    for (p = first; p < end; p++) {
        st = ((get_derivatives_fn)p->get_derivatives)(p->component, dx + p->offset, p->n);
        if (st > 1) return fmi_failed(ctl, st, CALL_GET_DERIVATIVES, (size_t)(p - first), t);
    }
    ctl->n_rhs++;
    return 0;
}

/* </model_rhs> */

static int completed_step(const pysweep_me_model *m, pysweep_me_control *ctl, double t)
{
    size_t u;
    int st, event = 0;
    for (u = 0; u < m->n_units; u++) {
        const pysweep_me_unit *p = m->units + u;
        if (p->fmi3) {
            _Bool enter = 0, terminate = 0;
            st = ((completed3_fn)p->completed_step)(p->component, 1, &enter, &terminate);
            event = enter || terminate;
        } else {
            int enter = 0, terminate = 0;
            st = ((completed2_fn)p->completed_step)(p->component, 1, &enter, &terminate);
            event = enter || terminate;
        }
        if (st > 1) return fmi_failed(ctl, st, CALL_COMPLETED, u, t);
        if (event) { ctl->reason = ME_EVENT; ctl->unit = u; ctl->t_fail = t; return -1; }
    }
    return 0;
}

/* scipy.integrate._ivp.common.norm: the RMS norm */
static double rms(const double *v, size_t n)
{
    double s = 0.0;
    size_t i;
    for (i = 0; i < n; i++) s += v[i] * v[i];
    return sqrt(s) / sqrt((double)n);
}

static int all_finite(const double *v, size_t n)
{
    size_t i;
    for (i = 0; i < n; i++) if (!isfinite(v[i])) return 0;
    return 1;
}

/* scipy's select_initial_step (Hairer, Norsett & Wanner, Sec. II.4) for the 7th-order estimator */
static int initial_step(const pysweep_me_model *m, pysweep_me_control *ctl, double t0, const double *y0,
                        const double *f0, double t_end, double *w, double *h_out)
{
    size_t n = m->n, i;
    double *scale = w, *v = w + n, *f1 = w + 2 * n;
    double interval = fabs(t_end - t0), d0, d1, d2, h0, h1, h;
    for (i = 0; i < n; i++) scale[i] = ctl->atol + fabs(y0[i]) * ctl->rtol;
    for (i = 0; i < n; i++) v[i] = y0[i] / scale[i];
    d0 = rms(v, n);
    for (i = 0; i < n; i++) v[i] = f0[i] / scale[i];
    d1 = rms(v, n);
    h0 = (d0 < 1e-5 || d1 < 1e-5) ? 1e-6 : 0.01 * d0 / d1;
    if (interval < h0) h0 = interval;
    for (i = 0; i < n; i++) v[i] = y0[i] + h0 * f0[i];
    if (model_rhs(m, ctl, t0 + h0, v, f1)) return -1;
    for (i = 0; i < n; i++) v[i] = (f1[i] - f0[i]) / scale[i];
    d2 = rms(v, n) / h0;
    if (d1 <= 1e-15 && d2 <= 1e-15) h1 = (h0 * 1e-3 > 1e-6) ? h0 * 1e-3 : 1e-6;
    else h1 = pow(0.01 / (d2 > d1 ? d2 : d1), 1.0 / 8.0);
    h = 100 * h0;
    if (h1 < h) h = h1;
    if (interval < h) h = interval;
    *h_out = h;
    return 0;
}

/* scipy's rk_step: stages K[1..11] from K[0] = f(t, y), y_new, K[12] = f(t + h, y_new) */
static int rk_step(const pysweep_me_model *m, pysweep_me_control *ctl, double t, const double *y, double h,
                   double *K, double *y_new, double *tmp)
{
    size_t n = m->n, i, j, s;
    for (s = 1; s < N_STAGES; s++) {
        for (i = 0; i < n; i++) {
            double dy = 0.0;
            for (j = 0; j < s; j++) dy += K[j * n + i] * A[s * N_EXT + j];
            tmp[i] = y[i] + dy * h;
        }
        if (model_rhs(m, ctl, t + C[s] * h, tmp, K + s * n)) return -1;
    }
    for (i = 0; i < n; i++) {
        double dy = 0.0;
        for (j = 0; j < N_STAGES; j++) dy += K[j * n + i] * B[j];
        y_new[i] = y[i] + h * dy;
    }
    return model_rhs(m, ctl, t + h, y_new, K + N_STAGES * n);
}

/* DOP853._estimate_error_norm */
static double error_norm(const double *K, size_t n, double h, const double *y, const double *y_new,
                         double rtol, double atol)
{
    double s5 = 0.0, s3 = 0.0, n5, n3;
    size_t i, j;
    for (i = 0; i < n; i++) {
        double a = fabs(y[i]), b = fabs(y_new[i]);
        double scale = atol + (isnan(a) || isnan(b) ? NAN : (a > b ? a : b)) * rtol;
        double e5 = 0.0, e3 = 0.0;
        for (j = 0; j <= N_STAGES; j++) {
            e5 += K[j * n + i] * E5[j];
            e3 += K[j * n + i] * E3[j];
        }
        e5 /= scale;
        e3 /= scale;
        s5 += e5 * e5;
        s3 += e3 * e3;
    }
    n5 = sqrt(s5); n5 *= n5;
    n3 = sqrt(s3); n3 *= n3;
    if (n5 == 0.0 && n3 == 0.0) return 0.0;
    return fabs(h) * n5 / sqrt((n5 + 0.01 * n3) * (double)n);
}

/* Workspace of one advance: K (N_EXT rows), y, y_new, tmp, 3 more for the initial step */
#define WORK_ROWS (N_EXT + 6)

/* MEIntegrator.advance: from (t, x) to t_end > t. f: f(t, x) if have_f, else computed. On success x
 * holds x(t_end), ctl->h the step-size memory and ctl->n_steps counts the steps; on failure
 * returns -1 with ctl's failure fields set and x unchanged. */
static int advance(const pysweep_me_model *m, pysweep_me_control *ctl, double *x, double t, double t_end,
                   const double *f, int have_f, double *w)
{
    size_t n = m->n;
    double *K = w, *y = w + N_EXT * n, *y_new = y + n, *tmp = y_new + n, *extra = tmp + n;
    double h_abs, h = 0.0, t_new, min_step, err, factor, h_keep = 0.0;
    double h_min = ctl->h_min_relative * (t_end - t);
    long steps = 0;
    int rejected;
    memcpy(y, x, n * sizeof(double));
    if (have_f) memcpy(K, f, n * sizeof(double));
    else if (model_rhs(m, ctl, t, y, K)) return -1;
    if (ctl->h > 0.0) h_abs = (t_end - t < ctl->h) ? t_end - t : ctl->h;
    else if (initial_step(m, ctl, t, y, K, t_end, extra, &h_abs)) return -1;
    for (;;) {  /* one accepted step (RungeKutta._step_impl) */
        min_step = 10 * fabs(nextafter(t, INFINITY) - t);
        if (h_abs < min_step) h_abs = min_step;
        rejected = 0;
        for (;;) {
            if (h_abs < min_step) { ctl->reason = ME_TOO_SMALL; ctl->t_fail = t; return -1; }
            t_new = t + h_abs;
            if (t_new - t_end > 0) t_new = t_end;
            h = t_new - t;
            h_abs = fabs(h);
            if (rk_step(m, ctl, t, y, h, K, y_new, tmp)) return -1;
            err = error_norm(K, n, h, y, y_new, ctl->rtol, ctl->atol);
            if (err < 1) {
                if (err == 0) factor = 10.0;
                else {
                    factor = 0.9 * pow(err, -1.0 / 8.0);
                    if (factor > 10.0) factor = 10.0;
                }
                if (rejected && factor > 1.0) factor = 1.0;
                h_abs *= factor;
                break;
            }
            factor = 0.9 * pow(err, -1.0 / 8.0);
            h_abs *= (factor > 0.2) ? factor : 0.2;  /* a NaN factor gives 0.2, as Python's max */
            rejected = 1;
            ctl->n_rejected++;
        }
        t = t_new;
        memcpy(y, y_new, n * sizeof(double));
        memcpy(K, K + N_STAGES * n, n * sizeof(double));
        steps++;
        ctl->n_steps++;
        if (!all_finite(y, n)) { ctl->reason = ME_NONFINITE; ctl->t_fail = t; return -1; }
        if (t - t_end < 0 && fabs(h) < h_min) {
            ctl->reason = ME_H_MIN; ctl->t_fail = t; ctl->h_fail = fabs(h); return -1;
        }
        if (steps > ctl->max_steps) { ctl->reason = ME_MAX_STEPS; ctl->t_fail = t; return -1; }
        if (steps == 1 || t < t_end) h_keep = fabs(h);
        if (t - t_end >= 0) break;
    }
    if (completed_step(m, ctl, t_end)) return -1;
    memcpy(x, y, n * sizeof(double));
    ctl->h = h_keep;
    return 0;
}

/* FMUSystem.advance on model exchange: x(t_end) from (t, x). Returns 0 or -1 (ctl says why). */
int pysweep_me_advance(const pysweep_me_model *m, pysweep_me_control *ctl, double *x, double t, double t_end,
                       double *w)
{
    ctl->reason = ME_OK;
    ctl->stage = 0;
    if (!(t_end > t)) return 0;
    return advance(m, ctl, x, t, t_end, NULL, 0, w);
}

/* FMUSystem.record on model exchange: for k = 0 .. n_times-1 advance from (t, x) to
 * t + (times[k] - t) (FMUSystem.advance's end point), set t = times[k] and write [x, f(t, x)] in
 * the caller's state order (perm) into out + k * stride; f(t_k, x_k) is also the first stage of the
 * next advance. x: in the state at t, out the state at the last point completed; *done: the points
 * completed. On failure returns -1 with ctl->stage 0 (in an advance: x, t at point *done - 1) or 1
 * (in the derivative at point *done, after its advance: x at that point). */
int pysweep_me_record(const pysweep_me_model *m, pysweep_me_control *ctl, double *x, double t,
                      const double *times, size_t n_times, const size_t *perm, double *out, size_t stride,
                      double *w, size_t *done)
{
    size_t n = m->n, k, j;
    double *f = w + WORK_ROWS * n;
    ctl->reason = ME_OK;
    *done = 0;
    ctl->stage = 0;
    if (n_times == 0) return 0;
    if (model_rhs(m, ctl, t, x, f)) return -1;
    for (k = 0; k < n_times; k++) {
        double t_end = t + (times[k] - t);
        ctl->stage = 0;
        if (t_end > t && advance(m, ctl, x, t, t_end, f, 1, w)) return -1;
        t = times[k];
        ctl->stage = 1;
        if (model_rhs(m, ctl, t, x, f)) return -1;
        for (j = 0; j < n; j++) {
            out[k * stride + j] = x[perm[j]];
            out[k * stride + n + j] = f[perm[j]];
        }
        *done = k + 1;
    }
    ctl->stage = 0;
    return 0;
}

/* f(t, x) of all units once (single evaluations: a state's derivative, an output read). */
int pysweep_me_rhs(const pysweep_me_model *m, pysweep_me_control *ctl, double t, const double *x, double *dx)
{
    ctl->reason = ME_OK;
    return model_rhs(m, ctl, t, x, dx);
}

/* The 7th-order dense output of the last accepted step of a (t_old, y_old, h) with stages K (the
 * first 13 rows as rk_step leaves them: K[0] = f_old, K[12] = f(t_old + h, y_new)): the 3 extra
 * stages, then y(t) at the n_t times (DOP853._dense_output_impl and Dop853DenseOutput). */
int pysweep_me_dense(const pysweep_me_model *m, pysweep_me_control *ctl, double t_old, const double *y_old,
                     const double *y_new, double h, double *K, const double *t, size_t n_t, double *out,
                     double *F, double *tmp)
{
    size_t n = m->n, i, j, s, k, p;
    for (s = N_STAGES + 1; s < N_EXT; s++) {
        for (i = 0; i < n; i++) {
            double dy = 0.0;
            for (j = 0; j < s; j++) dy += K[j * n + i] * A[s * N_EXT + j];
            tmp[i] = y_old[i] + dy * h;
        }
        if (model_rhs(m, ctl, t_old + C[s] * h, tmp, K + s * n)) return -1;
    }
    for (i = 0; i < n; i++) {
        double dy = y_new[i] - y_old[i];
        F[i] = dy;
        F[n + i] = h * K[i] - dy;
        F[2 * n + i] = 2 * dy - h * (K[N_STAGES * n + i] + K[i]);
        for (p = 3; p < N_INTERP; p++) {
            double d = 0.0;
            for (j = 0; j < N_EXT; j++) d += D[(p - 3) * N_EXT + j] * K[j * n + i];
            F[p * n + i] = h * d;
        }
    }
    for (k = 0; k < n_t; k++) {
        double x = (t[k] - t_old) / h;
        for (i = 0; i < n; i++) {
            double y = 0.0;
            for (p = 0; p < N_INTERP; p++) {
                y += F[(N_INTERP - 1 - p) * n + i];
                y *= (p % 2 == 0) ? x : 1 - x;
            }
            out[k * n + i] = y + y_old[i];
        }
    }
    return 0;
}

typedef int (*dd2_fn)(void *, const unsigned int *, size_t, const unsigned int *, size_t, const double *, double *);
typedef int (*dd3_fn)(void *, const unsigned int *, size_t, const unsigned int *, size_t, const double *, size_t,
                      double *, size_t);
typedef int (*comp_fn)(void *);
typedef int (*setup2_fn)(void *, int, double, double, int, double);
typedef int (*enter_init3_fn)(void *, _Bool, double, double, _Bool, double);
typedef struct { int needed, terminate, nominals_changed, values_changed, next_defined; double next_time; } event_info2;
typedef int (*new_discrete2_fn)(void *, event_info2 *);
typedef int (*update_discrete3_fn)(void *, _Bool *, _Bool *, _Bool *, _Bool *, _Bool *, double *);

/* MEDerivatives.initialize of one unit in C (FMI 2.0: fn = Reset, SetupExperiment, SetReal,
 * EnterInitializationMode, ExitInitializationMode, NewDiscreteStates, EnterContinuousTimeMode; FMI 3.0:
 * Reset, -, SetFloat64, EnterInitializationMode, ExitInitializationMode, UpdateDiscreteStates,
 * EnterContinuousTimeMode): reset unless fresh, the values set before initialisation at t = 0 without a
 * tolerance, the event iteration, continuous-time mode. Returns 0, or -1 with ctl->call 5 + the index of
 * the failing call (status), or 12 when the FMU announces a time event or asks to terminate. */
static int reinitialize(const pysweep_me_model *m, size_t unit, pysweep_me_control *ctl, void *const *fn, int fresh,
                        const unsigned int *vr, const double *values, size_t n_vr)
{
    const pysweep_me_unit *u = m->units + unit;
    void *c = u->component;
    int st, i;
    if (!fresh && (st = ((comp_fn)fn[0])(c)) > 1) return fmi_failed(ctl, st, 5, unit, 0.0);
    if (u->fmi3) {
        if (n_vr && (st = ((set_float3_fn)fn[2])(c, vr, n_vr, values, n_vr)) > 1) return fmi_failed(ctl, st, 7, unit, 0.0);
        if ((st = ((enter_init3_fn)fn[3])(c, 0, 0.0, 0.0, 0, 0.0)) > 1) return fmi_failed(ctl, st, 8, unit, 0.0);
    } else {
        if ((st = ((setup2_fn)fn[1])(c, 0, 0.0, 0.0, 0, 0.0)) > 1) return fmi_failed(ctl, st, 6, unit, 0.0);
        if (n_vr && (st = ((set_real2_fn)fn[2])(c, vr, n_vr, values)) > 1) return fmi_failed(ctl, st, 7, unit, 0.0);
        if ((st = ((comp_fn)fn[3])(c)) > 1) return fmi_failed(ctl, st, 8, unit, 0.0);
    }
    if ((st = ((comp_fn)fn[4])(c)) > 1) return fmi_failed(ctl, st, 9, unit, 0.0);
    for (i = 0; i < 1000; i++) {
        int needed, stop;
        if (u->fmi3) {
            _Bool b[5] = {0, 0, 0, 0, 0};
            double next = 0.0;
            st = ((update_discrete3_fn)fn[5])(c, b, b + 1, b + 2, b + 3, b + 4, &next);
            needed = b[0];
            stop = b[1] || b[4];
        } else {
            event_info2 info = {0, 0, 0, 0, 0, 0.0};
            st = ((new_discrete2_fn)fn[5])(c, &info);
            needed = info.needed;
            stop = info.terminate || info.next_defined;
        }
        if (st > 1) return fmi_failed(ctl, st, 10, unit, 0.0);
        if (stop) return fmi_failed(ctl, 3, 12, unit, 0.0);
        if (!needed) break;
    }
    if (i == 1000) return fmi_failed(ctl, 3, 12, unit, 0.0);
    if ((st = ((comp_fn)fn[6])(c)) > 1) return fmi_failed(ctl, st, 11, unit, 0.0);
    return 0;
}

/* The right-hand side at n_points points (t[k], x + k n) into f + k n, the parameters of point k being
 * values + k n_vr (value references vr; unit u owns n_vr_unit[u] of them, one after another), and for
 * jac 1 or 2 its Jacobian (row-major, J + k n n): jac 1 by the FMU's directional derivatives (one unit
 * only; dd; the derivatives' value references unknowns, the states' knowns; column j = d f / d x_j after
 * f at the point), jac 2 by central differences of relative step fd_step, h_j = fd_step max(1, |x_j|)
 * (FMUModelFunctions._jac_point's arithmetic), through the copy schedule for a composed system. Unit u
 * (its 7 initialisation functions init_fn + 7 u) is re-initialised (reinitialize) at every point whose
 * values of that unit differ from the point before, and at the first unless same_first (it holds them
 * already); fresh[u]: instantiated and not yet initialised (cleared here). work: 3 n doubles. On failure
 * returns -1 with *done the points completed (ctl->call: 0-2 the derivatives, 4 GetDirectionalDerivative,
 * 5-12 reinitialize, 13-14 the copy schedule; ctl->unit the unit). */
int pysweep_me_points_units(const pysweep_me_model *m, pysweep_me_control *ctl, void *const *init_fn, int *fresh,
                            int same_first, const unsigned int *vr, const size_t *n_vr_unit, size_t n_vr,
                            const double *values, size_t n_points, const double *t, const double *x, double *f,
                            double *J, int jac, void *dd, const unsigned int *unknowns, const unsigned int *knowns,
                            double fd_step, double *work, size_t *done)
{
    size_t n = m->n, k, i, j, v, off;
    const pysweep_me_unit *u = m->units;
    double *xp = work, *fp = work + n, *fm = work + 2 * n, one = 1.0;
    int st;
    ctl->reason = ME_OK;
    ctl->n_steps = 0;  /* here: the re-initialisations */
    for (k = 0; k < n_points; k++) {
        const double *xk = x + k * n, *pk = values + k * n_vr;
        double *Jk = J + k * n * n;
        *done = k;
        for (v = 0, off = 0; v < m->n_units; off += n_vr_unit[v], v++) {
            const double *q = pk + off;
            if (k ? memcmp(q, q - n_vr, n_vr_unit[v] * sizeof(double)) != 0 : !same_first) {
                if (reinitialize(m, v, ctl, init_fn + 7 * v, fresh[v], vr + off, q, n_vr_unit[v])) return -1;
                fresh[v] = 0;
                ctl->n_steps++;
            }
        }
        if (model_rhs(m, ctl, t[k], xk, f + k * n)) return -1;
        if (jac == 1) {
            for (j = 0; j < n; j++) {
                st = u->fmi3 ? ((dd3_fn)dd)(u->component, unknowns, n, knowns + j, 1, &one, 1, fp, n)
                             : ((dd2_fn)dd)(u->component, unknowns, n, knowns + j, 1, &one, fp);
                if (st > 1) return fmi_failed(ctl, st, 4, 0, t[k]);
                for (i = 0; i < n; i++) Jk[i * n + j] = fp[i];
            }
        } else if (jac == 2) {
            for (j = 0; j < n; j++) {
                double h = fd_step * (fabs(xk[j]) > 1.0 ? fabs(xk[j]) : 1.0);
                memcpy(xp, xk, n * sizeof(double));
                xp[j] += h;
                if (model_rhs(m, ctl, t[k], xp, fp)) return -1;
                xp[j] = xk[j] - h;
                if (model_rhs(m, ctl, t[k], xp, fm)) return -1;
                for (i = 0; i < n; i++) Jk[i * n + j] = (fp[i] - fm[i]) / (2 * h);
            }
        }
    }
    *done = n_points;
    return 0;
}

/* pysweep_me_points_units for one unit (its values n_vr, fresh the flag itself). */
int pysweep_me_points(const pysweep_me_model *m, pysweep_me_control *ctl, void *const *init_fn, int fresh,
                      int same_first, const unsigned int *vr, size_t n_vr, const double *values, size_t n_points,
                      const double *t, const double *x, double *f, double *J, int jac, void *dd,
                      const unsigned int *unknowns, const unsigned int *knowns, double fd_step, double *work,
                      size_t *done)
{
    return pysweep_me_points_units(m, ctl, init_fn, &fresh, same_first, vr, &n_vr, n_vr, values, n_points, t, x, f,
                                   J, jac, dd, unknowns, knowns, fd_step, work, done);
}

/* One step of size h from (t, y) with f = f(t, y) in K[0], for tests of the dense output:
 * y_new and the stages in K. */
int pysweep_me_step(const pysweep_me_model *m, pysweep_me_control *ctl, double t, const double *y, double h,
                    double *K, double *y_new, double *tmp)
{
    if (model_rhs(m, ctl, t, y, K)) return -1;
    return rk_step(m, ctl, t, y, h, K, y_new, tmp);
}
"""
FLAGS = ["-std=c99", "-O2", "-fPIC", "-shared", "-Wall", "-Wextra", "-Werror"]
WORK_ROWS = DOP853.n_stages + 1 + len(DOP853.C_EXTRA) + 6

ME_OK, ME_FMI, ME_TOO_SMALL, ME_H_MIN, ME_MAX_STEPS, ME_NONFINITE, ME_EVENT = range(7)
_CALLS = ("SetTime", "SetContinuousStates", "GetDerivatives", "CompletedIntegratorStep", "GetDirectionalDerivative",
          "Reset", "SetupExperiment", "SetReal", "EnterInitializationMode", "ExitInitializationMode",
          "NewDiscreteStates", "EnterContinuousTimeMode", "initialisation", "GetReal", "SetReal")
_TOO_SMALL = "Required step size is less than spacing between numbers."  # scipy's OdeSolver message


class Unit(ctypes.Structure):
    _fields_ = [("set_time", ctypes.c_void_p), ("set_states", ctypes.c_void_p),
                ("get_derivatives", ctypes.c_void_p), ("completed_step", ctypes.c_void_p),
                ("component", ctypes.c_void_p), ("fmi3", ctypes.c_int), ("offset", ctypes.c_size_t),
                ("n", ctypes.c_size_t), ("get_real", ctypes.c_void_p), ("set_real", ctypes.c_void_p)]


class Copy(ctypes.Structure):
    """One entry of the copy schedule (``pysweep_me_copy``; made by ``pysweep.fmi.composition``)."""

    _fields_ = [("kind", ctypes.c_int), ("unit", ctypes.c_size_t), ("n", ctypes.c_size_t),
                ("vr", ctypes.c_void_p), ("slot", ctypes.c_void_p), ("state", ctypes.c_void_p),
                ("factor", ctypes.c_void_p), ("offset", ctypes.c_void_p), ("values", ctypes.c_void_p)]


class Model(ctypes.Structure):
    _fields_ = [("units", ctypes.POINTER(Unit)), ("n_units", ctypes.c_size_t), ("n", ctypes.c_size_t),
                ("copies", ctypes.POINTER(Copy)), ("n_copies", ctypes.c_size_t), ("buffer", ctypes.c_void_p)]


class Control(ctypes.Structure):
    _fields_ = [("rtol", ctypes.c_double), ("atol", ctypes.c_double), ("h_min_relative", ctypes.c_double),
                ("max_steps", ctypes.c_long), ("h", ctypes.c_double), ("n_rhs", ctypes.c_long),
                ("n_steps", ctypes.c_long), ("n_rejected", ctypes.c_long), ("reason", ctypes.c_int),
                ("status", ctypes.c_int), ("call", ctypes.c_int), ("stage", ctypes.c_int),
                ("unit", ctypes.c_size_t), ("t_fail", ctypes.c_double), ("h_fail", ctypes.c_double)]


# the kinds of a copy entry: the C enum's values (pysweep.fmi.composition's READ, WRITE, STATES)
COPY_READ, COPY_WRITE, COPY_STATES = 0, 1, 2
_RHS_BEGIN, _RHS_END = "/* <model_rhs> (composed_source replaces this part) */\n", "/* </model_rhs> */\n"


def _call(pointer: str, k: int, field: str, prefix: str | None, function: str) -> str:
    """A unit's FMI call: through its function pointer, or (``prefix``) direct to the prefixed
    function of a fused library (``pysweep.fmi.fused``)."""
    return f"{prefix}{function}(" if prefix is not None else f"(({pointer})u[{k}].{field})("


def _unit_calls(k: int, offset: int, n: int, prefix: str | None = None) -> tuple[str, str]:
    settime = _call("set_time_fn", k, "set_time", prefix, "fmi2SetTime")
    setx = _call("set_states_fn", k, "set_states", prefix, "fmi2SetContinuousStates")
    getdx = _call("get_derivatives_fn", k, "get_derivatives", prefix, "fmi2GetDerivatives")
    set_part = (f"    st = {settime}u[{k}].component, t);\n"
                f"    if (st > 1) return fmi_failed(ctl, st, CALL_SET_TIME, {k}, t);\n"
                f"    st = {setx}u[{k}].component, x + {offset}, {n});\n"
                f"    if (st > 1) return fmi_failed(ctl, st, CALL_SET_STATES, {k}, t);\n")
    get_part = (f"    st = {getdx}u[{k}].component, dx + {offset}, {n});\n"
                f"    if (st > 1) return fmi_failed(ctl, st, CALL_GET_DERIVATIVES, {k}, t);\n")
    return set_part, get_part


def _copy_calls(k: int, op, fmi3: bool, prefixes=None) -> str | None:
    """The C of copy entry k (a ``pysweep.fmi.composition.CopyOp``): the generic loop's reads,
    writes and arithmetic with the entry's numbers as constants; None if one is not finite."""
    m = len(op.vr)
    if op.kind == COPY_STATES:
        return "".join(f"    b[{s}] = x[{i}];\n" for s, i in zip(op.slots, op.states))
    vr = f"    {{ static const unsigned int vr{k}[{m}] = {{{', '.join(f'{int(v)}u' for v in op.vr)}}};\n"
    extra = f", {m}" if fmi3 else ""
    if op.kind == COPY_READ:
        fn, call = ("get_float3_fn" if fmi3 else "get_real2_fn"), "CALL_GET_OUTPUTS"
        before, after = "", "".join(f"      b[{s}] = v[{i}];\n" for i, s in enumerate(op.slots))
        target, function = "get_real", "fmi2GetReal"
    else:
        factor, offset = op.factor or [1.0] * m, op.offset or [0.0] * m
        if not all(np.isfinite(list(factor) + list(offset))):
            return None
        fn, call, target = ("set_float3_fn" if fmi3 else "set_real2_fn"), "CALL_SET_INPUTS", "set_real"
        function = "fmi2SetReal"
        before = "".join(f"      v[{i}] = {float(f)!r} * b[{s}] + {float(o)!r};\n"
                         for i, (s, f, o) in enumerate(zip(op.slots, factor, offset)))
        after = ""
    fmi = _call(fn, op.unit, target, None if prefixes is None else prefixes[op.unit], function)
    return (vr + before + f"      st = {fmi}u[{op.unit}].component, vr{k}, {m}, v{extra});\n"
            f"      if (st > 1) return fmi_failed(ctl, st, {call}, {op.unit}, t);\n" + after + "    }\n")


def composed_source(units, ops, prefixes=None) -> str | None:
    """The loop's C source with ``model_rhs`` written out for one composed system: its units
    (``pysweep_me_unit``: offset, n, fmi3 fixed) and copy schedule (``CopyOp`` entries) as straight
    code with their numbers as constants, the FMI calls, their order and the arithmetic those of
    the generic ``model_rhs`` / ``copy_schedule`` (so the results are the same bit for bit, the
    cost of interpreting the schedule gone: ~260 of ~1970 instructions per right-hand side of
    the machine + hand-arm + absorber system, ``benchmarks/bench_composed_instructions.py``).
    Only numbers from the composition are written into the source. None if a transformation's
    factor or offset is not finite (the generic loop then runs).

    ``prefixes``: the units' ``FMI2_FUNCTION_PREFIX`` in a fused library (``pysweep.fmi.fused``,
    FMI 2.0 units only): the FMI calls of ``model_rhs`` are then direct calls of the prefixed
    functions, declared here, and ``model_rhs`` is marked ``flatten`` so that the compiler inlines
    them (the same calls in the same order; every check of the glue stays)."""
    n_slots = 1 + max((s for op in ops for s in op.slots), default=0)
    n_values = max((len(op.vr) for op in ops), default=1)
    body = [_declarations(prefixes) if prefixes is not None else "",
            "__attribute__((flatten)) " if prefixes is not None else "",
            "static int model_rhs(const pysweep_me_model *m, pysweep_me_control *ctl, double t, const double *x, "
            "double *dx)\n{\n    const pysweep_me_unit *const u = m->units;\n",
            f"    double b[{n_slots}], v[{n_values}];\n    int st;\n    (void)b; (void)v;\n"]
    calls = [_unit_calls(k, int(u.offset), int(u.n), None if prefixes is None else prefixes[k])
             for k, u in enumerate(units)]
    body += [c[0] for c in calls]
    for k, op in enumerate(ops):
        code = _copy_calls(k, op, bool(units[op.unit].fmi3), prefixes)
        if code is None:
            return None
        body.append(code)
    body += [c[1] for c in calls]
    body.append("    ctl->n_rhs++;\n    return 0;\n}\n\n")
    a, b = SOURCE.index(_RHS_BEGIN), SOURCE.index(_RHS_END) + len(_RHS_END)
    return SOURCE[:a] + "".join(body) + SOURCE[b:]


def _declarations(prefixes) -> str:
    """The prefixed FMI 2.0 functions ``model_rhs`` calls, declared with the standard's types
    (``fmi2FunctionTypes.h``)."""
    names = ("SetTime", "SetContinuousStates", "GetDerivatives", "GetReal", "SetReal")
    return '#include "fmi2FunctionTypes.h"\n' + "".join(f"fmi2{n}TYPE {p}fmi2{n};\n" for p in prefixes for n in names)


_lock = threading.Lock()
_loaded: dict[str, object] = {}


def _build(source: str = SOURCE, prefix: str = "fmi-me"):
    try:
        lib = compiled_library(source, [FLAGS], prefix=prefix, what="the compiled Model Exchange loop").library
    except PysweepError:  # no C compiler, or it does not build or load: the reference path
        return None
    return loop_functions(lib)


def loop_functions(lib) -> dict:
    """The loop's entry points in a loaded library (``ctypes.CDLL``), with their signatures."""
    vp, sz, dbl = ctypes.c_void_p, ctypes.c_size_t, ctypes.c_double
    pm, pc = ctypes.POINTER(Model), ctypes.POINTER(Control)
    signatures = {"pysweep_me_advance": [pm, pc, vp, dbl, dbl, vp], "pysweep_me_rhs": [pm, pc, dbl, vp, vp],
                  "pysweep_me_record": [pm, pc, vp, dbl, vp, sz, vp, vp, sz, vp, ctypes.POINTER(sz)],
                  "pysweep_me_dense": [pm, pc, dbl, vp, vp, dbl, vp, vp, sz, vp, vp, vp],
                  "pysweep_me_step": [pm, pc, dbl, vp, dbl, vp, vp, vp],
                  "pysweep_me_points": [pm, pc, vp, ctypes.c_int, ctypes.c_int, vp, sz, vp, sz, vp, vp, vp, vp,
                                        ctypes.c_int, vp, vp, vp, dbl, vp, ctypes.POINTER(sz)],
                  "pysweep_me_points_units": [pm, pc, vp, vp, ctypes.c_int, vp, vp, sz, vp, sz, vp, vp, vp, vp,
                                              ctypes.c_int, vp, vp, vp, dbl, vp, ctypes.POINTER(sz)]}
    out = {}
    for name, args in signatures.items():
        fn = getattr(lib, name)
        fn.restype, fn.argtypes = ctypes.c_int, args
        fn._keep = lib  # the library stays loaded while a function is referenced
        out[name[len("pysweep_me_"):]] = fn
    return out


def me_loop() -> dict | None:
    """The compiled functions (``advance``, ``record``, ``rhs``, ``dense``, ``step``, ``points``,
    ``points_units``), or None (no compiler,
    or ``PYSWEEP_NO_NATIVE`` set: the reference path)."""
    if os.environ.get("PYSWEEP_NO_NATIVE"):
        return None
    key = str(default_cache_dir())
    with _lock:
        if key not in _loaded:
            _loaded[key] = _build()
        return _loaded[key]


def composed_loop(units, ops) -> dict | None:
    """The compiled functions of ``composed_source(units, ops)`` (as ``me_loop``), or None
    (``PYSWEEP_NO_NATIVE``, no compiler, or no such source: the caller keeps the generic loop)."""
    if os.environ.get("PYSWEEP_NO_NATIVE"):
        return None
    source = composed_source(units, ops)
    if source is None:
        return None
    key = f"{default_cache_dir()}:{hashlib.sha256(source.encode()).hexdigest()}"
    with _lock:
        if key not in _loaded:
            _loaded[key] = _build(source, "fmi-me-composed")
        return _loaded[key]


def native_me_available() -> bool:
    return me_loop() is not None


def fmu_unit(instance, offset: int = 0) -> Unit:
    """The loop's unit of one Model Exchange instance (``pysweep.fmi.instance``): its own function
    pointers, as the reference path calls them."""
    settime, setx, getdx = instance.raw_me
    fmi3 = instance.fmi_version.startswith("3")
    dll = instance._fmu.dll
    names = (("fmi3CompletedIntegratorStep", "fmi3GetFloat64", "fmi3SetFloat64") if fmi3 else
             ("fmi2CompletedIntegratorStep", "fmi2GetReal", "fmi2SetReal"))
    found = [getattr(dll, name, None) for name in names]
    missing = next((name for name, fn in zip(names, found) if fn is None), None)
    if missing is not None:
        raise PysweepError(f"the FMU does not export {missing}", fix="the reference path runs")
    completed, get_real, set_real = (ctypes.cast(fn, ctypes.c_void_p).value for fn in found)
    return Unit(address(settime), address(setx), address(getdx), completed, instance.c, 1 if fmi3 else 0, offset,
                instance.n_states, get_real, set_real)


class NativeMEIntegrator:
    """NativeMEIntegrator(instance, tolerance, loop=None, *, instances=None, schedule=None):
    ``MEIntegrator``'s interface (``rhs``, ``advance``, ``restart``, ``h``, ``n_rhs``) and ``record``,
    with the integration in C (module docstring). ``instances``: several Model Exchange instances
    integrated as one system, their states one after another in the state vector (the units of
    the C loop); ``schedule``: the output→input copies between them in feedthrough order (a
    composed system's ``pysweep.fmi.composition.CopySchedule``), run inside every right-hand side;
    ``schedule_compiled``: ``loop`` has its right-hand side written out for that schedule already."""

    name = "pysweep DOP853 (compiled, scipy's algorithm), rtol = atol = tolerance"

    def __init__(self, instance, tolerance: float, loop: dict | None = None, *, instances=None, schedule=None,
                 schedule_compiled: bool = False):
        self.loop = loop or me_loop()
        if self.loop is None:
            raise PysweepError("the compiled Model Exchange loop is not available",
                               fix="use pysweep.fmi.integrate.MEIntegrator")
        self.instances = list(instances or [instance])
        self.instance, self.tolerance = self.instances[0], float(tolerance)
        offsets = np.cumsum([0] + [i.n_states for i in self.instances])
        self.n = n = int(offsets[-1])
        self._units = (Unit * len(self.instances))(*(fmu_unit(i, int(o)) for i, o in zip(self.instances, offsets)))
        self._model = Model(self._units, len(self.instances), n)
        self.schedule = schedule  # a composed system's copy schedule (pysweep.fmi.composition.CopySchedule)
        if schedule is not None:
            schedule.attach(self._model)
            # the right-hand side written out for this schedule (the generic loop if not available),
            # unless ``loop`` already is (schedule_compiled: a fused library's, pysweep.fmi.fused)
            if not schedule_compiled:
                self.loop = composed_loop(self._units, schedule.ops) or self.loop
        self._ctl = Control(rtol=self.tolerance, atol=self.tolerance, h_min_relative=H_MIN_RELATIVE,
                            max_steps=MAX_STEPS)
        self._work = np.zeros((WORK_ROWS + 1) * max(n, 1))
        self._x = np.zeros(n)
        self._done = ctypes.c_size_t(0)
        self.h = None

    @property
    def n_rhs(self) -> int:
        return self._ctl.n_rhs

    def restart(self) -> None:
        self.h = None

    def rhs(self, t: float, x) -> np.ndarray:
        """f(t, x) once (a new array), by the same C calls."""
        self._x[:] = x
        dx = np.empty(self.n)
        if self.loop["rhs"](ctypes.byref(self._model), ctypes.byref(self._ctl), float(t), self._x.ctypes.data,
                            dx.ctypes.data):
            raise self._error(t)
        return dx

    def _error(self, t_start: float) -> FMICallError:
        """The reference path's error for the failure ``_ctl`` reports."""
        c = self._ctl
        if c.reason == ME_FMI:
            return self.instances[c.unit].error(_CALLS[c.call], c.status, f"t = {c.t_fail:.17g}")
        if c.reason == ME_EVENT:
            return FMICallError("CompletedIntegratorStep", 3, "the FMU asks for event mode or termination; "
                                "pysweep's Model Exchange driver handles no events")
        msg = {ME_TOO_SMALL: _TOO_SMALL, ME_NONFINITE: "non-finite state",
               ME_H_MIN: f"step size {c.h_fail:.3g} below {H_MIN_RELATIVE:g} of the interval",
               ME_MAX_STEPS: f"maximum number of steps ({MAX_STEPS}) exceeded"}.get(c.reason, "step failed")
        return FMICallError("DOP853", 2, f"pysweep's DOP853 on the FMU's derivatives failed at "
                            f"t = {c.t_fail:.17g}: {msg}")

    def _load(self, x) -> None:
        self._x[:] = x
        self._ctl.h = 0.0 if self.h is None else self.h

    def advance(self, x, t: float, t_end: float) -> np.ndarray:
        """x(t_end) from (t, x), a new array (raises FMICallError as the reference path)."""
        if not t_end > t:
            return np.array(x, dtype=float)
        self._load(x)
        if self.loop["advance"](ctypes.byref(self._model), ctypes.byref(self._ctl), self._x.ctypes.data,
                                float(t), float(t_end), self._work.ctypes.data):
            raise self._error(t)
        self.h = self._ctl.h or None
        return self._x.copy()

    def record(self, x, t: float, times: np.ndarray, perm: np.ndarray, out: np.ndarray):
        """Advance through ``times`` (increasing, > t) writing ``[x, f]`` in state order (``perm``:
        state k is FMU state perm[k]) into ``out`` (C-contiguous, (len(times), 2N)). Returns
        ``(x, done, error)``: the state at the last point completed, how many were, and None or
        ``(FMICallError, in_derivative)`` (False: it failed in the advance to point ``done``; True:
        in the derivative at point ``done``, reached)."""
        tarr = np.ascontiguousarray(times, dtype=np.float64)
        p = np.ascontiguousarray(perm, dtype=np.uintp)
        self._load(x)
        st = self.loop["record"](ctypes.byref(self._model), ctypes.byref(self._ctl), self._x.ctypes.data, float(t),
                                 tarr.ctypes.data, len(tarr), p.ctypes.data, out.ctypes.data, out.strides[0] // 8,
                                 self._work.ctypes.data, ctypes.byref(self._done))
        done = int(self._done.value)
        self.h = self._ctl.h or None  # written by every advance completed (0: none yet, no memory)
        error = None if st == 0 else (self._error(t), self._ctl.stage == 1)
        return self._x.copy(), done, error

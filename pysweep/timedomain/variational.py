"""Lyapunov exponents from the variational equations, compiled from the model: the fast path of
the charts' and sweeps' spectra (``lyapunov_method="variational"``).

Method (Benettin et al. 1980; Shimada & Nagashima 1979): integrate the state with k tangent
vectors, y = [x; V], V of shape (N, k),

    x' = f(t, x, p),      V' = ∂f/∂x(t, x, p) · V,

over intervals dt (one forcing period); at the end of each, factor V = Q R (modified Gram–Schmidt
with one re-orthogonalisation), restart from V = Q and accumulate λ_i ≈ Σ ln R_ii / (n·dt). The
spectrum, its spread, block estimates and class are computed from the ln R_ii by the same code as
the twin runs' (``pysweep.timedomain.lyapunov.spectrum_from_logs``), so both methods report alike.

Where the code comes from (nothing is written by hand for a model):

* the right-hand side ``[f; ∂f/∂x·V]`` is CasADi's C code generation of the model's CasADi graph
  (:attr:`pysweep.equations.modelfunctions.ModelFunctions.casadi_function`, exact AD derivatives), built
  from the Modelica sources that a pysweep FMU carries in ``documentation/modelica`` — the
  equations of the FMU itself;
* the integrator is DOP853 (Dormand–Prince 8(5,3), Hairer, Nørsett & Wanner, Solving ODEs I,
  Sec. II.10) — the method of pysweep's Model Exchange integrator (``pysweep.fmi.integrate``,
  SciPy's ``DOP853``) — as a few lines of C: its coefficients are read from SciPy's tables when
  the kernel is generated, its error norm and step-size rule are SciPy's; the FMU's tolerance
  (rtol = atol) on all N(k + 1) components. The step size carries on across intervals (only the
  cached derivative is dropped when V is replaced), so the result does not depend on how the
  intervals are split into calls.

One run of N(k + 1) equations instead of k + 1 re-initialised runs of N, and at tolerance 1e-8
DOP853 needs about half the right-hand sides of the FMU's Dormand–Prince 5(4): on the HIM–HAS–NVAI
model at its charts' settings 2.5-3.3x less time per spectrum than the compiled twin runs (4.8x for all six exponents)
(``benchmarks/bench_lyapunov.py``). The trajectory is integrated differently from the twin runs'
(another method, no restarts), so a chaotic point's exponents agree within their convergence
spread, not to rounding; a regular point's agree to ~1e-6 (tests/timedomain/test_variational.py).

Guards (a kernel that cannot be trusted is never used silently):

* the FMU must carry its Modelica sources and a C compiler must be available; otherwise
  :func:`kernel_for` returns ``None`` and the reason, and the caller uses twin runs;
* before each spectrum the kernel's f(t0, x0) is compared with the FMU's own ``der(x)`` at the
  same point: a difference beyond 1e-9 (relative to max(1, |der x|)) refuses the kernel for that
  FMU (``KernelMismatch``) and the caller uses twin runs.

The shared library is cached by ``pysweep.toolchain.ccache`` (``<FMU cache>/kernels/``, under the sha256 of
its source, tables included, the compiler and the flags, written atomically).
"""
from __future__ import annotations

import ctypes
import math
import os
import re
import tempfile
import threading
import time
import zipfile
from dataclasses import dataclass
from pathlib import Path, PurePosixPath

import numpy as np

from pysweep.dynamics.protocol import source_of
from pysweep.errors import InputError, PysweepError
from pysweep.results import Outcome, Status
from pysweep.toolchain.builder import CFLAGS
from pysweep.toolchain.cache import default_cache_dir
from pysweep.toolchain.ccache import compiled_library

KERNEL_VERSION = 2  # bump when the generated code or the driver changes meaning
MATCH_RTOL = 1e-9  # kernel f vs the FMU's der(x): beyond this the kernel is refused
# CasADi's functions leave parameters unused; -O3 as the HBM kernels. The build's
# -fvisibility=hidden stays: only the pysweep_var_* entry points are exported (PYSWEEP_EXPORT), so
# that two kernels loaded into one process cannot interpose each other's generated functions
_FLAGS = [*CFLAGS, "-O3", "-Wno-unused-parameter"]

_DRIVER = r"""
/* The augmented system y = [x; V]. */
static int var_rhs(long *n_rhs, double t, const double *y, const double *p, double *dy)
{
    const casadi_real *arg[3];
    casadi_real *res[1];
    casadi_real w[PYSWEEP_SZ_W + 1];
    casadi_int iw[PYSWEEP_SZ_IW + 1];
    double tt = t;
    (*n_rhs)++;
    arg[0] = &tt;
    arg[1] = y;
    arg[2] = p;
    res[0] = dy;
    return pysweep_var_rhs(arg, res, iw, w, 0);
}

/* DOP853 (Dormand-Prince 8(5,3)) with SciPy's step-size rule: the error norm of
 * scipy.integrate.DOP853 (rtol = atol, scale = atol + rtol max(|y|, |y_new|), RMS over all
 * components), factor 0.9 err^(-1/8) within [0.2, 10], no growth right after a rejection. The
 * step size carries on across calls; the derivative at the start is cached (k_valid). */
typedef struct {
    double rtol, atol, h, f0[NY];
    int k_valid, rejected;
    long n_rhs, n_accept, n_reject;
} var_ctx;

/* One attempt of step h from (t, y): K[1..NS] and ynew; *err the error norm. Non-zero if a
 * stage evaluation failed or the norm is not finite. */
static int attempt(var_ctx *ctx, double t, const double *y, const double *p, double h, double K[NS + 1][NY],
                   double *ynew, double *err)
{
    double yt[NY], n5 = 0.0, n3 = 0.0;
    int s, j, i;
    for (s = 1; s < NS; s++) {
        for (i = 0; i < NY; i++) {
            double acc = 0.0;
            for (j = 0; j < s; j++) acc += K[j][i] * D8_A[s * NS + j];
            yt[i] = y[i] + h * acc;
        }
        if (var_rhs(&ctx->n_rhs, t + D8_C[s] * h, yt, p, K[s])) return 1;
    }
    for (i = 0; i < NY; i++) {
        double acc = 0.0;
        for (j = 0; j < NS; j++) acc += K[j][i] * D8_B[j];
        ynew[i] = y[i] + h * acc;
    }
    if (var_rhs(&ctx->n_rhs, t + h, ynew, p, K[NS])) return 1;
    for (i = 0; i < NY; i++) {
        double sc = ctx->atol + ctx->rtol * fmax(fabs(y[i]), fabs(ynew[i])), e5 = 0.0, e3 = 0.0;
        for (j = 0; j <= NS; j++) {
            e5 += K[j][i] * D8_E5[j];
            e3 += K[j][i] * D8_E3[j];
        }
        e5 /= sc;
        e3 /= sc;
        n5 += e5 * e5;
        n3 += e3 * e3;
    }
    *err = (n5 == 0.0 && n3 == 0.0) ? 0.0 : fabs(h) * n5 / sqrt((n5 + 0.01 * n3) * (double)NY);
    return !isfinite(*err);
}

/* From t0 to exactly t1 (the last step clipped, or stretched by <= 1%, to land on it; such a step
 * leaves the natural step size untouched). 0, or -2 (too many steps), -3 (step too small), -4
 * (the derivative at the start failed). */
static int integrate(var_ctx *ctx, double t0, double t1, double *y, const double *p)
{
    double K[NS + 1][NY], ynew[NY], t = t0, err;
    long nstep = 0;
    int i, failed;
    if (!ctx->k_valid) {
        if (var_rhs(&ctx->n_rhs, t, y, p, ctx->f0)) return -4;
        ctx->k_valid = 1;
    }
    if (!(ctx->h > 0.0)) { /* first step: 1 % of the state's scale over its rate (Hairer's rule) */
        double d0 = 0.0, d1 = 0.0;
        for (i = 0; i < NY; i++) {
            double sc = ctx->atol + ctx->rtol * fabs(y[i]);
            d0 += (y[i] / sc) * (y[i] / sc);
            d1 += (ctx->f0[i] / sc) * (ctx->f0[i] / sc);
        }
        ctx->h = (d0 < 1e-10 || d1 < 1e-10) ? 1e-6 : 0.01 * sqrt(d0 / d1);
    }
    while (t < t1) {
        double h = ctx->h;
        int last = 0;
        if (++nstep > 1000000L) return -2;
        if (t + 1.01 * h >= t1) {
            h = t1 - t;
            last = 1;
        }
        memcpy(K[0], ctx->f0, sizeof(K[0]));
        err = 0.0;
        failed = attempt(ctx, t, y, p, h, K, ynew, &err);
        if (failed || err >= 1.0) { /* rejected (a failed evaluation as the largest shrink) */
            ctx->h = h * (failed ? 0.2 : fmax(0.2, 0.9 * pow(err, -0.125)));
            ctx->n_reject++;
            ctx->rejected = 1;
        } else {
            double fac = err == 0.0 ? 10.0 : fmin(10.0, 0.9 * pow(err, -0.125));
            if (ctx->rejected) fac = fmin(1.0, fac);
            t = last ? t1 : t + h;
            memcpy(y, ynew, sizeof(ynew));
            memcpy(ctx->f0, K[NS], sizeof(ctx->f0));
            ctx->n_accept++;
            ctx->rejected = 0;
            if (!last) ctx->h = h * fac;
        }
        if (ctx->h < 10.0 * DBL_EPSILON * fmax(1.0, fabs(t))) return -3;
    }
    return 0;
}

PYSWEEP_EXPORT size_t pysweep_var_ctx_size(void) { return sizeof(var_ctx); }

PYSWEEP_EXPORT void pysweep_var_init(void *vctx, double rtol)
{
    var_ctx *ctx = (var_ctx *)vctx;
    memset(ctx, 0, sizeof(*ctx));
    ctx->rtol = rtol;
    ctx->atol = rtol;
}

/* f(t, x) (the model alone, V = 0) into f: the check against the FMU's der(x). */
PYSWEEP_EXPORT int pysweep_var_f(const double *p, const double *x, double t, double *f)
{
    double y[NY], dy[NY];
    long n = 0;
    int i;
    for (i = 0; i < NY; i++) y[i] = i < PYSWEEP_N ? x[i] : 0.0;
    if (var_rhs(&n, t, y, p, dy) != 0) return 1;
    for (i = 0; i < PYSWEEP_N; i++) f[i] = dy[i];
    return 0;
}

/* Intervals k0 .. k1-1 of length dt ending at t_base + (j+1) dt, from y = [x; V] (V column-major,
 * orthonormal columns) at *t; after each, V = Q R by modified Gram-Schmidt twice, logs[(j-k0) K + i]
 * = ln R_ii, V = Q. Returns 0, -1 (a non-finite or zero column or state) or the integrator's code;
 * *done = intervals completed, *t and y at the last completed one. */
PYSWEEP_EXPORT int pysweep_var_intervals(void *vctx, const double *p, double *y, double *t, double t_base, double dt,
                          long k0, long k1, double *logs, long *done)
{
    var_ctx *ctx = (var_ctx *)vctx;
    double ys[NY];
    long j;
    int c, b, pass, i, st;
    *done = 0;
    for (j = k0; j < k1; j++) {
        double t1 = t_base + (double)(j + 1) * dt;
        memcpy(ys, y, sizeof(ys));
        st = integrate(ctx, *t, t1, ys, p);
        if (st != 0) return st;
        for (i = 0; i < PYSWEEP_N; i++)
            if (!isfinite(ys[i])) return -1;
        for (c = 0; c < PYSWEEP_K; c++) {
            double *v = ys + PYSWEEP_N + c * PYSWEEP_N, nrm = 0.0;
            for (pass = 0; pass < 2; pass++)
                for (b = 0; b < c; b++) {
                    const double *q = ys + PYSWEEP_N + b * PYSWEEP_N;
                    double d = 0.0;
                    for (i = 0; i < PYSWEEP_N; i++) d += v[i] * q[i];
                    for (i = 0; i < PYSWEEP_N; i++) v[i] -= d * q[i];
                }
            for (i = 0; i < PYSWEEP_N; i++) nrm += v[i] * v[i];
            nrm = sqrt(nrm);
            if (!(nrm > 0.0) || !isfinite(nrm)) return -1;
            logs[(j - k0) * PYSWEEP_K + c] = log(nrm);
            for (i = 0; i < PYSWEEP_N; i++) v[i] /= nrm;
        }
        memcpy(y, ys, sizeof(ys));
        *t = t1;
        ctx->k_valid = 0; /* V changed: the step size carries on, the derivative does not */
        (*done)++;
    }
    return 0;
}

PYSWEEP_EXPORT void pysweep_var_counters(const void *vctx, long *out)
{
    const var_ctx *ctx = (const var_ctx *)vctx;
    out[0] = ctx->n_rhs;
    out[1] = ctx->n_accept;
    out[2] = ctx->n_reject;
}
"""


def _dop853_tables() -> str:
    """Hairer's DOP853 coefficients as C arrays, read from the tables of SciPy's public
    ``scipy.integrate.DOP853`` class (not copied by hand)."""
    from scipy.integrate import DOP853 as method

    S = int(method.n_stages)

    def arr(name, a):
        a = np.asarray(a, float).ravel()
        return f"static const double {name}[{a.size}] = {{" + ", ".join(repr(float(x)) for x in a) + "};\n"

    return (f"#define NS {S}\n" + arr("D8_C", method.C[:S]) + arr("D8_A", method.A[:S, :S]) + arr("D8_B", method.B)
            + arr("D8_E3", method.E3) + arr("D8_E5", method.E5))


class KernelMismatch(PysweepError):
    """The compiled right-hand side differs from the FMU's ``der(x)``: the kernel is not used."""


def variational_function(functions, n_exponents: int):
    """``-> casadi.Function (t, y, p) -> dy``: y = [x; vec(V)] (V (N, k) column-major), dy =
    [f(t, x, p); vec(∂f/∂x · V)], from the model's CasADi graph (exact AD), expanded to SX."""
    import casadi as ca

    N, k = functions.n_states, int(n_exponents)
    n_p = len(functions.parameter_names)
    t, y, p = ca.SX.sym("t"), ca.SX.sym("y", N * (k + 1)), ca.SX.sym("p", n_p)
    f, jx = functions.casadi_function(t, y[:N], p)[:2]
    V = ca.reshape(y[N:], N, k)
    return ca.Function("pysweep_var_rhs", [t, y, p], [ca.vertcat(f, ca.vec(ca.mtimes(jx, V)))]).expand()


def generate_source(functions, n_exponents: int) -> str:
    """The C source of the kernel: DOP853 tables, the generated right-hand side, the driver."""
    import casadi as ca

    fn = variational_function(functions, n_exponents)
    with tempfile.TemporaryDirectory(prefix="pysweep-vgen-") as tmp:
        gen = ca.CodeGenerator("pysweep_var.c", {"with_header": False, "with_mem": False})
        gen.add(fn)
        gen.generate(tmp + os.sep)
        body = Path(tmp, "pysweep_var.c").read_text()
    N, k = functions.n_states, int(n_exponents)
    head = (f"/* pysweep variational kernel v{KERNEL_VERSION} */\n#include <float.h>\n#include <math.h>\n"
            f"#include <string.h>\n#include <stddef.h>\n#define PYSWEEP_N {N}\n#define PYSWEEP_K {k}\n"
            "#define CASADI_SYMBOL_EXPORT\n#define PYSWEEP_EXPORT __attribute__((visibility(\"default\")))\n"
            f"#define NY {N * (k + 1)}\n#define PYSWEEP_SZ_W {int(fn.sz_w())}\n#define PYSWEEP_SZ_IW {int(fn.sz_iw())}\n")
    return head + _dop853_tables() + body + _DRIVER


@dataclass(frozen=True)
class VariationalKernel:
    """A compiled kernel for one model and k (see the module docstring). ``path`` of the shared
    library; ``reused`` from the cache."""

    path: Path
    reused: bool
    n_states: int
    n_exponents: int
    n_parameters: int
    _lib: object

    def new_context(self, tolerance: float):
        ctx = ctypes.create_string_buffer(int(self._lib.pysweep_var_ctx_size()))
        self._lib.pysweep_var_init(ctx, ctypes.c_double(tolerance))
        return ctx

    def derivative(self, p: np.ndarray, x: np.ndarray, t: float) -> np.ndarray:
        """f(t, x, p) (N,) from the compiled code."""
        p = np.ascontiguousarray(p, dtype=float)
        x = np.ascontiguousarray(x, dtype=float)
        out = np.zeros(self.n_states)
        if self._lib.pysweep_var_f(p.ctypes.data, x.ctypes.data, ctypes.c_double(t), out.ctypes.data):
            out[:] = np.nan
        return out

    def intervals(self, ctx, p, y, t: float, t_base: float, dt: float, k0: int, k1: int, logs):
        """Intervals k0 .. k1-1 (see the C driver); y (N(k+1),) updated in place; writes
        logs[k0:k0+n]. Returns (n done, code, t)."""
        out = np.zeros((k1 - k0, self.n_exponents))
        tt = ctypes.c_double(t)
        done = ctypes.c_long(0)
        code = self._lib.pysweep_var_intervals(ctx, p.ctypes.data, y.ctypes.data, ctypes.byref(tt),
                                               ctypes.c_double(t_base), ctypes.c_double(dt), ctypes.c_long(k0),
                                               ctypes.c_long(k1), out.ctypes.data, ctypes.byref(done))
        n = int(done.value)
        logs[k0:k0 + n] = out[:n]
        return n, int(code), tt.value

    def counters(self, ctx) -> tuple[int, int, int]:
        out = (ctypes.c_long * 3)()
        self._lib.pysweep_var_counters(ctx, out)
        return int(out[0]), int(out[1]), int(out[2])


def compile_kernel(functions, n_exponents: int, *, cache_dir=None, cc: str | None = None):
    """``-> Outcome`` (a ``VariationalKernel`` or None, and the message): the kernel for ``functions`` (a ModelFunctions
    with a CasADi graph) and ``n_exponents`` tangent vectors, generated, compiled and cached on first
    use; ``None`` and the reason when that is not possible (the caller then uses twin runs)."""
    if getattr(functions, "casadi_function", None) is None:
        return Outcome(None, "the model functions have no CasADi graph")
    N, n_p = functions.n_states, len(functions.parameter_names)
    try:
        compiled = compiled_library(generate_source(functions, n_exponents), [_FLAGS], prefix="variational",
                                    what="the variational kernel", cache_dir=cache_dir, cc=cc)
    except PysweepError as exc:  # no compiler (ToolchainError), a compile error or a library that does not load
        return Outcome(None, exc.message)
    target, reused, lib = compiled.path, compiled.reused, compiled.library
    vp, d, lg = ctypes.c_void_p, ctypes.c_double, ctypes.c_long
    signatures = {"pysweep_var_ctx_size": (ctypes.c_size_t, []), "pysweep_var_init": (None, [vp, d]),
                  "pysweep_var_f": (ctypes.c_int, [vp, vp, d, vp]),
                  "pysweep_var_intervals": (ctypes.c_int, [vp, vp, vp, vp, d, d, lg, lg, vp, vp]),
                  "pysweep_var_counters": (None, [vp, vp])}
    for name, (restype, argtypes) in signatures.items():
        getattr(lib, name).restype = restype
        getattr(lib, name).argtypes = argtypes
    return Outcome(VariationalKernel(target, reused, N, int(n_exponents), n_p, lib),
                   f"compiled variational kernel {target.name} ({'reused' if reused else 'built'}; {compiled.compiler})")


# ----------------------------------------------------------------------------------------------
# the model of an FMU: its own Modelica sources
# ----------------------------------------------------------------------------------------------

_CLASS_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*")


def functions_of_fmu(fmu_path) -> Outcome:
    """``-> Outcome`` (``ModelFunctions`` or None, and the message): the model functions compiled from the Modelica
    sources the FMU carries (``documentation/modelica``, class ``modelName``); None and the reason
    if it carries none, its names are not plain (a class name, relative file names inside that
    folder), or they do not compile."""
    from pysweep.equations.modelfunctions import ModelFunctions
    from pysweep.fmi.check import read_info
    from pysweep.toolchain.compiler import compile_model

    try:
        with zipfile.ZipFile(fmu_path) as z:
            names = [n for n in z.namelist() if n.startswith("documentation/modelica/") and n.endswith(".mo")]
            if not names:
                return Outcome(None, "the FMU carries no Modelica sources (documentation/modelica)")
            model = read_info(fmu_path).model_name
            if not _CLASS_NAME.fullmatch(model or ""):
                return Outcome(None, f"the FMU's modelName {model!r} is not a Modelica class name")
            parts = model.split(".")
            with tempfile.TemporaryDirectory(prefix="pysweep-fmu-mo-") as tmp:
                base = Path(tmp).resolve()
                root = base / parts[0] if len(parts) > 1 else base
                for n in names:
                    rel = PurePosixPath(n).relative_to("documentation/modelica")
                    dest = (root / Path(*rel.parts)).resolve()
                    if "\\" in n or any(q in ("", ".", "..") for q in rel.parts) or not dest.is_relative_to(base):
                        return Outcome(None, f"the FMU's Modelica source name {n!r} is not a plain relative path")
                    dest.parent.mkdir(parents=True, exist_ok=True)
                    dest.write_bytes(z.read(n))
                mo = root.joinpath(*parts[1:-1], parts[-1] + ".mo") if len(parts) > 1 else root / (model + ".mo")
                if not mo.is_file():
                    return Outcome(None, f"the FMU's Modelica sources have no file for {model}")
                return Outcome(ModelFunctions.from_compiled(compile_model(mo, model)), f"model {model} from the FMU's sources")
    except (OSError, zipfile.BadZipFile, ValueError, PysweepError) as exc:
        return Outcome(None, f"the FMU's Modelica sources do not compile ({str(exc).splitlines()[0]})")


_kernels: dict = {}
_kernels_lock = threading.Lock()


def kernel_for(fmu_path, fmu_sha256: str, n_exponents: int):
    """``-> Outcome`` (a ``KernelBinding`` or None, and the message): the model functions and compiled kernel of the FMU
    with this sha256 (one per process and cache folder: a pure function of the FMU's bytes, k and
    the toolchain)."""
    key = (str(default_cache_dir()), fmu_sha256, int(n_exponents))
    with _kernels_lock:
        if key not in _kernels:
            functions, message = functions_of_fmu(fmu_path)
            kernel = None
            if functions is not None:
                try:
                    kernel, message = compile_kernel(functions, n_exponents)
                except (ImportError, AttributeError, ValueError, OSError) as exc:  # e.g. SciPy's tables moved
                    kernel, message = None, f"the variational kernel could not be generated ({exc})"
            _kernels[key] = Outcome(None if kernel is None else KernelBinding(functions, kernel), message)
        return _kernels[key]


@dataclass(frozen=True)
class KernelBinding:
    """The model functions of an FMU (from its sources) and their compiled kernel."""

    functions: object
    kernel: VariationalKernel

    def mismatch(self, system) -> str | None:
        """Why this binding cannot be the model of ``system`` (states or settable parameters differ),
        or None."""
        fn = self.functions
        if tuple(fn.state_names) != tuple(system.state_names):
            return f"the sources' states {tuple(fn.state_names)} are not the FMU's {tuple(system.state_names)}"
        missing = [n for n in fn.settable_names if n not in system.parameter_names]
        if missing:
            return f"the sources' parameters {missing} are not the FMU's"
        return None

    def parameter_vector(self, system) -> np.ndarray:
        """The model's parameter vector for the FMU system's current values (calculated entries are
        recomputed inside the kernel; their values here are the defaults)."""
        fn = self.functions
        settable = set(fn.settable_names)
        return np.array([system.parameter_value(n) if n in settable else fn.defaults[n]
                         for n in fn.parameter_names], dtype=float)


VAR_BLOCK = 200  # intervals per compiled call: Ctrl-C is seen between blocks
MIN_TOLERANCE = 1e-14  # as the FMU: a smaller tolerance is raised to this


def check_points(state, t: float, period: float, m: int) -> list:
    """The m points (state, time) at which a kernel is compared with the FMU before a spectrum:
    the start point, then states moved by 5 % of max(1, |x_i|) in fixed directions at phases
    j·T/m of the forcing (so that a difference hidden at one state or one forcing phase shows)."""
    x = np.asarray(state, float)
    i = np.arange(x.size)
    pts = [(x.copy(), float(t))]
    for j in range(1, m):
        pts.append((x + 0.05 * np.maximum(1.0, np.abs(x)) * np.cos(1.7 * j + 2.3 * i), float(t) + j * period / m))
    return pts


def verify(binding: KernelBinding, instances, points) -> None:
    """Compare the kernel's f with the FMU's der(x) at ``points`` (one instance per point, each
    re-initialised there; the instances have the same parameters). Raises KernelMismatch on a difference
    beyond MATCH_RTOL · max(1, |der x|), a failed evaluation or a binding of other names."""
    from pysweep.errors import RunError

    why = binding.mismatch(instances[0])
    if why:
        raise KernelMismatch(why)
    N = binding.kernel.n_states
    p = binding.parameter_vector(instances[0])  # the instances share their parameters
    for inst, (x, t) in zip(instances, points):
        try:
            inst.reinit(x, t)
            fmu_dx = inst.state_and_derivative()[N:]
        except RunError as exc:
            raise KernelMismatch(f"the FMU's der(x) could not be read for the check: {exc}") from exc
        dx = binding.kernel.derivative(p, x, t)
        scale = max(1.0, float(np.max(np.abs(fmu_dx))))
        if not np.all(np.abs(dx - fmu_dx) <= MATCH_RTOL * scale):
            raise KernelMismatch(f"the compiled model's der(x) differs from the FMU's at t = {t:g} by "
                                 f"{float(np.nanmax(np.abs(dx - fmu_dx))):.3g} (relative to {scale:.3g})")


def _frequency(system, omega):
    names = [n for n in (getattr(system, "omega_name", None),) if n is not None]
    if not names:
        raise InputError("the system names no forcing-frequency parameter", value=None,
                         rule="variational spectra are for periodically forced systems",
                         fix="use lyapunov_spectrum (twin runs) with period=...")
    own = float(system.parameter_value(names[0]))
    if omega is not None and not math.isclose(float(omega), own, rel_tol=1e-12):
        raise InputError(f"omega = {omega!r} is not the system's {names[0]} = {own!r}", value=omega,
                         rule="the spectrum is of the system as configured",
                         fix=f"set_parameters({names[0]}={omega!r}) first, or omit omega")
    if not own > 0:
        raise InputError(f"{names[0]} = {own!r} is not positive", value=own, rule=f"{names[0]} > 0",
                         fix=f"set_parameters({names[0]}=1.6903)")
    return own


def variational_spectrum(system, binding: KernelBinding | None = None, *, state, t0: float = 0.0,
                         omega: float | None = None, n_periods: int = 1000, max_periods: int | None = None,
                         n_blocks: int = 10, tol: float | None = None, n_exponents: int | None = None,
                         hyperchaos: bool = True, check: bool = True):
    """variational_spectrum(system, binding=None, *, state, t0=0.0, omega=None, n_periods=1000,
    max_periods=None, n_blocks=10, tol=2e-3, n_exponents=None, hyperchaos=True, check=True)
    -> LyapunovResult

    The leading ``n_exponents`` (default: the binding's k, else all N) Lyapunov exponents of the periodically forced FMU
    system at ``state`` (N,), time ``t0``, from the variational equations (module docstring),
    renormalised every forcing period T = 2π/Ω (Ω: the system's ``omega_name``; ``omega``, if
    given, must equal it), averaged over ``n_periods`` periods from ``state`` (no transient). The
    layout, uncertainty, spread, blocks and class are those of ``lyapunov.lyapunov_spectrum``, with
    its budget (``max_periods``: the averaging doubled while the class is undecided); the
    systematic part is ``tolerance`` (the tangent integrated at tolerance/100 along the same base
    states over the check window). ``settings["method"] = "variational"``.

    Keywords:
        binding: the FMU's model functions and kernel (default ``kernel_for`` the system's FMU).
        check: compare the kernel with the FMU first (``verify`` at ``check_points``; the system
            is re-initialised there), as every sweep does.

    Raises:
        KernelMismatch: the kernel's f differs from the FMU's der(x) (it is not the FMU's model).
        InputError: bad state, counts, tolerance or frequency. PysweepError: no kernel for this
            FMU (no Modelica sources in it, no C compiler), with why.
    """
    from pysweep.timedomain.lyapunov import DEFAULT_MAX_PERIODS, DEFAULT_TOL

    t_wall = time.perf_counter()
    tol = DEFAULT_TOL if tol is None else tol
    N = system.n_states
    k = n_exponents if n_exponents is not None else (binding.kernel.n_exponents if binding is not None else N)
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 1 <= k <= N:
        raise InputError(f"n_exponents = {n_exponents!r} is not a whole number in 1..{N}", value=n_exponents,
                         rule=f"1 <= n_exponents <= {N} (the number of states)", fix=f"n_exponents={N} or None")
    if max_periods is None and isinstance(n_periods, (int, np.integer)):
        max_periods = max(int(n_periods), DEFAULT_MAX_PERIODS)
    for name, val in (("n_periods", n_periods), ("n_blocks", n_blocks), ("max_periods", max_periods)):
        if isinstance(val, bool) or not isinstance(val, (int, np.integer)) or val < 1:
            raise InputError(f"{name} = {val!r} is not a whole number >= 1", value=val, rule=f"{name} >= 1",
                             fix=f"e.g. {name}=1000")
    if max_periods < n_periods:
        raise InputError(f"max_periods = {max_periods} is below n_periods = {n_periods}", value=max_periods,
                         rule="the budget is at least the averaging length", fix=f"max_periods={n_periods}")
    if not tol > 0:
        raise InputError(f"tol = {tol!r} is not positive", value=tol, rule="tol > 0", fix="tol=2e-3")
    x = np.asarray(state, float).reshape(-1)
    if x.shape != (N,) or not np.all(np.isfinite(x)):
        raise InputError(f"state has shape {x.shape} or non-finite values; the FMU has {N} states", value=x.tolist(),
                         rule=f"a finite vector of {N} values in state order", fix="pass the point's state")
    if system.tolerance is None:
        raise InputError("the system has no tolerance set", value=None, rule="variational spectra integrate at "
                         "the system's tolerance", fix="FMUSystem(..., tolerance=1e-8)")
    omega = _frequency(system, omega)
    if binding is None:
        binding, why = kernel_for(system.fmu_path, system.file.sha256, int(k))
        if binding is None:
            raise PysweepError(f"no variational kernel for {system.fmu_path}: {why}")
    kern = binding.kernel
    if kern.n_exponents != k or kern.n_states != N:
        raise InputError(f"the kernel is for {kern.n_states} states and {kern.n_exponents} exponents, not {N} and {k}",
                         value=k, rule="kernel_for(fmu, sha256, n_exponents)", fix=f"n_exponents={kern.n_exponents}")
    T = 2 * math.pi / omega
    if check:
        verify(binding, [system] * (k + 1), check_points(x, t0, T, k + 1))
    run = _VariationalRun(kern, binding.parameter_vector(system), x, float(t0), T, int(k),
                          max(float(system.tolerance), MIN_TOLERANCE), int(max_periods))
    run.advance(int(n_periods))
    parts = run.tolerance_part()
    settings = dict(method="variational", omega=omega, n_periods=int(n_periods), max_periods=int(max_periods), dt=T,
                    n_blocks=int(n_blocks), tol=tol, t0=t0, n_exponents=int(k), tolerance=system.tolerance,
                    kernel=kern.path.name, uncertainty_check_intervals=len(run.recorded))

    def result():
        from pysweep.timedomain.lyapunov import spectrum_from_logs

        n_rhs, n_acc, n_rej = kern.counters(run.ctx)
        return spectrum_from_logs(run.logs[:run.done], T, int(n_blocks), tol, forced=True, status=run.status,
                                  message=run.message, final_state=run.y[:N].copy(), n_steps=n_acc, n_reinits=0,
                                  t_wall=t_wall, settings={**settings, "n_rhs": n_rhs, "n_accept": n_acc,
                                                           "n_reject": n_rej},
                                  fmu_path=source_of(system), parameters=dict(system.parameters), systematic=parts,
                                  hyperchaos=hyperchaos)

    from pysweep.timedomain.lyapunov import lengthen

    res = result()
    while run.status == Status.OK and lengthen(res, run.done, run.n_budget, parts, hyperchaos):
        run.advance(min(2 * run.done, run.n_budget))
        res = result()
    return res


class _VariationalRun:
    """The variational equations from (x, t0) with k tangent vectors, interval by interval on one
    kernel context: ``advance(n)`` to n intervals (the first ``n_check`` run one at a time, their
    start states kept in ``recorded``), ``tolerance_part()`` the tangent at tolerance/100 along
    those states. ``logs`` holds the budget's intervals; ``done``, ``status``, ``message``."""

    def __init__(self, kern, p, x, t0: float, T: float, k: int, tolerance: float, max_periods: int):
        from pysweep.timedomain.lyapunov import check_intervals

        N = kern.n_states
        self.kern, self.p, self.t0, self.T, self.k, self.tolerance = kern, p, t0, T, k, tolerance
        self.y = np.zeros(N * (k + 1))
        self.y[:N] = x
        self.y[N:] = np.eye(N)[:, :k].T.reshape(-1)  # columns of V contiguous (column-major)
        self.ctx = kern.new_context(tolerance)
        self.n_budget = int(max_periods)
        self.logs = np.zeros((self.n_budget, k))
        self.t, self.done, self.status, self.message = float(t0), 0, Status.OK, ""
        self.n_check, self.recorded = None, []
        self._check_intervals = check_intervals

    def advance(self, n_int: int) -> None:
        if self.n_check is None:  # the window (``lyapunov.check_intervals``) of the requested intervals
            self.n_check = self._check_intervals(n_int)
        N = self.kern.n_states
        while self.done < n_int and self.status == Status.OK:
            one = self.done < self.n_check
            if one:
                self.recorded.append((self.y[:N].copy(), self.t))
            end = self.done + 1 if one else min(n_int, self.done + VAR_BLOCK)
            n, code, self.t = self.kern.intervals(self.ctx, self.p, self.y, self.t, self.t0, self.T, self.done, end,
                                                  self.logs)
            self.done += n
            if code:
                self.status = Status.FAILED
                self.message = {-1: f"non-finite tangent or state at t = {self.t:g}",
                                -2: f"the variational integration took too many steps after t = {self.t:g}",
                                -3: f"the variational integration's step size collapsed after t = {self.t:g}",
                                -4: f"the right-hand side failed at t = {self.t:g}"}.get(
                                    code, f"kernel code {code} at t = {self.t:g}")

    def tolerance_part(self) -> dict:
        """{"tolerance": (k,)}: |λ over the window − the same at tolerance/100 along the recorded
        states| (the base state re-set at each recorded start), or {} when no window was run."""
        from pysweep.timedomain.lyapunov import TOLERANCE_CHECK

        n_w, N = len(self.recorded), self.kern.n_states
        if n_w == 0 or self.done < n_w:
            return {}
        ctx = self.kern.new_context(max(self.tolerance * TOLERANCE_CHECK, MIN_TOLERANCE))
        y = np.zeros_like(self.y)
        y[N:] = np.eye(N)[:, : self.k].T.reshape(-1)
        logs = np.zeros((n_w, self.k))
        for j, (x, t) in enumerate(self.recorded):
            y[:N] = x
            n, code, _ = self.kern.intervals(ctx, self.p, y, t, self.t0, self.T, j, j + 1, logs)
            if code or n != 1:
                return {}
        main = self.logs[:n_w].sum(axis=0)
        return {"tolerance": np.abs(main - logs.sum(axis=0)) / (n_w * self.T)}


# ----------------------------------------------------------------------------------------------
# the fast path of the sweeps: the variational spectrum where its class is clear, twin runs elsewhere
# ----------------------------------------------------------------------------------------------

#: the variational estimate decides a point's class where its class is decided by its uncertainty
#: (``pysweep.timedomain.classes``: no exponent's λ ± U covers a threshold, after the averaging
#: budget) and the motion did not change while it was averaged. A trajectory that changes its
#: motion while it is averaged (transient chaos ending on a periodic orbit: seen once in the
#: paper's ten charts, λ₁ 0.041 by twin runs, -0.012 by the variational equations, whose first
#: block of 100 periods was 0.054) breaks the batch means' assumption of a stationary motion: the
#: first half of the average must fall in the class's region, a periodic class needs every block
#: estimate of λ₁ below +tol, a quasi-periodic one below QP_BLOCK_MAX · tol (measured on 93
#: quasi-periodic points: their largest block estimate ≤ 6.2 tol; chaotic blocks median 14 tol).
#: Every other point gets the twin runs' spectrum (the reference method). A point whose class is
#: still undecided after the budget keeps the variational result ("undecided (A or B)"): twin
#: runs over the same budget would not decide it either (their statistical part is the same).
QP_BLOCK_MAX = 8.0
MIN_BLOCKS = 4  # fewer blocks give no statistical part to judge by


def is_stationary(result) -> bool:
    """True if a variational ``result`` may stand: finite, at least MIN_BLOCKS blocks, and its motion
    did not change while it was averaged (the checks above)."""
    lam = np.asarray(result.state_exponents, float)
    if not result.success or lam.size == 0 or not np.all(np.isfinite(lam)) or len(result.block_exponents) < MIN_BLOCKS:
        return False
    tol = float(result.tol)
    blocks = np.asarray(result.block_exponents, float)
    column = int(np.argmax(blocks.mean(axis=0)))  # λ₁'s column
    first_half = blocks[: len(blocks) // 2, column].mean()

    def region(lam1):
        return 1 if lam1 > tol else (-1 if lam1 < -tol else 0)

    if region(first_half) != region(lam[0]):  # the motion changed during the average (e.g. transient chaos)
        return False
    lam1_blocks = blocks[:, column]
    if region(lam[0]) < 0 and np.max(lam1_blocks) > tol:  # periodic, but a block looked chaotic
        return False
    return not (region(lam[0]) == 0 and np.max(lam1_blocks) > QP_BLOCK_MAX * tol)  # a torus, a chaotic block


def is_decisive(result, *, hyperchaos: bool = True) -> bool:
    """True if a variational ``result``'s class is kept: ``is_stationary`` and its class decided
    (``hyperchaos`` is the result's own: a chart's results count chaotic and hyperchaotic as one)."""
    from pysweep.timedomain.classes import is_undecided

    return is_stationary(result) and not is_undecided(result.classification)


_VARIATIONAL_KEYS = {"n_periods", "max_periods", "n_blocks", "tol", "n_exponents", "d0"}  # d0: twin runs' only


def check_hyperchaos(value) -> bool:
    """The ``lyapunov["hyperchaos"]`` setting (True: chaotic and hyperchaotic are told apart; False:
    one class, a chart's), or one InputError naming the value."""
    if not isinstance(value, bool):
        raise InputError(f"lyapunov hyperchaos = {value!r} is not True or False", value=value,
                         rule="hyperchaos: bool (False: chaotic and hyperchaotic are one class)",
                         fix="lyapunov={'method': 'variational', 'hyperchaos': False}")
    return value


def sweep_spectrum(twins, *, state, omega: float | None, period: float | None, kw: dict):
    """The spectrum of one sweep point by ``lyapunov_method="variational"``: the variational
    equations (compiled from the FMU's own Modelica sources, checked against the FMU at
    ``check_points`` on the twin instances, averaged up to the budget while the class is
    undecided) where ``is_stationary`` (decided, or undecided after the budget), else
    ``lyapunov.lyapunov_spectrum`` on ``twins`` with the same keywords — as for an autonomous
    system, keywords the variational path does not take (``dt``, ``t0``, ...), an FMU without
    sources or a kernel that does not match the FMU. ``settings["method"]`` says which one gave
    the result ("variational", else the twin runs' settings). ``kw["hyperchaos"]`` (default True)
    False: chaotic and hyperchaotic are one class (a chart's), so λ₂ need not be decided."""
    kw = dict(kw)
    hyperchaos = check_hyperchaos(kw.pop("hyperchaos", True))
    from pysweep.timedomain.lyapunov import lyapunov_spectrum

    system = twins.system
    k = kw.get("n_exponents") or None
    k = system.n_states if k is None else k
    usable = (period is None and omega is not None and set(kw) <= _VARIATIONAL_KEYS
              and isinstance(k, (int, np.integer)) and not isinstance(k, bool) and 1 <= k <= system.n_states
              and len(twins.twins) >= k and getattr(system, "file", None) is not None)  # an FMU: its sources
    if usable:
        binding, _ = kernel_for(system.fmu_path, system.file.sha256, int(k))
        if binding is not None:
            twins.sync_parameters()
            runs = [twins.base, *twins.twins[:k]]  # all touched, so the twin loop's compiled path stays open
            try:
                verify(binding, runs, check_points(state, 0.0, 2 * math.pi / omega, len(runs)))
                res = variational_spectrum(twins.base, binding, state=state, t0=0.0, omega=omega,
                                           n_periods=kw.get("n_periods", 1000), max_periods=kw.get("max_periods"),
                                           n_blocks=kw.get("n_blocks", 10), tol=kw.get("tol"), n_exponents=int(k),
                                           hyperchaos=hyperchaos, check=False)
            except PysweepError:  # a mismatch or bad input: the twin runs decide (and report bad input)
                res = None
            if res is not None and is_stationary(res):
                return res
    return lyapunov_spectrum(twins, state=state, n_transient=0, omega=omega, period=period, hyperchaos=hyperchaos,
                             **kw)

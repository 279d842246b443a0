"""Lyapunov exponents from the variational equations, compiled from the model: the fast path of
the charts' and sweeps' spectra (``lyapunov_method="variational"``).

Method (Benettin et al. 1980; Shimada & Nagashima 1979): integrate the state with k tangent
vectors, y = [x; V], V of shape (N, k),

    x' = f(t, x, p),      V' = ∂f/∂x(t, x, p) · V,

over intervals dt (one forcing period); at the end of each, factor V = Q R (modified Gram–Schmidt
with one re-orthogonalisation), restart from V = Q and accumulate λ_i ≈ Σ ln R_ii / (n·dt). The
spectrum, its spread, block estimates and class are computed from the ln R_ii by the same code as
the twin runs' (``pysweep.lyapunov.spectrum_from_logs``), so both methods report alike.

Where the code comes from (nothing is written by hand for a model):

* the right-hand side ``[f; ∂f/∂x·V]`` is CasADi's C code generation of the model's CasADi graph
  (:attr:`pysweep.modelfunctions.ModelFunctions.casadi_function`, exact AD derivatives), built
  from the Modelica sources that a pysweep FMU carries in ``documentation/modelica`` — the
  equations of the FMU itself;
* the integrator is the FMU's own Dormand–Prince 5(4) (``fmu/fmi2/dopri5.c``, compiled here with
  the augmented system as its model), with the FMU's tolerance (rtol = atol) and its step-size
  control, applied to all N(k + 1) components; the controller carries on across intervals (only
  the derivative cache is dropped when V is replaced), so the result does not depend on how the
  intervals are split into calls.

One run of N(k + 1) equations instead of k + 1 re-initialised runs of N: on the HIM–HAS–NVAI
model at its charts' settings about 3x less work per spectrum (``benchmarks/bench_lyapunov.py``).
The trajectory is integrated differently from the twin runs' (no restarts, error control on the
tangent vectors too), so a chaotic point's exponents agree within their convergence spread, not to
rounding (tests/test_variational.py).

Guards (a kernel that cannot be trusted is never used silently):

* the FMU must carry its Modelica sources and a C compiler must be available; otherwise
  :func:`kernel_for` returns ``None`` and the reason, and the caller uses twin runs;
* before each spectrum the kernel's f(t0, x0) is compared with the FMU's own ``der(x)`` at the
  same point: a difference beyond 1e-9 (relative to max(1, |der x|)) refuses the kernel for that
  FMU (``KernelMismatch``) and the caller uses twin runs.

The shared library is cached in ``<FMU cache>/kernels/`` under the sha256 of its source, the
integrator's source, the compiler and the flags, written atomically.
"""
from __future__ import annotations

import ctypes
import hashlib
import math
import os
import subprocess
import tempfile
import threading
import time
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pysweep.build.builder import CFLAGS, find_c_compiler
from pysweep.build.cache import default_cache_dir
from pysweep.build.resources import GLUE_DIR
from pysweep.errors import PysweepError

KERNEL_VERSION = 1  # bump when the generated code or the driver changes meaning
MATCH_RTOL = 1e-9  # kernel f vs the FMU's der(x): beyond this the kernel is refused
# CasADi's functions leave parameters unused; the entry points must stay visible (the FMU build
# hides every symbol but the FMI API); -O3 as the HBM kernels
_FLAGS = [*CFLAGS, "-O3", "-Wno-unused-parameter", "-fvisibility=default"]

_CONFIG = """#ifndef PYSWEEP_MODEL_CONFIG_H
#define PYSWEEP_MODEL_CONFIG_H
#define MODEL_IDENTIFIER pysweep_variational
#define MODEL_GUID "variational"
#define MODEL_N_STATES {ny}
#define MODEL_N_PARAMS {n_p}
#define MODEL_DEFAULT_TOLERANCE 1e-08
#endif
"""

_DRIVER = r"""
/* The augmented system y = [x; V] as the integrator's model (names mapped by model.h). */
int model_derivatives(double t, const double *x, const double *p, double *dx)
{
    const casadi_real *arg[3];
    casadi_real *res[1];
    casadi_real w[PYSWEEP_SZ_W + 1];
    casadi_int iw[PYSWEEP_SZ_IW + 1];
    double tt = t;
    arg[0] = &tt;
    arg[1] = x;
    arg[2] = p;
    res[0] = dx;
    return pysweep_var_rhs(arg, res, iw, w, 0);
}

size_t pysweep_var_ctx_size(void) { return sizeof(dopri5_ctx); }

void pysweep_var_init(void *ctx, double rtol) { dopri5_init((dopri5_ctx *)ctx, rtol, rtol); }

/* f(t, x) (the model alone, V = 0) into f: the check against the FMU's der(x). */
int pysweep_var_f(const double *p, const double *x, double t, double *f)
{
    double y[MODEL_N_STATES], dy[MODEL_N_STATES];
    int i;
    for (i = 0; i < MODEL_N_STATES; i++) y[i] = i < PYSWEEP_N ? x[i] : 0.0;
    if (model_derivatives(t, y, p, dy) != 0) return 1;
    for (i = 0; i < PYSWEEP_N; i++) f[i] = dy[i];
    return 0;
}

/* Intervals k0 .. k1-1 of length dt ending at t_base + (j+1) dt, from y = [x; V] (V column-major,
 * orthonormal columns) at *t; after each, V = Q R by modified Gram-Schmidt twice, logs[(j-k0) K + i]
 * = ln R_ii, V = Q. Returns 0, -1 (a non-finite or zero column) or the integrator's code; *done =
 * intervals completed, *t and y at the last completed one. */
int pysweep_var_intervals(void *vctx, const double *p, double *y, double *t, double t_base, double dt,
                          long k0, long k1, double *logs, long *done)
{
    dopri5_ctx *ctx = (dopri5_ctx *)vctx;
    double ys[MODEL_N_STATES];
    long j;
    int c, b, pass, i, st;
    *done = 0;
    for (j = k0; j < k1; j++) {
        double t1 = t_base + (double)(j + 1) * dt, reached;
        memcpy(ys, y, sizeof(ys));
        st = dopri5_integrate(ctx, *t, t1, ys, p, &reached);
        if (st != DOPRI5_OK) return st;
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
        for (i = 0; i < PYSWEEP_N; i++)
            if (!isfinite(ys[i])) return -1;
        memcpy(y, ys, sizeof(ys));
        *t = t1;
        dopri5_invalidate_cache(ctx); /* V changed: the step size carries on, the derivative does not */
        (*done)++;
    }
    return 0;
}

void pysweep_var_counters(const void *vctx, long *out)
{
    const dopri5_ctx *ctx = (const dopri5_ctx *)vctx;
    out[0] = ctx->n_rhs;
    out[1] = ctx->n_accept;
    out[2] = ctx->n_reject;
}
"""


class KernelMismatch(PysweepError):
    """The compiled right-hand side differs from the FMU's ``der(x)``: the kernel is not used."""


def kernel_cache_dir() -> Path:
    return default_cache_dir() / "kernels"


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
    """The C source of the kernel (generated right-hand side + driver); dopri5.c is compiled with it."""
    import casadi as ca

    fn = variational_function(functions, n_exponents)
    with tempfile.TemporaryDirectory(prefix="pysweep-vgen-") as tmp:
        gen = ca.CodeGenerator("pysweep_var.c", {"with_header": False, "with_mem": False})
        gen.add(fn)
        gen.generate(tmp + os.sep)
        body = Path(tmp, "pysweep_var.c").read_text()
    N = functions.n_states
    head = (f"/* pysweep variational kernel v{KERNEL_VERSION} */\n#include <math.h>\n#include <string.h>\n"
            f"#include <stddef.h>\n#include \"dopri5.h\"\n#define PYSWEEP_N {N}\n#define PYSWEEP_K {int(n_exponents)}\n"
            f"#define PYSWEEP_SZ_W {int(fn.sz_w())}\n#define PYSWEEP_SZ_IW {int(fn.sz_iw())}\n")
    return head + body + _DRIVER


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
    """``-> (VariationalKernel | None, message)``: the kernel for ``functions`` (a ModelFunctions
    with a CasADi graph) and ``n_exponents`` tangent vectors, generated, compiled and cached on first
    use; ``None`` and the reason when that is not possible (the caller then uses twin runs)."""
    from pysweep.errors import ToolchainError

    if getattr(functions, "casadi_function", None) is None:
        return None, "the model functions have no CasADi graph"
    try:
        cc = find_c_compiler(cc)
        version = subprocess.run([cc, "--version"], capture_output=True, text=True, check=True).stdout
    except ToolchainError as exc:
        return None, f"no C compiler ({exc.message})"
    except (OSError, subprocess.CalledProcessError) as exc:
        return None, f"the C compiler {cc} does not run ({exc})"
    N, n_p = functions.n_states, len(functions.parameter_names)
    source = generate_source(functions, n_exponents)
    config = _CONFIG.format(ny=N * (n_exponents + 1), n_p=n_p)
    glue = "".join((GLUE_DIR / f).read_text() for f in ("dopri5.c", "dopri5.h", "model.h"))
    digest = hashlib.sha256("\0".join([source, config, glue, version, " ".join(_FLAGS)]).encode()).hexdigest()
    target = Path(cache_dir or kernel_cache_dir()) / f"variational-{digest[:24]}.so"
    reused = target.is_file()
    if not reused:
        try:
            _compile_with_config(source, config, cc, target)
        except (PysweepError, OSError) as exc:
            return None, str(exc)
    try:
        lib = ctypes.CDLL(str(target))
    except OSError as exc:
        return None, f"the variational kernel at {target} does not load ({exc})"
    vp, d, lg = ctypes.c_void_p, ctypes.c_double, ctypes.c_long
    signatures = {"pysweep_var_ctx_size": (ctypes.c_size_t, []), "pysweep_var_init": (None, [vp, d]),
                  "pysweep_var_f": (ctypes.c_int, [vp, vp, d, vp]),
                  "pysweep_var_intervals": (ctypes.c_int, [vp, vp, vp, vp, d, d, lg, lg, vp, vp]),
                  "pysweep_var_counters": (None, [vp, vp])}
    for name, (restype, argtypes) in signatures.items():
        getattr(lib, name).restype = restype
        getattr(lib, name).argtypes = argtypes
    return (VariationalKernel(target, reused, N, int(n_exponents), n_p, lib),
            f"compiled variational kernel {target.name} ({'reused' if reused else 'built'}; {cc})")


def _compile_with_config(source: str, config: str, cc: str, target: Path) -> None:
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="pysweep-vkernel-", dir=target.parent) as tmp:
        Path(tmp, "model_config.h").write_text(config)
        src = Path(tmp) / "variational.c"
        src.write_text(source)
        so = Path(tmp) / target.name
        cmd = [cc, *_FLAGS, "-I", tmp, "-I", str(GLUE_DIR), "-o", str(so), str(src), str(GLUE_DIR / "dopri5.c"), "-lm"]
        r = subprocess.run(cmd, capture_output=True, text=True)
        if r.returncode != 0:
            raise PysweepError(f"compiling the variational kernel failed: {r.stderr.strip()[:2000]}")
        os.replace(so, target)  # atomic: concurrent builders write the same content


# ----------------------------------------------------------------------------------------------
# the model of an FMU: its own Modelica sources
# ----------------------------------------------------------------------------------------------

def functions_of_fmu(fmu_path) -> tuple[object | None, str]:
    """``-> (ModelFunctions | None, message)``: the model functions compiled from the Modelica
    sources the FMU carries (``documentation/modelica``, class ``modelName``); None and the reason
    if it carries none or they do not compile."""
    from pysweep.build.compiler import compile_model
    from pysweep.modelfunctions import ModelFunctions

    try:
        with zipfile.ZipFile(fmu_path) as z:
            names = [n for n in z.namelist() if n.startswith("documentation/modelica/") and n.endswith(".mo")]
            if not names:
                return None, "the FMU carries no Modelica sources (documentation/modelica)"
            from fmpy import read_model_description

            model = read_model_description(str(fmu_path)).modelName
            parts = model.split(".")
            with tempfile.TemporaryDirectory(prefix="pysweep-fmu-mo-") as tmp:
                root = Path(tmp, *parts[:1]) if len(parts) > 1 else Path(tmp)
                for n in names:
                    rel = Path(n).relative_to("documentation/modelica")
                    if rel.is_absolute() or ".." in rel.parts:
                        return None, f"the FMU's Modelica source name {n!r} is not a plain relative path"
                    dest = root / rel
                    dest.parent.mkdir(parents=True, exist_ok=True)
                    dest.write_bytes(z.read(n))
                mo = root.joinpath(*parts[1:-1], parts[-1] + ".mo") if len(parts) > 1 else root / (model + ".mo")
                if not mo.is_file():
                    return None, f"the FMU's Modelica sources have no file for {model}"
                return ModelFunctions.from_compiled(compile_model(mo, model)), f"model {model} from the FMU's sources"
    except (OSError, zipfile.BadZipFile, PysweepError) as exc:
        return None, f"the FMU's Modelica sources do not compile ({str(exc).splitlines()[0]})"


_kernels: dict = {}
_kernels_lock = threading.Lock()


def kernel_for(fmu_path, fmu_sha256: str, n_exponents: int):
    """``-> (KernelBinding | None, message)``: the model functions and compiled kernel of the FMU
    with this sha256 (one per process; a pure function of the FMU's bytes and k)."""
    key = (str(default_cache_dir()), fmu_sha256, int(n_exponents))
    with _kernels_lock:
        if key not in _kernels:
            functions, message = functions_of_fmu(fmu_path)
            kernel = None
            if functions is not None:
                kernel, message = compile_kernel(functions, n_exponents)
            _kernels[key] = (None if kernel is None else KernelBinding(functions, kernel), message)
        return _kernels[key]


@dataclass(frozen=True)
class KernelBinding:
    functions: object
    kernel: VariationalKernel

    def parameter_vector(self, system) -> np.ndarray:
        """The model's parameter vector for the FMU system's current values (calculated entries are
        recomputed inside the kernel; their values here are the defaults)."""
        fn = self.functions
        settable = set(fn.settable_names)
        return np.array([system.parameter_value(n) if n in settable else fn.defaults[n]
                         for n in fn.parameter_names], dtype=float)


VAR_BLOCK = 200  # intervals per compiled call: Ctrl-C is seen between blocks


def variational_spectrum(system, binding: KernelBinding | None = None, *, state, t0: float = 0.0, omega: float,
                         n_periods: int = 1000, n_blocks: int = 10, tol: float | None = None,
                         n_exponents: int | None = None, derivative=None):
    """variational_spectrum(system, binding=None, *, state, t0=0.0, omega, n_periods=1000, n_blocks=10,
    tol=2e-3, n_exponents=None, derivative=None) -> LyapunovResult

    ``binding``: the FMU's model functions and kernel (default ``kernel_for`` the system's FMU and
    ``n_exponents``, default all N). The leading ``n_exponents`` (default the kernel's k) Lyapunov exponents of the forced FMU system
    at ``state`` (N,), time ``t0``, from the variational equations (module docstring), renormalised
    every forcing period T = 2π/ω, averaged over ``n_periods`` periods (no transient: ``state`` is
    the point's transient state). The layout, spread, blocks and class are those of
    ``lyapunov.lyapunov_spectrum``; ``settings["method"] = "variational"``. ``derivative``: the
    FMU's (t, der(x) (N,)) at ``state`` if the caller has it (a sweep records it); otherwise
    ``system`` is re-initialised at ``state`` to read it.

    Raises:
        KernelMismatch: the kernel's f differs from the FMU's der(x) at ``state`` (the kernel is
            not the FMU's model).
        PysweepError: no kernel for this FMU (no Modelica sources in it, no C compiler), with why.
    """
    from pysweep.lyapunov import DEFAULT_TOL, spectrum_from_logs

    t_wall = time.perf_counter()
    tol = DEFAULT_TOL if tol is None else tol
    if binding is None:
        binding, why = kernel_for(system.fmu_path, system.file.sha256,
                                 system.n_states if n_exponents is None else int(n_exponents))
        if binding is None:
            raise PysweepError(f"no variational kernel for {system.fmu_path}: {why}")
    kern = binding.kernel
    k = kern.n_exponents if n_exponents is None else int(n_exponents)
    if k != kern.n_exponents:
        raise PysweepError(f"the kernel has {kern.n_exponents} tangent vectors, {k} exponents were asked")
    N = kern.n_states
    x = np.asarray(state, float).reshape(-1)
    p = binding.parameter_vector(system)
    if derivative is None:
        system.reinit(x, t0)
        derivative = (t0, system.state_and_derivative()[N:])
    t_check, fmu_dx = float(derivative[0]), np.asarray(derivative[1], float)
    dx = kern.derivative(p, x, t_check)
    scale = max(1.0, float(np.max(np.abs(fmu_dx))))
    if not np.all(np.abs(dx - fmu_dx) <= MATCH_RTOL * scale):
        raise KernelMismatch(f"the compiled model's der(x) differs from the FMU's at t = {t_check:g} by "
                             f"{float(np.max(np.abs(dx - fmu_dx))):.3g} (relative to {scale:.3g}): twin runs are used")
    T = 2 * math.pi / float(omega)
    n_int = int(n_periods)
    y = np.zeros(N * (k + 1))
    y[:N] = x
    y[N:] = np.eye(N)[:, :k].T.reshape(-1)  # columns of V contiguous (column-major)
    ctx = kern.new_context(system.tolerance)
    logs = np.zeros((n_int, k))
    t, done, status, message = float(t0), 0, "ok", ""
    while done < n_int:
        n, code, t = kern.intervals(ctx, p, y, t, t0, T, done, min(n_int, done + VAR_BLOCK), logs)
        done += n
        if code:
            status = "failed"
            message = (f"non-finite tangent or state at t = {t:g}" if code == -1 else
                       f"the variational integration failed at t = {t:g} (Dormand-Prince code {code})")
            break
    n_rhs, n_acc, n_rej = kern.counters(ctx)
    settings = dict(method="variational", omega=float(omega), n_periods=int(n_periods), dt=T, n_blocks=n_blocks,
                    tol=tol, t0=t0, n_exponents=k, tolerance=system.tolerance, n_rhs=n_rhs, n_accept=n_acc,
                    n_reject=n_rej, kernel=kern.path.name)
    return spectrum_from_logs(logs[:done], T, n_blocks, tol, forced=True, status=status, message=message,
                              final_state=y[:N].copy(), n_steps=n_acc, n_reinits=0, t_wall=t_wall, settings=settings,
                              fmu_path=str(system.fmu_path), parameters=dict(system.parameters))


# ----------------------------------------------------------------------------------------------
# the fast path of the sweeps: the variational spectrum where its class is clear, twin runs elsewhere
# ----------------------------------------------------------------------------------------------

#: the variational estimate decides a point's class only far from the thresholds ±tol: λ₁ farther
#: than max(BAND_SPREADS · spread₁, BAND_MIN · tol) from both below +tol, or more than
#: CHAOS_SPREADS · spread₁ above it. Measured against twin runs on 162 unsafe points of the
#: nominal chart: a quasi-periodic point's λ₁ agrees to ≤ 2.4e-6 (far below its spread), a
#: chaotic one's differs by about its spread, at most 5.5 spreads. Every other point gets the twin
#: runs' spectrum (the reference method).
BAND_SPREADS = 2.0
BAND_MIN = 0.1
CHAOS_SPREADS = 8.0


def is_decisive(result) -> bool:
    """True if a variational ``result``'s class is kept (the bands above): finite and λ₁ far from
    the thresholds."""
    if not result.success or not np.all(np.isfinite(result.state_exponents)):
        return False
    lam1, tol = float(result.state_exponents[0]), float(result.tol)
    spread1 = float(result.spread[1 if result.phase_index == 0 else 0])  # λ₁'s (the phase entry is 0)
    if lam1 > tol:
        return lam1 - tol > CHAOS_SPREADS * spread1
    band = max(BAND_SPREADS * spread1, BAND_MIN * tol)
    return lam1 < tol - band and abs(lam1 + tol) > band


def sweep_spectrum(twins, *, state, omega: float | None, period: float | None, kw: dict, derivative=None):
    """The spectrum of one sweep point by ``lyapunov_method="variational"``: the variational
    equations (compiled from the FMU's own Modelica sources) where ``is_decisive``, else
    ``lyapunov.lyapunov_spectrum`` on ``twins`` with the same keywords — as for an autonomous
    system, a renormalisation interval other than one period, an FMU without sources or a kernel
    that does not match the FMU. ``settings["method"]`` says which one gave the result.
    ``derivative``: the FMU's (t, der(x)) at ``state`` (``variational_spectrum``); without it the
    check re-initialises a separate instance, never the twins (their compiled loop needs them
    untouched)."""
    from pysweep.lyapunov import lyapunov_spectrum

    twins.sync_parameters()
    system = twins.base  # a clone with the point's parameters, only read here
    usable = (period is None and omega is not None and kw.get("dt") is None and not kw.get("progress")
              and kw.get("n_transient", 0) == 0 and kw.get("t_transient") is None)
    k = kw.get("n_exponents") or system.n_states
    if usable:
        binding, _ = kernel_for(system.fmu_path, system.file.sha256, k)
        if binding is not None and binding.kernel.n_states == system.n_states:
            try:
                if derivative is None:
                    checker = twins.system.clone()
                    try:
                        checker.configure(system.parameters, system.start_values)
                        checker.reinit(state, 0.0)
                        derivative = (0.0, checker.state_and_derivative()[system.n_states:])
                    finally:
                        checker.close()
                res = variational_spectrum(system, binding, state=state, t0=0.0, omega=omega,
                                           n_periods=kw.get("n_periods", 1000), n_blocks=kw.get("n_blocks", 10),
                                           tol=kw.get("tol"), n_exponents=k, derivative=derivative)
            except KernelMismatch:
                res = None
            if res is not None and is_decisive(res):
                return res
    return lyapunov_spectrum(twins, state=state, n_transient=0, omega=omega, period=period, **kw)

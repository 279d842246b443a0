"""Compiled batch kernels of the stability chart, generated from the model: the HBM residual with
its Jacobians, and the RK4 monodromy, as C code from CasADi, compiled once and called in batches
through ctypes (the fast path of :func:`pysweep.hbm.batch_continuation.batch_continuation`).

What is generated (CasADi's C code generation of SX functions built from
:attr:`pysweep.modelfunctions.ModelFunctions.casadi_function`, i.e. from the ``.mo`` file):

* ``res(X, p) -> (R, ∂R/∂X, ∂R/∂p_c)``: the AFT residual of :class:`pysweep.hbm.residual.HBMProblem`
  (R = Ω D X − Γ⁺ f(θ_j/Ω, Γ X, p)) and its exact derivatives (CasADi AD), for the continuation
  parameter c;
* ``jsamp(X, p)``: the nonzeros of ∂f/∂x at the 2(d−1)H+1 phases of
  :func:`pysweep.hbm.floquet.batched_monodromy`;
* ``step(Φ, J samples, s_0, s_1, s_2, h) -> Φ'``: one classical RK4 step of Φ' = J(t) Φ with the
  Jacobian at the three RK4 nodes synthesised from the samples (weights s_i, rows of the same
  synthesis matrix as the reference), using the structural sparsity of ∂f/∂x.

A small model-independent C driver loops over the batch (and, for the monodromy, over the RK4
steps). So the fast path does the reference path's arithmetic in another order: results agree to
rounding (tests/hbm/test_kernels.py). Compiled with the FMU build's flags
(:data:`pysweep.build.builder.CFLAGS`: -O2 -Wall -Wextra -Werror) plus ``-Wno-unused-parameter``
(CasADi's functions share one signature). The shared library is cached in ``<FMU cache>/kernels/`` under the sha256 of its
source, compiler and flags, written atomically; without a C compiler (or if compiling fails)
:func:`compiled_hbm` returns ``None`` with the reason and the caller uses the NumPy reference path.
"""
from __future__ import annotations

import ctypes
import hashlib
import os
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pysweep.build.builder import CFLAGS, find_c_compiler
from pysweep.build.cache import default_cache_dir
from pysweep.errors import PysweepError
from pysweep.hbm.floquet import rk4_node_phases

KERNEL_VERSION = 1  # bump when the generated code or the driver changes meaning
# CasADi's generated functions share one signature and leave some parameters unused; everything
# else of the FMU build's -Wall -Wextra -Werror stays on
_RELAXED = ["-Wno-unused-parameter"]
_OPENMP = ["-fopenmp"]  # tried first; without it the pragmas are ignored (-Wno-unknown-pragmas)

_DRIVER = r"""
/* ---- pysweep batch driver (model independent): loops over the batch, OpenMP threads when
   compiled with -fopenmp; every batch element is independent, so results do not depend on the
   number of threads ---- */
static int pysweep_threads = 1;

int pysweep_set_threads(int n) {
  pysweep_threads = n < 1 ? 1 : n;
  return pysweep_threads;
}

static int pysweep_work(int (*work)(casadi_int*, casadi_int*, casadi_int*, casadi_int*),
                        casadi_int *sz_iw, casadi_int *sz_w) {
  casadi_int sz_arg, sz_res;
  return work(&sz_arg, &sz_res, sz_iw, sz_w);
}

int pysweep_res_batch(long long B, const double *X, const double *P, double *R, double *Jx, double *Jc) {
  casadi_int sz_iw, sz_w;
  int status = 0;
  if (pysweep_work(pysweep_res_work, &sz_iw, &sz_w)) return 1;
#pragma omp parallel num_threads(pysweep_threads)
  {
    long long b;
    const casadi_real *arg[2];
    casadi_real *res[3];
    casadi_int *iw = (casadi_int*)malloc(sizeof(casadi_int) * (size_t)(sz_iw + 1));
    casadi_real *w = (casadi_real*)malloc(sizeof(casadi_real) * (size_t)(sz_w + 1));
    if (!iw || !w) {
#pragma omp atomic write
      status = 2;
    }
#pragma omp for schedule(static)
    for (b = 0; b < B; ++b) {
      if (!iw || !w) continue;
      arg[0] = X + b * PYSWEEP_SIZE;
      arg[1] = P + b * PYSWEEP_NP;
      res[0] = R + b * PYSWEEP_SIZE;
      res[1] = Jx + b * PYSWEEP_SIZE * PYSWEEP_SIZE;
      res[2] = Jc + b * PYSWEEP_SIZE;
      if (pysweep_res(arg, res, iw, w, 0)) {
#pragma omp atomic write
        status = 3;
      }
    }
    free(iw);
    free(w);
  }
  return status;
}

int pysweep_mono_batch(long long B, const double *X, const double *P, const double *S, double *Phi) {
  casadi_int iw1, w1, iw2, w2;
  int status = 0;
  if (pysweep_work(pysweep_jsamp_work, &iw1, &w1) || pysweep_work(pysweep_step_work, &iw2, &w2)) return 1;
  if (iw2 > iw1) iw1 = iw2;
  if (w2 > w1) w1 = w2;
#pragma omp parallel num_threads(pysweep_threads)
  {
    long long b;
    int k, i;
    const casadi_real *arg[6];
    casadi_real *res[1];
    casadi_real h, *tmp;
    casadi_int *iw = (casadi_int*)malloc(sizeof(casadi_int) * (size_t)(iw1 + 1));
    casadi_real *w = (casadi_real*)malloc(sizeof(casadi_real) * (size_t)(w1 + 1));
    casadi_real *Js = (casadi_real*)malloc(sizeof(casadi_real) * (size_t)(PYSWEEP_NJ * PYSWEEP_NNZ + 1));
    casadi_real *A = (casadi_real*)malloc(sizeof(casadi_real) * (size_t)(PYSWEEP_N * PYSWEEP_N));
    casadi_real *Bm = (casadi_real*)malloc(sizeof(casadi_real) * (size_t)(PYSWEEP_N * PYSWEEP_N));
    int ok = iw && w && Js && A && Bm;
    if (!ok) {
#pragma omp atomic write
      status = 2;
    }
#pragma omp for schedule(static)
    for (b = 0; b < B; ++b) {
      if (!ok) continue;
      arg[0] = X + b * PYSWEEP_SIZE;
      arg[1] = P + b * PYSWEEP_NP;
      res[0] = Js;
      if (pysweep_jsamp(arg, res, iw, w, 0)) {
#pragma omp atomic write
        status = 3;
        continue;
      }
      /* h = (2 pi / Omega) / n_steps, as the reference */
      h = (6.283185307179586 / P[b * PYSWEEP_NP + PYSWEEP_FI]) / PYSWEEP_NSTEPS;
      for (i = 0; i < PYSWEEP_N * PYSWEEP_N; ++i) A[i] = (i % (PYSWEEP_N + 1)) == 0 ? 1.0 : 0.0;
      for (k = 0; k < PYSWEEP_NSTEPS; ++k) {
        arg[0] = A;
        arg[1] = Js;
        arg[2] = S + (2 * k) * PYSWEEP_NJ;
        arg[3] = S + (2 * k + 1) * PYSWEEP_NJ;
        arg[4] = S + (2 * k + 2) * PYSWEEP_NJ;
        arg[5] = &h;
        res[0] = Bm;
        if (pysweep_step(arg, res, iw, w, 0)) {
#pragma omp atomic write
          status = 3;
        }
        tmp = A; A = Bm; Bm = tmp;
      }
      /* column-major -> row-major */
      for (i = 0; i < PYSWEEP_N * PYSWEEP_N; ++i)
        Phi[b * PYSWEEP_N * PYSWEEP_N + (i % PYSWEEP_N) * PYSWEEP_N + i / PYSWEEP_N] = A[i];
    }
    free(iw); free(w); free(Js); free(A); free(Bm);
  }
  return status;
}
/* Gaussian elimination with partial pivoting, A row-major n x n (destroyed), b overwritten by x;
   1 on a zero pivot */
static int pysweep_lu_solve(int n, double *A, double *b) {
  int i, j, k, piv;
  double m, t;
  for (k = 0; k < n; ++k) {
    piv = k;
    for (i = k + 1; i < n; ++i) if (fabs(A[i * n + k]) > fabs(A[piv * n + k])) piv = i;
    if (A[piv * n + k] == 0.0) return 1;
    if (piv != k) {
      for (j = 0; j < n; ++j) { t = A[k * n + j]; A[k * n + j] = A[piv * n + j]; A[piv * n + j] = t; }
      t = b[k]; b[k] = b[piv]; b[piv] = t;
    }
    for (i = k + 1; i < n; ++i) {
      m = A[i * n + k] / A[k * n + k];
      if (m == 0.0) continue;
      for (j = k + 1; j < n; ++j) A[i * n + j] -= m * A[k * n + j];
      b[i] -= m * b[k];
    }
  }
  for (i = n - 1; i >= 0; --i) {
    t = b[i];
    for (j = i + 1; j < n; ++j) t -= A[i * n + j] * b[j];
    b[i] = t / A[i * n + i];
  }
  return 0;
}

/* the scaled augmented system at U = (X / xs, lam / lam_scale): rows 0..N-1 = [Jx xs, Jc lam_scale]
   (row-major, N+1 columns), R; returns 0 when every entry is finite */
static int pysweep_scaled(const double *U, const double *Pb, double xs, double lam_scale, double *A,
                          double *R, double *work, casadi_int *iw, casadi_real *w) {
  const casadi_real *arg[2];
  casadi_real *res[3];
  double *X = work, *Q = work + PYSWEEP_SIZE, *Jx = Q + PYSWEEP_NP, *Jc = Jx + PYSWEEP_SIZE * PYSWEEP_SIZE;
  int i, j, finite = 1;
  for (i = 0; i < PYSWEEP_SIZE; ++i) X[i] = U[i] * xs;
  for (i = 0; i < PYSWEEP_NP; ++i) Q[i] = Pb[i];
  Q[PYSWEEP_C] = U[PYSWEEP_SIZE] * lam_scale;
  arg[0] = X; arg[1] = Q; res[0] = R; res[1] = Jx; res[2] = Jc;
  if (pysweep_res(arg, res, iw, w, 0)) return 1;
  for (i = 0; i < PYSWEEP_SIZE; ++i) {
    for (j = 0; j < PYSWEEP_SIZE; ++j) A[i * (PYSWEEP_SIZE + 1) + j] = Jx[j * PYSWEEP_SIZE + i] * xs;
    A[i * (PYSWEEP_SIZE + 1) + PYSWEEP_SIZE] = Jc[i] * lam_scale;
  }
  for (i = 0; i < PYSWEEP_SIZE * (PYSWEEP_SIZE + 1); ++i) finite &= isfinite(A[i]) ? 1 : 0;
  for (i = 0; i < PYSWEEP_SIZE; ++i) finite &= isfinite(R[i]) ? 1 : 0;
  return finite ? 0 : 2;
}

#define PYSWEEP_NU (PYSWEEP_SIZE + 1)
#define PYSWEEP_SCRATCH (PYSWEEP_SIZE + PYSWEEP_NP + PYSWEEP_SIZE * PYSWEEP_SIZE + PYSWEEP_SIZE)

/* one Newton correction of the pseudo-arclength system for every element:
   [Ju; t0] dv = -[R; t0.(V - u0) - h]; ok = 0 where a value is not finite or the matrix singular
   (dv = 0 there) */
int pysweep_newton_batch(long long B, const double *V, const double *U0, const double *T0, const double *Hs,
                         const double *XS, const double *P, double lam_scale, double *DV, double *OK) {
  casadi_int sz_iw, sz_w;
  int status = 0;
  if (pysweep_work(pysweep_res_work, &sz_iw, &sz_w)) return 1;
#pragma omp parallel num_threads(pysweep_threads)
  {
    long long b;
    int i, r;
    double g;
    casadi_int *iw = (casadi_int*)malloc(sizeof(casadi_int) * (size_t)(sz_iw + 1));
    casadi_real *w = (casadi_real*)malloc(sizeof(casadi_real) * (size_t)(sz_w + 1));
    double *A = (double*)malloc(sizeof(double) * PYSWEEP_NU * PYSWEEP_NU);
    double *rhs = (double*)malloc(sizeof(double) * PYSWEEP_NU);
    double *work = (double*)malloc(sizeof(double) * PYSWEEP_SCRATCH);
    int ok = iw && w && A && rhs && work;
    if (!ok) {
#pragma omp atomic write
      status = 2;
    }
#pragma omp for schedule(static)
    for (b = 0; b < B; ++b) {
      const double *v = V + b * PYSWEEP_NU, *u0 = U0 + b * PYSWEEP_NU, *t0 = T0 + b * PYSWEEP_NU;
      double *dv = DV + b * PYSWEEP_NU;
      if (!ok) continue;
      for (i = 0; i < PYSWEEP_NU; ++i) dv[i] = 0.0;
      OK[b] = 0.0;
      r = pysweep_scaled(v, P + b * PYSWEEP_NP, XS[b], lam_scale, A, rhs, work, iw, w);
      if (r == 1) {
#pragma omp atomic write
        status = 3;
      }
      if (r) continue;
      g = 0.0;
      for (i = 0; i < PYSWEEP_NU; ++i) g += t0[i] * (v[i] - u0[i]);
      g -= Hs[b];
      if (!isfinite(g)) continue;
      for (i = 0; i < PYSWEEP_SIZE; ++i) rhs[i] = -rhs[i];
      rhs[PYSWEEP_SIZE] = -g;
      for (i = 0; i < PYSWEEP_NU; ++i) A[PYSWEEP_SIZE * PYSWEEP_NU + i] = t0[i];
      if (pysweep_lu_solve(PYSWEEP_NU, A, rhs)) continue;
      for (i = 0; i < PYSWEEP_NU; ++i) dv[i] = rhs[i];
      OK[b] = 1.0;
    }
    free(iw); free(w); free(A); free(rhs); free(work);
  }
  return status;
}

/* unit tangent at V: [Ju; prev] t = e_N, t / |t|, oriented along prev; NaN where that fails */
int pysweep_tangent_batch(long long B, const double *V, const double *PREV, const double *XS, const double *P,
                          double lam_scale, double *TAU) {
  casadi_int sz_iw, sz_w;
  int status = 0;
  if (pysweep_work(pysweep_res_work, &sz_iw, &sz_w)) return 1;
#pragma omp parallel num_threads(pysweep_threads)
  {
    long long b;
    int i, r;
    double nrm, dot;
    casadi_int *iw = (casadi_int*)malloc(sizeof(casadi_int) * (size_t)(sz_iw + 1));
    casadi_real *w = (casadi_real*)malloc(sizeof(casadi_real) * (size_t)(sz_w + 1));
    double *A = (double*)malloc(sizeof(double) * PYSWEEP_NU * PYSWEEP_NU);
    double *rhs = (double*)malloc(sizeof(double) * PYSWEEP_NU);
    double *work = (double*)malloc(sizeof(double) * PYSWEEP_SCRATCH);
    int ok = iw && w && A && rhs && work;
    if (!ok) {
#pragma omp atomic write
      status = 2;
    }
#pragma omp for schedule(static)
    for (b = 0; b < B; ++b) {
      const double *prev = PREV + b * PYSWEEP_NU;
      double *t = TAU + b * PYSWEEP_NU;
      if (!ok) continue;
      for (i = 0; i < PYSWEEP_NU; ++i) t[i] = NAN;
      r = pysweep_scaled(V + b * PYSWEEP_NU, P + b * PYSWEEP_NP, XS[b], lam_scale, A, rhs, work, iw, w);
      if (r == 1) {
#pragma omp atomic write
        status = 3;
      }
      if (r) continue;
      for (i = 0; i < PYSWEEP_NU; ++i) { A[PYSWEEP_SIZE * PYSWEEP_NU + i] = prev[i]; rhs[i] = 0.0; }
      rhs[PYSWEEP_SIZE] = 1.0;
      if (pysweep_lu_solve(PYSWEEP_NU, A, rhs)) continue;
      nrm = 0.0;
      dot = 0.0;
      for (i = 0; i < PYSWEEP_NU; ++i) nrm += rhs[i] * rhs[i];
      nrm = sqrt(nrm);
      for (i = 0; i < PYSWEEP_NU; ++i) { rhs[i] /= nrm; dot += rhs[i] * prev[i]; }
      for (i = 0; i < PYSWEEP_NU; ++i) t[i] = dot < 0 ? -rhs[i] : (dot > 0 ? rhs[i] : 0.0 * rhs[i]);
    }
    free(iw); free(w); free(A); free(rhs); free(work);
  }
  return status;
}
"""


def kernel_cache_dir() -> Path:
    """``<FMU cache>/kernels`` (``$PYSWEEP_CACHE_DIR`` overrides the FMU cache, as for FMUs)."""
    return default_cache_dir() / "kernels"


def _casadi_functions(problem, parameter: str, n_steps: int):
    """The three SX functions (see the module docstring), built from the model's CasADi graph."""
    import casadi as ca

    fns = problem.functions
    allf = fns.casadi_function  # [t, x, p] -> [f, df/dx, df/dt, df/dp]
    L = problem.layout
    K, n, N = L.n_coefficients, problem.n_states, L.n_samples
    size, n_p = problem.size, len(fns.parameter_names)
    fi = problem.frequency_index
    c = fns.parameter_index(parameter)
    X = ca.SX.sym("X", size)
    p = ca.SX.sym("p", n_p)
    pc = ca.SX.sym("pc")
    q = ca.vertcat(*[pc if i == c else p[i] for i in range(n_p)])
    Om = q[fi]
    Xk = [[X[k * n + i] for i in range(n)] for k in range(K)]
    f_samples = []
    for j in range(N):
        x_j = ca.vertcat(*[sum(float(L.synthesis[j, k]) * Xk[k][i] for k in range(K)) for i in range(n)])
        f_samples.append(allf(float(L.theta[j]) / Om, x_j, q)[0])
    R = []
    for k in range(K):
        for i in range(n):
            dx = sum(float(L.derivative[k, m]) * Xk[m][i] for m in range(K) if L.derivative[k, m] != 0)
            proj = sum(float(L.analysis[k, j]) * f_samples[j][i] for j in range(N))
            R.append(Om * dx - proj)
    R = ca.vertcat(*R)
    Jx = ca.densify(ca.jacobian(R, X))
    Jc = ca.densify(ca.jacobian(R, pc))
    sub = lambda e: ca.substitute(e, pc, p[c])  # noqa: E731
    opts = {"cse": True}
    res = ca.Function("pysweep_res", [X, p], [sub(R), sub(Jx), sub(Jc)], opts)

    # monodromy: J samples (as batched_monodromy), then RK4 steps with synthesised node values
    d = problem.degree
    Hj = max(1, (d - 1) * problem.n_harmonics)
    Nj = 2 * Hj + 1
    th = 2 * np.pi * np.arange(Nj) / Nj
    OmP = p[fi]
    sp = None
    Js = []
    for j in range(Nj):
        x_j = ca.vertcat(*[X[i] + sum(float(np.cos(m * th[j])) * X[(2 * m - 1) * n + i]
                                      + float(np.sin(m * th[j])) * X[2 * m * n + i]
                                      for m in range(1, problem.n_harmonics + 1)) for i in range(n)])
        J = allf(float(th[j]) / OmP, x_j, p)[1]
        sp = J.sparsity() if sp is None else sp
        if J.sparsity() != sp:
            raise PysweepError("internal: the Jacobian's sparsity changes between samples")
        Js.append(ca.vertcat(*J.nonzeros()) if J.nnz() else ca.SX.zeros(0))
    jsamp = ca.Function("pysweep_jsamp", [X, p], [ca.vertcat(*Js)], opts)
    nnz = sp.nnz()
    Phi = ca.SX.sym("Phi", n, n)
    Jsym = ca.SX.sym("Js", Nj * nnz)
    s = [ca.SX.sym(f"s{i}", Nj) for i in range(3)]
    h = ca.SX.sym("h")

    def node(w):
        nz = [sum(w[j] * Jsym[j * nnz + qq] for j in range(Nj)) for qq in range(nnz)]
        return ca.SX(sp, ca.vertcat(*nz)) if nnz else ca.SX(n, n)

    J0, J1, J2 = node(s[0]), node(s[1]), node(s[2])
    k1 = ca.mtimes(J0, Phi)
    k2 = ca.mtimes(J1, Phi + 0.5 * h * k1)
    k3 = ca.mtimes(J1, Phi + 0.5 * h * k2)
    k4 = ca.mtimes(J2, Phi + h * k3)
    Phi1 = ca.densify(Phi + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4))
    step = ca.Function("pysweep_step", [Phi, Jsym, s[0], s[1], s[2], h], [Phi1], opts)

    # the synthesis matrix of the reference (node values from samples), rows per node
    A = np.full((2 * Hj + 1, Nj), 1.0 / Nj)
    for m in range(1, Hj + 1):
        A[2 * m - 1] = 2.0 / Nj * np.cos(m * th)
        A[2 * m] = 2.0 / Nj * np.sin(m * th)
    nodes = rk4_node_phases(n_steps)
    G = np.ones((len(nodes), 2 * Hj + 1))
    for m in range(1, Hj + 1):
        G[:, 2 * m - 1] = np.cos(m * nodes)
        G[:, 2 * m] = np.sin(m * nodes)
    S = np.ascontiguousarray(G @ A)
    defines = dict(PYSWEEP_SIZE=size, PYSWEEP_NP=n_p, PYSWEEP_N=n, PYSWEEP_NJ=Nj, PYSWEEP_NNZ=nnz,
                   PYSWEEP_FI=fi, PYSWEEP_NSTEPS=int(n_steps))
    defines["PYSWEEP_C"] = c
    return (res, jsamp, step), S, defines


def generate_source(problem, parameter: str, n_steps: int) -> tuple[str, np.ndarray]:
    """``-> (C source, synthesis matrix S)`` of the kernels for ``problem``, continuation
    ``parameter`` and ``n_steps`` RK4 steps per period."""
    import casadi as ca

    functions, S, defines = _casadi_functions(problem, parameter, n_steps)
    with tempfile.TemporaryDirectory(prefix="pysweep-kgen-") as tmp:
        gen = ca.CodeGenerator("pysweep_kernels.c", {"with_header": False, "with_mem": False})
        for f in functions:
            gen.add(f)
        gen.generate(tmp + os.sep)
        body = Path(tmp, "pysweep_kernels.c").read_text()
    head = "".join(f"#define {k} {v}\n" for k, v in defines.items())
    return f"/* pysweep HBM kernels v{KERNEL_VERSION} */\n#include <math.h>\n#include <stdlib.h>\n" + head + body + _DRIVER, S


@dataclass(frozen=True)
class CompiledHBM:
    """Batch kernels of one HBM problem (see the module docstring): ``full_derivatives(X (B, size),
    P (B, n_parameters)) -> (R, ∂R/∂X, ∂R/∂p_c)`` and ``monodromy(X, P) -> Φ (B, n, n)``, the same
    calls as the reference path. ``path`` of the shared library, ``reused`` from the cache."""

    path: Path
    reused: bool
    size: int
    n_states: int
    n_parameters: int
    n_steps: int
    S: np.ndarray
    _lib: object

    def _call(self, name, *arrays, scalar=None):
        ptr = [np.ascontiguousarray(a, dtype=float).ctypes.data_as(ctypes.POINTER(ctypes.c_double))
               if isinstance(a, np.ndarray) else a for a in arrays]
        if scalar is not None:
            ptr.append(ctypes.c_double(scalar))
        rc = getattr(self._lib, name)(ctypes.c_longlong(arrays[0].shape[0]), *ptr)
        if rc != 0:
            raise PysweepError(f"compiled kernel {name} failed (code {rc})", value=rc)

    def set_threads(self, n: int) -> int:
        """OpenMP threads of the batch loops (default 1; only where compiled with OpenMP)."""
        return int(self._lib.pysweep_set_threads(int(n)))

    def newton_step(self, V, U0, T0, hk, xs, P, lam_scale: float):
        """One pseudo-arclength Newton correction for every row (scaled unknowns U = (X/xs,
        λ/λ_scale) as in ``batch_continuation``): ``-> (dv (B, size+1), ok (B,) bool)``."""
        V, U0, T0 = (np.ascontiguousarray(a, dtype=float) for a in (V, U0, T0))
        hk, xs = np.ascontiguousarray(hk, dtype=float), np.ascontiguousarray(xs, dtype=float)
        P = np.ascontiguousarray(P, dtype=float)
        dv, ok = np.empty_like(V), np.empty(V.shape[0])
        args = [a.ctypes.data_as(ctypes.POINTER(ctypes.c_double)) for a in (V, U0, T0, hk, xs, P)]
        out = [a.ctypes.data_as(ctypes.POINTER(ctypes.c_double)) for a in (dv, ok)]
        rc = self._lib.pysweep_newton_batch(ctypes.c_longlong(V.shape[0]), *args, ctypes.c_double(lam_scale), *out)
        if rc != 0:
            raise PysweepError(f"compiled kernel pysweep_newton_batch failed (code {rc})", value=rc)
        return dv, ok.astype(bool)

    def tangent(self, V, prev, xs, P, lam_scale: float):
        """Unit tangents at V oriented along ``prev`` (NaN rows where the system is singular)."""
        V, prev = np.ascontiguousarray(V, dtype=float), np.ascontiguousarray(prev, dtype=float)
        xs, P = np.ascontiguousarray(xs, dtype=float), np.ascontiguousarray(P, dtype=float)
        tau = np.empty_like(V)
        args = [a.ctypes.data_as(ctypes.POINTER(ctypes.c_double)) for a in (V, prev, xs, P)]
        rc = self._lib.pysweep_tangent_batch(ctypes.c_longlong(V.shape[0]), *args, ctypes.c_double(lam_scale),
                                             tau.ctypes.data_as(ctypes.POINTER(ctypes.c_double)))
        if rc != 0:
            raise PysweepError(f"compiled kernel pysweep_tangent_batch failed (code {rc})", value=rc)
        return tau

    def _inputs(self, X, P):
        X = np.ascontiguousarray(X, dtype=float)
        P = np.ascontiguousarray(np.broadcast_to(P, (X.shape[0], self.n_parameters)), dtype=float)
        return X, P

    def full_derivatives(self, X, P):
        X, P = self._inputs(X, P)
        B, N = X.shape[0], self.size
        R, Jx, Jc = np.empty((B, N)), np.empty((B, N, N)), np.empty((B, N))
        self._call("pysweep_res_batch", X, P, R, Jx, Jc)
        return R, Jx.transpose(0, 2, 1), Jc  # Jx was written column-major

    def monodromy(self, X, P):
        X, P = self._inputs(X, P)
        Phi = np.empty((X.shape[0], self.n_states, self.n_states))
        self._call("pysweep_mono_batch", X, P, self.S, Phi)
        return Phi


def _compile(source: str, cc: str, flags: list[str], target: Path) -> None:
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="pysweep-kernel-", dir=target.parent) as tmp:
        src = Path(tmp) / "kernels.c"
        src.write_text(source)
        so = Path(tmp) / target.name
        r = subprocess.run([cc, *flags, "-o", str(so), str(src), "-lm"], capture_output=True, text=True)
        if r.returncode != 0:
            raise PysweepError(f"compiling the HBM kernels failed: {r.stderr.strip()[:2000]}")
        os.replace(so, target)  # atomic: concurrent builders write the same content


def compiled_hbm(problem, parameter: str, n_steps: int, *, cache_dir=None, cc: str | None = None):
    """``compiled_hbm(problem, parameter, n_steps) -> (CompiledHBM | None, message)``: the compiled
    kernels for ``problem`` (its functions must be a :class:`~pysweep.modelfunctions.ModelFunctions`
    with a CasADi graph), generated, compiled and cached on first use. ``None`` and the reason
    when that is not possible (FMU functions, no C compiler, a compile error): the caller then
    uses the NumPy reference path and says so."""
    from pysweep.errors import ToolchainError

    if getattr(problem.functions, "casadi_function", None) is None:
        return None, "the model functions have no CasADi graph (e.g. an FMU): NumPy reference path"
    try:
        cc = find_c_compiler(cc)
    except ToolchainError as exc:
        return None, f"no C compiler ({exc.message}): NumPy reference path"
    source, S = generate_source(problem, parameter, n_steps)
    try:
        version = subprocess.run([cc, "--version"], capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError) as exc:
        return None, f"the C compiler {cc} does not run ({exc}): NumPy reference path"
    cache = Path(cache_dir) if cache_dir else kernel_cache_dir()
    errors = []
    for extra in (_OPENMP, ["-Wno-unknown-pragmas"]):
        flags = [*CFLAGS, *_RELAXED, *extra]
        digest = hashlib.sha256("\0".join([source, version, " ".join(flags)]).encode()).hexdigest()
        target = cache / f"hbm-{digest[:24]}.so"
        reused = target.is_file()
        if reused:
            break
        try:
            _compile(source, cc, flags, target)
            break
        except (PysweepError, OSError) as exc:
            errors.append(str(exc))
    else:
        return None, f"{errors[-1]}: NumPy reference path"
    try:
        lib = ctypes.CDLL(str(target))
    except OSError as exc:
        return None, f"the compiled kernels at {target} do not load ({exc}): NumPy reference path"
    for name in ("pysweep_res_batch", "pysweep_mono_batch", "pysweep_newton_batch", "pysweep_tangent_batch",
                 "pysweep_set_threads"):
        getattr(lib, name).restype = ctypes.c_int
    kern = CompiledHBM(target, reused, problem.size, problem.n_states, len(problem.functions.parameter_names),
                       int(n_steps), S, lib)
    return kern, f"compiled C kernels {target.name} ({'reused' if reused else 'built'}; {cc})"

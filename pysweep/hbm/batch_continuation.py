"""Batched pseudo-arclength continuation of B independent HBM problems in one parameter (the
columns of a stability chart), with Floquet multipliers at every branch point.

The predictor–corrector is the one of :mod:`pysweep.hbm.predictor_corrector` (the one
:func:`pysweep.hbm.continuation.continuation` runs as a batch of one), here for all columns at once:
one stacked ``np.linalg.solve`` (or one compiled ``newton_step``) per Newton iteration for every
active column, per-column step sizes, columns finishing independently. The multipliers are
post-processing on every accepted point; no fold location (the chart locates folds from the branch
points, :mod:`pysweep.charts.column_analysis`).
"""
from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, replace

import numpy as np

from pysweep.errors import InputError
from pysweep.hbm.floquet import batched_monodromy, hill_exponents
from pysweep.hbm.predictor_corrector import CorrectorSettings, follow, tangent_from_jacobian
from pysweep.hbm.residual import HBMProblem


@dataclass(frozen=True)
class BatchBranches:
    """Branches of a batched continuation: ``lam`` (S, B) and ``X`` (S, B, size) per accepted step
    (NaN where a column had finished), ``multipliers`` (S, B, n) = eig ``monodromy`` (S, B, n, n),
    ``arclength`` (S, B) (chord
    lengths summed, in the scaled variables); per column ``column_status`` (B,) (0 reached the bound,
    1 step limit, 2 step below h_min) and ``n_points`` (B,)."""

    lam: np.ndarray
    X: np.ndarray
    multipliers: np.ndarray
    column_status: np.ndarray
    n_points: np.ndarray
    n_newton: int
    n_rejected: int
    arclength: np.ndarray | None = None
    monodromy: np.ndarray | None = None


@dataclass(frozen=True)
class BatchSettings:
    """The keywords of ``batch_continuation`` (documented there), as one object."""

    x_scale: object = None
    lam_scale: float | None = None
    h0: float = 0.02
    h_max: float = 0.05
    h_min: float = 1e-6
    max_steps: int = 2000
    max_iter: int = 8
    tol: float = 1e-8
    n_steps: int = 48
    stability: str = "monodromy"
    progress: bool = False
    kernels: object = None
    threads: int = 1


def batch_continuation(problem: HBMProblem, P, parameter: str, lam_max: float, *,
                       settings: BatchSettings | None = None, **keywords) -> BatchBranches:
    """``batch_continuation(problem, P (B, n_parameters), parameter, lam_max, ...,
    stability="monodromy")``: pseudo-arclength continuation of B independent HBM problems in
    ``parameter`` from the value in P (with X = 0, which must solve R there, e.g. F = 0) up to
    ``lam_max``; multipliers at every point: ``stability="monodromy"`` (batched RK4, ``n_steps``;
    the monodromy matrices are kept) or ``"hill"`` (Hill's method on the HBM Jacobian the
    continuation has anyway; no monodromy matrices).

    ``kernels``: None (the NumPy reference path: :meth:`HBMProblem.full_derivatives` and
    :func:`pysweep.hbm.floquet.batched_monodromy`) or an object with the same two batch
    evaluations, ``full_derivatives(X, P) -> (R, dR/dX, dR/dparameter)`` and
    ``monodromy(X, P) -> Φ`` (e.g. :class:`pysweep.hbm.kernels.CompiledHBM`, generated C; with its
    ``newton_step`` and ``tangent`` the corrector's linear algebra runs in C too). ``threads``:
    the multipliers (eigenvalues of the monodromy matrices) are computed in that many chunks on
    threads (LAPACK releases the GIL; the values are those of one call). The keywords are the fields
    of ``BatchSettings`` (``settings=`` passes them as one object)."""
    s = replace(settings or BatchSettings(), **keywords)
    x_scale, lam_scale, n_steps, stability, kernels, threads = (s.x_scale, s.lam_scale, s.n_steps, s.stability,
                                                                 s.kernels, s.threads)
    if stability not in ("monodromy", "hill"):
        raise InputError(f"stability = {stability!r}", value=stability,
                         rule="the chart's stability method is 'monodromy' or 'hill'",
                         fix="use stability='monodromy' (default) or 'hill'")
    fns = problem.functions
    c = fns.parameter_index(parameter)
    B, N = P.shape[0], problem.size
    if kernels is None:
        def full_derivatives(X, Q):
            return problem.full_derivatives(X, Q, parameter)

        def monodromy(X, Q):
            return batched_monodromy(problem, X, Q, n_steps=n_steps)
    else:
        full_derivatives, monodromy = kernels.full_derivatives, kernels.monodromy
    P = np.array(P, float)
    lam_scale = lam_scale or max(1.0, abs(lam_max))
    if x_scale is None:
        Pm = P.copy()
        Pm[:, c] = lam_max
        x_scale = np.maximum(1.0, np.max(np.abs(problem.linear_guess(Pm)), axis=1))
    xs = np.broadcast_to(np.asarray(x_scale, float), (B,)).copy()
    # kernels that also do the Newton correction and the tangent in compiled code (one call per
    # iteration for all columns instead of the NumPy assembly and batched solve)
    fused = kernels is not None and hasattr(kernels, "newton_step")
    residual = (_CompiledColumns if fused else _Columns)(full_derivatives, P, c, N, xs, lam_scale, kernels)
    pool = ThreadPoolExecutor(threads) if threads > 1 else None

    def eigvals(A):
        if pool is None or len(A) < 2 * threads:
            return np.linalg.eigvals(A)
        return np.concatenate(list(pool.map(np.linalg.eigvals, np.array_split(A, threads))))

    try:
        return _continue(problem, residual, lam_max, monodromy, eigvals, s)
    finally:
        if pool is not None:
            pool.shutdown()


@dataclass(frozen=True)
class _Columns:
    """The HBM residual of the chart's columns in the scaled variables U = (X/xs, λ/λ_scale) (a
    :class:`~pysweep.hbm.predictor_corrector.BatchResidual`): ``P`` (B, n_parameters), continuation
    parameter index ``c``, ``N`` unknowns, per-column scale ``xs`` (B,)."""

    full_derivatives: object
    P: np.ndarray
    c: int
    N: int
    xs: np.ndarray
    lam_scale: float
    kernels: object = None

    def parameters(self, V, idx):
        Q = self.P[idx].copy()
        Q[:, self.c] = V[:, self.N] * self.lam_scale
        return Q

    def evaluate(self, V, idx):
        R, Jx, Jl = self.full_derivatives(V[:, :self.N] * self.xs[idx, None], self.parameters(V, idx))
        return R, np.concatenate([Jx * self.xs[idx, None, None], (Jl * self.lam_scale)[:, :, None]], axis=2)


@dataclass(frozen=True)
class _CompiledColumns(_Columns):
    """:class:`_Columns` with the compiled kernels' Newton correction and tangent (the linear algebra in C)."""

    def newton_step(self, V, U0, T0, hk, idx):
        return self.kernels.newton_step(V, U0, T0, hk, self.xs[idx], self.P[idx], self.lam_scale)

    def tangent(self, V, prev, idx):
        return self.kernels.tangent(V, prev, self.xs[idx], self.P[idx], self.lam_scale)


@dataclass
class _History:
    """The accepted points of all columns, one row per accepted step (NaN where a column had no
    point), with their multipliers (the stability post-processing) and arclengths (chord lengths
    summed)."""

    problem: HBMProblem
    residual: _Columns
    stability: str
    monodromy: object
    eigvals: object
    lam_max: float
    bar: object = None

    def __post_init__(self):
        self.lam, self.X, self.mu, self.arc, self.phi = [], [], [], [], []
        self.arc_now = np.zeros(self.residual.P.shape[0])

    def record(self, idx, Uk, Juk):
        problem, r = self.problem, self.residual
        B, N = r.P.shape[0], r.N
        arc = np.full(B, np.nan)
        arc[idx] = self.arc_now[idx]
        self.arc.append(arc)
        lam = np.full(B, np.nan)
        X = np.full((B, N), np.nan)
        mu = np.full((B, problem.n_states), np.nan, complex)
        phi = np.full((B, problem.n_states, problem.n_states), np.nan)
        lam[idx] = Uk[:, N] * r.lam_scale
        X[idx] = Uk[:, :N] * r.xs[idx, None]
        Qk = r.parameters(Uk, idx)
        if self.stability == "hill":
            Om = Qk[:, problem.frequency_index]
            lam_h = hill_exponents(problem, Juk[:, :, :N] / r.xs[idx, None, None], Om)
            mu[idx] = np.exp(lam_h * (2 * np.pi / Om)[:, None])
        else:
            phi[idx] = self.monodromy(X[idx], Qk)
            mu[idx] = self.eigvals(phi[idx])
            self.phi.append(phi)
        self.lam.append(lam)
        self.X.append(X)
        self.mu.append(mu)

    def accept(self, a):
        self.arc_now[a.idx] += np.linalg.norm(a.V - a.U0, axis=1)
        self.record(a.idx, a.V, a.jacobian)
        if self.bar is not None:
            self.bar.update(int(np.sum(a.V[:, self.residual.N] * self.residual.lam_scale > self.lam_max)))


def _continue(problem, residual: _Columns, lam_max, monodromy, eigvals, s: BatchSettings):
    """The columns' continuation on the one predictor–corrector, from X = 0 at the parameters P."""
    r = residual
    B, N = r.P.shape[0], problem.size
    U = np.zeros((B, N + 1))
    U[:, N] = r.P[:, r.c] / r.lam_scale
    allidx = np.arange(B)
    _, Ju = r.evaluate(U, allidx)
    prev = np.zeros((B, N + 1))
    prev[:, N] = 1.0
    tau = tangent_from_jacobian(Ju, prev)
    history = _History(problem, r, s.stability, monodromy, eigvals, lam_max)
    history.record(allidx, U, Ju)
    if s.progress:
        from tqdm import tqdm

        history.bar = tqdm(total=B, desc=f"chart: columns done (H={problem.n_harmonics})", leave=False)
    core = CorrectorSettings(h0=s.h0, h_min=s.h_min, h_max=s.h_max, max_steps=s.max_steps, max_iter=s.max_iter,
                             step_tol=s.tol, residual_tol=None, grow=1.5, quick_iter=3, slow_iter=5)
    trace = follow(r, U, tau, (-np.inf, lam_max), r.lam_scale, np.broadcast_to(r.xs[:, None], (B, N)), core,
                   on_accept=history.accept, need_jacobian=s.stability == "hill")
    if history.bar is not None:
        history.bar.close()
    lam = np.array(history.lam)
    return BatchBranches(lam, np.array(history.X), np.array(history.mu), trace.row_status,
                         np.sum(np.isfinite(lam), axis=0), trace.n_iterations, trace.n_rejected,
                         np.array(history.arc), np.array(history.phi) if history.phi else None)

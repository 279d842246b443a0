"""Batched pseudo-arclength continuation of B independent HBM problems in one parameter (the
columns of a stability chart), with Floquet multipliers at every branch point.

The predictor–corrector is that of :func:`pysweep.hbm.continuation.continuation` (Keller's
pseudo-arclength; its step control :func:`~pysweep.hbm.continuation.adapt_step`), run for all
columns at once: one stacked ``np.linalg.solve`` per Newton iteration for every active column,
per-column step sizes, columns finishing independently. No fold location (the chart locates folds
from the branch points, :mod:`pysweep.charts.column_analysis`).
"""
from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, replace

import numpy as np

from pysweep.errors import InputError
from pysweep.hbm.continuation import adapt_step
from pysweep.hbm.floquet import batched_monodromy, hill_exponents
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
    # kernels that also do the Newton correction and the tangent in compiled code (one call per
    # iteration for all columns instead of the NumPy assembly and batched solve)
    fused = kernels is not None and hasattr(kernels, "newton_step")
    P = np.array(P, float)
    lam_scale = lam_scale or max(1.0, abs(lam_max))
    if x_scale is None:
        Pm = P.copy()
        Pm[:, c] = lam_max
        x_scale = np.maximum(1.0, np.max(np.abs(problem.linear_guess(Pm)), axis=1))
    xs = np.broadcast_to(np.asarray(x_scale, float), (B,)).copy()

    def F(U, idx):
        Q = P[idx].copy()
        Q[:, c] = U[:, N] * lam_scale
        R, Jx, Jl = full_derivatives(U[:, :N] * xs[idx, None], Q)
        Ju = np.concatenate([Jx * xs[idx, None, None], (Jl * lam_scale)[:, :, None]], axis=2)
        return R, Ju, Q

    def tangent(Ju, prev):
        A = np.concatenate([Ju, prev[:, None, :]], axis=1)
        rhs = np.zeros(A.shape[:2])
        rhs[:, -1] = 1.0
        t = np.linalg.solve(A, rhs[..., None])[..., 0]
        t /= np.linalg.norm(t, axis=1, keepdims=True)
        return t * np.sign(np.sum(t * prev, axis=1))[:, None]

    pool = ThreadPoolExecutor(threads) if threads > 1 else None

    def eigvals(A):
        if pool is None or len(A) < 2 * threads:
            return np.linalg.eigvals(A)
        return np.concatenate(list(pool.map(np.linalg.eigvals, np.array_split(A, threads))))

    try:
        return _continue(problem, P, c, lam_max, lam_scale, xs, F, tangent, monodromy, fused, eigvals, s)
    finally:
        if pool is not None:
            pool.shutdown()


def _continue(problem, P, c, lam_max, lam_scale, xs, F, tangent, monodromy, fused, eigvals, s: BatchSettings):
    """The predictor-corrector loop of ``batch_continuation`` (its arguments, prepared)."""
    B, N = P.shape[0], problem.size
    kernels, h0, h_max, h_min, max_steps = s.kernels, s.h0, s.h_max, s.h_min, s.max_steps
    max_iter, tol, stability, progress = s.max_iter, s.tol, s.stability, s.progress
    U = np.zeros((B, N + 1))
    U[:, N] = P[:, c] / lam_scale
    allidx = np.arange(B)
    R, Ju, Q = F(U, allidx)
    prev = np.zeros((B, N + 1))
    prev[:, N] = 1.0
    tau = tangent(Ju, prev)
    h = np.full(B, h0)
    active = np.ones(B, bool)
    status = np.ones(B, int)
    lam_hist, X_hist, mu_hist, arc_hist, phi_hist = [], [], [], [], []
    arc_now = np.zeros(B)
    n_newton = n_rej = 0

    def record(idx, Uk, Qk, Juk):
        arc = np.full(B, np.nan)
        arc[idx] = arc_now[idx]
        arc_hist.append(arc)
        lam = np.full(B, np.nan)
        X = np.full((B, N), np.nan)
        mu = np.full((B, problem.n_states), np.nan, complex)
        phi = np.full((B, problem.n_states, problem.n_states), np.nan)
        lam[idx] = Uk[:, N] * lam_scale
        X[idx] = Uk[:, :N] * xs[idx, None]
        if stability == "hill":
            Om = Qk[:, problem.frequency_index]
            lam_h = hill_exponents(problem, Juk[:, :, :N] / xs[idx, None, None], Om)
            mu[idx] = np.exp(lam_h * (2 * np.pi / Om)[:, None])
        else:
            phi[idx] = monodromy(X[idx], Qk)
            mu[idx] = eigvals(phi[idx])
            phi_hist.append(phi)
        lam_hist.append(lam)
        X_hist.append(X)
        mu_hist.append(mu)

    record(allidx, U, Q, Ju)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=B, desc=f"chart: columns done (H={problem.n_harmonics})", leave=False)
    for _step in range(max_steps):
        idx = np.nonzero(active)[0]
        if idx.size == 0:
            break
        u0, t0, hk = U[idx], tau[idx], h[idx]
        V = u0 + hk[:, None] * t0
        conv = np.zeros(idx.size, bool)
        its = np.zeros(idx.size, int)
        for it in range(max_iter):
            n_newton += 1
            if fused:
                dv, ok = kernels.newton_step(V, u0, t0, hk, xs[idx], P[idx], lam_scale)
            else:
                R, Ju, Q = F(V, idx)
                g = np.sum(t0 * (V - u0), axis=1) - hk
                A = np.concatenate([Ju, t0[:, None, :]], axis=1)
                b = -np.concatenate([R, g[:, None]], axis=1)
                ok = np.all(np.isfinite(A), axis=(1, 2)) & np.all(np.isfinite(b), axis=1)
                dv = np.zeros_like(V)
                if ok.any():
                    try:
                        dv[ok] = np.linalg.solve(A[ok], b[ok][..., None])[..., 0]
                    except np.linalg.LinAlgError:
                        dv[ok] = np.linalg.lstsq(A[ok][0], b[ok][0], rcond=None)[0]  # pragma: no cover
            dv[conv] = 0.0
            V = V + dv
            small = np.max(np.abs(dv), axis=1) <= tol * np.maximum(1.0, np.max(np.abs(V), axis=1))
            its[~conv & small] = it + 1
            conv |= small & ok
            if conv.all():
                break
        good = conv & np.all(np.isfinite(V), axis=1)
        # rejected steps: halve
        bad = idx[~good]
        h[bad] *= 0.5
        n_rej += bad.size
        fail = bad[h[bad] < h_min]
        active[fail] = False
        status[fail] = 2
        gi = idx[good]
        if gi.size:
            Vg = V[good]
            if fused and stability != "hill":
                tau[gi] = kernels.tangent(Vg, t0[good], xs[gi], P[gi], lam_scale)
                Qg, Jug = P[gi].copy(), None
                Qg[:, c] = Vg[:, N] * lam_scale
            else:
                _, Jug, Qg = F(Vg, gi)
                tau[gi] = tangent(Jug, t0[good])
            arc_now[gi] += np.linalg.norm(Vg - u0[good], axis=1)
            U[gi] = Vg
            record(gi, Vg, Qg, Jug)
            h[gi] = adapt_step(h[gi], its[good], h_max=h_max, grow=1.5, quick_iter=3, slow_iter=5)
            done = gi[Vg[:, N] * lam_scale > lam_max]
            active[done] = False
            status[done] = 0
            if bar is not None and done.size:
                bar.update(done.size)
    if bar is not None:
        bar.close()
    lam = np.array(lam_hist)
    return BatchBranches(lam, np.array(X_hist), np.array(mu_hist), status,
                         np.sum(np.isfinite(lam), axis=0), n_newton, n_rej, np.array(arc_hist),
                         np.array(phi_hist) if phi_hist else None)

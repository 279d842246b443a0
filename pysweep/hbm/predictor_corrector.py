"""The one pseudo-arclength predictor–corrector, for B independent branches at once (B = 1 is the
scalar case), generic over the residual.

Keller's pseudo-arclength (Keller 1977; Allgower & Georg, *Introduction to Numerical Continuation
Methods*, 1990, Ch. 2; Seydel, *Practical Bifurcation and Stability Analysis*, 2010, Sec. 4.5): in
scaled variables u = (y/y_scale, λ/λ_scale), from a point u_k with unit tangent τ_k (the null vector
of [R_u], oriented along τ_{k-1}), predict u_k + h τ_k and correct with Newton on

    R(u) = 0,   τ_k · (u − u_k) − h = 0.

One convergence test: the Newton step is at most ``step_tol``·max(1, ||v||_∞) and, when
``residual_tol`` is given, the residual at the corrected point is at most
``residual_tol``·max(1, ||y||_∞) (an iteration that stalls on a small step with a large residual
goes on). One step-acceptance rule: a converged, finite corrector is accepted and the step adapted
(:func:`adapt_step`, kept in [h_min, h_max]); otherwise h is halved, and a branch whose h falls
below ``h_min`` stops (status 2). A branch stops with status 0 when λ leaves its bounds.

The residual (a :class:`BatchResidual`) evaluates R and its Jacobian in the scaled variables for a
batch of rows; it may bring its own linear algebra (``newton_step`` and ``tangent``, e.g. compiled
kernels), which the core then uses instead of the stacked NumPy solves. Fold location, branch
points and stability are post-processing on top (:mod:`pysweep.hbm.continuation`,
:mod:`pysweep.hbm.batch_continuation`): they reuse :func:`correct`, not a second corrector.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np


class BatchResidual(Protocol):
    """R(u) = 0 in scaled variables u = (y/y_scale, λ/λ_scale) of size n+1, for rows ``idx`` of the
    batch: ``evaluate(V (b, n+1), idx (b,)) -> (R (b, n), R_u (b, n, n+1))``. Optional, each
    on its own: ``newton_step(V, U0, T0, h, idx) -> (dv (b, n+1), ok (b,))``, one pseudo-arclength
    Newton correction, ``tangent(V, prev, idx) -> τ (b, n+1)``, unit tangents oriented along
    ``prev``, and ``row_dot(a, b) -> (b,)``, the dot product of each pair of rows that the core's
    NumPy linear algebra uses (default :func:`summed_row_dot`)."""

    def evaluate(self, V, idx): ...


def summed_row_dot(a, b):
    """Σ_j a_ij b_ij per row i, by NumPy's pairwise summation along the row (the batched charts'
    reduction); a row's value does not depend on the other rows."""
    return np.sum(a * b, axis=1)


def blas_row_dot(a, b):
    """a_i · b_i per row i, each by one BLAS dot product: what a one-dimensional ``a @ b`` or
    ``np.linalg.norm`` computes, bit for bit (the scalar continuation's reduction)."""
    return np.matmul(a[:, None, :], b[:, :, None])[:, 0, 0]


def row_dot_of(residual):
    """The residual's own row reduction, else :func:`summed_row_dot`."""
    return getattr(residual, "row_dot", summed_row_dot)


@dataclass(frozen=True)
class CorrectorSettings:
    """Step sizes (scaled arclength), step limit, Newton limit and the convergence tolerances (the
    adapters' settings give them; the defaults are theirs)."""

    h0: float
    h_min: float
    h_max: float
    max_steps: int
    max_iter: int
    step_tol: float
    residual_tol: float | None = None
    grow: float = 1.5
    quick_iter: int = 3
    slow_iter: int = 4


def adapt_step(h, its, *, h_max: float, grow: float = 1.5, quick_iter: int = 3, slow_iter: int = 4,
               shrink: float = 0.7):
    """The step control after an accepted corrector (scalars or arrays): ``h``·``grow`` (at most
    ``h_max``) after a quick convergence (``its`` ≤ ``quick_iter``), ``h``·``shrink`` after a slow
    one (``its`` > ``slow_iter``), else unchanged. A rejected corrector halves h."""
    return np.where(its <= quick_iter, np.minimum(h_max, h * grow), np.where(its > slow_iter, h * shrink, h))


def tangent_from_jacobian(Ju, prev, row_dot=summed_row_dot):
    """Unit null vectors of ``Ju`` (b, n, n+1), oriented along ``prev`` (b, n+1): the solution of
    [Ju; prev] τ = e_{n+1}, normalised (norms and orientation by ``row_dot``)."""
    A = np.concatenate([Ju, prev[:, None, :]], axis=1)
    rhs = np.zeros(A.shape[:2])
    rhs[:, -1] = 1.0
    t = np.linalg.solve(A, rhs[..., None])[..., 0]
    t /= np.sqrt(row_dot(t, t))[:, None]
    return t * np.sign(row_dot(t, prev))[:, None]


def bordered_det(Ju, prev):
    """det [Ju; prev] per row: its sign changes at a branch point (without a fold)."""
    return np.linalg.det(np.concatenate([Ju, prev[:, None, :]], axis=1))


def _numpy_newton_step(residual, V, U0, T0, hk, idx):
    """One Newton correction of the bordered system for every row, by a stacked solve; rows with
    non-finite values or a singular matrix come back ``ok`` False with dv = 0."""
    R, Ju = residual.evaluate(V, idx)
    g = row_dot_of(residual)(T0, V - U0) - hk
    A = np.concatenate([Ju, T0[:, None, :]], axis=1)
    b = -np.concatenate([R, g[:, None]], axis=1)
    ok = np.all(np.isfinite(A), axis=(1, 2)) & np.all(np.isfinite(b), axis=1)
    if ok.all():  # the usual case, without the copies of the masked rows
        try:
            return np.linalg.solve(A, b[..., None])[..., 0], ok
        except np.linalg.LinAlgError:
            pass
    dv = np.zeros_like(V)
    if ok.any():
        try:
            dv[ok] = np.linalg.solve(A[ok], b[ok][..., None])[..., 0]
        except np.linalg.LinAlgError:  # some row is singular: solve row by row, mark those rows
            for i in np.nonzero(ok)[0]:
                try:
                    dv[i] = np.linalg.solve(A[i], b[i])
                except np.linalg.LinAlgError:
                    ok[i] = False
    return dv, ok


@dataclass(frozen=True)
class Correction:
    """Result of :func:`correct` for b rows: ``V`` (b, n+1) corrected points, ``converged`` (b,),
    ``iterations`` (b,) (the iteration that converged), ``jacobian`` (b, n, n+1) at V and
    ``residual_norm`` (b,) where the residual test evaluated them (else None and NaN),
    ``n_iterations`` (batch iterations) and ``n_evaluations`` (residual evaluations)."""

    V: np.ndarray
    converged: np.ndarray
    iterations: np.ndarray
    jacobian: np.ndarray | None
    residual_norm: np.ndarray
    n_iterations: int
    n_evaluations: int


def correct(residual, U0, T0, hk, idx, s: CorrectorSettings, y_scale) -> Correction:
    """Predict U0 + hk·T0 and correct every row with Newton on the bordered system (the module's
    convergence test; ``y_scale`` (b, n) unscales y for the residual test)."""
    fused = hasattr(residual, "newton_step")
    V = U0 + hk[:, None] * T0
    b, N = V.shape[0], V.shape[1] - 1
    conv, failed = np.zeros(b, bool), np.zeros(b, bool)
    its = np.zeros(b, int)
    J = None if s.residual_tol is None else np.zeros((b, N, N + 1))
    rn = np.full(b, np.nan)
    n_it = n_ev = 0
    for it in range(s.max_iter):
        n_it += 1
        if fused:
            dv, ok = residual.newton_step(V, U0, T0, hk, idx)
        else:
            dv, ok = _numpy_newton_step(residual, V, U0, T0, hk, idx)
            n_ev += 1
        if it:
            dv[conv] = 0.0
        V = V + dv
        failed |= ~ok & ~conv
        small = ~conv & ~failed & (np.max(np.abs(dv), axis=1) <= s.step_tol * np.maximum(1.0, np.max(np.abs(V), axis=1)))
        if s.residual_tol is not None and small.any():
            rows = np.nonzero(small)[0]
            R, Ju = residual.evaluate(V[rows], idx[rows])
            n_ev += 1
            y_norm = np.max(np.abs(V[rows, :N] * y_scale[rows]), axis=1)
            r_norm = np.max(np.abs(R), axis=1)
            passed = r_norm <= s.residual_tol * np.maximum(1.0, y_norm)
            J[rows[passed]], rn[rows[passed]] = Ju[passed], r_norm[passed]
            small[rows[~passed]] = False
        its[small] = it + 1
        conv |= small
        if (conv | failed).all():
            break
    conv &= np.all(np.isfinite(V), axis=1)
    return Correction(V, conv, its, J, rn, n_it, n_ev)


@dataclass(frozen=True)
class Accepted:
    """One accepted step of :func:`follow` for rows ``idx``: the attempt number ``step``, the previous
    points ``U0`` and tangents ``T0``, the new points ``V`` and tangents ``tau``, the steps ``h``
    taken, the Jacobians R_u at V (None unless evaluated) and the residual norms at V (NaN unless
    evaluated)."""

    step: int
    idx: np.ndarray
    U0: np.ndarray
    T0: np.ndarray
    V: np.ndarray
    tau: np.ndarray
    h: np.ndarray
    jacobian: np.ndarray | None
    residual_norm: np.ndarray


@dataclass(frozen=True)
class Trace:
    """Result of :func:`follow`: per row ``row_status`` (B,) (0 left the bounds, 1 step limit, 2 step
    below h_min), the final points ``U`` and tangents ``tau``; counters ``n_iterations`` (batch Newton
    iterations), ``n_evaluations`` (residual evaluations), ``n_rejected`` (rejected steps)."""

    row_status: np.ndarray
    U: np.ndarray
    tau: np.ndarray
    n_iterations: int
    n_evaluations: int
    n_rejected: int


def follow(residual, U, tau, lam_bounds, lam_scale: float, y_scale, s: CorrectorSettings, *,
           on_accept=None, need_jacobian: bool = False) -> Trace:
    """Continue B branches from points ``U`` (B, n+1) with unit tangents ``tau`` until each leaves
    ``lam_bounds = (lo, hi)`` (unscaled λ = u_n·``lam_scale``), takes ``max_steps`` steps or fails.
    ``y_scale`` (B, n). After each accepted step, ``on_accept`` gets an :class:`Accepted` (its
    Jacobians are always evaluated with ``need_jacobian``, e.g. for Hill's method)."""
    U, tau = np.array(U, float), np.array(tau, float)
    B, N = U.shape[0], U.shape[1] - 1
    lo, hi = lam_bounds
    fused_tangent = hasattr(residual, "tangent") and not need_jacobian
    h = np.full(B, float(s.h0))
    active = np.ones(B, bool)
    status = np.ones(B, int)
    n_it = n_ev = n_rej = 0
    for step in range(s.max_steps):
        idx = np.nonzero(active)[0]
        if idx.size == 0:
            break
        u0, t0, hk = U[idx], tau[idx], h[idx]
        c = correct(residual, u0, t0, hk, idx, s, y_scale[idx])
        n_it += c.n_iterations
        n_ev += c.n_evaluations
        good = c.converged
        bad = idx[~good]
        h[bad] *= 0.5
        n_rej += bad.size
        fail = bad[h[bad] < s.h_min]
        active[fail] = False
        status[fail] = 2
        gi = idx[good]
        if not gi.size:
            continue
        Vg, tg = c.V[good], t0[good]
        J = None if c.jacobian is None else c.jacobian[good]
        if J is None and fused_tangent:
            tau[gi] = residual.tangent(Vg, tg, gi)
        else:
            if J is None:
                J = residual.evaluate(Vg, gi)[1]
                n_ev += 1
            tau[gi] = tangent_from_jacobian(J, tg, row_dot_of(residual))
        if on_accept is not None:
            on_accept(Accepted(step, gi, u0[good], tg, Vg, tau[gi], hk[good], J, c.residual_norm[good]))
        U[gi] = Vg
        h[gi] = np.maximum(adapt_step(hk[good], c.iterations[good], h_max=s.h_max, grow=s.grow,
                                      quick_iter=s.quick_iter, slow_iter=s.slow_iter), s.h_min)
        lam = Vg[:, N] * lam_scale
        done = gi[(lam < lo) | (lam > hi)]
        active[done] = False
        status[done] = 0
    return Trace(status, U, tau, n_it, n_ev, n_rej)

"""Newton's method and pseudo-arclength continuation of one branch, generic over any residual.

A residual is a callable ``fun(y, lam) -> (R (n,), dR/dy (n, n), dR/dlam (n,))``. Nothing here knows
about harmonic balance.

:func:`continuation` is the scalar adapter of the one predictor–corrector,
:mod:`pysweep.hbm.predictor_corrector` (Keller's pseudo-arclength, its convergence test and step
control), run as a batch of one: it corrects the start point, scales the variables and, on the
accepted points, post-processes the special points. A **fold** (limit point) in lam is where the
lam-component of the tangent changes sign; it is located to ``fold_tol`` by a secant (Illinois)
search on the step length from the point before it, with the same corrector. A **branch point** is
flagged where the sign of det[[R_y, R_lam], [τᵀ]] changes without a fold.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from pysweep.errors import InputError
from pysweep.hbm.predictor_corrector import (
    CorrectorSettings,
    adapt_step,
    blas_row_dot,
    bordered_det,
    correct,
    follow,
    tangent_from_jacobian,
)

__all__ = ["Branch", "ContinuationSettings", "NewtonResult", "SpecialPoint", "adapt_step", "continuation", "newton"]


@dataclass(frozen=True)
class NewtonResult:
    """Result of :func:`newton`. ``y`` has shape ``(n,)``; ``status`` 0 converged, 1 iteration limit,
    2 singular Jacobian, 3 non-finite values."""

    y: np.ndarray
    success: bool
    status: int
    message: str
    residual_norm: float
    n_iterations: int
    n_evaluations: int


def newton(fun, y0, *, tol: float = 1e-10, max_iter: int = 30, step_tol: float = 1e-13) -> NewtonResult:
    """``newton(fun, y0, tol=1e-10, max_iter=30) -> NewtonResult``: solve R(y) = 0.

    ``fun(y) -> (R (n,), dR/dy (n, n))``. Converged when ||R||_∞ ≤ tol·max(1, ||y||_∞) or the step
    is below ``step_tol`` relative. Non-convergence is data: ``success`` False, ``status``,
    ``message`` and the last ``residual_norm``.
    """
    y = np.array(y0, dtype=float)
    n_eval = 0
    rn = np.inf
    for it in range(max_iter + 1):
        R, J = fun(y)
        n_eval += 1
        rn = float(np.max(np.abs(R))) if R.size else 0.0
        if not np.isfinite(rn):
            return NewtonResult(y, False, 3, "residual is not finite", rn, it, n_eval)
        if rn <= tol * max(1.0, float(np.max(np.abs(y)))):
            return NewtonResult(y, True, 0, "converged", rn, it, n_eval)
        if it == max_iter:
            break
        try:
            dy = np.linalg.solve(J, -R)
        except np.linalg.LinAlgError:
            return NewtonResult(y, False, 2, "singular Jacobian", rn, it, n_eval)
        y = y + dy
        if np.max(np.abs(dy)) <= step_tol * max(1.0, float(np.max(np.abs(y)))):
            R, _ = fun(y)
            n_eval += 1
            rn = float(np.max(np.abs(R)))
            return NewtonResult(y, True, 0, "converged (step below step_tol)", rn, it + 1, n_eval)
    return NewtonResult(y, False, 1, f"no convergence in {max_iter} iterations "
                        f"(last residual norm {rn:.3e})", rn, max_iter, n_eval)


@dataclass(frozen=True)
class SpecialPoint:
    """A fold (``kind`` "fold") or branch point ("branch") located between points ``index`` and
    ``index+1`` of the branch; ``y`` (n,), ``lam``."""

    kind: str
    index: int
    y: np.ndarray
    lam: float


@dataclass(frozen=True)
class Branch:
    """Result of :func:`continuation`.

    Attributes:
        y: ``(n_points, n)`` solutions; lam: ``(n_points,)``; tangent: ``(n_points, n+1)`` unit
        tangents in scaled variables; arclength: ``(n_points,)`` (scaled).
        special: folds and branch points (located).
        success, status (0 reached a bound, 1 max_steps, 2 step size below h_min, 3 start failed),
        message, residual_norm (the last point's), n_steps, n_evaluations, n_rejected.
    """

    y: np.ndarray
    lam: np.ndarray
    tangent: np.ndarray
    arclength: np.ndarray
    special: tuple
    success: bool
    status: int
    message: str
    residual_norm: float
    n_steps: int
    n_evaluations: int
    n_rejected: int

    @property
    def folds(self) -> list[SpecialPoint]:
        return [s for s in self.special if s.kind == "fold"]


@dataclass(frozen=True)
class ContinuationSettings:
    """The keywords of ``continuation`` (documented there), as one object."""

    direction: float = 1.0
    h0: float = 0.01
    h_min: float = 1e-8
    h_max: float = 0.1
    max_steps: int = 5000
    y_scale: float | np.ndarray | None = None
    lam_scale: float = 1.0
    tol: float = 1e-10
    max_iter: int = 12
    target_iter: int = 4
    grow: float = 1.5
    fold_tol: float = 1e-12
    locate_folds: bool = True
    callback: object = None


def continuation(fun, y0, lam0, lam_bounds, *, settings: ContinuationSettings | None = None, **keywords) -> Branch:
    """``continuation(fun, y0, lam0, lam_bounds, direction=1.0, h0=0.01, h_min=1e-8, h_max=0.1,
    max_steps=5000, y_scale=None, lam_scale=1.0, tol=1e-10, ...) -> Branch``.

    Pseudo-arclength continuation of R(y, lam) = 0 from (y0, lam0) (y0 is first corrected at fixed
    lam0) until lam leaves ``lam_bounds = (lo, hi)``; ``direction`` ±1 is the initial sense of lam.
    ``fun(y, lam) -> (R (n,), R_y (n, n), R_lam (n,))``. Steps ``h`` are in scaled arclength, with
    ``y_scale`` (default max(1, ||y0||_∞ after correction)) and ``lam_scale``. The corrector has
    converged when its step is below 1e-11 relative and the residual below 1e3·``tol`` relative;
    ``target_iter`` iterations keep h, fewer grow it by ``grow``, more shrink it. ``callback(k, y,
    lam)`` is called at each accepted point (e.g. a progress bar). The keywords are the fields of
    ``ContinuationSettings`` (``settings=`` passes them as one object).
    """
    s = replace(settings or ContinuationSettings(), **keywords)
    lo, hi = lam_bounds
    if not lo < hi:
        raise InputError(f"lam_bounds = {lam_bounds!r} is empty", value=lam_bounds,
                         rule="lam_bounds = (lo, hi) with lo < hi", fix="swap or widen the bounds")
    if not (s.h_min > 0 and s.h0 >= s.h_min and s.h_max >= s.h0):
        raise InputError(f"step sizes h_min={s.h_min}, h0={s.h0}, h_max={s.h_max} are inconsistent",
                         value=(s.h_min, s.h0, s.h_max), rule="0 < h_min ≤ h0 ≤ h_max",
                         fix="e.g. h_min=1e-8, h0=0.01, h_max=0.1")
    start = newton(lambda y: fun(y, lam0)[:2], y0, tol=s.tol, max_iter=30)
    y = start.y
    n = y.size
    if not start.success:
        return Branch(y[None], np.array([lam0]), np.zeros((1, n + 1)), np.zeros(1), (), False, 3,
                      "start point: " + start.message, start.residual_norm, 0, start.n_evaluations, 0)
    if s.y_scale is None:
        ys = np.full(n, max(1.0, float(np.max(np.abs(y)))))
    else:
        ys = np.broadcast_to(np.asarray(s.y_scale, float), (n,)).copy()
    residual = _ScaledResidual(fun, ys, s.lam_scale)
    core = CorrectorSettings(h0=s.h0, h_min=s.h_min, h_max=s.h_max, max_steps=s.max_steps, max_iter=s.max_iter,
                             step_tol=1e-11, residual_tol=1e3 * s.tol, grow=s.grow,
                             quick_iter=s.target_iter - 1, slow_iter=s.target_iter)
    u = np.append(y / ys, lam0 / s.lam_scale)[None]
    prev = np.zeros((1, n + 1))
    prev[0, n] = np.sign(s.direction) or 1.0
    Ju = residual.evaluate(u, None)[1]
    points = _Points([u[0]], [tangent_from_jacobian(Ju, prev, blas_row_dot)[0]], [bordered_det(Ju, prev)[0]], [0.0], [],
                     [start.residual_norm], s.callback, ys, s.lam_scale)
    trace = follow(residual, u, np.array(points.taus[-1:]), (lo, hi), s.lam_scale, ys[None], core,
                   on_accept=points.accept)
    special, n_fold_eval = _special_points(residual, points, core, n, s) if len(points.us) > 1 else ((), 0)
    status = int(trace.row_status[0])
    message = {0: f"the branch was followed to the end of the parameter range [{lo:g}, {hi:g}]",
               1: f"max_steps = {s.max_steps} reached",
               2: f"step size below h_min = {s.h_min} at lam = {points.us[-1][n] * s.lam_scale:.8g}"}[status]
    U = np.array(points.us)
    return Branch(U[:, :n] * ys, U[:, n] * s.lam_scale, np.array(points.taus), np.array(points.arc),
                  special, status == 0, status, message, float(points.rn[-1]), len(points.us) - 1,
                  start.n_evaluations + 1 + trace.n_evaluations + n_fold_eval, trace.n_rejected)


@dataclass
class _ScaledResidual:
    """``fun`` in the scaled variables u = (y/ys, lam/lam_scale), row by row (a batch of one)."""

    fun: object
    ys: np.ndarray
    lam_scale: float
    # one BLAS dot per reduction, as a one-dimensional branch has always been reduced
    row_dot = staticmethod(blas_row_dot)

    def evaluate(self, V, idx):
        n = self.ys.size
        out = [self.fun(v[:n] * self.ys, v[n] * self.lam_scale) for v in V]
        R = np.array([o[0] for o in out])
        Ju = np.array([np.hstack([Ry * self.ys, (Rl * self.lam_scale)[:, None]]) for _, Ry, Rl in out])
        return R, Ju


@dataclass
class _Points:
    """The accepted points of a scalar branch (scaled): points, tangents, bordered determinants,
    arclength, the steps taken and residual norms; ``accept`` is the core's ``on_accept``."""

    us: list
    taus: list
    dets: list
    arc: list
    hs: list
    rn: list
    callback: object
    ys: np.ndarray
    lam_scale: float

    def accept(self, a):
        self.dets.append(bordered_det(a.jacobian, a.T0)[0])
        self.us.append(a.V[0])
        self.taus.append(a.tau[0])
        self.arc.append(self.arc[-1] + float(a.h[0]))
        self.hs.append(float(a.h[0]))
        self.rn.append(float(a.residual_norm[0]))
        if self.callback is not None:
            n = self.ys.size
            self.callback(a.step, a.V[0, :n] * self.ys, a.V[0, n] * self.lam_scale)


def _special_points(residual, points, core, n, s):
    """Folds (located, when ``s.locate_folds``) and branch points between consecutive accepted
    points ``-> (special points, residual evaluations spent locating)``."""
    special, n_eval = [], 0
    for k in range(len(points.us) - 1):
        t_k, t_next = points.taus[k], points.taus[k + 1]
        if s.locate_folds and np.sign(t_next[n]) != np.sign(t_k[n]) and t_k[n] != 0:
            fold, used = _locate_fold(residual, core, points.us[k], t_k, points.hs[k], points.ys, k, s.fold_tol)
            special.append(fold)
            n_eval += used
        elif np.sign(points.dets[k + 1]) != np.sign(points.dets[k]):
            v = points.us[k + 1]
            special.append(SpecialPoint("branch", k, v[:n] * points.ys, float(v[n] * residual.lam_scale)))
    return tuple(special), n_eval


def _locate_fold(residual, core, u_k, tau_k, h, ys, index, fold_tol):
    """Illinois search for the step s in (0, h) where the lam-component of the tangent vanishes
    ``-> (SpecialPoint, residual evaluations)``."""
    n = ys.size
    used = 0

    def g(step):
        nonlocal used
        c = correct(residual, u_k[None], tau_k[None], np.array([step]), np.zeros(1, int), core, ys[None])
        used += c.n_evaluations
        if not c.converged[0]:
            return None, None
        return tangent_from_jacobian(c.jacobian, tau_k[None], blas_row_dot)[0, n], c.V[0]

    a, fa = 0.0, tau_k[n]
    b = h
    fb, vb = g(b)
    side = 0
    v = vb
    for _ in range(100):
        if fb is None:
            break
        s = (a * fb - b * fa) / (fb - fa)
        fs, vs = g(s)
        if fs is None:  # the corrector failed inside the bracket: the last converged iterate stands
            break
        v = vs
        if abs(fs) < fold_tol or abs(b - a) < 1e-15:
            break
        if np.sign(fs) == np.sign(fb):
            b, fb = s, fs
            if side == -1:
                fa *= 0.5
            side = -1
        else:
            a, fa = s, fs
            if side == 1:
                fb *= 0.5
            side = 1
    return SpecialPoint("fold", index, v[:n] * ys, float(v[n] * residual.lam_scale)), used

"""The F–Ω stability chart (Alabi, Gupta & Barry 2023, Fig. 3), vectorised across the grid.

Method: for every Ω column at once, batched pseudo-arclength continuation of the HBM residual in F
from rest (F = 0, X = 0) up to ``overshoot``·max(F) (default 1.25, so that pieces coming back into
the chart after a fold above max F are seen) — one stacked ``np.linalg.solve`` per Newton
iteration for all columns, per-column step sizes — so folds in F are passed and every coexisting
periodic solution on the branch is found. At every branch point the Floquet multipliers come from
a batched RK4 monodromy (``n_steps`` per period) whose Jacobian along the orbit is synthesised from
its exact Fourier coefficients: for a degree-d polynomial nonlinearity ∂f/∂x(t) holds harmonics up
to (d−1)H, so it is sampled at 2(d−1)H+1 phases (model functions called once per point) and
evaluated at the RK4 nodes by one matrix product; or (``stability="hill"``) from Hill's method on
the HBM Jacobian. The branch is then cut at each F of the grid (interpolation between branch
points in arclength, with the monodromy matrix interpolated across multiplier collisions:
:func:`analyse_column`):

* ``dominant`` — |μ_dom| of the solution a forward sweep from rest is on (the branch from rest;
  at a fold the path jumps to the next piece of the branch on which F increases, preferring a
  stable one);
* ``n_solutions`` / ``n_stable`` — how many branch crossings (periodic solutions) exist at (F, Ω)
  and how many of them are stable;
* ``boundary`` (per Ω) — the first F along the branch from rest where it loses stability: |μ_dom|
  reaches 1, or the branch folds, with its ``bifurcation`` type (fold / period-doubling /
  Neimark–Sacker);
* ``sweep_boundary`` (per Ω) — the first F where the forward-sweep path has no stable periodic
  solution left: where a fold jump lands on a stable piece this is that piece's later
  Neimark–Sacker (or period-doubling) point, otherwise it equals ``boundary``. This is what a
  time-domain forward sweep from rest measures as its first loss of periodicity.

Only the branch connected to rest is continued: solutions on isolas are not counted, nor pieces
that return below max F only after a fold above ``overshoot``·max F.

Accuracy notes (measured, nondimensional model): the H = 1 monodromy of a truncated orbit can call
the middle (saddle) piece of an S-shaped response stable (|μ| down to 0.61 on the piece from
F = 375 back to 312 at Ω = 1.6; at H = 3 and 5 ≥ 0.99, reaching 1 only at the folds), so n_stable
at H = 1 is too large there; H = 1 Hill misses the Neimark–Sacker loss
altogether (|μ| = 0.55 at Ω = 1.45, F = 210, converged 1.058). Use H ≥ 3 for the boundaries.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import xarray as xr

from pysweep.errors import InputError
from pysweep.hbm.floquet import BIFURCATION_CODES, crossing_kind, hill_exponents
from pysweep.hbm.fourier import evaluate
from pysweep.hbm.frf import _functions
from pysweep.hbm.residual import HBMProblem
from pysweep.provenance import provenance_attrs


def _check_grid(values, name):
    v = np.atleast_1d(np.asarray(values, float))
    if v.ndim != 1 or v.size < 1:
        raise InputError(f"the {name} grid has {v.size} points", value=v.size,
                         rule="a grid has at least 1 point", fix=f"e.g. {name} = np.linspace(...)")
    if not np.all(np.isfinite(v)):
        raise InputError(f"the {name} grid has non-finite values", value=v, rule="finite values",
                         fix="remove NaN/inf")
    return v


def _check_n_steps(n_steps) -> None:
    if isinstance(n_steps, bool) or not isinstance(n_steps, (int, np.integer)) or n_steps < 1:
        raise InputError(f"n_steps = {n_steps!r} is not a whole number >= 1", value=n_steps,
                         rule="RK4 steps per period of the monodromy: n_steps >= 1", fix="e.g. --n-steps 48")


def batched_monodromy(problem: HBMProblem, X, p, *, n_steps: int = 48) -> np.ndarray:
    """``batched_monodromy(problem, X (B, size), p (B, n_parameters), n_steps=48) -> (B, n, n)``:
    RK4 monodromy with the Jacobian synthesised from its 2(d−1)H+1-point Fourier coefficients."""
    _check_n_steps(n_steps)
    fns = problem.functions
    H, n, d = problem.n_harmonics, problem.n_states, problem.degree
    Hj = max(1, (d - 1) * H)
    Nj = 2 * Hj + 1
    Xc = problem.unflatten(X)
    Om = p[:, problem.frequency_index]
    th = 2 * np.pi * np.arange(Nj) / Nj

    xs = evaluate(Xc, th)  # (B, Nj, n)
    J = fns.jac_x(th[None, :] / Om[:, None], xs, p[:, None, :])  # (B, Nj, n, n)
    # Fourier coefficients of J (exact for harmonics <= Hj), then values at the RK4 nodes
    A = np.full((2 * Hj + 1, Nj), 1.0 / Nj)
    for m in range(1, Hj + 1):
        A[2 * m - 1] = 2.0 / Nj * np.cos(m * th)
        A[2 * m] = 2.0 / Nj * np.sin(m * th)
    nodes = np.pi * np.arange(2 * n_steps + 1) / n_steps
    G = np.ones((len(nodes), 2 * Hj + 1))
    for m in range(1, Hj + 1):
        G[:, 2 * m - 1] = np.cos(m * nodes)
        G[:, 2 * m] = np.sin(m * nodes)
    S = G @ A  # (2M+1, Nj): node values from samples
    B = X.shape[0]
    Jn = (S @ J.reshape(B, Nj, n * n)).reshape(B, len(nodes), n, n)
    h = (2 * np.pi / Om / n_steps)[:, None, None]
    Phi = np.broadcast_to(np.eye(n), (B, n, n)).copy()
    for k in range(n_steps):
        J0, J1, J2 = Jn[:, 2 * k], Jn[:, 2 * k + 1], Jn[:, 2 * k + 2]
        k1 = J0 @ Phi
        k2 = J1 @ (Phi + 0.5 * h * k1)
        k3 = J1 @ (Phi + 0.5 * h * k2)
        k4 = J2 @ (Phi + h * k3)
        Phi += h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return Phi


@dataclass(frozen=True)
class BatchBranches:
    """Branches of a batched continuation: ``lam`` (S, B) and ``X`` (S, B, size) per accepted step
    (NaN where a column had finished), ``multipliers`` (S, B, n) = eig ``monodromy`` (S, B, n, n),
    ``arclength`` (S, B) (chord
    lengths summed, in the scaled variables); per column ``status`` (B,) (0 reached the bound,
    1 step limit, 2 step below h_min) and ``n_points`` (B,)."""

    lam: np.ndarray
    X: np.ndarray
    multipliers: np.ndarray
    status: np.ndarray
    n_points: np.ndarray
    n_newton: int
    n_rejected: int
    arclength: np.ndarray | None = None
    monodromy: np.ndarray | None = None


def batch_continuation(problem: HBMProblem, P, parameter: str, lam_max: float, *, x_scale=None,
                       lam_scale: float | None = None, h0: float = 0.02, h_max: float = 0.05,
                       h_min: float = 1e-6, max_steps: int = 2000, max_iter: int = 8,
                       tol: float = 1e-8, n_steps: int = 48, stability: str = "monodromy",
                       progress: bool = False) -> BatchBranches:
    """``batch_continuation(problem, P (B, n_parameters), parameter, lam_max, ...,
    stability="monodromy")``: pseudo-arclength continuation of B independent HBM problems in
    ``parameter`` from the value in P (with X = 0, which must solve R there, e.g. F = 0) up to
    ``lam_max``; multipliers at every point: ``stability="monodromy"`` (batched RK4, ``n_steps``;
    the monodromy matrices are kept) or ``"hill"`` (Hill's method on the HBM Jacobian the
    continuation has anyway; no monodromy matrices)."""
    if stability not in ("monodromy", "hill"):
        raise InputError(f"stability = {stability!r}", value=stability,
                         rule="the chart's stability method is 'monodromy' or 'hill'",
                         fix="use stability='monodromy' (default) or 'hill'")
    fns = problem.functions
    c = fns.parameter_index(parameter)
    B, N = P.shape[0], problem.size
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
        R, Jx, Jl = problem.full_derivatives(U[:, :N] * xs[idx, None], Q, parameter)
        Ju = np.concatenate([Jx * xs[idx, None, None], (Jl * lam_scale)[:, :, None]], axis=2)
        return R, Ju, Q

    def tangent(Ju, prev):
        A = np.concatenate([Ju, prev[:, None, :]], axis=1)
        rhs = np.zeros(A.shape[:2])
        rhs[:, -1] = 1.0
        t = np.linalg.solve(A, rhs[..., None])[..., 0]
        t /= np.linalg.norm(t, axis=1, keepdims=True)
        return t * np.sign(np.sum(t * prev, axis=1))[:, None]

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
            phi[idx] = batched_monodromy(problem, X[idx], Qk, n_steps=n_steps)
            mu[idx] = np.linalg.eigvals(phi[idx])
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
            R, Ju, Q = F(V, idx)
            n_newton += 1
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
            _, Jug, Qg = F(Vg, gi)
            tau[gi] = tangent(Jug, t0[good])
            arc_now[gi] += np.linalg.norm(Vg - u0[good], axis=1)
            U[gi] = Vg
            record(gi, Vg, Qg, Jug)
            quick = its[good] <= 3
            h[gi] = np.where(quick, np.minimum(h_max, h[gi] * 1.5), np.where(its[good] > 5, h[gi] * 0.7, h[gi]))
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


def _vertex(s, y, k, sign=1.0):
    """Value at the vertex of the parabola through (s, y)[k-1 : k+2]: a fold's F from the three
    branch points around the extreme F (``sign`` +1 a maximum, −1 a minimum); y[k] when that is
    not possible."""
    if k <= 0 or k >= len(s) - 1:
        return float(y[k])
    ss = s[k - 1:k + 2] - s[k]
    if not (np.all(np.isfinite(ss)) and ss[0] < 0 < ss[2]):
        return float(y[k])
    a, b, c = np.polyfit(ss, sign * y[k - 1:k + 2], 2)
    if not a < 0:
        return float(y[k])
    sv = -b / (2 * a)
    if not ss[0] <= sv <= ss[2]:
        return float(y[k])
    return float(sign * max(sign * y[k], c - b * b / (4 * a)))


@dataclass(frozen=True)
class ColumnAnalysis:
    """What one Ω column of the chart says (see :func:`analyse_column`).

    Attributes:
        dominant (nF,): |μ_dom| of the solution the forward sweep is on at each grid F (NaN where
            the branch does not reach it).
        n_solutions, n_stable (nF,): branch crossings at each grid F and how many are stable.
        boundary, bifurcation: first F where the branch followed from rest (before any jump)
            loses stability, and the type code (a fold: at the located fold).
        sweep_boundary, sweep_bifurcation: first F where the forward-sweep path has no stable
            periodic solution left (NS/period doubling on the piece it is on, or a fold whose jump
            lands on an unstable piece), and the type code; NaN/0 if it stays stable.
        first_jump: F of the first fold jump (NaN: none); jump_to_stable: whether the piece it
            lands on is stable there.
        folds: the F of every fold of the branch in arclength order (located by a parabola
            through the three points around it).
    """

    dominant: np.ndarray
    n_solutions: np.ndarray
    n_stable: np.ndarray
    boundary: float
    bifurcation: int
    sweep_boundary: float
    sweep_bifurcation: int
    first_jump: float
    jump_to_stable: bool
    folds: tuple


def analyse_column(lam, multipliers, arclength, F, monodromy=None) -> ColumnAnalysis:
    """``analyse_column(lam (L,), multipliers (L, n), arclength (L,), F (nF,), monodromy=None)
    -> ColumnAnalysis``.

    One branch continued in F from rest (points in arclength order) cut at the grid ``F``.

    Values between branch points: the branch is parametrised by its arclength, in which F, the
    monodromy matrix and the multipliers are smooth also through folds (in F they have square-root
    shapes there); at a grid F the quadratic F(s) through neighbouring points is solved for s and
    |μ_dom| evaluated by quadratic interpolation in s (the mean of the two 3-point stencils; linear
    where none applies). On segments across which the multipliers change structure (a complex pair
    collides and splits into two reals, or the dominant one changes kind) |μ_dom| = max |eig Φ| has
    a kink, so there (with ``monodromy`` (L, n, n) given) the monodromy matrix Φ, smooth, is
    interpolated instead and its eigenvalues taken. Stability crossings are located on the
    segment by bisection on the interpolant. (Interpolating |μ_dom| linearly in F across a
    collision was off by 1.1e-2 at Ω = 1.4, F = 133 on the paper's grid; interpolating Φ, by
    2e-5.) Right after a collision the multipliers are ill-conditioned (an error δ in Φ moves them
    by ~√δ), so there the monodromy's own integration error dominates: 5e-4 with the chart's RK4
    of 48 steps at Ω = 1.4, F = 286.4 (0.3 past a collision), 3e-5 with 96 steps, 2e-6 with 200.

    The **forward-sweep path** models what a quasi-static forward sweep in F does: it follows the
    branch while F increases; at a fold (the branch turns back in F) it jumps to the first later
    piece of the same branch on which F increases through the fold's F, preferring a stable one
    (for an S-shaped response: from the lower fold up to the upper piece). Jumps to solutions that
    are not on this branch (isolas, non-periodic attractors) are outside the model; when every
    landing piece is unstable the path loses periodicity at the fold. ``sweep_boundary`` is where
    the path first has no stable periodic solution: the quantity a time-domain forward sweep
    from rest measures as its first loss of periodicity.

    A real multiplier crossing +1 within two points of a fold is that fold (not a separate loss).
    """
    lam = np.asarray(lam, float)
    mu = np.asarray(multipliers)
    F = np.asarray(F, float)
    L, nF = len(lam), len(F)
    arc = np.arange(L, dtype=float) if arclength is None else np.asarray(arclength, float)
    Phi = None if monodromy is None else np.asarray(monodromy, float)
    dom = np.full(nF, np.nan)
    nsol = np.zeros(nF, int)
    nst = np.zeros(nF, int)
    if L < 2:
        return ColumnAnalysis(dom, nsol, nst, np.nan, 0, np.nan, 0, np.nan, False, ())
    mod = np.max(np.abs(mu), axis=1)
    dmu = mu[np.arange(L), np.argmax(np.abs(mu), axis=1)]

    def seg_t(q, Fv):
        q = np.asarray(q)
        d = lam[q + 1] - lam[q]
        return np.clip(np.where(d != 0, (Fv - lam[q]) / np.where(d != 0, d, 1.0), 0.0), 0.0, 1.0)

    # segments across which the multipliers change structure (a complex pair turns into two
    # reals or back, or the dominant one changes kind): |μ_dom| has a kink there, so those use the
    # interpolated monodromy matrix; elsewhere |μ_dom| is smooth and its linear interpolation is
    # the more accurate of the two (the RK4 monodromy's own error is smooth in F)
    n_real = np.sum(mu.imag == 0, axis=1)
    dom_real = dmu.imag == 0
    kink = (n_real[:-1] != n_real[1:]) | (dom_real[:-1] != dom_real[1:])
    if Phi is None:
        kink[:] = False

    def values(q, t):
        """(|μ_dom|, μ_dom) on segments q at fractions t (arrays)."""
        q, t = np.atleast_1d(q), np.atleast_1d(t).astype(float)
        m = interpolate(mod, q, t, smooth_only=True)
        d = np.where(t < 0.5, dmu[q], dmu[q + 1])
        kq = kink[q]
        if kq.any():
            qk, tk = q[kq], t[kq]
            ev = np.linalg.eigvals(interpolate(Phi, qk, tk, smooth_only=False))
            d[kq] = ev[np.arange(len(qk)), np.argmax(np.abs(ev), axis=1)]
            m[kq] = np.abs(d[kq])
        return m, d

    def interpolate(Y, q, t, smooth_only):
        """Y (L, ...) on segments q at F = lam[q] + t (lam[q+1] − lam[q]): the branch is
        parametrised by its arclength s, in which F and Y are smooth also through folds; for each
        of the stencils (q−1, q, q+1) and (q, q+1, q+2) the quadratic F(s) is solved for the s in
        the segment and the quadratic Y(s) evaluated there; the mean of the valid stencils is taken
        (with ``smooth_only``, stencils spanning a kink are invalid), else linear in F."""
        Fv = lam[q] + t * (lam[q + 1] - lam[q])
        ex = (slice(None),) + (None,) * (Y.ndim - 1)
        out = (1 - t)[ex] * Y[q] + t[ex] * Y[q + 1]
        if L < 3:
            return out
        acc = np.zeros_like(out)
        cnt = np.zeros(len(q))
        sa, sb = np.zeros(len(q)), arc[q + 1] - arc[q]  # the segment in s, shifted by arc[q]
        for off in (-1, 0):
            i0 = q + off
            valid = (i0 >= 0) & (i0 + 2 < L)
            i0 = np.clip(i0, 0, L - 3)
            if smooth_only:
                valid &= ~kink[i0] & ~kink[i0 + 1]
            x0, x1, x2 = (arc[i0 + k] - arc[q] for k in range(3))
            l0, l1, l2 = lam[i0], lam[i0 + 1], lam[i0 + 2]
            with np.errstate(divide="ignore", invalid="ignore"):
                d01 = (l1 - l0) / (x1 - x0)
                d012 = ((l2 - l1) / (x2 - x1) - d01) / (x2 - x0)
                A = d012
                B = d01 - d012 * (x0 + x1)
                C = l0 - d01 * x0 + d012 * x0 * x1 - Fv
                disc = np.sqrt(np.maximum(B * B - 4 * A * C, 0.0))
                lin_root = -C / B
                r1 = (-B + disc) / (2 * A)
                r2 = (-B - disc) / (2 * A)
            tol = 1e-9 * np.maximum(sb, 1e-300)
            small = np.abs(A * sb) < 1e-12 * np.abs(B)
            in1 = (r1 >= sa - tol) & (r1 <= sb + tol)
            in2 = (r2 >= sa - tol) & (r2 <= sb + tol)
            sv = np.where(small, lin_root, np.where(in1, r1, r2))
            valid &= np.isfinite(sv) & (small | in1 | in2) & (sv >= sa - tol) & (sv <= sb + tol)
            if not valid.any():
                continue
            with np.errstate(divide="ignore", invalid="ignore"):
                w0 = (sv - x1) * (sv - x2) / ((x0 - x1) * (x0 - x2))
                w1 = (sv - x0) * (sv - x2) / ((x1 - x0) * (x1 - x2))
                w2 = (sv - x0) * (sv - x1) / ((x2 - x0) * (x2 - x1))
            quad = w0[ex] * Y[i0] + w1[ex] * Y[i0 + 1] + w2[ex] * Y[i0 + 2]
            valid &= np.all(np.isfinite(quad.reshape(len(q), -1)), axis=1)
            acc[valid] += quad[valid]
            cnt[valid] += 1
        has = cnt > 0
        out[has] = acc[has] / cnt[has][ex]
        return out

    def crossing(q):
        """(F, μ_dom) where |μ_dom| = 1 on segment q (mod[q] < 1 <= mod[q+1] or the reverse)."""
        if L < 3:
            t = (1 - mod[q]) / (mod[q + 1] - mod[q])
            return lam[q] + t * (lam[q + 1] - lam[q]), (dmu[q] if t < 0.5 else dmu[q + 1])
        a, b = 0.0, 1.0
        below = mod[q] < 1
        for _ in range(4):  # 4 rounds of 32 subintervals: t to 1e-6
            tt = np.linspace(a, b, 33)
            side = (values(np.full(33, q), tt)[0] < 1) == below
            k = int(np.argmin(side)) if not side.all() else 32
            a, b = tt[max(k - 1, 0)], tt[k]
        t = 0.5 * (a + b)
        return lam[q] + t * (lam[q + 1] - lam[q]), values(q, t)[1][0]

    # counts: every branch crossing of each grid F
    a, b = lam[:-1], lam[1:]
    lo_, hi_ = np.minimum(a, b), np.maximum(a, b)
    last_seg = np.arange(L - 1) == L - 2
    inside = ((F[:, None] >= lo_[None, :]) & (F[:, None] < hi_[None, :])) | \
             ((F[:, None] == hi_[None, :]) & (b == hi_)[None, :] & last_seg[None, :])
    nsol[:] = inside.sum(axis=1)
    ii, qq = np.nonzero(inside)
    cache = np.full(inside.shape, np.nan)  # |μ_dom| at (grid F, segment) pairs on the branch
    if ii.size:
        m_in, _ = values(qq, seg_t(qq, F[ii]))
        np.add.at(nst, ii, (m_in < 1).astype(int))
        cache[ii, qq] = m_in

    turn = np.nonzero(b < a)[0]  # segment q goes backward: point q is the last before a fold
    fold_pts = [int(q) for q in turn if q == 0 or lam[q] >= lam[q - 1]]
    fold_F = {q: _vertex(arc, lam, q) for q in fold_pts}
    low_pts = [int(q) + 1 for q in turn if q + 2 < L and lam[q + 2] >= lam[q + 1]]  # turning up again
    all_folds = sorted([(q, fold_F[q]) for q in fold_pts] + [(q, _vertex(arc, lam, q, -1.0)) for q in low_pts])

    def is_fold_crossing(q, k_end, mu_c):
        return crossing_kind(mu_c, mu_c) == "fold" and k_end < L - 1 and k_end - q <= 2

    # first instability on the branch from rest, before any jump
    boundary, bif = np.nan, 0
    k0 = int(turn[0]) if turn.size else L - 1
    for q in range(0, k0):
        if mod[q] < 1 <= mod[q + 1]:
            Fc, mu_c = crossing(q)
            fold = is_fold_crossing(q, k0, mu_c)
            boundary = fold_F[k0] if fold else Fc
            bif = BIFURCATION_CODES["fold" if fold else crossing_kind(mu_c, mu_c)]
            break
    if np.isnan(boundary) and k0 < L - 1:
        # the branch folds before any multiplier reaches 1: still a fold (at low H the monodromy
        # of the truncated orbit need not show the +1 multiplier there; Hill's method does)
        boundary, bif = fold_F[k0], BIFURCATION_CODES["fold"]

    # the forward-sweep path
    sweep_b, sweep_code = np.nan, 0
    first_jump, jump_stable = np.nan, False
    s, F0 = 0, float(lam[0])
    for _ in range(L):
        k = s
        while k < L - 1 and lam[k + 1] >= lam[k]:
            k += 1
        Ff = fold_F.get(k, float(lam[k])) if k < L - 1 else float(lam[k])
        # grid points on this piece (segments s..k-1, F increasing)
        sel = np.nonzero((F >= F0) & ((F < Ff) | ((k == L - 1) & (F <= Ff))) & np.isnan(dom))[0]
        if sel.size:
            if k > s:
                q = s + np.clip(np.searchsorted(lam[s:k + 1], F[sel], side="right") - 1, 0, k - s - 1)
                dom[sel] = cache[sel, q]
                hit = np.isfinite(dom[sel])
                if (~hit).any():
                    dom[sel[~hit]] = values(q[~hit], seg_t(q[~hit], F[sel[~hit]]))[0]
            else:
                dom[sel] = mod[k]
        if np.isnan(sweep_b):
            for q in range(s, k):
                if mod[q] < 1 <= mod[q + 1]:
                    Fc, mu_c = crossing(q)
                    if Fc < F0:
                        continue
                    if is_fold_crossing(q, k, mu_c):
                        break  # the approach to this piece's fold: the jump below decides
                    sweep_b, sweep_code = Fc, BIFURCATION_CODES[crossing_kind(mu_c, mu_c)]
                    break
        if k == L - 1:
            break
        cands = [j for j in range(k + 1, L - 1) if lam[j] <= Ff < lam[j + 1]]
        if not cands:
            break
        m_c = values(np.array(cands), seg_t(np.array(cands), Ff))[0]
        stable = [j for j, m in zip(cands, m_c) if m < 1]
        j = stable[0] if stable else cands[0]
        if np.isnan(first_jump):
            first_jump, jump_stable = Ff, bool(stable)
        if np.isnan(sweep_b) and not stable:
            sweep_b, sweep_code = Ff, BIFURCATION_CODES["fold"]
        s, F0 = j, Ff
    return ColumnAnalysis(dom, nsol, nst, float(boundary), int(bif), float(sweep_b), int(sweep_code),
                          float(first_jump), jump_stable, tuple(f for _, f in all_folds))


@dataclass(frozen=True)
class StabilityChart:
    """The F–Ω stability chart.

    Arrays (nF × nΩ grid):
        F (nF,), Omega (nΩ,);
        dominant (nF, nΩ): |μ_dom| of the solution the forward-sweep path is on (the branch from
            rest, jumping at folds as in :func:`analyse_column`);
        n_solutions, n_stable (nF, nΩ) int: periodic solutions on the continued branch at (F, Ω)
            and how many are stable;
        boundary (nΩ,): first F where the branch followed from rest loses stability, before any
            jump (NaN: stable up to max F); a fold is given at its located F;
        bifurcation (nΩ,) int: BIFURCATION_CODES of that crossing;
        sweep_boundary (nΩ,), sweep_bifurcation (nΩ,): first F where the forward-sweep path has
            no stable periodic solution (= where a time-domain forward sweep from rest should first
            lose periodicity) and its type; equal to boundary unless the first loss is a fold whose
            jump lands on a stable piece;
        first_jump (nΩ,): F of the first fold jump of the path (NaN: none);
        column_status (nΩ,): 0 ok, 1 step limit, 2 step below h_min (continuation failed).
    Also: n_harmonics, n_samples, n_steps (RK4 per period), wall_time, timings (dict), settings.
    """

    F: np.ndarray
    Omega: np.ndarray
    dominant: np.ndarray
    n_solutions: np.ndarray
    n_stable: np.ndarray
    boundary: np.ndarray
    bifurcation: np.ndarray
    sweep_boundary: np.ndarray
    sweep_bifurcation: np.ndarray
    first_jump: np.ndarray
    column_status: np.ndarray
    n_harmonics: int
    n_samples: int
    n_steps: int
    success: bool
    status: int
    message: str
    wall_time: float
    timings: dict = field(default_factory=dict)
    settings: dict = field(default_factory=dict)
    parameters: dict = field(default_factory=dict)

    def to_dataset(self):


        attrs = provenance_attrs(self.settings, parameters=self.parameters)
        attrs.update(kind="stability_chart", n_harmonics=self.n_harmonics, n_samples=self.n_samples,
                     n_steps=self.n_steps, success=int(self.success), status=self.status,
                     message=self.message, wall_time=self.wall_time,
                     bifurcation_codes=str(BIFURCATION_CODES))
        return xr.Dataset(
            {"dominant_modulus": (("F", "Omega"), self.dominant),
             "n_solutions": (("F", "Omega"), self.n_solutions.astype(np.int16)),
             "n_stable": (("F", "Omega"), self.n_stable.astype(np.int16)),
             "boundary": ("Omega", self.boundary),
             "bifurcation": ("Omega", self.bifurcation.astype(np.int8)),
             "sweep_boundary": ("Omega", self.sweep_boundary),
             "sweep_bifurcation": ("Omega", self.sweep_bifurcation.astype(np.int8)),
             "first_jump": ("Omega", self.first_jump),
             "column_status": ("Omega", self.column_status.astype(np.int8))},
            coords={"F": self.F, "Omega": self.Omega}, attrs=attrs)

    def summary(self) -> dict:
        inv = {v: k for k, v in BIFURCATION_CODES.items()}
        return {"n_harmonics": self.n_harmonics, "stability": self.settings.get("stability", "monodromy"),
                "n_steps": self.n_steps, "shape": [len(self.F), len(self.Omega)],
                "F": [float(self.F.min()), float(self.F.max())],
                "Omega": [float(self.Omega.min()), float(self.Omega.max())],
                "unstable_fraction": float(np.mean(self.n_stable < np.maximum(self.n_solutions, 1))),
                "max_coexisting": int(self.n_solutions.max()),
                "boundary_min_F": float(np.nanmin(self.boundary)) if np.isfinite(self.boundary).any() else None,
                "bifurcations": {inv[k]: int(np.sum(self.bifurcation == k)) for k in inv},
                "sweep_boundary_min_F": float(np.nanmin(self.sweep_boundary))
                if np.isfinite(self.sweep_boundary).any() else None,
                "columns_with_jump_to_stable_branch": int(np.sum(np.isfinite(self.first_jump)
                                                                 & (self.sweep_boundary != self.boundary))),
                "success": self.success, "status": self.status, "message": self.message,
                "wall_time": self.wall_time, "timings": self.timings}


def stability_chart(model="nondimensional", *, F=None, Omega=None, n_harmonics: int = 1,
                    parameters: dict | None = None, n_steps: int = 48, n_samples: int | None = None,
                    frequency: str = "Omega", amplitude_name: str = "F", h_max: float = 0.05,
                    stability: str = "monodromy", overshoot: float = 1.25,
                    progress: bool = False) -> StabilityChart:
    """``stability_chart(model="nondimensional", F=np.linspace(0, 500, 1000), Omega=np.linspace(1.4, 2,
    500), n_harmonics=1, parameters=None, n_steps=48, h_max=0.05, stability="monodromy",
    overshoot=1.25, progress=False) -> StabilityChart``.

    See the module docstring for the method. ``F`` must start at or above 0 (the branches start
    from rest at F = 0). ``stability``: "monodromy" (the paper's; batched RK4 with ``n_steps``) or
    "hill" (Hill's method on the continuation's HBM Jacobian: consistent with the HBM's own folds
    at any H, where the monodromy of a truncated H = 1 orbit can call a middle, saddle piece
    stable; no monodromy matrices, so |μ_dom| is not refined across multiplier collisions).
    ``overshoot``: the branches are continued to ``overshoot``·max(F), so that pieces which come
    back into the chart after a fold above max(F) are counted.
    """

    t_start = time.perf_counter()
    fns = _functions(model)
    F = _check_grid(np.linspace(0, 500, 1000) if F is None else F, "F")
    Om = _check_grid(np.linspace(1.4, 2.0, 500) if Omega is None else Omega, "Omega")
    if not np.all(Om > 0):
        raise InputError(f"the Omega grid holds non-positive values (min {Om.min():g})", value=float(Om.min()),
                         rule="forcing frequencies are > 0 (the period is 2π/Ω)", fix="e.g. --omega 1.4:2:500")
    _check_n_steps(n_steps)
    if F.min() < 0:
        raise InputError(f"F grid starts at {F.min()}", value=float(F.min()), rule="F ≥ 0 (branches start from rest at F = 0)",
                         fix="use F from 0 upwards")
    problem = HBMProblem(fns, n_harmonics, frequency=frequency, n_samples=n_samples)
    over = dict(parameters or {})
    over[amplitude_name] = 0.0
    p = fns.parameter_vector(over)
    P = np.broadcast_to(p, (len(Om), len(p))).copy()
    P[:, problem.frequency_index] = Om
    t0 = time.perf_counter()
    if not (isinstance(overshoot, (int, float)) and overshoot >= 1):
        raise InputError(f"overshoot = {overshoot!r}", value=overshoot, rule="overshoot ≥ 1",
                         fix="use overshoot=1.25 (default) or 1 (stop at max F)")
    F_end = float(F.max()) * float(overshoot) * (1 + 1e-9) + 1e-9
    br = batch_continuation(problem, P, amplitude_name, F_end, n_steps=n_steps, h_max=h_max,
                            stability=stability, progress=progress)
    t1 = time.perf_counter()
    nF, nO = len(F), len(Om)
    dom = np.full((nF, nO), np.nan)
    nsol = np.zeros((nF, nO), int)
    nst = np.zeros((nF, nO), int)
    boundary, sweep_b, first_jump = (np.full(nO, np.nan) for _ in range(3))
    bif, sweep_code = np.zeros(nO, int), np.zeros(nO, int)
    for j in range(nO):
        ok = np.isfinite(br.lam[:, j])
        c = analyse_column(br.lam[ok, j], br.multipliers[ok, j], br.arclength[ok, j], F,
                           None if br.monodromy is None else br.monodromy[ok, j])
        dom[:, j], nsol[:, j], nst[:, j] = c.dominant, c.n_solutions, c.n_stable
        boundary[j], bif[j] = c.boundary, c.bifurcation
        sweep_b[j], sweep_code[j], first_jump[j] = c.sweep_boundary, c.sweep_bifurcation, c.first_jump
    t2 = time.perf_counter()
    ok = bool(np.all(br.status == 0))
    msg = "ok" if ok else f"{int(np.sum(br.status != 0))} columns did not reach max F (see column_status)"
    beyond = lambda v: v > F.max() * (1 + 1e-12)  # noqa: E731 - found in the overshoot only
    bif[beyond(boundary)] = 0
    sweep_code[beyond(sweep_b)] = 0
    boundary[beyond(boundary)] = np.nan
    sweep_b[beyond(sweep_b)] = np.nan
    first_jump[beyond(first_jump)] = np.nan
    method = ("batched pseudo-arclength in F + " +
              ("Hill's method on the HBM Jacobian" if stability == "hill" else "batched RK4 monodromy"))
    settings = dict(n_harmonics=n_harmonics, n_samples=problem.n_samples, n_steps=n_steps, h_max=h_max,
                    F=[float(F.min()), float(F.max()), nF], Omega=[float(Om.min()), float(Om.max()), nO],
                    model=fns.name, stability=stability, overshoot=overshoot, method=method)
    return StabilityChart(F, Om, dom, nsol, nst, boundary, bif, sweep_b, sweep_code, first_jump,
                          br.status, problem.n_harmonics,
                          problem.n_samples, n_steps, ok, 0 if ok else 1, msg, time.perf_counter() - t_start,
                          {"continuation_and_floquet": t1 - t0, "gridding": t2 - t1,
                           "newton_iterations": br.n_newton, "rejected_steps": br.n_rejected,
                           "branch_points_per_column": float(np.mean(br.n_points))},
                          settings, {k: float(v) for k, v in (parameters or {}).items()})

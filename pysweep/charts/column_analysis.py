"""One Ω column of the stability chart: a branch continued in F from rest, cut at the grid F
(dominant multiplier of the forward-sweep path, coexisting and stable solutions, the stability
boundary and its bifurcation type, fold jumps). See :func:`analyse_column`."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pysweep.hbm.floquet import BIFURCATION_CODES, crossing_kind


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

    Pure data, without success/status/message: it analyses a branch already computed and cannot
    fail (a column the continuation did not finish is marked in the chart's ``column_status``).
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
    col = _Branch(lam, multipliers, arclength, monodromy)
    F = np.asarray(F, float)
    nF = len(F)
    if col.L < 2:
        return ColumnAnalysis(np.full(nF, np.nan), np.zeros(nF, int), np.zeros(nF, int), np.nan, 0, np.nan, 0,
                              np.nan, False, ())
    nsol, nst, cache = col.counts(F)
    boundary, bif = col.boundary()
    dom, sweep_b, sweep_code, first_jump, jump_stable = col.sweep_path(F, cache)
    return ColumnAnalysis(dom, nsol, nst, float(boundary), int(bif), float(sweep_b), int(sweep_code),
                          float(first_jump), jump_stable, tuple(f for _, f in col.all_folds))


class _Branch:
    """A continued branch (points in arclength order) with its multipliers: interpolation in the
    arclength, stability crossings, folds (the pieces of ``analyse_column``)."""

    def __init__(self, lam, multipliers, arclength, monodromy):
        self.lam = lam = np.asarray(lam, float)
        self.mu = mu = np.asarray(multipliers)
        self.L = L = len(lam)
        self.arc = np.arange(L, dtype=float) if arclength is None else np.asarray(arclength, float)
        self.Phi = None if monodromy is None else np.asarray(monodromy, float)
        if L < 2:
            return
        self.mod = np.max(np.abs(mu), axis=1)
        self.dmu = mu[np.arange(L), np.argmax(np.abs(mu), axis=1)]
        # segments across which the multipliers change structure (a complex pair turns into two
        # reals or back, or the dominant one changes kind): |μ_dom| has a kink there, so those use the
        # interpolated monodromy matrix; elsewhere |μ_dom| is smooth and its linear interpolation is
        # the more accurate of the two (the RK4 monodromy's own error is smooth in F)
        n_real = np.sum(mu.imag == 0, axis=1)
        dom_real = self.dmu.imag == 0
        self.kink = (n_real[:-1] != n_real[1:]) | (dom_real[:-1] != dom_real[1:])
        if self.Phi is None:
            self.kink[:] = False
        a, b = lam[:-1], lam[1:]
        self.turn = turn = np.nonzero(b < a)[0]  # segment q goes backward: point q is the last before a fold
        fold_pts = [int(q) for q in turn if q == 0 or lam[q] >= lam[q - 1]]
        self.fold_F = {q: _vertex(self.arc, lam, q) for q in fold_pts}
        low_pts = [int(q) + 1 for q in turn if q + 2 < L and lam[q + 2] >= lam[q + 1]]  # turning up again
        self.all_folds = sorted([(q, self.fold_F[q]) for q in fold_pts]
                                + [(q, _vertex(self.arc, lam, q, -1.0)) for q in low_pts])

    def seg_t(self, q, Fv):
        lam = self.lam
        q = np.asarray(q)
        d = lam[q + 1] - lam[q]
        return np.clip(np.where(d != 0, (Fv - lam[q]) / np.where(d != 0, d, 1.0), 0.0), 0.0, 1.0)

    def values(self, q, t):
        """(|μ_dom|, μ_dom) on segments q at fractions t (arrays)."""
        q, t = np.atleast_1d(q), np.atleast_1d(t).astype(float)
        m = self.interpolate(self.mod, q, t, smooth_only=True)
        d = np.where(t < 0.5, self.dmu[q], self.dmu[q + 1])
        kq = self.kink[q]
        if kq.any():
            qk, tk = q[kq], t[kq]
            ev = np.linalg.eigvals(self.interpolate(self.Phi, qk, tk, smooth_only=False))
            d[kq] = ev[np.arange(len(qk)), np.argmax(np.abs(ev), axis=1)]
            m[kq] = np.abs(d[kq])
        return m, d

    def interpolate(self, Y, q, t, smooth_only):
        """Y (L, ...) on segments q at F = lam[q] + t (lam[q+1] − lam[q]): the branch is
        parametrised by its arclength s, in which F and Y are smooth also through folds; for each
        of the stencils (q−1, q, q+1) and (q, q+1, q+2) the quadratic F(s) is solved for the s in
        the segment and the quadratic Y(s) evaluated there; the mean of the valid stencils is taken
        (with ``smooth_only``, stencils spanning a kink are invalid), else linear in F."""
        lam, arc, L = self.lam, self.arc, self.L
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
                valid &= ~self.kink[i0] & ~self.kink[i0 + 1]
            sv, ok = _stencil_root(arc, lam, q, i0, Fv, sa, sb)
            valid &= ok
            if not valid.any():
                continue
            x0, x1, x2 = (arc[i0 + k] - arc[q] for k in range(3))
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

    def crossing(self, q):
        """(F, μ_dom) where |μ_dom| = 1 on segment q (mod[q] < 1 <= mod[q+1] or the reverse)."""
        lam, mod, dmu = self.lam, self.mod, self.dmu
        if self.L < 3:
            t = (1 - mod[q]) / (mod[q + 1] - mod[q])
            return lam[q] + t * (lam[q + 1] - lam[q]), (dmu[q] if t < 0.5 else dmu[q + 1])
        a, b = 0.0, 1.0
        below = mod[q] < 1
        for _ in range(4):  # 4 rounds of 32 subintervals: t to 1e-6
            tt = np.linspace(a, b, 33)
            side = (self.values(np.full(33, q), tt)[0] < 1) == below
            k = int(np.argmin(side)) if not side.all() else 32
            a, b = tt[max(k - 1, 0)], tt[k]
        t = 0.5 * (a + b)
        return lam[q] + t * (lam[q + 1] - lam[q]), self.values(q, t)[1][0]

    def counts(self, F):
        """(solutions, stable solutions) at each grid F (every branch crossing), and the |μ_dom|
        computed at the (grid F, segment) pairs (``_Cache``)."""
        lam, L, nF = self.lam, self.L, len(F)
        nsol, nst = np.zeros(nF, int), np.zeros(nF, int)
        a, b = lam[:-1], lam[1:]
        lo_, hi_ = np.minimum(a, b), np.maximum(a, b)
        # (grid F, segment) pairs with lo ≤ F < hi, and F = hi on the last segment when it ends
        # there going up: per segment a range of the sorted grid (searchsorted, not an nF × L mask)
        order = np.argsort(F, kind="stable")
        Fs = F[order]
        start = np.searchsorted(Fs, lo_, side="left")
        end = np.searchsorted(Fs, hi_, side="left")
        if L >= 2 and b[-1] == hi_[-1]:
            end[-1] = np.searchsorted(Fs, hi_[-1], side="right")
        counts = np.maximum(end - start, 0)
        qq = np.repeat(np.arange(L - 1), counts)
        ii = order[np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts) + np.repeat(start, counts)]
        srt = np.lexsort((qq, ii))  # the order of np.nonzero on the mask
        ii, qq = ii[srt], qq[srt]
        nsol[:] = np.bincount(ii, minlength=nF)
        m_in = np.zeros(0)
        if ii.size:
            m_in, _ = self.values(qq, self.seg_t(qq, F[ii]))
            np.add.at(nst, ii, (m_in < 1).astype(int))
        return nsol, nst, _Cache(ii * (L - 1) + qq, m_in, L)

    def is_fold_crossing(self, q, k_end, mu_c):
        return crossing_kind(mu_c, mu_c) == "fold" and k_end < self.L - 1 and k_end - q <= 2

    def boundary(self):
        """(F, type code) of the first instability on the branch from rest, before any jump."""
        mod, L = self.mod, self.L
        boundary, bif = np.nan, 0
        k0 = int(self.turn[0]) if self.turn.size else L - 1
        for q in range(0, k0):
            if mod[q] < 1 <= mod[q + 1]:
                Fc, mu_c = self.crossing(q)
                fold = self.is_fold_crossing(q, k0, mu_c)
                boundary = self.fold_F[k0] if fold else Fc
                bif = BIFURCATION_CODES["fold" if fold else crossing_kind(mu_c, mu_c)]
                break
        if np.isnan(boundary) and k0 < L - 1:
            # the branch folds before any multiplier reaches 1: still a fold (at low H the monodromy
            # of the truncated orbit need not show the +1 multiplier there; Hill's method does)
            boundary, bif = self.fold_F[k0], BIFURCATION_CODES["fold"]
        return boundary, bif

    def piece_loss(self, s, k, F0):
        """(F, type code) where the piece s..k first loses stability at or above F0 (not the approach
        to its own fold), or None."""
        for q in range(s, k):
            if self.mod[q] < 1 <= self.mod[q + 1]:
                Fc, mu_c = self.crossing(q)
                if Fc < F0:
                    continue
                if self.is_fold_crossing(q, k, mu_c):
                    return None  # the approach to this piece's fold: the jump decides
                return Fc, BIFURCATION_CODES[crossing_kind(mu_c, mu_c)]
        return None

    def piece_dominant(self, dom, F, s, k, F0, Ff, cache):
        """|μ_dom| at the grid F on the piece s..k (F from F0 up to its fold's Ff), into ``dom``."""
        lam, L = self.lam, self.L
        sel = np.nonzero((F >= F0) & ((F < Ff) | ((k == L - 1) & (F <= Ff))) & np.isnan(dom))[0]
        if not sel.size:
            return
        if k > s:
            q = s + np.clip(np.searchsorted(lam[s:k + 1], F[sel], side="right") - 1, 0, k - s - 1)
            dom[sel] = cache(sel, q)
            hit = np.isfinite(dom[sel])
            if (~hit).any():
                dom[sel[~hit]] = self.values(q[~hit], self.seg_t(q[~hit], F[sel[~hit]]))[0]
        else:
            dom[sel] = self.mod[k]

    def sweep_path(self, F, cache):
        """The forward-sweep path (``analyse_column``): (|μ_dom| per grid F, sweep boundary, its
        code, first jump, whether it lands on a stable piece)."""
        lam, L = self.lam, self.L
        dom = np.full(len(F), np.nan)
        sweep_b, sweep_code = np.nan, 0
        first_jump, jump_stable = np.nan, False
        s, F0 = 0, float(lam[0])
        for _ in range(L):
            k = s
            while k < L - 1 and lam[k + 1] >= lam[k]:
                k += 1
            Ff = self.fold_F.get(k, float(lam[k])) if k < L - 1 else float(lam[k])
            self.piece_dominant(dom, F, s, k, F0, Ff, cache)
            if np.isnan(sweep_b):
                loss = self.piece_loss(s, k, F0)
                if loss is not None:
                    sweep_b, sweep_code = loss
            if k == L - 1:
                break
            cands = [j for j in range(k + 1, L - 1) if lam[j] <= Ff < lam[j + 1]]
            if not cands:
                break
            m_c = self.values(np.array(cands), self.seg_t(np.array(cands), Ff))[0]
            stable = [j for j, m in zip(cands, m_c) if m < 1]
            j = stable[0] if stable else cands[0]
            if np.isnan(first_jump):
                first_jump, jump_stable = Ff, bool(stable)
            if np.isnan(sweep_b) and not stable:
                sweep_b, sweep_code = Ff, BIFURCATION_CODES["fold"]
            s, F0 = j, Ff
        return dom, sweep_b, sweep_code, first_jump, jump_stable


class _Cache:
    """|μ_dom| at the (grid F, segment) pairs ``counts`` computed (keys sorted); NaN where a pair
    is not one of them."""

    def __init__(self, keys, m_in, L):
        self.keys, self.m_in, self.L = keys, m_in, L

    def __call__(self, i_grid, q_seg):
        keys, m_in = self.keys, self.m_in
        key = np.asarray(i_grid) * (self.L - 1) + np.asarray(q_seg)
        pos = np.clip(np.searchsorted(keys, key), 0, max(len(keys) - 1, 0))
        hit = (pos < len(keys)) & (keys[pos] == key) if len(keys) else np.zeros(key.shape, bool)
        return np.where(hit, m_in[pos] if len(keys) else np.nan, np.nan)


def _stencil_root(arc, lam, q, i0, Fv, sa, sb):
    """(s, valid): the root in the segment [sa, sb] (shifted by arc[q]) of the quadratic F(s)
    through the stencil i0, i0 + 1, i0 + 2 equal to Fv."""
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
    valid = np.isfinite(sv) & (small | in1 | in2) & (sv >= sa - tol) & (sv <= sb + tol)
    return sv, valid

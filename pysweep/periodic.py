"""Periodicity of periodically forced systems: the stroboscopic (Poincaré) map, periodic orbits
by shooting with their Floquet multipliers, and the stroboscopic period of a recording.

- ``StroboscopicMap(system, period)``: x_{k+1} = P(x_k), one step per application.
- ``periodic_orbit(system, x0, period, k)``: a fixed point of P^k by Newton's method and the
  eigenvalues of ∂P^k/∂x (forward differences).
- ``stroboscopic_period(system, points, ...)``: the period (in forcing periods) a recording has
  reached, by repetition and a Floquet check of the orbit.

All three need only ``reinit`` / ``advance_to`` / ``state`` / ``record`` of an ``FMUSystem``-like
object (any interface, any FMI version).
"""
from __future__ import annotations

import numpy as np

from pysweep.errors import FMICallError, InputError
from pysweep.results import PeriodicOrbit
from pysweep.sampling import period_of, spread_of

DEFAULT_PERIOD_RTOL = 1e-3
DEFAULT_PERIOD_ATOL = 1e-6
DEFAULT_PERIOD_GATE = 0.1
PERIOD_CHECKS = ("floquet", "direct")


class StroboscopicMap:
    """StroboscopicMap(system, period): the period-``period`` map of a periodically forced system,
    x_{k+1} = P(x_k), one ``doStep`` per application.

    ``step(n=1)`` advances n periods and returns the state (N,); ``orbit(n)`` returns the n
    points, shape (n, N). Time stays on the grid t0 + k·period (computed as multiples, no drift).
    """

    def __init__(self, system, period: float):
        if not period > 0:
            raise InputError(f"period {period!r} is not positive", value=period, rule="period > 0",
                             fix="pass 2*pi/omega")
        self.system, self.period = system, float(period)
        self.k = 0
        self.t0 = system.t

    def step(self, n: int = 1) -> np.ndarray:
        for _ in range(n):
            self.k += 1
            self.system.advance_to(self.t0 + self.k * self.period)
        return self.system.state

    def orbit(self, n: int) -> np.ndarray:
        times = self.t0 + self.period * np.arange(self.k + 1, self.k + n + 1)
        out = np.empty((n, 2 * self.system.n_states))
        self.system.record(times, out)
        self.k += n
        return out[:, : self.system.n_states].copy()


def periodic_orbit(system, x0, period: float, k: int = 1, *, t0: float = 0.0, scale=None,
                   d0: float = 1e-6, h_min: float | None = None, xtol: float = 1e-7, max_iter: int = 8):
    """periodic_orbit(system, x0, period, k=1, *, t0=0.0, scale=None, d0=1e-6, h_min=None, xtol=1e-7,
    max_iter=8) -> PeriodicOrbit

    A fixed point of the k-fold stroboscopic map P^k (x ↦ the state k·period after ``reinit(x, t0)``)
    by Newton's method (shooting), and its Floquet multipliers: the eigenvalues of the monodromy
    matrix ∂P^k/∂x, approximated by forward differences of N + 1 runs per iteration
    (x and x + δ_j e_j, δ_j = max(d0·scale_j, h_min); base and perturbed runs are re-initialised
    alike, so the integrator's errors largely cancel). Only ``reinit``/``advance_to``/``state`` are
    used: any periodically forced FMU works; ``t0`` sets the forcing phase.

    ``h_min`` (default 1e4 × the system's tolerance) bounds the differences from below: FMI 2 passes
    one tolerance, which FMUs (ours included) also apply as an absolute error bound, so a
    difference quotient with step δ carries an error ~tolerance/δ. Measured at rest (F = 0, where
    the exact multipliers are exp(λT) of the linearisation, |μ|max = 0.600194): δ = 1e-12 gives
    1.32 (a false instability), δ = 1e-6 gives 0.59921, δ ≥ 1e-4 gives 0.60016–0.60019.

    Keywords:
        x0: start guess (N,), e.g. the last stroboscopic point of a recording.
        scale: positive magnitude per state (N,) for the difference steps and the convergence test
            (default max(|x0_j|, 1e-6·‖x0‖∞), or 1 if x0 = 0).
        xtol: converged when every Newton step |dx_j| ≤ xtol·scale_j (default 1e-7).
        max_iter: Newton iterations (default 8); from the third on, a residual that has not
            halved stops the iteration (not converging).

    Returns:
        PeriodicOrbit(state, multipliers (N,) complex, sorted by modulus descending, max_modulus,
        converged, iterations, residual = max_j |P^k(x)_j − x_j| / scale_j, n_runs). Not converged
        (e.g. near a fold, where ∂P^k/∂x − I is singular, or a diverging run) is data:
        ``converged=False`` with the last iterate. The system is left at the end of the last run.
    """

    if not (period > 0 and np.isfinite(period)):
        raise InputError(f"period {period!r} is not positive", value=period, rule="period > 0",
                         fix="pass 2*pi/omega")
    k = int(k)
    if k < 1:
        raise InputError(f"k = {k} is not a whole number ≥ 1", value=k, rule="k ≥ 1", fix="k=1")
    x = np.asarray(x0, dtype=float).reshape(-1).copy()
    N = system.n_states
    if x.shape != (N,):
        raise InputError(f"x0 has shape {x.shape}, the FMU has {N} states", value=x.shape,
                         rule=f"({N},) in state order {system.state_names}", fix="pass a state vector")
    if scale is None:
        top = float(np.max(np.abs(x)))
        s = np.maximum(np.abs(x), 1e-6 * top) if top > 0 else np.ones(N)
    else:
        s = np.asarray(scale, dtype=float).reshape(-1)
        if s.shape != (N,) or not np.all(s > 0):
            raise InputError("scale must be N positive numbers", value=np.asarray(scale).tolist(),
                             rule=f"shape ({N},), every entry > 0", fix="e.g. the largest |x_j| seen")
    if h_min is None:
        h_min = 1e4 * float(getattr(system, "tolerance", 0.0))
    t_end = t0 + k * float(period)
    n_runs = 0

    many = getattr(system, "run_many", None)

    def runs(Y):  # P at each row of Y: reinit, advance, state (from compiled code when possible)
        nonlocal n_runs
        n_runs += len(Y)
        if many is not None:
            return many(Y, t0, t_end)
        out = np.empty_like(Y)
        for r, y in enumerate(Y):
            system.reinit(y, t0)
            system.advance_to(t_end)
            out[r] = system.state
        return out

    def P(y):
        return runs(np.asarray(y, float)[None, :])[0]

    J = np.eye(N)
    converged, it, residual = False, 0, np.inf
    try:
        for it in range(1, max_iter + 1):
            px = P(x)
            previous, residual = residual, float(np.max(np.abs(px - x) / s))
            if it >= 3 and residual > 0.5 * previous:
                break  # not converging (no orbit nearby, or a fold where ∂P/∂x − I is singular)
            steps = np.maximum(d0 * s, h_min)
            J[:, :] = ((runs(x[None, :] + np.diag(steps)) - px) / steps[:, None]).T  # column j: (P(x + h_j e_j) - P(x)) / h_j
            if not np.all(np.isfinite(J)):
                break
            dx = np.linalg.solve(J - np.eye(N), x - px)
            x = x + dx
            if not np.all(np.isfinite(x)):
                break
            if np.all(np.abs(dx) <= xtol * s):
                converged = True
                residual = float(np.max(np.abs(P(x) - x) / s))
                break
    except (FMICallError, np.linalg.LinAlgError):
        converged = False
    mu = np.linalg.eigvals(J) if np.all(np.isfinite(J)) else np.full(N, np.nan + 0j)
    mu = mu[np.argsort(-np.abs(mu), kind="stable")]
    return PeriodicOrbit(state=x, multipliers=mu, max_modulus=float(np.abs(mu[0])), converged=converged,
                         iterations=it, residual=residual, n_runs=n_runs, period=float(period), k=k)


def stroboscopic_period(system, points, x_start=None, period: float | None = None, *,
                        max_period: int = 16, rtol: float = DEFAULT_PERIOD_RTOL,
                        atol: float = DEFAULT_PERIOD_ATOL, check: str = "floquet",
                        gate: float = DEFAULT_PERIOD_GATE, t0: float = 0.0, return_orbit: bool = False):
    """stroboscopic_period(system, points, x_start=None, period=None, *, max_period=16, rtol=1e-3,
    atol=1e-6, check="floquet", gate=0.1, t0=0.0, return_orbit=False) -> (k, multiplier[, orbit])

    The period (in forcing periods) of the attractor a recording has reached; 0 = not periodic.
    ``points`` (n, N): the recorded stroboscopic states (one per period, phase t0), ``x_start``: the
    state the point started from (its hand-off state), ``period``: the forcing period T.

    Rule (every threshold a keyword):

    1. direct: k_d = ``period_of(points, rtol, atol=atol·S)`` with S = max(|x_start|, |points|):
       the points repeat after k_d periods to rtol relative, or to the absolute floor atol·S (a
       motion decayed to rest relative to where the point started is period 1).
    2. check="floquet" (forced systems): take k = k_d, or if k_d = 0 the smallest k whose k-step
       spread over the last half of the record is ≤ gate (relative) and still shrinking (its
       maximum over the last quarter of the record below that over the first); find the fixed point x* of
       P^k from the last point by shooting (``periodic_orbit``) and its Floquet
       multipliers. It counts only if shooting converges within ‖x* − P_last‖∞ ≤ gate·max|P|
       (Newton can land on a coexisting orbit far away, e.g. a stable period-7 orbit beside the
       torus at F = 320, Ω = 1.6903). Then k is the period iff |μ|max < 1 (an unstable orbit is not the
       attractor, however close the record still is to it) and, when k_d = 0, the record
       approaches x* (max distance over its last quarter < over its first quarter: a slowly
       decaying transient, e.g. near a Neimark–Sacker point where |μ| → 1). k is then reduced to
       the orbit's minimal period (x* = P^d(x*) for a divisor d of k: a spiral converging to a
       period-1 orbit that turns ≈ 1/6 per period repeats after 6 periods to rtol and passes step
       1 as "period 6"). If shooting does not converge the direct result stands.

    Why: near a bifurcation the transient decays like |μ|^n with |μ| → 1 (critical slowing
    down), so any fixed transient length misplaces where periodicity is lost or regained; the
    Floquet check places it where |μ|max crosses 1, independent of the transient length.

    Returns k and max|μ| of the orbit found, as a fixed point of P^k (NaN if none was computed);
    with ``return_orbit`` also the ``PeriodicOrbit`` when it is the attractor (k > 0), else None.
    """
    result = _stroboscopic_period(system, points, x_start, period, max_period=max_period, rtol=rtol, atol=atol,
                                  check=check, gate=gate, t0=t0)
    return result if return_orbit else result[:2]


def _stroboscopic_period(system, points, x_start, period, *, max_period, rtol, atol, check, gate, t0):
    if check not in PERIOD_CHECKS:
        raise InputError(f"period check {check!r} is not one of {PERIOD_CHECKS}", value=check,
                         rule="period_check = 'floquet' | 'direct'", fix="period_check='floquet'")
    p = np.asarray(points, float)
    x0 = p[0] if x_start is None else np.asarray(x_start, float)
    top = max(float(np.max(np.abs(p))) if p.size else 0.0, float(np.max(np.abs(x0))))
    k_d = period_of(p, max_period=max_period, rtol=rtol, atol=atol * top)
    if check == "direct" or system is None or period is None or len(p) < 2:
        return k_d, float("nan"), None
    k = k_d
    if k == 0:
        half = p[len(p) // 2 :]

        def settling(j):  # small and still shrinking: max over the last quarter < the first
            if spread_of(half, j) > gate:
                return False
            e = np.max(np.abs(p[j:] - p[:-j]), axis=1)
            q = len(e) // 4
            return q < 2 or np.max(e[-q:]) < np.max(e[:q])

        k = next((j for j in range(1, min(max_period, len(half) - 1) + 1) if settling(j)), 0)
        if k == 0:
            return 0, float("nan"), None
    s = np.maximum(np.max(np.abs(p), axis=0), np.abs(x0))
    s = np.maximum(s, 1e-6 * top) if top > 0 else np.ones_like(s)
    orbit = periodic_orbit(system, p[-1], period, k, t0=t0, scale=s)
    ptop = float(np.max(np.abs(p)))
    if not orbit.converged or np.max(np.abs(orbit.state - p[-1])) > gate * ptop:
        return k_d, float("nan"), None  # none found, or another (coexisting) orbit far from the record
    mu = orbit.max_modulus
    if not mu < 1.0:
        return 0, mu, None
    for d in (j for j in range(1, k) if k % j == 0):  # the minimal period: a spiral converging to a
        system.reinit(orbit.state, t0)               # period-1 orbit with rotation ≈ 1/6 per period
        system.advance_to(t0 + d * period)           # repeats after 6 periods to rtol
        if np.max(np.abs(system.state - orbit.state) / s) <= 1e-5:
            mu, k = mu ** (d / k), d
            break
    if k_d == 0:
        sub = p[(len(p) - 1) % k :: k]
        d = np.max(np.abs(sub - orbit.state) / s, axis=1)
        q = len(d) // 4
        if q >= 2 and not np.max(d[-q:]) < np.max(d[:q]):
            return 0, mu, None
    return k, mu, orbit

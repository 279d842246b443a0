"""Periodicity of periodically forced systems: the stroboscopic (Poincaré) map, periodic orbits
by shooting with their Floquet multipliers, and the stroboscopic period of a recording.

- ``StroboscopicMap(system, period)``: x_{k+1} = P(x_k), one step per application.
- ``periodic_orbit(system, x0, period, k)``: a fixed point of P^k by Newton's method and the
  eigenvalues of ∂P^k/∂x (forward differences).
- ``stroboscopic_period(system, points, ...)``: the period (in forcing periods) a recording has
  reached, by repetition and a Floquet check of the orbit.

All three need only the system interface (``pysweep.dynamics.System``: ``reinit`` /
``advance_to`` / ``state`` / ``record``, and its ensemble of runs for shooting): any FMU (any
interface, any FMI version) or any other implementation.
"""
from __future__ import annotations

import functools
import math

import numpy as np

from pysweep.dynamics.ensemble import ensemble_of
from pysweep.errors import InputError, RunError
from pysweep.results import PeriodicOrbit
from pysweep.timedomain.sampling import period_of, spread_of

DEFAULT_PERIOD_RTOL = 1e-3
DEFAULT_PERIOD_ATOL = 1e-6
DEFAULT_PERIOD_GATE = 0.1
PERIOD_CHECKS = ("floquet", "direct")
DEFAULT_TRANSIENT_RTOL = 1e-9
SETTLE_CHUNK = 16  # stroboscopic points per recording call of ``settle`` (the test runs after each)
TRANSIENT_CHUNK = 1000  # periods per doStep of a transient (the FMU solver's step budget is per call)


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


def settled_period(points, *, max_period: int = 16, rtol: float = DEFAULT_TRANSIENT_RTOL,
                   scale: float = 0.0) -> int:
    """settled_period(points, *, max_period=16, rtol=1e-9, scale=0.0) -> k

    The smallest k ≤ max_period for which the last 3k + 1 of the stroboscopic ``points`` (n, N)
    repeat with period k to ``rtol``: ‖P_j − P_{j−k}‖∞ ≤ rtol · max(max‖P‖∞ over those points,
    ``scale``) for each of the last 2k + 1 values of j, i.e. every phase of the orbit has repeated
    at least twice; 0 if none. ``scale`` is an absolute floor (``settle`` passes ‖P_0‖∞, the start
    state's size, so that a decay to rest settles as its points shrink together). A transient that
    has settled on a periodic attractor or at rest passes it once its remaining decay is below
    rtol; a torus, chaos or a slowly decaying transient does not.
    """
    p = np.asarray(points, float)
    n = len(p) - 1
    K = min(int(max_period), n // 3)
    if K < 1:
        return 0
    w = p[n - 3 * K:]  # the last 3K + 1 points; row i pairs with row i - k
    if np.all(np.max(np.abs(w[-1] - w[-2 : -K - 2 : -1]), axis=1) > rtol * max(np.max(np.abs(w)), scale)):
        return 0  # the last point repeats no earlier one even to the widest scale: the usual case, cheaply
    rows, lag, last = _settle_indices(K)
    dist = np.max(np.abs(w[rows] - w[lag]), axis=-1)  # (3K + 1, K): ‖P_i − P_{i−k}‖∞, 0 off the test rows
    dist[~last] = 0.0
    top = np.maximum(np.maximum.accumulate(np.max(np.abs(w), axis=1)[::-1])[::-1], scale)  # max‖P‖∞ from row i on
    ok = np.max(dist, axis=0) <= rtol * top[3 * K - 3 * np.arange(1, K + 1)]
    return int(np.argmax(ok)) + 1 if ok.any() else 0


@functools.lru_cache(maxsize=64)
def _settle_indices(K: int):
    """Index arrays of ``settled_period`` for windows of 3K + 1 points: rows (3K+1, K), their
    partners i − k (clipped at 0), and the mask of the last 2k + 1 rows of each column k."""
    i = np.arange(3 * K + 1)[:, None]
    k = np.arange(1, K + 1)[None, :]
    rows = np.broadcast_to(i, (3 * K + 1, K))
    return rows, np.maximum(i - k, 0), i >= 3 * K - 2 * k


def periodicity_gap(points, *, max_period: int = 16, scale: float = 0.0) -> float:
    """periodicity_gap(points, *, max_period=16, scale=0.0) -> min over k ≤ max_period of
    ‖P_n − P_{n−k}‖∞ / max(max‖P‖∞, scale) over the last max_period + 1 points: how far the last
    stroboscopic point is from repeating an earlier one (0 at rest or on a periodic orbit, O(0.1)
    on a torus or in chaos); inf with fewer than 2 points or all of them (and scale) 0."""
    p = np.asarray(points, float)
    n = len(p) - 1
    K = min(int(max_period), n)
    if K < 1:
        return float("inf")
    top = max(float(np.max(np.abs(p[n - K:]))), float(scale))
    d = float(np.min(np.max(np.abs(p[-1] - p[-2 : -K - 2 : -1]), axis=1)))
    return 0.0 if d == 0 else (d / top if top > 0 else float("inf"))


MAX_TRANSIENT_RTOL = 1e-3  # looser than the period test (DEFAULT_PERIOD_RTOL) would call motion settled that is not


def check_transient_rtol(value) -> float:
    """The ``transient_rtol`` setting as a float (None → 0: every transient period), or one
    InputError naming the value, the rule 0 ≤ rtol ≤ 1e-3 and the fix."""
    v = 0.0 if value is None else value
    ok = isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))
    if not (ok and 0 <= float(v) <= MAX_TRANSIENT_RTOL):
        raise InputError(f"transient_rtol = {value!r} is not a number in [0, {MAX_TRANSIENT_RTOL:g}]", value=value,
                         rule=f"0 <= transient_rtol <= {MAX_TRANSIENT_RTOL:g} (0: every transient period; looser "
                         "would call motion settled that the period test does not)",
                         fix=f"transient_rtol={DEFAULT_TRANSIENT_RTOL:g}, or 0")
    return float(v)


def settle(system, n_max: int, period: float, *, rtol: float = DEFAULT_TRANSIENT_RTOL, max_period: int = 16,
           chunk: int = SETTLE_CHUNK) -> tuple[int, bool]:
    """settle(system, n_max, period, *, rtol=1e-9, max_period=16, chunk=16) -> (n, settled)

    A transient of at most ``n_max`` forcing periods from where the system is (time t0 =
    ``system.t``) that ends once it has settled: at the first whole period n at which
    ``settled_period`` of the stroboscopic points P_0 … P_n (P_0 the start state) is k > 0. The
    points are recorded ``chunk`` periods per call and tested after each call, so n is at most
    chunk − 1 periods past the first period that passes. The system is left at t0 + n·period.

    A motion that is not expected to settle within n_max periods (a torus, chaos, a slow decay),
    judged after every call from ``periodicity_gap`` (from the second call on: a gap that did not
    shrink over the last call, or whose geometric rate over it would not reach rtol by n_max:
    usually after 32 or 48 periods), runs the rest of its n_max periods in one ``advance_to`` call;
    then (n_max, False). Its first periods were stepped one by one, so its trajectory differs from
    one ``advance_to`` over all n_max periods at the level of the integration tolerance (a torus:
    ~1e-8 relative; chaos amplifies it to a different trajectory on the same attractor).

    Why: a sweep point on a stable periodic orbit typically settles within 30-100 of the 300
    transient periods of the paper; the rest of its transient changes its state by less than rtol
    (1e-9, far below every threshold the sweep applies: the period test's 1e-3, shooting's 1e-7).
    What changes is the state handed to the next point: by up to about rtol (relative) where the
    point settled, at the integration tolerance's level where it did not. A point whose outcome
    depends on that (a coexisting attractor reached through transient chaos) may end on the other
    attractor, as it does under a 1e-9 change of its start state with every transient period run
    (``benchmarks/bench_reproducibility.py``; ``bench_sensitivity.py`` for 1e-12).
    """
    n_max = int(n_max)
    if not check_transient_rtol(rtol) > 0:
        raise InputError("settle needs transient_rtol > 0", value=rtol, rule="0 < transient_rtol <= 1e-3",
                         fix="run the transient with advance_to instead")
    if n_max < 1:
        return 0, True
    N = system.n_states
    t0 = system.t
    points = np.empty((n_max + 1, N))
    points[0] = system.state
    scale = float(np.max(np.abs(points[0]))) if N else 0.0
    buf = np.empty((chunk, 2 * N))
    n, gaps = 0, []
    while n < n_max:
        m = min(chunk, n_max - n)
        system.record(t0 + period * np.arange(n + 1, n + m + 1), buf[:m])
        points[n + 1 : n + m + 1] = buf[:m, :N]
        n += m
        if settled_period(points[: n + 1], max_period=max_period, rtol=rtol, scale=scale):
            return n, True
        gaps.append(periodicity_gap(points[: n + 1], max_period=max_period, scale=scale))
        if len(gaps) >= 2 and n < n_max:
            g, g0 = gaps[-1], gaps[-2]
            if g == 0.0:  # the last point repeats exactly (e.g. stuck at rest): the next test decides
                continue
            if not g < g0 or n + math.log(rtol / g) / (math.log(g / g0) / m) > n_max:
                break  # not shrinking (a torus, chaos, a transient still wandering), or too slowly
    if n < n_max:
        system.advance_to(t0 + n_max * period, max_step=TRANSIENT_CHUNK * period)
    return n_max, False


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

    ens = ensemble_of(system)  # runs one after another on the system (compiled loops where it has them)

    def runs(Y):  # P at each row of Y: reinit, advance, state
        nonlocal n_runs
        n_runs += len(Y)
        ens.reinit_all(Y, t0)
        ens.advance_all_to(t_end)
        return ens.states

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
    except (RunError, np.linalg.LinAlgError):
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

"""Floquet stability of a harmonic-balance periodic solution.

Two independent routes to the Floquet multipliers μ of x*(t) (period T = 2π/Ω):

* **Monodromy** (as Alabi, Gupta & Barry 2023, Sec. 4.2): integrate the variational equation
  Φ' = ∂f/∂x(t, x*(t)) Φ, Φ(0) = I over one period around the HBM solution x*(t) = Γ(t) X and take
  μ = eig Φ(T). ``method="rk4"``: fixed-step classical Runge–Kutta, vectorised over any batch;
  ``method="dop853"``: scipy's adaptive DOP853 per point (rtol 1e-11), the accurate reference.
* **Hill's method** (Lazarus & Thomas, C. R. Mécanique 338 (2010) 510): the eigenvalues λ of
  −∂R/∂X (the HBM Jacobian) are the Floquet exponents and their copies shifted by i·mΩ; the n
  exponents kept are those whose eigenvectors have the most symmetric harmonic content; μ = exp(λT)
  (shift-invariant).

The forced system has no trivial multiplier, so the dominant multiplier is the one of largest
modulus; the leading Floquet (Lyapunov) exponent is ln|μ_dom|/T. Where |μ_dom| crosses 1 along a
branch the bifurcation is: real μ → +1 fold (saddle-node), real μ → −1 period doubling, complex pair
Neimark–Sacker (classified by :func:`classify_crossing`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from pysweep.errors import InputError
from pysweep.hbm.fourier import evaluate


@dataclass(frozen=True)
class FloquetResult:
    """Multipliers of a batch of periodic solutions.

    Attributes:
        multipliers: ``(*batch, n)`` complex, sorted by decreasing modulus.
        dominant: ``(*batch,)`` complex, the largest-modulus multiplier.
        exponent: ``(*batch,)`` ln|μ_dom|/T (the leading Floquet exponent, = largest Lyapunov exponent).
        stable: ``(*batch,)`` bool, |μ_dom| < 1.
        method: "rk4", "dop853" or "hill"; n_steps: RK4 steps per period (0 otherwise);
        n_harmonics: H of the HBM solution.
        success, status, message: status 0 ok, 1 some multipliers not finite.
    """

    multipliers: np.ndarray
    dominant: np.ndarray
    exponent: np.ndarray
    stable: np.ndarray
    method: str
    n_steps: int
    n_harmonics: int
    success: bool
    status: int
    message: str


def _finish(mu, T, method, n_steps, H) -> FloquetResult:
    order = np.argsort(-np.abs(mu), axis=-1)
    mu = np.take_along_axis(mu, order, -1)
    dom = mu[..., 0]
    with np.errstate(divide="ignore"):
        expo = np.log(np.abs(dom)) / T
    ok = bool(np.all(np.isfinite(mu)))
    return FloquetResult(mu, dom, expo, np.abs(dom) < 1.0, method, n_steps, H, ok, 0 if ok else 1,
                         "ok" if ok else "some multipliers are not finite")


def _period_and_coeffs(problem, X, p):
    Xc = problem.unflatten(X)
    p = np.asarray(p, float)
    Om = np.broadcast_to(p[..., problem.frequency_index], Xc.shape[:-2])
    return Xc, p, Om, 2 * np.pi / Om


def monodromy_matrix(problem, X, p, *, n_steps: int = 200, method: str = "rk4") -> np.ndarray:
    """``monodromy_matrix(problem, X (*b, size), p, n_steps=200, method="rk4") -> (*b, n, n)``:
    Φ(T) of Φ' = ∂f/∂x(t, x*(t)) Φ, Φ(0) = I, x*(t) the HBM solution."""
    Xc, p, Om, T = _period_and_coeffs(problem, X, p)
    n = problem.n_states
    fns = problem.functions
    batch = Xc.shape[:-2]
    if method == "dop853":

        out = np.empty(batch + (n, n))
        pb = np.broadcast_to(p, batch + p.shape[-1:])
        for idx in np.ndindex(*batch):
            Xi, pi, Ti, Oi = Xc[idx], pb[idx], float(T[idx]), float(Om[idx])

            def var(t, y):
                x = evaluate(Xi, np.array([Oi * t]))[0]
                J = fns.jac_x(t, x, pi)
                return (J @ y.reshape(n, n)).ravel()

            sol = solve_ivp(var, (0.0, Ti), np.eye(n).ravel(), method="DOP853", rtol=1e-11, atol=1e-12)
            out[idx] = sol.y[:, -1].reshape(n, n)
        return out
    if method != "rk4":
        raise InputError(f"method = {method!r} is not a monodromy method", value=method,
                         rule="method is 'rk4' (batched, fixed step) or 'dop853' (adaptive, per point)",
                         fix="use method='rk4' or method='dop853'")
    if int(n_steps) < 1:
        raise InputError(f"n_steps = {n_steps!r}", value=n_steps, rule="n_steps ≥ 1",
                         fix="use n_steps=200 (default)")
    h = T / n_steps  # (*b,)
    # Jacobian at the RK4 nodes: t_k and t_k + h/2, k = 0..n_steps (phases 2π k / n_steps).
    theta = rk4_node_phases(n_steps)
    xs = evaluate(Xc, theta)  # (*b, 2M+1, n)
    ts = theta / Om[..., None]
    J = fns.jac_x(ts, xs, p[..., None, :])  # (*b, 2M+1, n, n)
    return rk4_variational(J, h, n_steps)


def rk4_node_phases(n_steps: int) -> np.ndarray:
    """``(2·n_steps+1,)`` phases Ωt of the RK4 nodes t_k and t_k + h/2 over one period."""
    return np.pi * np.arange(2 * n_steps + 1) / n_steps


def node_synthesis(Hj: int, n_steps: int) -> np.ndarray:
    """``(2·n_steps+1, 2·Hj+1)`` matrix S: values at the RK4 nodes of a signal from its ``Nj = 2·Hj+1``
    equally spaced samples over one period (its Fourier coefficients, exact for harmonics <= Hj,
    evaluated at the nodes)."""
    Nj = 2 * Hj + 1
    th = 2 * np.pi * np.arange(Nj) / Nj
    A = np.full((2 * Hj + 1, Nj), 1.0 / Nj)
    for m in range(1, Hj + 1):
        A[2 * m - 1] = 2.0 / Nj * np.cos(m * th)
        A[2 * m] = 2.0 / Nj * np.sin(m * th)
    nodes = rk4_node_phases(n_steps)
    G = np.ones((len(nodes), 2 * Hj + 1))
    for m in range(1, Hj + 1):
        G[:, 2 * m - 1] = np.cos(m * nodes)
        G[:, 2 * m] = np.sin(m * nodes)
    return G @ A


def rk4_variational(J, h, n_steps: int) -> np.ndarray:
    """``rk4_variational(J (*b, 2·n_steps+1, n, n), h (*b,), n_steps) -> Φ (*b, n, n)``: classical
    RK4 for Φ' = J(t) Φ, Φ(0) = I, with J given at the nodes t_k, t_k + h/2 (the stepper every
    monodromy here shares)."""
    n = J.shape[-1]
    Phi = np.broadcast_to(np.eye(n), J.shape[:-3] + (n, n)).copy()
    hh = np.asarray(h, float)[..., None, None]
    for k in range(n_steps):
        J0, J1, J2 = J[..., 2 * k, :, :], J[..., 2 * k + 1, :, :], J[..., 2 * k + 2, :, :]
        k1 = J0 @ Phi
        k2 = J1 @ (Phi + 0.5 * hh * k1)
        k3 = J1 @ (Phi + 0.5 * hh * k2)
        k4 = J2 @ (Phi + hh * k3)
        Phi = Phi + hh / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return Phi


def check_n_steps(n_steps) -> None:
    """Refuse an RK4 step count that is not a whole number ≥ 1."""
    if isinstance(n_steps, bool) or not isinstance(n_steps, (int, np.integer)) or n_steps < 1:
        raise InputError(f"n_steps = {n_steps!r} is not a whole number >= 1", value=n_steps,
                         rule="RK4 steps per period of the monodromy: n_steps >= 1", fix="e.g. --n-steps 48")


def batched_monodromy(problem, X, p, *, n_steps: int = 48) -> np.ndarray:
    """``batched_monodromy(problem, X (B, size), p (B, n_parameters), n_steps=48) -> (B, n, n)``:
    the RK4 monodromy of :func:`rk4_variational` with the Jacobian along the orbit synthesised from
    its Fourier coefficients: for a degree-d polynomial nonlinearity ∂f/∂x(t) holds harmonics up to
    (d−1)H, so it is sampled at 2(d−1)H+1 phases (the model functions called once per sample) and
    evaluated at the RK4 nodes by one matrix product (exact for polynomial models; the reference
    path of the stability chart)."""
    check_n_steps(n_steps)
    fns = problem.functions
    H, n, d = problem.n_harmonics, problem.n_states, problem.degree
    Hj = max(1, (d - 1) * H)
    Nj = 2 * Hj + 1
    Xc = problem.unflatten(X)
    Om = p[:, problem.frequency_index]
    th = 2 * np.pi * np.arange(Nj) / Nj

    xs = evaluate(Xc, th)  # (B, Nj, n)
    J = fns.jac_x(th[None, :] / Om[:, None], xs, p[:, None, :])  # (B, Nj, n, n)
    S = node_synthesis(Hj, n_steps)  # (2M+1, Nj): node values from samples
    B = X.shape[0]
    Jn = (S @ J.reshape(B, Nj, n * n)).reshape(B, S.shape[0], n, n)
    return rk4_variational(Jn, 2 * np.pi / Om / n_steps, n_steps)


def floquet_monodromy(problem, X, p, *, n_steps: int = 200, method: str = "rk4") -> FloquetResult:
    """``floquet_monodromy(problem, X (*b, size), p, n_steps=200, method="rk4") -> FloquetResult``:
    multipliers = eig Φ(T) (see :func:`monodromy_matrix`)."""
    Phi = monodromy_matrix(problem, X, p, n_steps=n_steps, method=method)
    _, _, _, T = _period_and_coeffs(problem, X, p)
    return _finish(np.linalg.eigvals(Phi), T, method, n_steps if method == "rk4" else 0,
                   problem.n_harmonics)


def hill_exponents(problem, jacobian, Om) -> np.ndarray:
    """``hill_exponents(problem, dR/dX (*b, size, size), Ω (*b,)) -> (*b, n)`` complex: the n
    eigenvalues of −dR/dX whose eigenvectors have the most symmetric harmonic content (mean index
    k̄ = Σ k|c_k|²/Σ|c_k|² closest to 0 in the complex form c_k, k = −H..H; Lazarus & Thomas
    2010), shifted into −Ω/2 < Im λ ≤ Ω/2."""
    n = problem.n_states
    H = problem.n_harmonics
    lam, vec = np.linalg.eig(-np.asarray(jacobian))
    V = vec.reshape(vec.shape[:-2] + (2 * H + 1, n, vec.shape[-1]))
    # complex-exponential weights |c_k|^2, k = -H..H: c_0 = V_0, c_{±m} = (a_m ∓ i b_m)/2
    w = [np.sum(np.abs(V[..., 0, :, :]) ** 2, axis=-2)]
    kbar = np.zeros(w[0].shape)
    total = w[0].copy()
    for m in range(1, H + 1):
        a, b = V[..., 2 * m - 1, :, :], V[..., 2 * m, :, :]
        wp = np.sum(np.abs(a - 1j * b) ** 2, axis=-2) / 4
        wm = np.sum(np.abs(a + 1j * b) ** 2, axis=-2) / 4
        kbar += m * (wp - wm)
        total += wp + wm
    kbar = np.abs(kbar / total)
    idx = np.argsort(kbar, axis=-1, kind="stable")[..., :n]
    lam = np.take_along_axis(lam, idx, -1)
    Om = np.asarray(Om)[..., None]
    shift = np.round(lam.imag / Om)
    return lam - 1j * shift * Om


def floquet_hill(problem, X, p) -> FloquetResult:
    """``floquet_hill(problem, X (*b, size), p) -> FloquetResult``: multipliers exp(λT) from Hill's
    method on the HBM Jacobian at X."""
    _, J = problem.residual_and_jacobian(X, p)
    _, _, Om, T = _period_and_coeffs(problem, X, p)
    lam = hill_exponents(problem, J, Om)
    return _finish(np.exp(lam * T[..., None]), T, "hill", 0, problem.n_harmonics)


def classify_crossing(mu_before: np.ndarray, mu_after: np.ndarray, imag_tol: float = 1e-6) -> str:
    """Bifurcation type where the dominant multiplier leaves (or enters) the unit circle between two
    neighbouring solutions: "fold" (real, near +1), "period-doubling" (real, near −1),
    "neimark-sacker" (complex pair), or "none" (no crossing)."""
    a, b = abs(mu_before), abs(mu_after)
    if (a < 1) == (b < 1):
        return "none"
    return crossing_kind(mu_before, mu_after, imag_tol)


def crossing_kind(mu_before, mu_after, imag_tol: float = 1e-6) -> str:
    """Type of a crossing already known to happen between two neighbouring solutions, from the
    dominant multiplier closer to the unit circle: "neimark-sacker" (complex), "fold" (real > 0) or
    "period-doubling" (real < 0)."""
    mu = mu_before if abs(abs(mu_before) - 1) < abs(abs(mu_after) - 1) else mu_after
    if abs(mu.imag) > imag_tol * max(1.0, abs(mu)):
        return "neimark-sacker"
    return "fold" if mu.real > 0 else "period-doubling"


BIFURCATION_CODES = {"none": 0, "fold": 1, "period-doubling": 2, "neimark-sacker": 3}


def multiplier_distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``(*b, n), (*b, n) -> (*b,)``: max over the multipliers of ``a`` of the distance to the nearest
    multiplier of ``b`` and vice versa (order-free comparison of two sets of multipliers)."""
    d = np.abs(np.asarray(a)[..., :, None] - np.asarray(b)[..., None, :])
    return np.maximum(d.min(axis=-1).max(axis=-1), d.min(axis=-2).max(axis=-1))

"""Fourier coefficient layout and the alternating frequency–time (AFT) scheme.

Coefficient layout (documented once, used everywhere): for ``n`` states and ``H`` harmonics the
coefficients of a periodic signal

    x_i(t) = X[0, i] + sum_{m=1..H} ( X[2m-1, i] cos(m Ω t) + X[2m, i] sin(m Ω t) )

are stored harmonic-major as an array of shape ``(2H+1, n)``; flattened (``X.reshape(-1)``) the
entry of state ``i`` in row ``k`` sits at ``k*n + i``. Batches put any leading axes in front:
``(*batch, 2H+1, n)`` or ``(*batch, (2H+1)*n)``.

AFT: the signal is sampled at the phases θ_j = 2π j/N (t_j = θ_j/Ω), j = 0..N-1, the nonlinear
function evaluated there and projected back on the harmonics 0..H by the discrete Fourier
transform. For a polynomial nonlinearity of degree ``d`` the sampled product of H-harmonic signals
holds harmonics up to d·H; they do not alias onto 0..H when N ≥ (d+1)·H + 1 (Cameron & Griffin
1989; Krack & Gross, *Harmonic Balance for Nonlinear Vibration Problems*, 2019, Sec. 3.3). The
Jacobian's integrand (degree d−1 times one harmonic) obeys the same bound. This is the rule
:func:`check_samples` enforces.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from pysweep.errors import InputError


def check_harmonics(n_harmonics) -> int:
    """Validate ``n_harmonics`` (H ≥ 1, whole number)."""
    if isinstance(n_harmonics, bool) or not float(n_harmonics).is_integer() or int(n_harmonics) < 1:
        raise InputError(f"n_harmonics = {n_harmonics!r} is not a whole number ≥ 1", value=n_harmonics,
                         rule="the harmonic balance needs at least one harmonic (H ≥ 1)",
                         fix="use n_harmonics=1 (the paper's choice) or more, e.g. 3, 5, 9")
    return int(n_harmonics)


def min_samples(n_harmonics: int, degree: int = 3) -> int:
    """Smallest alias-free AFT sample count ``(degree+1)*H + 1``."""
    return (int(degree) + 1) * int(n_harmonics) + 1


def check_samples(n_samples, n_harmonics: int, degree: int = 3) -> int:
    """Validate (or choose, when ``None``) the AFT sample count for a degree-``degree`` nonlinearity."""
    need = min_samples(n_harmonics, degree)
    if n_samples is None:
        return need
    if isinstance(n_samples, bool) or not float(n_samples).is_integer() or int(n_samples) < need:
        raise InputError(
            f"n_samples = {n_samples!r} aliases for n_harmonics = {n_harmonics} and a degree-{degree} "
            "nonlinearity", value=n_samples,
            rule=f"n_samples ≥ (degree+1)·H + 1 = {need} so that the harmonics up to {degree}·H of the "
                 "cubic terms do not fold back onto 0..H",
            fix=f"use n_samples ≥ {need} (or leave it unset for {need})")
    return int(n_samples)


@dataclass(frozen=True)
class FourierLayout:
    """Matrices of the AFT scheme for ``n_harmonics`` H and ``n_samples`` N.

    Attributes:
        n_harmonics: H.
        n_samples: N.
        theta: ``(N,)`` sample phases 2π j/N.
        synthesis: ``(N, 2H+1)`` Γ, with x(θ_j) = Γ @ X.
        analysis: ``(2H+1, N)`` Γ⁺ (exact inverse on harmonics 0..H), with X = Γ⁺ @ x(θ_j).
        derivative: ``(2H+1, 2H+1)`` D, coefficients of dx/dθ = D @ X (so dx/dt = Ω D X).
    """

    n_harmonics: int
    n_samples: int
    theta: np.ndarray
    synthesis: np.ndarray
    analysis: np.ndarray
    derivative: np.ndarray

    @property
    def n_coefficients(self) -> int:
        return 2 * self.n_harmonics + 1

    def to_time(self, X: np.ndarray) -> np.ndarray:
        """``(*b, 2H+1, n) -> (*b, N, n)``: samples at θ_j."""
        return np.einsum("jk,...kn->...jn", self.synthesis, X)

    def to_freq(self, x: np.ndarray) -> np.ndarray:
        """``(*b, N, n) -> (*b, 2H+1, n)``: projection on harmonics 0..H."""
        return np.einsum("kj,...jn->...kn", self.analysis, x)


@lru_cache(maxsize=64)
def fourier_layout(n_harmonics: int, n_samples: int | None = None, degree: int = 3) -> FourierLayout:
    """``fourier_layout(n_harmonics, n_samples=None, degree=3) -> FourierLayout`` (validated, cached)."""
    H = check_harmonics(n_harmonics)
    N = check_samples(n_samples, H, degree)
    theta = 2 * np.pi * np.arange(N) / N
    K = 2 * H + 1
    G = np.ones((N, K))
    A = np.full((K, N), 1.0 / N)
    D = np.zeros((K, K))
    for m in range(1, H + 1):
        G[:, 2 * m - 1] = np.cos(m * theta)
        G[:, 2 * m] = np.sin(m * theta)
        A[2 * m - 1] = 2.0 / N * np.cos(m * theta)
        A[2 * m] = 2.0 / N * np.sin(m * theta)
        D[2 * m - 1, 2 * m] = m  # a'_m = m b_m
        D[2 * m, 2 * m - 1] = -m  # b'_m = -m a_m
    for arr in (theta, G, A, D):
        arr.setflags(write=False)
    return FourierLayout(H, N, theta, G, A, D)


def evaluate(X: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """``evaluate(X (*b, 2H+1, n), theta (M,)) -> (*b, M, n)``: the Fourier series at phases θ."""
    K = X.shape[-2]
    H = (K - 1) // 2
    G = np.ones((len(theta), K))
    for m in range(1, H + 1):
        G[:, 2 * m - 1] = np.cos(m * theta)
        G[:, 2 * m] = np.sin(m * theta)
    return np.einsum("jk,...kn->...jn", G, X)


def amplitude(X: np.ndarray, state: int, n_points: int = 512) -> np.ndarray:
    """``amplitude(X (*b, 2H+1, n), state) -> (*b,)``: half the peak-to-peak of x_state over one
    period (max and min refined by a parabola through the three samples around each). For H = 1
    this is exactly sqrt(a_1² + b_1²)."""
    K = X.shape[-2]
    if K == 3:
        return np.hypot(X[..., 1, state], X[..., 2, state])
    theta = 2 * np.pi * np.arange(n_points) / n_points
    x = evaluate(X[..., :, state:state + 1], theta)[..., 0]

    def refined(sign):
        y = sign * x
        j = np.argmax(y, axis=-1)
        ym = np.take_along_axis(y, ((j - 1) % n_points)[..., None], -1)[..., 0]
        y0 = np.take_along_axis(y, j[..., None], -1)[..., 0]
        yp = np.take_along_axis(y, ((j + 1) % n_points)[..., None], -1)[..., 0]
        den = ym - 2 * y0 + yp
        with np.errstate(invalid="ignore", divide="ignore"):
            d = np.where(den != 0, 0.5 * (ym - yp) / den, 0.0)
        return sign * (y0 - 0.25 * (ym - yp) * d)

    return 0.5 * (refined(1.0) - refined(-1.0))

"""The harmonic-balance residual R(X) of a forced first-order system and its exact Jacobian.

For dx/dt = f(t, x, p) with forcing period T = 2π/Ω (Ω = the parameter ``frequency``), the periodic
ansatz of :mod:`pysweep.hbm.fourier` turns the ODE into the algebraic system (Krack & Gross 2019,
Eq. 3.13; Alabi, Gupta & Barry 2023, Sec. 4.1 with H = 1)

    R(X; p) = Ω D X − Γ⁺ f(θ_j/Ω, Γ X, p) = 0,                     shape (2H+1, n)

    ∂R/∂X[(k,i),(l,m)] = Ω D[k,l] δ_im − Σ_j Γ⁺[k,j] ∂f_i/∂x_m(t_j) Γ[j,l]
    ∂R/∂p_c = δ_{c,Ω} (D X + Γ⁺ (f_t t_j/Ω)) − Γ⁺ ∂f/∂p_c

The right-hand side and its derivatives come from :class:`pysweep.equations.modelfunctions.ModelFunctions`
(generated from the compiled Modelica model) or any object with the same methods
(``rhs``/``rhs_and_jac``; ``derivatives(t, x, p, c)`` for the time and parameter
derivatives), e.g. the FMU path
:class:`pysweep.equations.modelfunctions.FMUModelFunctions`.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pysweep.errors import InputError
from pysweep.hbm.fourier import FourierLayout, fourier_layout


def forcing_names(functions, frequency: str | None = None, amplitude: str | None = None) -> tuple[str, str | None]:
    """(frequency, amplitude) parameter names: given, or declared by the model (``forcing_frequency``,
    ``forcing_amplitude`` of the functions); one InputError if the frequency is neither."""
    frequency = frequency if frequency is not None else getattr(functions, "forcing_frequency", None)
    amplitude = amplitude if amplitude is not None else getattr(functions, "forcing_amplitude", None)
    if frequency is None:
        raise InputError("the model declares no forcing frequency and none was given", value=None,
                         rule="the harmonic balance needs the forcing-frequency parameter",
                         fix="pass forcing_frequency=NAME (CLI --forcing-frequency NAME; a parameter described "
                             "as its 'forcing frequency' declares it)")
    return frequency, amplitude


@dataclass(frozen=True)
class HBMProblem:
    """``HBMProblem(functions, n_harmonics=1, frequency=None, n_samples=None, degree=3)``.

    A pure residual ``R(X, p)`` and its Jacobian for the model ``functions``. All methods are
    vectorised: ``X`` of shape ``(*batch, (2H+1)*n)`` (layout of :mod:`pysweep.hbm.fourier`), ``p``
    of shape ``(*batch, n_parameters)`` or ``(n_parameters,)`` (a full parameter vector,
    ``functions.parameter_vector(...)``); the frequency Ω is read from ``p`` at ``frequency``.

    Keywords:
        n_harmonics: H ≥ 1 (default 1, the paper's choice).
        frequency: name of the forcing-frequency parameter (default: the one the model declares,
            ``functions.forcing_frequency``); the forcing must be 2π/Ω-periodic in t.
        n_samples: AFT samples N (default (degree+1)H+1; fewer raise InputError: aliasing).
        degree: polynomial degree of the nonlinearity for the sampling rule (default 3, cubic).
    """

    functions: object
    n_harmonics: int = 1
    frequency: str | None = None
    n_samples: int | None = None
    degree: int = 3
    layout: FourierLayout = field(init=False, repr=False)
    frequency_index: int = field(init=False)

    def __post_init__(self):
        object.__setattr__(self, "frequency", forcing_names(self.functions, self.frequency)[0])
        object.__setattr__(self, "layout", fourier_layout(self.n_harmonics, self.n_samples, self.degree))
        object.__setattr__(self, "n_samples", self.layout.n_samples)
        object.__setattr__(self, "frequency_index", self.functions.parameter_index(self.frequency))

    @property
    def n_states(self) -> int:
        return self.functions.n_states

    @property
    def size(self) -> int:
        """Number of unknowns (2H+1)·n."""
        return self.layout.n_coefficients * self.n_states

    def unflatten(self, X):
        X = np.asarray(X, float)
        return X.reshape(X.shape[:-1] + (self.layout.n_coefficients, self.n_states))

    def _samples(self, X, p):
        L = self.layout
        Xc = self.unflatten(X)
        p = np.asarray(p, float)
        Om = p[..., self.frequency_index]
        t = L.theta / Om[..., None]  # (*b, N)
        x = L.to_time(Xc)  # (*b, N, n)
        return Xc, Om, t, x, p[..., None, :]

    def residual(self, X, p) -> np.ndarray:
        """``residual(X (*b, size), p) -> (*b, size)``: R(X; p)."""
        L = self.layout
        Xc, Om, t, x, pb = self._samples(X, p)
        f = self.functions.rhs(t, x, pb)
        R = Om[..., None, None] * np.einsum("kl,...ln->...kn", L.derivative, Xc) - L.to_freq(f)
        return R.reshape(R.shape[:-2] + (-1,))

    def _jacobian_from(self, Om, J):
        L = self.layout
        n, K = self.n_states, L.n_coefficients
        dR = -np.einsum("kj,...jim,jl->...kilm", L.analysis, J, L.synthesis)
        dR = dR + Om[..., None, None, None, None] * np.einsum("kl,im->kilm", L.derivative, np.eye(n))
        return dR.reshape(dR.shape[:-4] + (K * n, K * n))

    def residual_and_jacobian(self, X, p) -> tuple[np.ndarray, np.ndarray]:
        """``-> (R (*b, size), dR/dX (*b, size, size))``, exact."""
        L = self.layout
        Xc, Om, t, x, pb = self._samples(X, p)
        f, J = self.functions.rhs_and_jac(t, x, pb)
        R = Om[..., None, None] * np.einsum("kl,...ln->...kn", L.derivative, Xc) - L.to_freq(f)
        return R.reshape(R.shape[:-2] + (-1,)), self._jacobian_from(Om, J)

    def jacobian(self, X, p) -> np.ndarray:
        """``jacobian(X, p) -> (*b, size, size)``: dR/dX."""
        return self.residual_and_jacobian(X, p)[1]

    def full_derivatives(self, X, p, parameter: str):
        """``-> (R, dR/dX, dR/dp_parameter (*b, size))`` for continuation in ``parameter``."""
        L = self.layout
        c = self.functions.parameter_index(parameter)
        Xc, Om, t, x, pb = self._samples(X, p)
        f, J, ft, g = self.functions.derivatives(t, x, pb, c)  # g = df/dp_c, (*b, N, n)
        R = Om[..., None, None] * np.einsum("kl,...ln->...kn", L.derivative, Xc) - L.to_freq(f)
        Rc = -L.to_freq(g)
        if c == self.frequency_index:
            Rc = Rc + np.einsum("kl,...ln->...kn", L.derivative, Xc) + L.to_freq(ft * (t / Om[..., None])[..., None])
        flat = lambda A: A.reshape(A.shape[:-2] + (-1,))
        return flat(R), self._jacobian_from(Om, J), flat(Rc)

    def linear_guess(self, p) -> np.ndarray:
        """``(*b, size)``: the solution of the system linearised about x = 0 (one Newton step from 0)."""
        p = np.asarray(p, float)
        X0 = np.zeros(p.shape[:-1] + (self.size,))
        R, J = self.residual_and_jacobian(X0, p)
        return X0 - np.linalg.solve(J, R[..., None])[..., 0]

"""HBM H=1 on the forced Duffing oscillator vs the classical single-harmonic relation
[(1-Ω²)A + 3/4 γ A³]² + (2ζΩA)² = F² and its two fold points (independent oracle)."""
import numpy as np
import pytest
from scipy.optimize import fsolve

from pysweep.hbm.continuation import continuation
from pysweep.hbm.residual import HBMProblem

ZETA, GAMMA, F = 0.05, 0.1, 1.0


def G(A, W):
    return ((1 - W ** 2) * A + 0.75 * GAMMA * A ** 3) ** 2 + (2 * ZETA * W * A) ** 2 - F ** 2


def classical_folds():
    """(Ω, A) where G = 0 and dG/dA = 0 (vertical tangent of A(Ω))."""
    def eqs(v):
        A, W = v
        dA = 2 * ((1 - W ** 2) * A + 0.75 * GAMMA * A ** 3) * ((1 - W ** 2) + 2.25 * GAMMA * A ** 2) + 2 * (2 * ZETA * W) ** 2 * A
        return [G(A, W), dA]
    return [fsolve(eqs, g, xtol=1e-12) for g in ([5.5, 1.8], [1.9, 1.33])]


@pytest.fixture(scope="module")
def branch(duffing):
    prob = HBMProblem(duffing, 1)
    p0 = duffing.parameter_vector(dict(zeta=ZETA, gamma=GAMMA, F=F, Omega=0.5))
    c = prob.frequency_index

    def fun(y, lam):
        p = p0.copy()
        p[c] = lam
        return prob.full_derivatives(y, p, "Omega")

    return prob, continuation(fun, np.zeros(prob.size), 0.5, (0.5, 3.0), h0=0.01, h_max=0.05)


def test_amplitude_relation_to_1e8(branch):
    prob, br = branch
    assert br.success
    X = prob.unflatten(br.y)
    A = np.hypot(X[:, 1, 0], X[:, 2, 0])
    # relative error of A against the root of the classical relation at the same Ω: |G| / |dG/dA| / A
    W = br.lam
    dG = 2 * ((1 - W ** 2) * A + 0.75 * GAMMA * A ** 3) * ((1 - W ** 2) + 2.25 * GAMMA * A ** 2) + 2 * (2 * ZETA * W) ** 2 * A
    far = np.abs(dG) > 1e-3
    assert np.max(np.abs(G(A, W))) < 1e-8
    assert np.max(np.abs(G(A, W)[far] / dG[far]) / A[far]) < 1e-8
    assert X[:, 0, 0].max() < 1e-12  # no mean term for the odd nonlinearity


def test_both_folds_to_1e8(branch):
    prob, br = branch
    folds = sorted([(f.lam, np.hypot(*prob.unflatten(f.y)[1:, 0])) for f in br.folds], reverse=True)
    ref = sorted([(W, A) for A, W in classical_folds()], reverse=True)
    assert len(folds) == 2
    for (W, A), (Wr, Ar) in zip(folds, ref):
        assert abs(W - Wr) < 1e-8 and abs(A - Ar) / Ar < 1e-8


def test_jacobian_matches_differences(duffing):
    prob = HBMProblem(duffing, 3)
    p = duffing.parameter_vector(dict(Omega=1.3))
    X = np.random.default_rng(2).normal(size=prob.size)
    R, J = prob.residual_and_jacobian(X, p)
    h = 1e-6
    Jfd = np.array([(prob.residual(X + h * e, p) - prob.residual(X - h * e, p)) / (2 * h) for e in np.eye(prob.size)]).T
    assert np.max(np.abs(J - Jfd)) < 1e-8
    _, _, Rl = prob.full_derivatives(X, p, "Omega")
    q1, q2 = p.copy(), p.copy()
    q1[prob.frequency_index] += h
    q2[prob.frequency_index] -= h
    assert np.max(np.abs(Rl - (prob.residual(X, q1) - prob.residual(X, q2)) / (2 * h))) < 1e-8


def test_aliasing_rule_is_exact_for_cubic(duffing):
    """With N = 4H+1 samples the residual equals the one with many samples (no aliasing)."""
    X = np.random.default_rng(3).normal(size=(5 * 2 + 1) * 2)
    p = duffing.parameter_vector(dict(Omega=1.1))
    r_min = HBMProblem(duffing, 5).residual(X, p)
    r_big = HBMProblem(duffing, 5, n_samples=64).residual(X, p)
    assert np.max(np.abs(r_min - r_big)) < 1e-12
    r_alias = HBMProblem(duffing, 5, n_samples=20, degree=2).residual(X, p)  # 20 < 21 for cubic
    assert np.max(np.abs(r_alias - r_big)) > 1e-3

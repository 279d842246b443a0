"""Floquet multipliers: monodromy (RK4 batched, DOP853) vs Hill, and the leading exponent vs a
time-domain Lyapunov exponent (QR of the variational equations of the spec oracle along a long
DOP853 run; independent of the HBM)."""
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pysweep.hbm.floquet import classify_crossing, floquet_hill, floquet_monodromy, multiplier_distance
from pysweep.hbm.fourier import evaluate
from pysweep.hbm.frf import start_from_rest
from pysweep.hbm.residual import HBMProblem
from tests.oracles import SPEC, spec_jac, spec_rhs


def lyapunov_reference(P, x0, n_periods=150, n_transient=40, n_align=30):
    """Two largest exponents by QR re-orthonormalisation every period (Benettin et al. 1980)."""
    n = 6
    T = 2 * np.pi / P["Omega"]

    def rhs(t, z):
        x = z[:n]
        Q = z[n:].reshape(n, n)
        return np.concatenate([spec_rhs(t, x, P), (spec_jac(t, x, P) @ Q).ravel()])

    x = solve_ivp(lambda t, y: spec_rhs(t, y, P), (0, n_transient * T), x0, method="DOP853",
                  rtol=1e-12, atol=1e-10).y[:, -1]
    Q = np.eye(n)
    logs = np.zeros(n)
    for k in range(n_align + n_periods):
        t0 = (n_transient + k) * T
        z = solve_ivp(rhs, (t0, t0 + T), np.concatenate([x, Q.ravel()]), method="DOP853",
                      rtol=1e-11, atol=1e-12).y[:, -1]
        x = z[:n]
        Q, R = np.linalg.qr(z[n:].reshape(n, n))
        if k >= n_align:  # let the tangent frame align with the Oseledets subspaces first
            logs += np.log(np.abs(np.diag(R)))
    return np.sort(logs / (n_periods * T))[::-1]


@pytest.fixture(scope="module")
def orbit(nvai):
    prob = HBMProblem(nvai, 5)
    p = nvai.parameter_vector(dict(F=100.0, Omega=1.6))
    sol = start_from_rest(prob, p)
    assert sol.success
    return prob, p, sol.X


def test_monodromy_rk4_dop853_and_hill_agree(orbit):
    prob, p, X = orbit
    rk4 = floquet_monodromy(prob, X.reshape(-1), p, n_steps=200)
    ref = floquet_monodromy(prob, X.reshape(-1), p, method="dop853")
    hill = floquet_hill(prob, X.reshape(-1), p)
    d_rk4 = multiplier_distance(rk4.multipliers, ref.multipliers)
    d_hill = multiplier_distance(hill.multipliers, ref.multipliers)
    print(f"|mu_rk4 - mu_dop853| = {d_rk4:.2e}, |mu_hill - mu_dop853| = {d_hill:.2e}")
    assert d_rk4 < 1e-8  # measured 5.4e-9
    assert d_hill < 1e-7  # measured 1.2e-12 (H = 5)
    assert rk4.stable and rk4.n_harmonics == 5


def test_hill_h1_is_a_truncation(nvai):
    """At H = 1 Hill's and the monodromy multipliers differ by the truncation, and converge with H."""
    p = nvai.parameter_vector(dict(F=100.0, Omega=1.6))
    d = []
    for H in (1, 3, 5):
        prob = HBMProblem(nvai, H)
        X = start_from_rest(prob, p).X.reshape(-1)
        d.append(multiplier_distance(floquet_hill(prob, X, p).multipliers,
                                     floquet_monodromy(prob, X, p, method="dop853").multipliers))
    print("Hill vs monodromy, H = 1, 3, 5:", d)
    assert d[0] > d[1] > d[2] and d[2] < 1e-7


def test_leading_exponent_equals_lyapunov_exponent(orbit):
    prob, p, X = orbit
    fr = floquet_monodromy(prob, X.reshape(-1), p, method="dop853")
    mu = fr.multipliers
    T = 2 * np.pi / 1.6
    x0 = evaluate(X, np.array([0.0]))[0] + 1.0  # start near the orbit
    lyap = lyapunov_reference(dict(SPEC, F=100.0, Omega=1.6), x0)
    floq = np.sort(np.log(np.abs(mu)) / T)[::-1]
    print("Floquet exponents ln|mu|/T:", floq[:2], " Lyapunov (QR, 150 periods):", lyap[:2])
    # complex pair: the two QR exponents oscillate about their mean, which converges like 1/n
    assert abs(0.5 * (lyap[0] + lyap[1]) - floq[0]) < 1e-4 * abs(floq[0])  # measured 7e-6
    assert abs(lyap[0] - floq[0]) < 5e-3 * abs(floq[0])  # measured 1.3e-3


def test_classify_crossings():
    assert classify_crossing(0.99 + 0j, 1.01 + 0j) == "fold"
    assert classify_crossing(-0.99 + 0j, -1.02 + 0j) == "period-doubling"
    assert classify_crossing(0.6 + 0.79j, 0.61 + 0.8j) == "neimark-sacker"
    assert classify_crossing(0.5 + 0j, 0.6 + 0j) == "none"

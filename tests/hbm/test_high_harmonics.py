"""H up to 9: a strongly nonlinear Duffing orbit, whose higher harmonics matter, converges to the
time-domain periodic orbit (SciPy DOP853, independent of the HBM code) as H grows."""
import numpy as np
from scipy.integrate import solve_ivp

from pysweep.hbm.fourier import evaluate
from pysweep.hbm.frf import pad_harmonics, solve_periodic
from pysweep.hbm.residual import HBMProblem
from tests.oracles import duffing_rhs

P = dict(zeta=0.05, gamma=5.0, F=2.0, Omega=1.5)  # hard spring: x³ dominates, harmonics 3, 5, ... count


def test_duffing_orbit_converges_with_h_up_to_9(duffing):
    T = 2 * np.pi / P["Omega"]
    p = duffing.parameter_vector(P)
    errors, X = {}, None
    sol = solve_ivp(duffing_rhs, (0, 400 * T), [0.0, 0.0], method="DOP853", rtol=1e-12, atol=1e-12, args=(P,))
    x0 = sol.y[:, -1]  # on the attracting orbit; phase 0 of the forcing at t = 400 T
    theta = np.linspace(0, 2 * np.pi, 200, endpoint=False)
    ref = solve_ivp(duffing_rhs, (400 * T, 401 * T), x0, method="DOP853", rtol=1e-12, atol=1e-12, args=(P,),
                    t_eval=400 * T + theta / P["Omega"]).y[0]
    for H in (1, 3, 5, 7, 9):
        problem = HBMProblem(duffing, H)
        X0 = None if X is None else pad_harmonics(X, H).reshape(-1)
        s = solve_periodic(problem, p, X0)
        assert s.success, s.message
        X = s.X
        errors[H] = float(np.max(np.abs(evaluate(X, theta)[:, 0] - ref)) / np.max(np.abs(ref)))
    print("max |x_HBM - x_DOP853| / peak by H:", errors)
    # measured: 9.2e-2, 6.5e-3, 4.4e-4, 3.0e-5, 2.1e-6 (spectral convergence, ~14x per two harmonics)
    assert errors[9] < 5e-6
    hs = (1, 3, 5, 7, 9)
    assert all(errors[a] > 5 * errors[b] for a, b in zip(hs, hs[1:]))

"""Independent references for the tests: the spec's equations written out by hand here (never
used by the package), and a high-accuracy SciPy integrator."""
from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

NOMINAL = dict(zeta1=0.034, zeta2=0.13, zeta3=0.0083, zeta4=0.052, kr1=0.21, kr2=0.052, kr3=0.014,
               krnl1=3.27e-6, krnl2=1.90e-8, alpha=17.15, alpha2=1.12, F=100.0, Omega=1.6903)
STATE_ORDER = ("xH", "vH", "xa", "va", "xN", "vN")


def nvai_rhs(t, y, p):
    """model-spec.md, 'Nondimensional equations implemented (corrected Eq. 4)', state order
    (yH, yH', ya, ya', yN, yN')."""
    yH, vH, ya, va, yN, vN = y
    d = yH - yN
    aH = (-2 * p["zeta1"] * vH - yH - 2 * p["zeta2"] * (vH - va) - p["kr1"] * (yH - ya)
          - 2 * p["zeta3"] * (vH - vN) - p["kr2"] * d - p["krnl1"] * yH**3 - p["krnl2"] * d**3
          + p["F"] * p["Omega"] ** 2 * np.sin(p["Omega"] * t))
    aa = -p["alpha2"] * (p["kr3"] * ya + 2 * p["zeta4"] * va + p["kr1"] * (ya - yH) + 2 * p["zeta2"] * (va - vH))
    aN = -p["alpha"] * (2 * p["zeta3"] * (vN - vH) + p["kr2"] * (yN - yH) + p["krnl2"] * (yN - yH) ** 3)
    return np.array([vH, aH, va, aa, vN, aN])


def nvai_jacobian(t, y, p):
    """∂f/∂y of ``nvai_rhs`` (written out from the same spec equations)."""
    yH, vH, ya, va, yN, vN = y
    d = yH - yN
    J = np.zeros((6, 6))
    J[0, 1] = J[2, 3] = J[4, 5] = 1.0
    c = 3 * p["krnl2"] * d ** 2
    J[1] = [-1 - p["kr1"] - p["kr2"] - 3 * p["krnl1"] * yH ** 2 - c,
            -2 * (p["zeta1"] + p["zeta2"] + p["zeta3"]), p["kr1"], 2 * p["zeta2"], p["kr2"] + c, 2 * p["zeta3"]]
    a2 = p["alpha2"]
    J[3] = [a2 * p["kr1"], a2 * 2 * p["zeta2"], -a2 * (p["kr3"] + p["kr1"]), -a2 * 2 * (p["zeta4"] + p["zeta2"]), 0, 0]
    a = p["alpha"]
    J[5] = [a * (p["kr2"] + c), a * 2 * p["zeta3"], 0, 0, -a * (p["kr2"] + c), -a * 2 * p["zeta3"]]
    return J


# the names the HBM tests use: the nominal parameters at Omega = 1.6
SPEC = dict(NOMINAL, Omega=1.6)
spec_rhs = nvai_rhs
spec_jac = nvai_jacobian


def reference_solution(rhs, y0, t_eval, params, rtol=1e-11, atol=1e-11):
    sol = solve_ivp(lambda t, y: rhs(t, y, params), (t_eval[0], t_eval[-1]), y0, method="DOP853",
                    t_eval=t_eval, rtol=rtol, atol=atol)
    assert sol.success, sol.message
    return sol.y


def duffing_rhs(t, y, p):
    x, v = y
    return np.array([v, p["F"] * np.cos(p["Omega"] * t) - 2 * p["zeta"] * v - x - p["gamma"] * x**3])


def linear_free_response(t, m, c, k, x0, v0):
    """Underdamped m x'' + c x' + k x = 0."""
    wn = np.sqrt(k / m)
    z = c / (2 * np.sqrt(k * m))
    wd = wn * np.sqrt(1 - z**2)
    a = z * wn
    return np.exp(-a * t) * (x0 * np.cos(wd * t) + (v0 + a * x0) / wd * np.sin(wd * t))

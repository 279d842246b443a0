"""HIM–HAS–NVAI at F = 100: HBM hand-arm amplitudes vs a DOP853 steady state of the spec oracle
(same branch: started from the HBM orbit, 80 periods of transient, amplitude over 2 periods)."""
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pysweep.hbm.fourier import evaluate
from pysweep.hbm.frf import frequency_response
from tests.oracles import SPEC, spec_rhs

OMEGAS = (1.4, 1.55, 1.7, 1.85, 2.0)


def steady_amplitude(Omega, x0, F=100.0, n_transient=80):
    P = dict(SPEC, F=F, Omega=Omega)
    T = 2 * np.pi / Omega
    sol = solve_ivp(spec_rhs, (0, (n_transient + 2) * T), x0, method="DOP853", rtol=1e-12, atol=1e-10,
                    args=(P,), dense_output=True)
    t = np.linspace(n_transient * T, (n_transient + 2) * T, 4001)
    xa = sol.sol(t)[2]
    # refine the extrema with a parabola through the 3 samples around each
    def peak(y):
        j = np.argmax(y)
        ym, y0, yp = y[j - 1], y[j], y[j + 1]
        return y0 - 0.125 * (ym - yp) ** 2 / (ym - 2 * y0 + yp)
    return 0.5 * (peak(xa) - (-peak(-xa)))


@pytest.fixture(scope="module")
def branches(nvai):
    return {H: frequency_response(nvai, F=100.0, omega_range=(1.4, 2.0), n_harmonics=H, stability="none")
            for H in (1, 3, 5)}


@pytest.fixture(scope="module")
def reference(branches):
    b = branches[5]
    out = {}
    for W in OMEGAS:
        i = np.argmin(np.abs(b.values - W))
        x0 = evaluate(b.X[i], np.array([0.0]))[0]
        out[W] = (b.values[i], steady_amplitude(b.values[i], x0))
    return out


def test_hbm_amplitudes_converge_to_time_domain(branches, reference):
    errs = {}
    for H, b in branches.items():
        assert b.success and b.n_harmonics == H
        e = []
        for Wi, A_ref in reference.values():
            A = np.interp(Wi, b.values, b.amplitude)
            e.append(abs(A - A_ref) / A_ref)
        errs[H] = max(e)
    print("max relative amplitude error vs DOP853:", errs)
    assert errs[1] < 1e-3  # measured 2.6e-4
    assert errs[3] < 2e-6  # measured 4.3e-7
    assert errs[5] < 1e-8  # measured 1.5e-9 (the reference extrema refinement limits it)
    assert errs[1] > errs[3] > errs[5]

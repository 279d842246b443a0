"""The FMU's numbers against independent oracles: the spec's equations integrated by SciPy at
rtol = atol = 1e-11, the analytic linear oscillator, and the dimensional/nondimensional scaling."""
import math

import numpy as np
import pytest

from pysweep import simulate
from tests.oracles import NOMINAL, STATE_ORDER, duffing_rhs, linear_free_response, nvai_rhs, reference_solution

T_END = 200.0
N_OUT = 2001


@pytest.fixture(scope="module")
def nvai_reference():
    t = np.linspace(0, T_END, N_OUT)
    return t, reference_solution(nvai_rhs, np.zeros(6), t, NOMINAL)


def _max_error_rel_peak(result, t_ref, y_ref):
    assert np.allclose(result.time, t_ref, rtol=0, atol=1e-9)
    errors = []
    for i, name in enumerate(STATE_ORDER):
        errors.append(np.max(np.abs(result.values[name] - y_ref[i])) / np.max(np.abs(y_ref[i])))
    return max(errors)


def test_cosimulation_matches_scipy_reference(fmus, nvai_reference):
    """CS with tolerance 1e-9: max error <= 1e-5 relative to the peak amplitude (spec)."""
    t, y = nvai_reference
    res = simulate(fmus["nondimensional"], stop_time=T_END, output_interval=T_END / (N_OUT - 1),
                   tolerance=1e-9, parameters={"F": 100.0, "Omega": 1.6903})
    err = _max_error_rel_peak(res, t, y)
    print(f"CS tol 1e-9: max error / peak = {err:.2e}")
    assert err <= 1e-5


def test_cosimulation_error_falls_with_tolerance(fmus, nvai_reference):
    t, y = nvai_reference
    errs = [_max_error_rel_peak(simulate(fmus["nondimensional"], stop_time=T_END,
                                         output_interval=T_END / (N_OUT - 1), tolerance=tol), t, y)
            for tol in (1e-6, 1e-10)]
    print(f"CS errors at tol 1e-6, 1e-10: {errs}")
    assert errs[1] < errs[0] / 100 and errs[1] < 1e-6


def test_model_exchange_matches_scipy_reference(fmus, nvai_reference):
    """ME through FMPy's own solver (CVODE); its accuracy is CVODE's, so the bound is looser."""
    t, y = nvai_reference
    res = simulate(fmus["nondimensional"], stop_time=T_END, output_interval=T_END / (N_OUT - 1),
                   tolerance=1e-10, fmi_type="ModelExchange")
    err = _max_error_rel_peak(res, t, y)
    print(f"ME (CVODE, rtol 1e-10): max error / peak = {err:.2e}")
    assert err <= 1e-4


TABLE1 = dict(mH=1.7, ma=1.55, ms=0.049, kHL=3.0e5, ka=4279.0, ks=62804.0, kNL=13280.0, kH=3.0e8,
              kN=2.5e6, cH=50.0, ca=76.0, cs=192.90, cN=9.3, Fref=300.0, omegaRef=164.0)


def derived_nondimensional(p, omega, g=9.81):
    """The spec's scaling, written out independently of the package."""
    m1, m2 = p["mH"] + p["ms"], 0.02 * p["mH"] + 0.04 * p["mH"]
    w1 = math.sqrt(p["kHL"] / m1)
    x0 = g / w1**2
    s = 2 * math.sqrt(m1 * p["kHL"])
    nd = dict(zeta1=p["cH"] / s, zeta2=p["cs"] / s, zeta3=p["cN"] / s, zeta4=p["ca"] / s,
              kr1=p["ks"] / p["kHL"], kr2=p["kNL"] / p["kHL"], kr3=p["ka"] / p["kHL"],
              krnl1=p["kH"] * x0**2 / p["kHL"], krnl2=p["kN"] * x0**2 / p["kHL"], alpha=m1 / m2,
              alpha2=m1 / p["ma"], F=p["Fref"] / (m1 * x0 * p["omegaRef"] ** 2), Omega=omega / w1)
    return nd, w1, x0


def test_dimensional_response_scales_to_the_nondimensional(fmus):
    """x(t)/x0 at tau = w1 t equals y(tau) of the nondimensional model with derived parameters."""
    omega = 1.6903 * math.sqrt(TABLE1["kHL"] / (TABLE1["mH"] + TABLE1["ms"]))
    nd, w1, x0 = derived_nondimensional(TABLE1, omega)
    periods = 20
    t_end = periods * 2 * math.pi / omega
    dim = simulate(fmus["dimensional"], stop_time=t_end, output_interval=t_end / 400, tolerance=1e-12,
                   parameters={"omega": omega})
    non = simulate(fmus["nondimensional"], stop_time=t_end * w1, output_interval=t_end * w1 / 400,
                   tolerance=1e-12, parameters=nd)
    for body in ("H", "a", "N"):
        y_dim = dim.values[f"x{body}"] / x0
        y_non = non.values[f"x{body}"]
        rel = np.max(np.abs(y_dim - y_non)) / np.max(np.abs(y_non))
        print(f"x{body}: scaled dimensional vs nondimensional, max rel difference {rel:.1e}")
        assert rel < 1e-8


def test_linear_oscillator_matches_analytic(fmus):
    m, c, k, x0, v0 = 1.0, 0.2, 4.0, 1.0, 0.0
    res = simulate(fmus["linear"], stop_time=30.0, output_interval=0.01, tolerance=1e-10)
    exact = linear_free_response(res.time, m, c, k, x0, v0)
    err = np.max(np.abs(res.values["x"] - exact))
    print(f"linear oscillator: max |x - analytic| = {err:.1e}")
    assert err < 1e-8


def test_linear_oscillator_with_set_parameters_and_start_values(fmus):
    res = simulate(fmus["linear"], stop_time=10.0, output_interval=0.01, tolerance=1e-10,
                   parameters={"m": 2.0, "k": 3.0, "c": 0.5}, start_values={"x": -0.3, "v": 0.7})
    exact = linear_free_response(res.time, 2.0, 0.5, 3.0, -0.3, 0.7)
    assert np.max(np.abs(res.values["x"] - exact)) < 1e-8


def test_duffing_matches_scipy(fmus):
    p = dict(zeta=0.05, gamma=0.1, F=1.0, Omega=1.2)
    res = simulate(fmus["duffing"], stop_time=100.0, output_interval=0.05, tolerance=1e-10)
    ref = reference_solution(duffing_rhs, np.zeros(2), res.time, p)
    err = np.max(np.abs(res.values["x"] - ref[0])) / np.max(np.abs(ref[0]))
    print(f"Duffing: max error / peak = {err:.1e}")
    assert err < 1e-7


def test_unknown_parameter_lists_the_valid_names(fmus):
    from pysweep.errors import UnknownNameError

    with pytest.raises(UnknownNameError) as info:
        simulate(fmus["nondimensional"], stop_time=1.0, parameters={"krnl3": 1.0})
    msg = str(info.value)
    assert "krnl3" in msg and "krnl2" in msg and "zeta1" in msg
    with pytest.raises(UnknownNameError, match="cH"):  # a calculated parameter is not settable
        simulate(fmus["nondimensional"], stop_time=1.0, parameters={"cH": 1.0})
    with pytest.raises(UnknownNameError) as info:
        simulate(fmus["nondimensional"], stop_time=1.0, start_values={"yH": 1.0})
    assert "xH" in str(info.value)

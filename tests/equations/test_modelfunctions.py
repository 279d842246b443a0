"""The generated NumPy functions against the spec oracle and against CasADi itself."""
import numpy as np
import pytest

from tests.oracles import SPEC, spec_jac, spec_rhs


def test_rhs_and_jacobian_match_spec_oracle(nvai_functions):
    rng = np.random.default_rng(0)
    P = dict(SPEC, F=250.0, Omega=1.7)
    p = nvai_functions.parameter_vector(P)
    x = rng.normal(scale=150, size=(200, 6))
    t = rng.uniform(0, 10, 200)
    f, J = nvai_functions.rhs_and_jac(t, x, p)
    f_ref = np.array([spec_rhs(ti, xi, P) for ti, xi in zip(t, x)])
    J_ref = np.array([spec_jac(ti, xi, P) for ti, xi in zip(t, x)])
    assert np.max(np.abs(f - f_ref) / (1 + np.abs(f_ref))) < 1e-13
    assert np.max(np.abs(J - J_ref) / (1 + np.abs(J_ref))) < 1e-13


def test_parameter_derivatives_include_bindings(nvai_functions):
    """df/dOmega goes through the binding omega = Omega (chain rule) - checked by differences."""
    P = dict(SPEC)
    x = np.array([120.0, -30.0, 40.0, 5.0, 80.0, 2.0])
    p = nvai_functions.parameter_vector(P)
    _, _, ft, fp = nvai_functions.all_derivatives(0.7, x, p)
    for name in ("Omega", "F", "zeta1", "krnl2", "alpha"):
        h = 1e-6 * max(1.0, abs(P[name]))
        fd = (spec_rhs(0.7, x, dict(P, **{name: P[name] + h})) - spec_rhs(0.7, x, dict(P, **{name: P[name] - h}))) / (2 * h)
        assert np.allclose(fp[:, nvai_functions.parameter_index(name)], fd, rtol=1e-6, atol=1e-6 * np.max(np.abs(fd)))
    fd_t = (spec_rhs(0.7 + 1e-6, x, P) - spec_rhs(0.7 - 1e-6, x, P)) / 2e-6
    assert np.allclose(ft, fd_t, rtol=1e-6, atol=1e-5)


def test_unknown_parameter_is_named(nvai_functions):
    from pysweep.errors import UnknownNameError

    with pytest.raises(UnknownNameError, match="Omgea"):
        nvai_functions.parameter_vector({"Omgea": 1.6})


def test_fmu_path_agrees_with_generated_functions(nvai_functions):
    """Second path: the FMU's fmi2GetDerivatives (+ directional derivatives or differences)."""
    from pysweep.equations.modelfunctions import FMUModelFunctions
    from pysweep.toolchain import build_fmu

    fmu = FMUModelFunctions(build_fmu("nondimensional").path, parameter_names=nvai_functions.parameter_names,
                            settable_names=nvai_functions.settable_names)
    rng = np.random.default_rng(1)
    p = nvai_functions.parameter_vector(dict(F=300.0, Omega=1.69, krnl2=2.7e-8))
    x = rng.normal(scale=100, size=(20, 6))
    t = rng.uniform(0, 5, 20)
    f, J = nvai_functions.rhs_and_jac(t, x, p)
    f2, J2 = fmu.rhs_and_jac(t, x, p)
    assert np.max(np.abs(f - f2) / (1 + np.abs(f))) < 1e-12
    assert np.max(np.abs(J - J2) / (1 + np.abs(J))) < 1e-6
    fmu.close()

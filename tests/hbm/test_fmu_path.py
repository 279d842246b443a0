"""The second path: harmonic balance on the built Model Exchange FMU (``FMUModelFunctions``:
fmi2GetDerivatives, finite-difference Jacobians and parameter derivatives) against the functions
generated from the compiled model (exact CasADi derivatives). Same residual, same continuation,
same Floquet code; only the model functions differ, so the branches must coincide."""
import numpy as np
import pytest

from pysweep.hbm.floquet import floquet_monodromy, multiplier_distance
from pysweep.hbm.frf import frequency_response
from pysweep.hbm.residual import HBMProblem

H = 3
OMEGA_RANGE = (1.55, 1.75)


@pytest.fixture(scope="module")
def fmu_functions(nvai):
    from pysweep.equations.modelfunctions import FMUModelFunctions
    from pysweep.toolchain import build_fmu

    fm = FMUModelFunctions(build_fmu("nondimensional").path, parameter_names=nvai.parameter_names,
                           settable_names=nvai.settable_names)
    yield fm
    fm.close()


@pytest.fixture(scope="module")
def branches(nvai, fmu_functions):
    gen = frequency_response(nvai, F=100.0, omega_range=OMEGA_RANGE, n_harmonics=H)
    n0 = fmu_functions.n_calls
    fmu = frequency_response(fmu_functions, F=100.0, omega_range=OMEGA_RANGE, n_harmonics=H)
    assert fmu_functions.n_calls > n0  # the FMU path really evaluated the FMU
    return gen, fmu


def test_fmu_and_generated_functions_give_the_same_branch(nvai, branches):
    """Amplitudes and multipliers along a frequency response at F = 100 (H = 3, monodromy RK4
    200 steps). Tolerances: distance of each FMU-path point to the generated solution at its Ω
    (one Newton step) 1e-10 relative (measured 7e-16), multipliers 1e-7 (measured 3.4e-10: the
    FMU's Jacobian is central differences with relative step 1e-6)."""
    gen, fmu = branches
    assert gen.success and fmu.success, (gen.message, fmu.message)
    assert fmu.n_harmonics == gen.n_harmonics == H
    assert len(fmu.values) > 10
    # step-independent comparison: the generated branch interpolated at the FMU branch's Ω
    # (no fold at F = 100 in this range, so amplitude(Ω) is single-valued)
    order = np.argsort(gen.values)
    A_gen = np.interp(fmu.values, gen.values[order], gen.amplitude[order])
    rel_amp_interp = np.max(np.abs(fmu.amplitude - A_gen) / A_gen)
    # pointwise: one generated-model Newton step from each FMU point measures its distance to the
    # generated solution at that Ω
    prob = HBMProblem(nvai, H)
    newton_step, d_mu = [], []
    for W, X, mu in zip(fmu.values, fmu.X, fmu.multipliers):
        p = nvai.parameter_vector(dict(F=100.0, Omega=W))
        R, J = prob.residual_and_jacobian(X.reshape(-1), p)
        newton_step.append(np.max(np.abs(np.linalg.solve(J, R))) / np.max(np.abs(X)))
        ref = floquet_monodromy(prob, X.reshape(-1), p, n_steps=200)
        d_mu.append(multiplier_distance(ref.multipliers, mu))
    print(f"FMU vs generated: {len(fmu.values)} points, Newton step {max(newton_step):.2e} (relative), "
          f"amplitude (interpolated) {rel_amp_interp:.2e}, multipliers {max(d_mu):.2e}")
    assert max(newton_step) < 1e-10
    assert rel_amp_interp < 1e-6  # linear interpolation between the generated branch's points
    assert max(d_mu) < 1e-7
    # the step placement follows the tangent, whose dR/dΩ is a finite difference on the FMU path:
    # the points themselves may drift apart slightly (measured 2e-9 in Ω), the solutions do not
    assert len(fmu.values) == len(gen.values)
    assert np.max(np.abs(fmu.values - gen.values)) < 1e-7


def test_fmu_path_parameter_helpers(nvai, fmu_functions):
    """The FMU path's parameter vector uses the FMU's start values (= the model's defaults) and
    names unknown parameters."""
    from pysweep.errors import UnknownNameError

    p_fmu = fmu_functions.parameter_vector(dict(F=100.0))
    p_gen = nvai.parameter_vector(dict(F=100.0))
    for name in nvai.settable_names:
        i = nvai.parameter_index(name)
        assert p_fmu[i] == pytest.approx(p_gen[i], rel=1e-15), name
    with pytest.raises(UnknownNameError, match="Omgea"):
        fmu_functions.parameter_vector({"Omgea": 1.0})

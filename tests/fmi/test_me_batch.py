"""The FMU's right-hand side and Jacobian at many points in one compiled call (``pysweep.fmi.me_batch``,
used by ``FMUModelFunctions``: ``frf`` / ``stability --fmu``) against the point-by-point reference
path (``PYSWEEP_NO_NATIVE=1``): the same FMU calls with the same arguments, so the same values bit
for bit; and the harmonic balance through it against the generated-kernel path."""
from __future__ import annotations

import numpy as np
import pytest

from pysweep.equations.modelfunctions import FMUModelFunctions, ModelFunctions
from pysweep.errors import FMICallError
from pysweep.fmi.me_native import native_me_available
from pysweep.hbm.frf import frequency_response

pytestmark = pytest.mark.skipif(not native_me_available(), reason="no C compiler: the compiled loop is not built")


def _functions(fmu, generated=None, **kw):
    names = {} if generated is None else dict(parameter_names=generated.parameter_names,
                                              settable_names=generated.settable_names)
    return FMUModelFunctions(fmu, **names, **kw)


def _both(monkeypatch, make, run):
    monkeypatch.delenv("PYSWEEP_NO_NATIVE", raising=False)
    fast = make()
    assert fast._compiled is not None
    a = run(fast), fast.n_calls
    fast.close()
    monkeypatch.setenv("PYSWEEP_NO_NATIVE", "1")
    ref = make()
    assert ref._compiled is None
    b = run(ref), ref.n_calls
    ref.close()
    monkeypatch.delenv("PYSWEEP_NO_NATIVE")
    return a, b


@pytest.fixture(params=["nvai-fmi2", "nvai-fmi2-differences", "vanderpol-fmi2", "nvai-fmi3"])
def make(request, fmus, vdp_fmu, nvai_fmi3):
    path = {"nvai-fmi2": fmus["nondimensional"], "nvai-fmi2-differences": fmus["nondimensional"],
            "vanderpol-fmi2": vdp_fmu, "nvai-fmi3": nvai_fmi3}[request.param]

    def make():
        f = _functions(path)
        if request.param.endswith("differences"):
            f.provides_directional = False  # the Jacobian by central differences
        return f
    return make


def test_batched_values_equal_the_point_by_point_path(make, monkeypatch):
    """f, J, df/dt and df/dp at 3 × 7 points with 3 parameter vectors (one of them twice, apart)."""
    def run(fns):
        rng = np.random.default_rng(7)
        p0 = fns.parameter_vector()
        c = int(np.argmax(np.abs(p0)))  # a parameter that is not zero
        ps = np.array([p0, p0 * (1 + 1e-3), p0])[:, None, :] * np.ones((1, 7, 1))
        ps[1, :, c] *= 1.1
        t = rng.uniform(0, 5, (3, 7))
        x = rng.normal(0, 0.3, (3, 7, fns.n_states))
        return fns.rhs(t, x, ps), *fns.rhs_and_jac(t, x, ps), *fns.derivatives(t, x, ps, c)

    (a, na), (b, nb) = _both(monkeypatch, make, run)
    for u, v in zip(a, b):
        assert np.array_equal(u, v)
    # the point loop evaluates f again before each point's directional derivatives; the C call once
    assert 0 < na <= nb


def test_harmonic_balance_through_the_fmu_equals_the_generated_kernels(fmus, monkeypatch):
    """The NVAI frequency response at F = 100, H = 3: through the batched FMU functions exactly the
    point-by-point one, and the generated path's amplitudes to 1e-8 (relative)."""
    generated = ModelFunctions.from_name("nondimensional")
    kw = dict(F=100.0, omega_range=(1.55, 1.75), n_harmonics=3)
    (fast, _), (ref, _) = _both(monkeypatch, lambda: _functions(fmus["nondimensional"], generated),
                                lambda fns: frequency_response(fns, **kw))
    gen = frequency_response(generated, **kw)
    assert fast.success and np.array_equal(fast.values, ref.values) and np.array_equal(fast.amplitude, ref.amplitude)
    assert len(fast.values) == len(gen.values) and np.max(np.abs(fast.values - gen.values)) < 1e-8
    assert np.max(np.abs(fast.amplitude - gen.amplitude) / gen.amplitude) < 1e-8


def test_a_failed_point_is_reported_as_by_the_point_by_point_path(fmus, monkeypatch):
    def run(fns):
        x = np.zeros((4, fns.n_states))
        x[2, 0] = np.nan  # refused by the FMU's SetContinuousStates
        with pytest.raises(FMICallError) as err:
            fns.rhs(np.zeros(4), x, fns.parameter_vector())
        return err.value.function, fns.rhs(0.0, np.zeros(fns.n_states), fns.parameter_vector())

    (a, _), (b, _) = _both(monkeypatch, lambda: _functions(fmus["nondimensional"]), run)
    assert a[0] == b[0] and "SetContinuousStates" in a[0]
    assert np.array_equal(a[1], b[1])  # usable afterwards

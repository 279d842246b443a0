"""Models at the edges of the size range: no parameters (P = 0) builds and simulates, no states
(N = 0, outputs only) is refused with one clear line."""
import fmpy
import numpy as np
import pytest

from pysweep.errors import ModelicaError
from pysweep.toolchain import build_fmu

NO_PARAMETERS = "model M\n  Real x(start=1);\nequation\n  der(x) = -x;\nend M;\n"
NO_STATES = "model M\n  parameter Real a = 2;\n  output Real y;\nequation\n  y = a*time;\nend M;\n"


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_a_model_without_parameters_builds_and_matches_exp_minus_t(tmp_path, fmi_version):
    # P = 0 used to fail: gcc -Werror=maybe-uninitialized on the parameter padding of the glue
    mo = tmp_path / "M.mo"
    mo.write_text(NO_PARAMETERS)
    built = build_fmu("M", mo_path=mo, cache_dir=tmp_path / "cache", fmi_version=fmi_version)
    result = fmpy.simulate_fmu(str(built.path), stop_time=3.0, output_interval=0.01, output=["x"])
    assert result["time"][-1] == pytest.approx(3.0)
    np.testing.assert_allclose(result["x"], np.exp(-result["time"]), rtol=1e-8, atol=1e-12)


def test_a_model_without_states_is_refused_in_one_line(tmp_path):
    mo = tmp_path / "M.mo"
    mo.write_text(NO_STATES)
    with pytest.raises(ModelicaError, match="has no continuous states") as info:
        build_fmu("M", mo_path=mo, cache_dir=tmp_path / "cache")
    assert "\n" not in info.value.message and "der(x)" in str(info.value)

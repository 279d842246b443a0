import numpy as np
import pytest

from pysweep.errors import InputError
from pysweep.hbm.continuation import newton
from pysweep.hbm.fourier import fourier_layout
from pysweep.hbm.residual import HBMProblem


def test_zero_harmonics(duffing):
    with pytest.raises(InputError, match=r"n_harmonics = 0") as e:
        HBMProblem(duffing, 0)
    assert "H ≥ 1" in str(e.value) and e.value.fix


def test_aliasing_sample_count():
    with pytest.raises(InputError, match="aliases") as e:
        fourier_layout(3, 12)
    assert e.value.value == 12 and "13" in e.value.rule


def test_grid_of_zero_points():
    from pysweep.charts.stability_chart import stability_chart
    from pysweep.cli.common import parse_grid

    with pytest.raises(InputError, match="0 points"):
        parse_grid("1.4:2:0")
    with pytest.raises(InputError, match="at least 1 point"):
        stability_chart("duffing", F=np.array([]), Omega=np.array([1.0]))


def test_non_converging_newton_is_data(duffing):
    prob = HBMProblem(duffing, 1)
    p = duffing.parameter_vector(dict(gamma=10.0, F=50.0, Omega=1.0))
    r = newton(lambda y: prob.residual_and_jacobian(y, p), np.full(prob.size, 1e3), max_iter=3)
    assert not r.success and r.status == 1 and "3 iterations" in r.message
    assert np.isfinite(r.residual_norm) and r.residual_norm > 1.0


def test_bad_stability_method(duffing):
    from pysweep.hbm.frf import frequency_response

    with pytest.raises(InputError, match="stability"):
        frequency_response(duffing, F=1.0, omega_range=(0.5, 1.0), stability="eigen")


def test_chart_bad_stability_method_and_overshoot(duffing):
    from pysweep.charts.stability_chart import stability_chart

    with pytest.raises(InputError, match="stability = 'eigen'") as e:
        stability_chart(duffing, F=np.linspace(0, 1, 3), Omega=np.array([1.0]), stability="eigen")
    assert "monodromy" in e.value.rule and e.value.fix
    with pytest.raises(InputError, match="overshoot") as e:
        stability_chart(duffing, F=np.linspace(0, 1, 3), Omega=np.array([1.0]), overshoot=0.5)
    assert e.value.rule == "overshoot ≥ 1"


def test_fmu_functions_missing_file(tmp_path):
    from pysweep.equations.modelfunctions import FMUModelFunctions

    with pytest.raises(InputError, match="no FMU file") as e:
        FMUModelFunctions(tmp_path / "missing.fmu")
    assert "Model Exchange" in e.value.rule and "build_fmu" in e.value.fix

"""The variational spectra (pysweep.timedomain.variational) against analytic exponents, against the twin runs
(the reference method) and in the sweeps' fast path (lyapunov method "variational")."""
from __future__ import annotations

import math
import shutil
import zipfile

import numpy as np
import pytest

import pysweep.timedomain.variational as variational
from pysweep.errors import InputError
from pysweep.fmi.system import FMUSystem
from pysweep.timedomain.lyapunov import TwinRuns, lyapunov_spectrum
from pysweep.timedomain.sweep import bifurcation, run_column
from pysweep.timedomain.variational import (
    KernelMismatch,
    functions_of_fmu,
    is_decisive,
    is_stationary,
    kernel_for,
    variational_spectrum,
)


def _binding(system, k):
    binding, message = kernel_for(system.fmu_path, system.file.sha256, k)
    assert binding is not None, message
    return binding


def _transient_state(system, omega, n=300):
    T = 2 * math.pi / omega
    system.reinit(None, 0.0)
    system.advance_to(n * T, max_step=1000 * T)
    return system.state


def test_linear_oscillator_exponents_are_minus_c_over_2m(fmus):
    """m x'' + c x' + k x = F cos ωt: both exponents are -c/(2m) (underdamped), whatever F."""
    with FMUSystem(fmus["linear"], parameters={"F": 1.0, "omega": 1.5}) as s:
        res = variational_spectrum(s, _binding(s, 2), state=np.array([0.3, -0.2]), omega=1.5, n_periods=200)
    assert res.success and res.settings["method"] == "variational"
    lam = res.state_exponents
    assert np.allclose(lam, -0.2 / 2, atol=2e-3)  # the Benettin average of a rotating pair
    assert abs(lam.sum() + 0.2) < 1e-7  # the trace (volume contraction) is exact
    assert res.classification == "periodic" and res.exponents[0] == 0.0  # the phase exponent


@pytest.mark.parametrize("F, omega, cls", [(300.0, 1.6903, "quasi-periodic"), (400.0, 1.45, "periodic")])
def test_variational_agrees_with_twin_runs_on_regular_points(fmus, F, omega, cls):
    with FMUSystem(fmus["nondimensional"], parameters={"F": F, "Omega": omega}) as s:
        x = _transient_state(s, omega)
        twin = lyapunov_spectrum(TwinRuns(s, n_twins=2), state=x, n_transient=0, omega=omega, n_exponents=2)
        var = variational_spectrum(s, _binding(s, 2), state=x, omega=omega, n_exponents=2)
    assert twin.classification == var.classification == cls
    # regular motion: the two methods integrate the same trajectory, far inside the spread
    assert np.max(np.abs(twin.exponents - var.exponents)) < 1e-5
    assert var.settings["n_rhs"] > 0 and var.n_intervals == 1000


def test_variational_agrees_with_twin_runs_on_a_chaotic_point(fmus):
    omega, F = 1.9593, 357.1428571428571
    with FMUSystem(fmus["nondimensional"], parameters={"F": F, "Omega": omega}) as s:
        x = _transient_state(s, omega)
        twin = lyapunov_spectrum(TwinRuns(s, n_twins=2), state=x, n_transient=0, omega=omega, n_exponents=2)
        var = variational_spectrum(s, _binding(s, 2), state=x, omega=omega, n_exponents=2)
    assert twin.classification == var.classification == "chaotic"
    spread = max(twin.spread[0], var.spread[0])
    assert abs(twin.exponents[0] - var.exponents[0]) < 6 * spread  # measured: up to 2.6 of these on 49 points


def test_result_does_not_depend_on_the_block_size(fmus, monkeypatch):
    with FMUSystem(fmus["nondimensional"], parameters={"F": 300.0, "Omega": 1.6903}) as s:
        x = _transient_state(s, 1.6903, n=50)
        b = _binding(s, 2)
        a = variational_spectrum(s, b, state=x, omega=1.6903, n_periods=60)
        monkeypatch.setattr(variational, "VAR_BLOCK", 7)
        c = variational_spectrum(s, b, state=x, omega=1.6903, n_periods=60)
        d = variational_spectrum(s, b, state=x, omega=1.6903, n_periods=60)  # twice in one process
    assert np.array_equal(a.history, c.history) and np.array_equal(c.history, d.history)
    assert np.array_equal(a.final_state, c.final_state)


def test_a_kernel_of_other_equations_is_refused(fmus, monkeypatch):
    with FMUSystem(fmus["nondimensional"], parameters={"F": 300.0, "Omega": 1.6903}) as s:
        x = _transient_state(s, 1.6903, n=20)
        b = _binding(s, 2)
        wrong = b.parameter_vector(s)
        wrong[list(b.functions.parameter_names).index("zeta1")] *= 1.5  # not the FMU's parameters
        monkeypatch.setattr(type(b), "parameter_vector", lambda self, system: wrong)
        with pytest.raises(KernelMismatch, match="differs from the FMU"):
            variational_spectrum(s, b, state=x, omega=1.6903, n_periods=10)
        # the sweeps' fast path then uses the twin runs
        twins = TwinRuns(s, n_twins=2)
        res = variational.sweep_spectrum(twins, state=x, omega=1.6903, period=None,
                                         kw={"n_exponents": 2, "n_periods": 30})
        ref = lyapunov_spectrum(twins, state=x, n_transient=0, omega=1.6903, n_exponents=2, n_periods=30)
    assert res.settings.get("method") != "variational"
    assert np.array_equal(res.exponents, ref.exponents)


def _rewritten(src, dst, edits):
    """A copy of the FMU ``src`` at ``dst`` with ``edits`` (member name -> bytes -> bytes) applied."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            zout.writestr(item, edits.get(item.filename, lambda b: b)(data))
    return dst


def _duffing_twin_and_fast(fmu):
    with FMUSystem(fmu, parameters={"F": 0.3, "Omega": 1.2}) as s:
        x = _transient_state(s, 1.2, n=20)
        twins = TwinRuns(s, n_twins=2)
        kw = {"n_exponents": 2, "n_periods": 40}
        fast = variational.sweep_spectrum(twins, state=x, omega=1.2, period=None, kw=kw)
        ref = lyapunov_spectrum(twins, state=x, n_transient=0, omega=1.2, **kw)
    return fast, ref


def test_sources_that_differ_from_the_binary_are_caught_at_another_forcing_phase(fmus, tmp_path):
    """The FMU's embedded equations changed by a term that vanishes at the start time (t = 0): the
    check at the other check points sees it, and the twin runs (the FMU's own equations) decide."""
    name = "documentation/modelica/Duffing.mo"
    fmu = _rewritten(fmus["duffing"], tmp_path / "tampered.fmu",
                     {name: lambda b: b.replace(b"- 2*zeta*v", b"- 2*zeta*v*(1 + 4*sin(Omega*time)^2)")})
    with zipfile.ZipFile(fmu) as z:
        assert b"4*sin(Omega*time)" in z.read(name)
    fast, ref = _duffing_twin_and_fast(fmu)
    assert fast.settings.get("method") != "variational"
    assert np.array_equal(fast.exponents, ref.exponents)
    # the untouched FMU: the variational path, and the same exponents as the twin runs
    good, ref_good = _duffing_twin_and_fast(fmus["duffing"])
    assert good.settings["method"] == "variational"
    assert np.max(np.abs(good.exponents - ref_good.exponents)) < 1e-4


def test_sources_with_other_parameters_fall_back_to_twin_runs(fmus, tmp_path):
    name = "documentation/modelica/Duffing.mo"
    fmu = _rewritten(fmus["duffing"], tmp_path / "extra.fmu",
                     {name: lambda b: b.replace(b"equation", b"  parameter Real extra = 1;\nequation", 1)})
    fast, ref = _duffing_twin_and_fast(fmu)
    assert fast.settings.get("method") != "variational" and np.array_equal(fast.exponents, ref.exponents)


def test_a_model_name_that_is_a_path_is_refused(fmus, tmp_path):
    fmu = _rewritten(fmus["duffing"], tmp_path / "path.fmu", {"modelDescription.xml": lambda b: b.replace(
        b'modelName="Oracles.Duffing"', f'modelName="{tmp_path}/evil/Oracles.Duffing"'.encode())})
    functions, message = functions_of_fmu(fmu)
    assert functions is None and "not a Modelica class name" in message
    assert not (tmp_path / "evil").exists()


def test_bad_input_to_variational_spectrum_is_one_clear_error(fmus):
    with FMUSystem(fmus["duffing"], parameters={"Omega": 1.2}) as s:
        b = _binding(s, 2)
        for kwargs, text in (({"omega": 1.56}, "is not the system's Omega"), ({"n_periods": 0}, "n_periods"),
                             ({"n_blocks": 0}, "n_blocks"), ({"n_exponents": 3}, "n_exponents"),
                             ({"state": [0.0]}, "state has shape")):
            with pytest.raises(InputError, match=text):
                variational_spectrum(s, b, **{"state": [0.1, 0.0], **kwargs})


def test_an_fmu_without_modelica_sources_has_no_kernel(fmus, tmp_path):
    src = fmus["duffing"]
    bare = tmp_path / "bare.fmu"
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(bare, "w") as zout:
        for item in zin.infolist():
            if not item.filename.startswith("documentation/modelica/"):
                zout.writestr(item, zin.read(item.filename))
    functions, message = functions_of_fmu(bare)
    assert functions is None and "no Modelica sources" in message
    copy = tmp_path / "copy.fmu"
    shutil.copy(src, copy)
    functions, message = functions_of_fmu(copy)
    assert functions is not None and functions.state_names == ("x", "v"), message


def _result(lam1, u1, tol=2e-3, status="ok", lam2=-0.1, u2=0.0, hyperchaos=True):
    """A variational-style result whose λ₁ and λ₂ carry the uncertainties u1, u2 (a systematic part
    given as such; the logs are constant, so the statistical and window parts are 0)."""
    from pysweep.timedomain.lyapunov import spectrum_from_logs

    return spectrum_from_logs(np.tile([lam1 * 1.0, lam2], (10, 1)), 1.0, 10, tol, forced=True, status=status,
                              message="", final_state=np.zeros(2), n_steps=0, n_reinits=0, t_wall=0.0, settings={},
                              systematic={"test": [u1, u2]}, hyperchaos=hyperchaos)


@pytest.mark.parametrize("lam1, u1, decisive", [
    (0.0003, 5e-4, True),    # quasi-periodic: [-2e-4, 8e-4] inside (-tol, tol)
    (0.0012, 9e-4, False),   # [3e-4, 2.1e-3] covers +tol
    (-0.0019, 2e-4, False),  # covers -tol
    (-0.05, 1e-4, True),     # clearly periodic
    (0.03, 2e-3, True),      # chaotic, far above +tol
    (0.006, 5e-3, False),    # chaotic or quasi-periodic
    (float("nan"), 0.0, False),
])
def test_decisive_means_decided_by_the_uncertainty(lam1, u1, decisive):
    assert is_decisive(_result(lam1, u1)) is decisive


def test_too_few_blocks_are_never_decisive():
    import dataclasses

    res = _result(0.05, 1e-4)
    assert is_decisive(res) and not is_decisive(dataclasses.replace(res, block_exponents=res.block_exponents[:2]))


def test_a_second_exponent_near_the_threshold_is_not_decisive():
    assert not is_decisive(_result(0.05, 1e-4, lam2=0.0021, u2=1e-3))  # hyperchaotic or chaotic depends on it
    # where chaotic and hyperchaotic are one class (a chart's), λ₁ alone decides ...
    assert is_decisive(_result(0.05, 1e-4, lam2=0.0021, u2=1e-3, hyperchaos=False))
    # ... but λ₁ ± U must still lie above +tol
    assert not is_decisive(_result(0.0025, 1e-3, lam2=0.0021, u2=1e-3, hyperchaos=False))


def test_bad_hyperchaos_setting_is_one_input_error(fmus):
    from pysweep.fmi.system import FMUSystem
    from pysweep.timedomain.lyapunov import TwinRuns
    from pysweep.timedomain.variational import sweep_spectrum

    with FMUSystem(fmus["nondimensional"]) as s:
        with pytest.raises(InputError, match="hyperchaos"):
            sweep_spectrum(TwinRuns(s, n_twins=2), state=s.default_state, omega=1.6903, period=None,
                           kw={"n_periods": 10, "n_exponents": 2, "hyperchaos": "no"})


def test_sweep_variational_equals_floquet_classes_on_a_column(fmus):
    """Small column with quasi-periodic, chaotic and periodic points: the classes are those of the
    reference (floquet + twin runs); decisive points' exponents within their spread; the deferred
    spectra on workers equal the inline ones."""
    F = np.array([0.0, 150.0, 300.0, 337.0, 357.1428571428571, 460.0])
    omega = 1.9593
    with FMUSystem(fmus["nondimensional"], parameters={"Omega": omega}) as s:
        kw = dict(n_transient=100, n_periods=10)
        ref = run_column(s, F, omega, lyapunov={"method": "floquet", "n_exponents": 2, "n_periods": 400}, **kw)
        fast = run_column(s, F, omega, lyapunov={"method": "variational", "n_exponents": 2, "n_periods": 400}, **kw)
        pooled = bifurcation(s, F, "F", direction="both", omega=omega, workers=2,
                             lyapunov={"method": "variational", "n_exponents": 2, "n_periods": 400}, **kw)
        inline = bifurcation(s, F, "F", direction="both", omega=omega, workers=1,
                             lyapunov={"method": "variational", "n_exponents": 2, "n_periods": 400}, **kw)
    for d in ("forward", "backward"):
        assert list(ref[d].lyapunov_class) == list(fast[d].lyapunov_class)
        diff = np.abs(ref[d].exponents - fast[d].exponents)
        spread = np.maximum(ref[d].lyapunov_spread, fast[d].lyapunov_spread)
        assert np.all(diff <= 6 * spread + 1e-5)
        assert np.array_equal(pooled[d].exponents, inline[d].exponents)
        assert list(pooled[d].lyapunov_class) == list(inline[d].lyapunov_class)


def test_an_unknown_lyapunov_method_is_one_clear_error(fmus):
    with FMUSystem(fmus["nondimensional"]) as s:
        with pytest.raises(InputError, match="not one of floquet, twin, variational"):
            bifurcation(s, [100.0], "F", direction="forward", omega=1.6903, n_transient=1, n_periods=2,
                        lyapunov={"method": "fast"})


def test_every_point_records_its_method(fmus):
    """The sweep and the chart say per point which method gave the spectrum."""
    from pysweep.charts.lyapunov_chart import METHOD_CODES, lyapunov_chart

    F = np.array([100.0, 300.0, 357.1428571428571])
    with FMUSystem(fmus["nondimensional"], parameters={"Omega": 1.9593}) as s:
        res = bifurcation(s, F, "F", direction="forward", omega=1.9593, n_transient=100, n_periods=10,
                          lyapunov={"method": "variational", "n_exponents": 2, "n_periods": 300})["forward"]
        twin = bifurcation(s, F, "F", direction="forward", omega=1.9593, n_transient=100, n_periods=10,
                           lyapunov={"method": "twin", "n_exponents": 2, "n_periods": 300})["forward"]
    assert set(res.lyapunov_method) <= {"floquet", "variational", "twin"} and "floquet" in res.lyapunov_method
    assert set(twin.lyapunov_method) == {"twin"}
    assert list(res.to_dataset()["lyapunov_method"].values) == list(res.lyapunov_method)
    chart = lyapunov_chart(fmus["nondimensional"], omegas=[1.9593], F_values=F, n_transient=100, n_periods=10,
                           n_lyapunov=300)
    codes = chart.dataset["lyapunov_method"].values
    assert set(np.unique(codes)) <= set(METHOD_CODES.values()) and (codes >= 0).all()
    assert sum(chart.summary()["lyapunov_methods"].values()) == codes.size


def test_a_motion_that_changes_while_averaged_is_not_decisive():
    """Transient chaos ending on a periodic orbit (seen once in the paper's charts): the average is
    periodic, but the first block is chaotic: the batch means make the class undecided, and the
    motion is not stationary, so the twin runs decide (the same holds for a smaller transient that
    leaves the class decided)."""
    from pysweep.timedomain.lyapunov import spectrum_from_logs

    logs = np.tile([-0.02, -0.03], (1000, 1))
    logs[:100, 0] = 0.054
    res = spectrum_from_logs(logs, 1.0, 10, 2e-3, forced=True, status="ok", message="", final_state=np.zeros(2),
                             n_steps=0, n_reinits=0, t_wall=0.0, settings={})
    assert res.classification.startswith("undecided") and not is_stationary(res) and not is_decisive(res)
    logs[:100, 0] = 0.01  # a first block of chaotic look: decided periodic, but not stationary
    mild = spectrum_from_logs(logs, 1.0, 10, 2e-3, forced=True, status="ok", message="", final_state=np.zeros(2),
                              n_steps=0, n_reinits=0, t_wall=0.0, settings={})
    assert mild.classification == "periodic" and not is_stationary(mild) and not is_decisive(mild)
    steady = spectrum_from_logs(np.tile([-0.02, -0.03], (1000, 1)), 1.0, 10, 2e-3, forced=True, status="ok",
                                message="", final_state=np.zeros(2), n_steps=0, n_reinits=0, t_wall=0.0, settings={})
    assert is_decisive(steady)


def test_the_twin_run_fallback_keeps_the_compiled_loop(fmus, tmp_path, monkeypatch):
    """The check re-initialises the twin instances at different states; the twin runs that follow
    (here after a mismatch) must still run in the compiled loop, not fall back to Python."""
    import pysweep.fmi.ensemble as ensemble_module

    seen = []
    init = ensemble_module._TwinBlocks.__init__

    def spy(self, runs, N):
        init(self, runs, N)
        seen.append(self.available)

    monkeypatch.setattr(ensemble_module._TwinBlocks, "__init__", spy)
    name = "documentation/modelica/Duffing.mo"
    fmu = _rewritten(fmus["duffing"], tmp_path / "tampered.fmu",
                     {name: lambda b: b.replace(b"- 2*zeta*v", b"- 2*zeta*v*(1 + 4*sin(Omega*time)^2)")})
    fast, _ = _duffing_twin_and_fast(fmu)
    assert fast.settings.get("method") != "variational" and seen and all(seen)

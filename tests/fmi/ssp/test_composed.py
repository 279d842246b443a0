"""The Model Exchange composition of an SSP (``pysweep.fmi.composed``) against the monolithic FMU
(a second model of the same equations, compiled as one FMU), an independent SciPy solution and its
own reference path.

The monolithic FMU runs through its Model Exchange interface, so that both sides are integrated by
the same DOP853 at the same tolerance: what differs is only the composition (three FMUs, the
outputs copied to inputs in feedthrough order) against one FMU, and the rounding of the sums in
their right-hand sides.
"""
import dataclasses
import math
import pickle
import sys

import numpy as np
import pytest

from pysweep.errors import InputError, UnknownNameError
from pysweep.fmi.composed import ComposedSystem, SSPFile, open_composed
from pysweep.fmi.me_native import native_me_available
from pysweep.fmi.system import FMUSystem, SystemSpec
from pysweep.timedomain.sweep import bifurcation
from tests.oracles import NOMINAL, nvai_rhs, reference_solution

OMEGA = 1.6903
T = 2 * math.pi / OMEGA
LAMBDA1_F100 = -0.1338  # the leading non-trivial exponent at F = 100, Omega = 1.6903 (periodic)


@pytest.fixture(scope="module")
def nvai_ssp(ssp_files):
    return ssp_files[("nondimensional", True)]


@pytest.fixture(scope="module")
def tmd_ssp(tmp_path_factory):
    """The system with a foreign Model Exchange absorber (CasADi's FMI 3.0 TMD)."""
    from pysweep.app.compose import compose
    from pysweep.fmi.ssp import write_ssp
    from tests.fmi.ssp.casadi_absorber import tmd_me_fmu

    out = tmp_path_factory.mktemp("tmd")
    return write_ssp(compose(absorber=tmd_me_fmu(out)), out / "tmd.ssp")


def _monolithic(fmus, model="nondimensional", **kw):
    return FMUSystem(fmus[model], interface="model-exchange", **kw)


def _trajectory(system, n_periods=40, spp=16):
    system.reinit()
    out = np.empty((n_periods * spp, 2 * system.n_states))
    system.record(T * np.arange(1, n_periods * spp + 1) / spp, out)
    return out


def test_the_names_are_the_monolithic_models(nvai_ssp, fmus):
    with ComposedSystem(nvai_ssp) as c, _monolithic(fmus) as m:
        assert c.state_names == m.state_names
        assert set(c.parameter_names) >= set(m.parameter_names)  # the same, and the calculated ones' inputs
        assert (c.omega_name, c.amplitude_name) == (m.omega_name, m.amplitude_name) == ("Omega", "F")
        assert c.settings["copy_schedule"] == ["take the states Machine.vH, Machine.xH",
                                               "write HandArm.xH, HandArm.vH", "write Absorber.xH, Absorber.vH",
                                               "read HandArm.Fha", "read Absorber.FN", "write Machine.Fha, Machine.FN"]


def test_a_51_point_sweep_equals_the_monolithic_fmu(nvai_ssp, fmus):
    """Amplitudes to 1e-8 (relative) at every point of both directions, the periods identical."""
    F = np.linspace(0, 500, 51)
    with ComposedSystem(nvai_ssp) as c, _monolithic(fmus) as m:
        rc = bifurcation(c, F, "F", omega=OMEGA, direction="both")
        rm = bifurcation(m, F, "F", omega=OMEGA, direction="both")
    worst = 0.0
    for d in ("forward", "backward"):
        a, b = np.asarray(rc[d].amplitude), np.asarray(rm[d].amplitude)
        assert rc[d].success and np.array_equal(rc[d].period, rm[d].period)
        scale = np.maximum(np.abs(b), 1e-12)
        worst = max(worst, float(np.max(np.abs(a - b)[b != 0] / scale[b != 0])))
        assert np.all(a[b == 0] == 0)
    print(f"\n51-point sweep, both directions: max relative amplitude difference {worst:.2e}")
    assert worst < 1e-8


def test_lyapunov_exponent_at_F100(nvai_ssp, fmus):
    """λ1 at F = 100, Ω = 1.6903 (a periodic orbit) within 1e-4 of -0.1338 and of the monolithic FMU's."""
    from pysweep.timedomain.lyapunov import lyapunov_spectrum

    out = []
    for make in (lambda: ComposedSystem(nvai_ssp, parameters={"F": 100.0}),
                 lambda: _monolithic(fmus, parameters={"F": 100.0})):
        with make() as s:
            r = lyapunov_spectrum(s, omega=OMEGA, n_transient=300, n_periods=1000, n_exponents=2)
            out.append(r.exponents[1])
    print(f"\nλ1 at F = 100: composed {out[0]:.6f}, monolithic {out[1]:.6f}")
    assert abs(out[0] - out[1]) < 1e-4 and abs(out[0] - LAMBDA1_F100) < 1e-4


def test_a_6x10_chart_has_the_monolithic_classes(nvai_ssp, fmus):
    """The Lyapunov chart on 2 worker processes (the composed system travels as a SystemSpec of
    the .ssp) gives the monolithic FMU's class at every point."""
    from pysweep.charts.lyapunov_chart import lyapunov_chart

    kw = dict(omegas=np.linspace(1.4, 2.0, 6), F_values=np.linspace(0, 500, 10), lyapunov_method="floquet",
              workers=2)
    c = lyapunov_chart(str(nvai_ssp), **kw)
    m = lyapunov_chart(str(fmus["nondimensional"]), interface="model-exchange", **kw)
    a, b = c.dataset["classification"].values, m.dataset["classification"].values
    dl = np.nanmax(np.abs(c.dataset["lambda_max"].values - m.dataset["lambda_max"].values))
    print(f"\n6 x 10 chart: {int((a != b).sum())} of {a.size} classes differ; unsafe cells "
          f"{int(((a == 1) | (a == 2)).sum())}; max |Δλ1| {dl:.1e}")
    assert c.success and m.success and np.array_equal(a, b) and ((a == 1) | (a == 2)).any()


def test_hbm_amplitudes_equal_the_monolithic_fmus(nvai_ssp, fmus, monkeypatch):
    """The frequency response at F = 100, H = 3 on the composed derivatives: the monolithic FMU's
    (through its ME interface, batched) to 1e-8, and the batched composed path equals its point-by-point
    path."""
    from pysweep.equations.composedfunctions import ComposedModelFunctions
    from pysweep.equations.modelfunctions import fmu_functions
    from pysweep.hbm.frf import frequency_response

    kw = dict(F=100.0, omega_range=(1.55, 1.75), n_harmonics=3)
    composed = frequency_response(ComposedModelFunctions(nvai_ssp), **kw)
    mono = frequency_response(fmu_functions(fmus["nondimensional"]), **kw)
    monkeypatch.setenv("PYSWEEP_NO_NATIVE", "1")
    point = frequency_response(ComposedModelFunctions(nvai_ssp), **kw)
    monkeypatch.delenv("PYSWEEP_NO_NATIVE")
    assert composed.success and len(composed.values) == len(mono.values)
    rel = np.max(np.abs(composed.amplitude - mono.amplitude) / mono.amplitude)
    print(f"\nHBM (H = 3, {len(mono.values)} points): max relative amplitude difference {rel:.1e}")
    assert rel < 1e-8 and np.max(np.abs(composed.values - mono.values)) < 1e-8
    assert np.array_equal(composed.amplitude, point.amplitude) and np.array_equal(composed.values, point.values)


def test_without_absorber_it_is_the_no_absorber_model_to_1e10(ssp_files, fmus):
    with ComposedSystem(ssp_files[("nondimensional", False)]) as c, _monolithic(fmus, "no-absorber") as m:
        assert c.state_names == m.state_names == ("xH", "vH", "xa", "va")
        a, b = _trajectory(c), _trajectory(m)
    rel = np.max(np.abs(a - b) / np.max(np.abs(b), axis=0))
    print(f"\nno absorber, 40 periods: max relative difference {rel:.1e}")
    assert rel < 1e-10


def test_a_foreign_me_absorber_equals_an_independent_solution(tmd_ssp):
    """CasADi's FMI 3.0 TMD in the system: the SciPy solution of the machine, the hand-arm system and
    the linear TMD (the NVAI equations with kr2 = k, 2 zeta3 = c, alpha = 1/m, no cubic term)."""
    from tests.fmi.ssp.casadi_absorber import TMD

    with ComposedSystem(tmd_ssp) as c:
        assert c.state_names == ("xH", "vH", "xa", "va", "x", "v") and c.settings["components"]["Absorber"] == "Absorber.fmu"
        out = _trajectory(c)
    p = dict(NOMINAL, kr2=TMD["k"], zeta3=TMD["c"] / 2, alpha=1 / TMD["m"], krnl2=0.0)
    times = np.concatenate([[0.0], T * np.arange(1, out.shape[0] + 1) / 16])
    ref = reference_solution(nvai_rhs, np.zeros(6), times, p)[:, 1:].T
    rel = np.max(np.abs(out[:, :6] - ref) / np.max(np.abs(ref), axis=0))
    assert rel < 1e-9, rel


@pytest.mark.skipif(not native_me_available(), reason="no C compiler: the compiled loop is not built")
def test_the_compiled_loop_equals_the_reference_path(nvai_ssp, monkeypatch):
    def run():
        with ComposedSystem(nvai_ssp, parameters={"F": 120.0}) as s:
            s.advance_to(5 * T, max_step=T)
            out = np.empty((48, 12))
            s.record(s.t + T * np.arange(1, 49) / 16, out)
            sweep = bifurcation(s, np.linspace(100, 300, 5), "F", omega=OMEGA, direction="forward")["forward"]
            return out, s.n_steps, s._ode.h, s.settings["integrator_reason"], np.asarray(sweep.amplitude)

    fast = run()
    monkeypatch.setenv("PYSWEEP_NO_NATIVE", "1")
    ref = run()
    assert np.max(np.abs(fast[0] - ref[0]) / np.max(np.abs(ref[0]), axis=0)) < 1e-12 and fast[1] == ref[1]
    assert fast[2] == pytest.approx(ref[2], rel=1e-6)
    assert fast[3].startswith("the compiled DOP853 loop with the units fused") and "PYSWEEP_NO_NATIVE" in ref[3]
    assert np.max(np.abs(fast[4] - ref[4]) / np.abs(ref[4])) < 1e-9


def test_the_written_out_right_hand_side_equals_the_generic_loop_bit_for_bit(nvai_ssp, tmd_ssp, monkeypatch):
    """The composed system's compiled loop through the units' binaries (not fused,
    ``pysweep.fmi.fused``: tests/fmi/test_fused.py) runs model_rhs written out for its schedule
    (me_native.composed_source); the generic loop (the schedule interpreted) gives the same bits,
    here and with a foreign FMI 3.0 absorber (fmi3GetFloat64/fmi3SetFloat64 in the schedule)."""
    from pysweep.fmi import composition, me_native
    from pysweep.fmi.me_native import composed_loop, composed_source, me_loop

    assert (me_native.COPY_READ, me_native.COPY_WRITE, me_native.COPY_STATES) == (
        composition.READ, composition.WRITE, composition.STATES)
    if not native_me_available():
        pytest.skip("no C compiler: the reference path runs")
    monkeypatch.setenv("PYSWEEP_NO_FUSED", "1")
    for ssp in (nvai_ssp, tmd_ssp):
        runs = []
        for generic in (False, True):
            with ComposedSystem(ssp, parameters={"F": 120.0}) as s:
                assert s._ode.loop is composed_loop(s._ode._units, s._schedule.ops)
                if generic:
                    s._ode.loop = me_loop()
                s.reinit()
                out = np.empty((48, 2 * s.n_states))
                s.record(T * np.arange(1, 49) / 16, out)
                runs.append((out, s._ode.n_rhs))
        assert runs[0][1] == runs[1][1] > 100
        assert np.array_equal(runs[0][0], runs[1][0])
    # only numbers go into the source; a non-finite factor leaves the generic loop
    with ComposedSystem(nvai_ssp) as s:
        ops = list(s._schedule.ops)
        k = next(i for i, op in enumerate(ops) if op.write)
        ops[k] = dataclasses.replace(ops[k], factor=(float("inf"),) * len(ops[k].vr))
        assert composed_source(s._ode._units, ops) is None and composed_loop(s._ode._units, ops) is None


def test_parameters_by_component_name_or_alone(nvai_ssp):
    with ComposedSystem(nvai_ssp) as s:
        s.set_parameters(**{"Machine.F": 250.0})
        assert s.parameters == {"F": 250.0} and s.parameter_value("F") == s.parameter_value("Machine.F") == 250.0
        assert s.parameter_value("krnl2") == 1.9e-8  # the SSP parameter set's value
        with pytest.raises(InputError, match="F and Machine.F name the same parameter with two values"):
            s.configure({"F": 1.0, "Machine.F": 2.0})
        with pytest.raises(InputError, match="HandArm.xH is an input connected to Machine.xH"):
            s.set_parameters(**{"HandArm.xH": 1.0})
        with pytest.raises(UnknownNameError):
            s.set_parameters(zeta9=1.0)


def test_an_ambiguous_name_is_refused_and_the_qualified_one_works(foreign_fmus, tmp_path):
    """A hand-arm system and an absorber from other tools, both with parameters k, c, m."""
    from pysweep.app.compose import compose
    from pysweep.fmi.ssp import write_ssp

    path = write_ssp(compose(absorber=foreign_fmus["TunedMassDamper"], hand_arm=foreign_fmus["LinearHandArm"]),
                     tmp_path / "two.ssp")
    with pytest.raises(InputError, match="the name k is ambiguous: HandArm.k, Absorber.k"):
        open_composed(path, parameters={"k": 0.1})
    s = open_composed(path, parameters={"Absorber.k": 0.05})
    try:
        assert s.parameter_value("Absorber.k") == 0.05 and "HandArm.k" in s.parameter_names
    finally:
        s.close()


def test_the_worker_recipe_opens_the_same_system_in_another_process(nvai_ssp):
    import subprocess

    with ComposedSystem(nvai_ssp, parameters={"F": 150.0}) as s:
        spec = SystemSpec.of(s)
        s.reinit()
        s.advance_to(10 * T)
        here = s.state
    code = ("import pickle, sys, math; spec = pickle.loads(sys.stdin.buffer.read()); s = spec.open(); s.reinit(); "
            "s.advance_to(10 * 2 * math.pi / 1.6903); sys.stdout.write(repr(s.state.tolist()))")
    proc = subprocess.run([sys.executable, "-c", code], input=pickle.dumps(spec), capture_output=True, check=True)
    assert np.array_equal(np.array(eval(proc.stdout.decode())), here)  # noqa: S307 (our own repr of floats)
    assert spec.fmu.endswith(".ssp") and spec.parameters == {"F": 150.0}


def test_snapshot_restore_and_clone(nvai_ssp):
    with ComposedSystem(nvai_ssp, parameters={"F": 200.0}) as s:
        s.reinit()
        s.advance_to(3 * T)
        snap = s.snapshot()
        s.advance_to(5 * T)
        after = s.state
        s.restore(snap)
        s.advance_to(5 * T)
        assert np.array_equal(s.state, after)
        twin = s.clone()
        twin.reinit()
        twin.advance_to(5 * T)
        s.reinit()
        s.advance_to(5 * T)
        assert np.array_equal(twin.state, s.state)
        twin.close()


def test_components_without_model_exchange_take_the_co_simulation_master(foreign_fmus, tmp_path):
    from pysweep.app.compose import compose
    from pysweep.fmi.ssp import write_ssp

    path = write_ssp(compose(absorber=foreign_fmus["TunedMassDamper"]), tmp_path / "pythonfmu.ssp")
    s = open_composed(path)
    try:
        assert s.interface == "co-simulation" and "Absorber has no Model Exchange" in s.interface_reason
        assert s.state_names == ("xH", "vH", "xa", "va")  # the PythonFMU declares no states
        with pytest.raises(InputError, match="the state of Absorber cannot be set"):
            s.reinit(np.zeros(4))
    finally:
        s.close()
    with pytest.raises(InputError, match="component Absorber .* has no Model Exchange interface"):
        ComposedSystem(path)


def test_the_ssp_file_is_read_once_per_content(nvai_ssp):
    assert SSPFile.open(nvai_ssp) is SSPFile.open(str(nvai_ssp))


def test_a_chart_on_a_dask_cluster_equals_the_serial_chart(nvai_ssp):
    """The composed system travels to Dask workers as the recipe of its .ssp (a SystemSpec)."""
    pytest.importorskip("distributed")
    from distributed import LocalCluster

    from pysweep.charts.lyapunov_chart import lyapunov_chart

    kw = dict(omegas=np.linspace(1.5, 1.9, 2), F_values=np.linspace(100, 300, 3), n_lyapunov=100, n_transient=100,
              lyapunov_method="floquet")
    serial = lyapunov_chart(str(nvai_ssp), **kw)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        dask = lyapunov_chart(str(nvai_ssp), scheduler=cluster.scheduler_address, **kw)
    for name in ("classification", "lambda_max", "amplitude", "period"):
        assert np.array_equal(serial.dataset[name].values, dask.dataset[name].values, equal_nan=True), name

"""The composed .ssp run by existing masters (FMPy's SSP runner, libcosim), against the monolithic
FMU and against an independent SciPy solution: the coupling error over the macro step h shrinks
at first order (inputs held over each step), and the two masters agree with each other."""
import numpy as np
import pytest

from pysweep import simulate
from pysweep.app.compose import MONOLITHIC, compose
from pysweep.fmi.ssp import write_ssp
from pysweep.fmi.ssp.masters import run_fmpy, run_libcosim
from pysweep.toolchain import build_fmu
from tests.oracles import NOMINAL, nvai_rhs, reference_solution

STEPS = (0.04, 0.02, 0.01, 0.005)


def _monolithic(model, stop_time, step, names):
    r = simulate(build_fmu(model).path, stop_time=stop_time, output_interval=step, output=list(names))
    return r.time, r.values


def _coupling_table(ssp, model, stop_time, steps, pairs):
    """Rows (h, FMPy error, libcosim error, FMPy - libcosim): max |composed - monolithic| over
    [0, stop_time] relative to the monolithic amplitude, for the (composed, monolithic) pairs."""
    rows = []
    for h in steps:
        results = [run(ssp, stop_time=stop_time, step_size=h, variables=[c for c, _ in pairs])
                   for run in (run_fmpy, run_libcosim)]
        t, mono = _monolithic(model, stop_time, h, [m for _, m in pairs])
        assert np.allclose(t[1:], results[0].time, rtol=0, atol=1e-9 * stop_time)
        errs = []
        for r in results:
            errs.append(max(np.max(np.abs(r.values[c] - mono[m][1:])) / np.max(np.abs(mono[m])) for c, m in pairs))
        between = max(np.max(np.abs(results[0].values[c] - results[1].values[c])) / np.max(np.abs(mono[m]))
                      for c, m in pairs)
        rows.append((h, *errs, between))
    print(f"\n{ssp.name}: h, FMPy err, libcosim err, |FMPy - libcosim| (relative to the amplitude)")
    for row in rows:
        print("  " + "  ".join(f"{v:.3e}" for v in row))
    return np.array(rows)


def _assert_first_order(rows):
    errs = rows[:, 1]
    orders = np.log2(errs[:-1] / errs[1:]) / np.log2(rows[:-1, 0] / rows[1:, 0])
    assert np.all((orders > 0.85) & (orders < 1.15)), orders
    assert np.allclose(rows[:, 1], rows[:, 2], rtol=1e-6)  # the two masters: the same Jacobi scheme
    assert np.all(rows[:, 3] < 1e-8)


@pytest.mark.parametrize("form", ["nondimensional", "dimensional"])
def test_with_absorber_converges_to_the_monolithic_fmu_at_first_order(ssp_files, form):
    pairs = [("Machine.xH", "xH"), ("HandArm.xa", "xa"), ("Absorber.xN", "xN"), ("HandArm.Fha", "Fha")]
    if form == "nondimensional":
        rows = _coupling_table(ssp_files[(form, True)], MONOLITHIC[(form, True)], 40.0, STEPS, pairs)
    else:  # the same steps in forcing periods: one period is 8.98 ms at omega = 700 rad/s
        rows = _coupling_table(ssp_files[(form, True)], MONOLITHIC[(form, True)], 0.04,
                               (1e-4, 5e-5, 2.5e-5, 1.25e-5), pairs)
    _assert_first_order(rows)
    assert rows[-1, 1] < 1.5e-2


def test_without_absorber_converges_to_the_no_absorber_fmu(ssp_files):
    rows = _coupling_table(ssp_files[("nondimensional", False)], "no-absorber", 40.0, STEPS,
                           [("Machine.xH", "xH"), ("HandArm.xa", "xa"), ("HandArm.Fha", "Fha")])
    _assert_first_order(rows)


def test_steady_amplitude_at_F100_converges(ssp_files):
    """The amplitude of xH over the last 10 forcing periods of 200 (F = 100, Omega = 1.6903)."""
    period = 2 * np.pi / 1.6903
    t_mono, mono = _monolithic("nondimensional", 200.0, 0.0025, ["xH"])
    window = t_mono >= 200.0 - 10 * period
    amp_mono = np.max(np.abs(mono["xH"][window]))
    errs = []
    for h in (0.02, 0.01, 0.005):
        r = run_libcosim(ssp_files[("nondimensional", True)], stop_time=200.0, step_size=h, variables=["Machine.xH"])
        # the composed samples interpolated onto the fine grid (their sampling error is O(h^2))
        amp = np.max(np.abs(np.interp(t_mono[window], r.time, r.values["Machine.xH"])))
        errs.append(abs(amp - amp_mono) / amp_mono)
    print(f"\namplitude {amp_mono:.6g}; relative errors at h = 0.02, 0.01, 0.005: {errs}")
    assert errs[0] > errs[1] > errs[2] and errs[1] / errs[2] > 1.6
    assert errs[2] < 1e-2


def test_a_foreign_absorber_converges_to_scipy(foreign_fmus, tmp_path):
    """The Den Hartog TMD from PythonFMU: the composed system against SciPy on the same equations
    (the scaled machine and hand-arm with a linear absorber m, k, c)."""
    system = compose(absorber=foreign_fmus["TunedMassDamper"])
    ssp = write_ssp(system, tmp_path / "tmd.ssp")
    m, k, c = (system.parameters[f"Absorber.{n}"] for n in "mkc")
    params = dict(NOMINAL, alpha=1 / m, zeta3=c / 2, kr2=k, krnl2=0.0)
    errs = []
    for h in (0.02, 0.01, 0.005):
        fm = run_fmpy(ssp, stop_time=40.0, step_size=h, variables=["Machine.xH", "Absorber.x"])
        lc = run_libcosim(ssp, stop_time=40.0, step_size=h, variables=["Machine.xH", "Absorber.x"])
        ref = reference_solution(nvai_rhs, np.zeros(6), np.concatenate([[0.0], fm.time]), params)
        errs.append(np.max(np.abs(fm.values["Machine.xH"] - ref[0, 1:])) / np.max(np.abs(ref[0])))
        assert np.max(np.abs(fm.values["Absorber.x"] - lc.values["Absorber.x"])) < 1e-9 * np.max(np.abs(ref[4]))
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    print(f"\nforeign TMD: errors {errs}, orders {orders}")
    assert np.all((orders > 0.85) & (orders < 1.15)) and errs[-1] < 1e-2


def test_fmpy_records_the_end_of_each_step(ssp_files):
    """FMPy's rows are labelled with the step's start; run_fmpy reports the end (the monolithic
    FMU's value at t = h, 2h, ... is what a row holds, not its value at 0, h, ...)."""
    from fmpy.ssp.simulation import simulate_ssp

    rows = simulate_ssp(str(ssp_files[("nondimensional", True)]), stop_time=0.95, step_size=0.1)
    t, mono = _monolithic("nondimensional", 1.0, 0.1, ["xH"])
    assert rows["time"][0] == 0.0 and rows["Machine.xH"][0] != 0.0 and mono["xH"][0] == 0.0
    late = np.abs(rows["Machine.xH"] - mono["xH"][:-1])
    on_time = np.abs(rows["Machine.xH"] - mono["xH"][1:])
    assert np.all(on_time < late)


def test_libcosim_crash_is_a_reported_failure(tmp_path, monkeypatch):
    """libcosimpy 0.0.6 segfaults on FMI 3.0 components: run_libcosim refuses them up front, and a
    crash of the child (reached here by skipping that check) is reported, not fatal."""
    import shutil
    import zipfile

    from pysweep.app.compose import component_fmu
    from pysweep.errors import InputError, PysweepError
    from pysweep.fmi.ssp import masters

    good = compose(with_absorber=False)
    ssp = write_ssp(good, tmp_path / "ok.ssp")
    bad = tmp_path / "fmi3.ssp"
    with zipfile.ZipFile(ssp) as src, zipfile.ZipFile(bad, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "resources/HandArm.fmu":
                data = component_fmu("HandArm", fmi_version=3).read_bytes()
            dst.writestr(item, data)
    shutil.rmtree(tmp_path / "unused", ignore_errors=True)
    with pytest.raises(InputError, match="SSP components are FMI 2.0 here"):
        run_libcosim(bad, stop_time=0.1, step_size=0.01, variables=["Machine.xH"])
    monkeypatch.setattr(masters, "_require_masters", lambda system: None)
    with pytest.raises(PysweepError, match="libcosim failed on fmi3.ssp"):
        run_libcosim(bad, stop_time=0.1, step_size=0.01, variables=["Machine.xH"])

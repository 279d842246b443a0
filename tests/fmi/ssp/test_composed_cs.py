"""The co-simulation master (``pysweep.fmi.composed_cs``) against the Model Exchange composition:
the coupling error over the macro step h shrinks at the order the input extrapolation states (p = 0:
first order, p = 1: second, p = 2: third), with input derivatives (FMI 2.0 canInterpolateInputs)
and with the midpoint hold of components that cannot take them; FMPy's and libcosim's fixed-step
masters (inputs held) beside them; a co-simulation-only component (PythonFMU) converges to an
independent SciPy solution at second order."""
import numpy as np
import pytest

from pysweep.fmi.composed import ComposedSystem, open_composed
from pysweep.fmi.composed_cs import CoSimulatedSystem, extrapolation_derivatives
from pysweep.fmi.ssp.masters import run_fmpy, run_libcosim
from tests.oracles import NOMINAL, nvai_rhs, reference_solution

STEPS = (0.04, 0.02, 0.01, 0.005)
STOP = 40.0
NAMES = ("xH", "xa", "xN")


def _orders(errors):
    e = np.asarray(errors)
    return np.log2(e[:-1] / e[1:])


def _cs_error(ssp, reference, h, **kw):
    with CoSimulatedSystem(ssp, macro_step=h, parameters={"F": 100.0}, **kw) as s:
        out = np.empty((len(reference[0]), 2 * s.n_states))
        s.record(reference[0], out)
        idx = [s.state_index(n) for n in NAMES]
        return float(np.max(np.max(np.abs(out[:, idx] - reference[1]), axis=0) / np.max(np.abs(reference[1]), axis=0)))


def test_extrapolation_derivatives_are_the_polynomials():
    t = np.array([0.0, 0.1, 0.3])
    u = np.array([[1.0], [1.5], [4.0]])  # u = 1 + 2 t + 25/3 t^2 ... any quadratic through the points
    c = np.polyfit(t, u[:, 0], 2)
    d1, d2 = extrapolation_derivatives(t, u, 2)
    assert d1[0] == pytest.approx(np.polyval(np.polyder(c), 0.3)) and d2[0] == pytest.approx(2 * c[0])
    assert extrapolation_derivatives(t, u, 1)[0][0] == pytest.approx((4.0 - 1.5) / 0.2)
    assert extrapolation_derivatives(t, u, 0) == []


def test_coupling_error_shrinks_at_the_stated_order(ssp_files):
    """xH, xa, xN over 40 time units at F = 100, max difference from the ME composition relative
    to the amplitude. The table is printed (README, "Co-simulation")."""
    ssp = ssp_files[("nondimensional", True)]
    times = np.arange(1, 401) * (STOP / 400)  # every macro step of the list lands on these points
    with ComposedSystem(ssp, parameters={"F": 100.0}) as me:
        out = np.empty((400, 12))
        me.reinit()
        me.record(times, out)
        reference = (times, out[:, [me.state_index(n) for n in NAMES]])
    columns = {"p=0": {}, "p=1": {}, "p=1 midpoint": {"input_derivatives": False}, "p=2": {}}
    table = {}
    for label, kw in columns.items():
        p = int(label[2])
        table[label] = [_cs_error(ssp, reference, h, extrapolation=p, **kw) for h in STEPS]
    for name, run in (("FMPy", run_fmpy), ("libcosim", run_libcosim)):  # their Jacobi masters hold the inputs
        errs = []
        for h in STEPS:
            r = run(ssp, stop_time=STOP, step_size=h, variables=[f"{c}.{n}" for c, n in
                                                                 (("Machine", "xH"), ("HandArm", "xa"), ("Absorber", "xN"))])
            vals = np.column_stack([np.interp(times, r.time, v) for v in r.values.values()])
            errs.append(float(np.max(np.max(np.abs(vals - reference[1]), axis=0) / np.max(np.abs(reference[1]), axis=0))))
        table[name] = errs
    print("\ncoupling error against the ME composition (max over xH, xa, xN, relative to the amplitude)")
    print("  h      " + "  ".join(f"{k:>12s}" for k in table))
    for i, h in enumerate(STEPS):
        print(f"  {h:<6g} " + "  ".join(f"{table[k][i]:12.2e}" for k in table))
    print("  order  " + "  ".join(f"{_orders(table[k])[-1]:12.2f}" for k in table))
    for label, order in (("p=0", 1), ("p=1", 2), ("p=1 midpoint", 2), ("p=2", 3), ("FMPy", 1), ("libcosim", 1)):
        assert abs(_orders(table[label])[-2:] - order).max() < 0.2, (label, _orders(table[label]))
    assert table["p=1"][-1] < 1e-4 < table["p=0"][-1]


def test_a_co_simulation_only_absorber_converges_to_scipy_at_second_order(foreign_fmus, tmp_path):
    """The PythonFMU Den Hartog TMD (no Model Exchange, cannot interpolate inputs: midpoint hold)
    with the shipped machine and hand-arm system: the linear-TMD NVAI equations by SciPy."""
    from pysweep.app.compose import compose
    from pysweep.fmi.ssp import write_ssp

    path = write_ssp(compose(absorber=foreign_fmus["TunedMassDamper"]), tmp_path / "tmd-cs.ssp")
    mu = 0.05
    f_opt = 1 / (1 + mu)
    zeta = (3 * mu / (8 * (1 + mu) ** 3)) ** 0.5
    p = dict(NOMINAL, kr2=mu * f_opt ** 2, zeta3=zeta * mu * f_opt, alpha=1 / mu, krnl2=0.0)
    times = np.arange(1, 201) * 0.1
    ref = reference_solution(nvai_rhs, np.zeros(6), np.concatenate([[0.0], times]), p)[:, 1:].T
    errs = []
    for h in (0.02, 0.01, 0.005):
        s = open_composed(path, macro_step=h, extrapolation=1)
        try:
            assert s.interface == "co-simulation" and s.settings["input_extrapolation"]["Absorber"].startswith("held at")
            out = np.empty((len(times), 2 * s.n_states))  # xH, vH, xa, va (the PythonFMU declares no states)
            s.record(times, out)
        finally:
            s.close()
        errs.append(float(np.max(np.abs(out[:, :4] - ref[:, :4]) / np.max(np.abs(ref[:, :4]), axis=0))))
    print(f"\nPythonFMU TMD, p = 1: errors {', '.join(f'{e:.2e}' for e in errs)}, orders {_orders(errs)}")
    assert np.all(np.abs(_orders(errs) - 2) < 0.25)


def test_fmi3_components_take_the_polynomial_by_intermediate_update(ssp_files, tmp_path):
    """pysweep's FMI 3.0 components (providesIntermediateUpdate, their inputs intermediateUpdate):
    inside fmi3DoStep they are called back before each right-hand side and given the extrapolation
    polynomial at that time. Second order, and the coupling error of the FMI 2.0 components that take
    the same polynomial as input derivatives."""
    import logging

    from pysweep.app.compose import component_fmu, compose
    from pysweep.fmi.ssp import write_ssp

    logging.getLogger("pysweep.app.compose").setLevel(logging.ERROR)  # FMI 3.0: pysweep's masters only
    try:
        fmi3 = write_ssp(compose(**{role: component_fmu(e, fmi_version=3) for role, e in
                                    (("machine", "Machine"), ("hand_arm", "HandArm"), ("absorber", "Absorber"))}),
                         tmp_path / "fmi3.ssp")
    finally:
        logging.getLogger("pysweep.app.compose").setLevel(logging.NOTSET)
    times = np.arange(1, 401) * (STOP / 400)
    with ComposedSystem(ssp_files[("nondimensional", True)], parameters={"F": 100.0}) as me:
        out = np.empty((400, 12))
        me.reinit()
        me.record(times, out)
        reference = (times, out[:, [me.state_index(n) for n in NAMES]])
    with CoSimulatedSystem(fmi3, macro_step=0.01) as s:
        assert set(s.settings["input_extrapolation"].values()) == {
            "the polynomial at each right-hand side (FMI 3.0 intermediate update)"}
    steps = (0.02, 0.01, 0.005)
    e3 = [_cs_error(fmi3, reference, h, extrapolation=1) for h in steps]
    e2 = [_cs_error(ssp_files[("nondimensional", True)], reference, h, extrapolation=1) for h in steps]
    print(f"\nFMI 3.0 intermediate update, p = 1: {', '.join(f'{e:.2e}' for e in e3)} (FMI 2.0 input derivatives: "
          f"{', '.join(f'{e:.2e}' for e in e2)})")
    assert np.all(np.abs(_orders(e3) - 2) < 0.1) and np.allclose(e3, e2, rtol=1e-3)


def test_the_worker_recipe_carries_the_masters_settings(ssp_files):
    import pickle
    import subprocess
    import sys

    from pysweep.fmi.system import SystemSpec

    with CoSimulatedSystem(ssp_files[("nondimensional", True)], macro_step=0.005, extrapolation=2,
                           parameters={"F": 50.0}) as s:
        spec = SystemSpec.of(s)
        s.reinit()
        s.advance_to(3.0)
        here = s.state
    assert dict(spec.options) == {"macro_step": 0.005, "extrapolation": 2, "input_derivatives": True}
    code = ("import pickle, sys; s = pickle.loads(sys.stdin.buffer.read()).open(); s.reinit(); s.advance_to(3.0); "
            "sys.stdout.write(repr((s.macro_step, s.extrapolation, s.state.tolist())))")
    proc = subprocess.run([sys.executable, "-c", code], input=pickle.dumps(spec), capture_output=True, check=True)
    h, p, state = eval(proc.stdout.decode())  # noqa: S307 (our own repr of numbers)
    assert (h, p) == (0.005, 2) and np.array_equal(np.array(state), here)

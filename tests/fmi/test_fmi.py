"""The FMI access layer (pysweep.fmi) and FMUSystem on it: one rule for states and parameters,
an unzip cache keyed by content, one exception type, clean instances after any failure, and the
model-exchange interface driven by pysweep's DOP853 (checked against the FMU's own co-simulation
solver, a second method)."""
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from pysweep.errors import FMICallError
from pysweep.fmi import FMUFile, open_instance
from pysweep.fmi.system import FMUSystem

OMEGA = 1.6903
NOMINAL_RUN = {"F": 100.0, "Omega": OMEGA}


def test_model_info_is_one_rule(fmus):
    info = FMUFile(fmus["nondimensional"]).info
    assert info.states == ("xH", "vH", "xa", "va", "xN", "vN")
    assert info.derivatives == tuple(f"der({s})" for s in info.states)
    assert {"F", "Omega", "zeta1", "krnl2"} <= set(info.parameters) and "cH" not in info.parameters
    assert info.is_pysweep and set(info.interfaces) == {"co-simulation", "model-exchange"}
    with FMUSystem(fmus["nondimensional"]) as s:
        assert s.interface == "co-simulation" and "pysweep's own" in s.interface_reason
        assert s.parameter_names == info.settable and s.state_names == info.states


def test_unzip_cache_is_keyed_by_content(fmus, tmp_path):
    a, b = tmp_path / "a.fmu", tmp_path / "b.fmu"
    shutil.copy(fmus["linear"], a)
    shutil.copy(fmus["linear"], b)
    fa, fb = FMUFile(a), FMUFile(b)
    assert fa.sha256 == fb.sha256 and fa.unzip_dir == fb.unzip_dir
    shutil.copy(fmus["duffing"], a)  # replaced in place: new content, new directory, new binary
    fc = FMUFile(a)
    assert fc.sha256 != fa.sha256 and fc.unzip_dir != fa.unzip_dir and fc.info.model_name != fa.info.model_name


def _run(system, parameters, periods=20):
    system.configure(parameters)
    system.reinit()
    system.advance_to(periods * 2 * np.pi / OMEGA)
    return system.state


def test_discard_then_reinit_is_usable_and_clean(fmus):
    with FMUSystem(fmus["nondimensional"]) as fresh:
        reference = _run(fresh, NOMINAL_RUN)
    with FMUSystem(fmus["nondimensional"]) as s:
        with pytest.raises(FMICallError) as info:
            _run(s, {"zeta1": -5.0, **NOMINAL_RUN})
        assert info.value.status == 2 and "Discard" in str(info.value) and "maximum number of steps" in str(info.value)
        for _ in range(2):  # twice: the failed call left nothing behind
            np.testing.assert_array_equal(_run(s, NOMINAL_RUN), reference)
        assert s.n_reinstantiations == 0  # fmi2Reset sufficed


def test_failed_reset_reinstantiates(fmus, monkeypatch):
    with FMUSystem(fmus["nondimensional"]) as fresh:
        reference = _run(fresh, NOMINAL_RUN)
    with FMUSystem(fmus["nondimensional"]) as s:
        _run(s, {"F": 300.0, "Omega": OMEGA})

        def broken():
            raise FMICallError("fmi2Reset", 3, "simulated reset failure")

        monkeypatch.setattr(s._inst, "reset", broken)
        np.testing.assert_array_equal(_run(s, NOMINAL_RUN), reference)
        assert s.n_reinstantiations == 1


def test_fmpy_exceptions_leave_as_fmi_call_error(fmus):
    f = FMUFile(fmus["linear"])
    inst = open_instance(f, "co-simulation", "probe")
    try:
        with pytest.raises(FMICallError, match="DeSerialize"):
            inst.deserialize(b"not a state at all")
        with pytest.raises(FMICallError):
            inst.check("fmi2DoStep", 3)
    finally:
        inst.free()


def test_no_private_fmpy_attribute_is_used():
    root = Path(__file__).resolve().parents[2] / "pysweep"
    bad = re.compile(r"\._functions\b|\._unzip\b|fmpy\.[\w.]*\._\w")
    hits = [f"{p.name}:{i + 1}" for p in root.rglob("*.py") for i, line in enumerate(p.read_text().splitlines())
            if bad.search(line)]
    assert not hits, hits


def test_model_exchange_with_dop853_equals_the_fmu_solver(fmus):
    """The same FMI 2.0 binary through its two interfaces: the FMU's Dormand–Prince 5(4) (CS) and
    pysweep's DOP853 on its derivatives (ME), both at tolerance 1e-10."""
    T = 2 * np.pi / OMEGA
    times = T * np.arange(1, 41) / 4
    out = {}
    for iface in ("co-simulation", "model-exchange"):
        with FMUSystem(fmus["nondimensional"], interface=iface, tolerance=1e-10, parameters=NOMINAL_RUN) as s:
            s.reinit()
            buf = np.empty((len(times), 12))
            s.record(times, buf)
            out[iface] = buf
    err = np.max(np.abs(out["co-simulation"] - out["model-exchange"])) / np.max(np.abs(out["co-simulation"]))
    print(f"CS vs ME (DOP853): max difference / peak = {err:.1e}")
    assert err < 1e-7


def test_model_exchange_snapshot_and_clone(fmus):
    with FMUSystem(fmus["nondimensional"], interface="model-exchange", parameters=NOMINAL_RUN) as s:
        s.reinit()
        s.advance_to(5.0)
        snap = s.snapshot(serialize=True)
        s.advance_to(9.0)
        x1 = s.state
        s.restore(snap)
        assert s.t == 5.0
        s.advance_to(9.0)
        np.testing.assert_array_equal(s.state, x1)  # bit-identical continuation
        twin = s.clone()
        twin.restore(snap)  # through the bytes
        twin.advance_to(9.0)
        np.testing.assert_array_equal(twin.state, x1)
        assert twin.interface == "model-exchange" and twin.parameters == s.parameters
        twin.close()
        with pytest.raises(FMICallError, match="DOP853"):  # the run diverges at once
            s.configure({**NOMINAL_RUN, "F": 1e300})
            s.reinit()
            s.advance_to(200.0)
        s.configure(NOMINAL_RUN)
        s.reinit()
        s.advance_to(9.0)
        s.restore(snap)
        s.advance_to(9.0)
        np.testing.assert_array_equal(s.state, x1)


def test_configure_replaces_and_set_parameters_updates(fmus):
    with FMUSystem(fmus["linear"], parameters={"c": 0.5, "k": 3.0}) as s:
        s.configure({"k": 2.0})
        assert s.parameters == {"k": 2.0} and s.parameter_value("c") == 0.2  # the FMU's start value
        s.set_parameters(c=0.7)
        assert s.parameters == {"k": 2.0, "c": 0.7}
        with pytest.raises(KeyError):
            s.configure({"nope": 1.0})
        assert s.parameters == {"k": 2.0, "c": 0.7}  # a refused configure changes nothing

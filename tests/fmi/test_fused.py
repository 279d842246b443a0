"""The composed Model Exchange system fused from its units' sources (``pysweep.fmi.fused``) against the
same system through the units' binaries (``PYSWEEP_NO_FUSED``, the pointer calls of the compiled
loop): the same results bit for bit, the units instantiated from the fused library, every other
system through the binaries with the reason said."""
from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from pysweep.fmi.composed import ComposedSystem
from pysweep.fmi.me_native import native_me_available
from pysweep.timedomain.sweep import bifurcation

OMEGA = 1.6903
T = 2 * math.pi / OMEGA
pytestmark = pytest.mark.skipif(not native_me_available(), reason="no C compiler: nothing is fused")


@pytest.fixture(scope="module")
def nvai_ssp(tmp_path_factory):
    from pysweep.app.compose import compose
    from pysweep.fmi.ssp import write_ssp

    return write_ssp(compose(), tmp_path_factory.mktemp("fused") / "nvai.ssp")


def _run(ssp, F=120.0):
    """A recorded trajectory (states and derivatives), the step count and a 5-point sweep."""
    with ComposedSystem(ssp, parameters={"F": F}) as s:
        s.advance_to(5 * T, max_step=T)
        out = np.empty((48, 2 * s.n_states))
        s.record(s.t + T * np.arange(1, 49) / 16, out)
        sweep = bifurcation(s, np.linspace(100, 300, 5), "F", omega=OMEGA, direction="forward")["forward"]
        return out, s.n_steps, np.asarray(sweep.amplitude), s.settings


def test_the_fused_system_equals_the_units_binaries_bit_for_bit(nvai_ssp, monkeypatch):
    fused = _run(nvai_ssp)
    monkeypatch.setenv("PYSWEEP_NO_FUSED", "1")
    binaries = _run(nvai_ssp)
    assert "fused from their sources" in fused[3]["integrator"]
    assert "through their binaries (PYSWEEP_NO_NATIVE or PYSWEEP_NO_FUSED is set)" in binaries[3]["integrator_reason"]
    assert np.array_equal(fused[0], binaries[0]) and fused[1] == binaries[1]
    assert np.array_equal(fused[2], binaries[2]) and np.all(np.isfinite(fused[2]))


def test_the_units_and_the_loop_are_the_fused_librarys(nvai_ssp):
    with ComposedSystem(nvai_ssp) as s:
        lib = s._fused
        assert lib.available and lib.prefixes == ("pysweep_u0_", "pysweep_u1_", "pysweep_u2_")
        assert s._ode.loop["advance"]._keep._name == str(lib.path)
        for inst, prefix in zip(s._insts, lib.prefixes):
            assert inst.library == (str(lib.path), prefix)
            assert inst._fmu.dll._prefix == prefix and inst._fmu.dll._dll._name == str(lib.path)


def test_two_fused_systems_in_one_process_keep_their_own_instances(nvai_ssp):
    """Two systems (and a clone) instantiated from the same fused library, advanced in turn, end
    where each ends alone."""
    alone = {}
    for F in (120.0, 260.0):
        with ComposedSystem(nvai_ssp, parameters={"F": F}) as s:
            for k in range(1, 21):
                s.advance_to(k * T)
            alone[F] = s.state
    with ComposedSystem(nvai_ssp, parameters={"F": 120.0}) as a, ComposedSystem(nvai_ssp, parameters={"F": 260.0}) as b:
        twin = a.clone()
        for k in range(1, 21):
            for s in (a, b, twin):
                s.advance_to(k * T)
        assert np.array_equal(a.state, alone[120.0]) and np.array_equal(b.state, alone[260.0])
        assert np.array_equal(twin.state, alone[120.0])
        twin.close()


def test_a_failed_build_runs_the_binaries_and_says_why(nvai_ssp, monkeypatch):
    from pysweep.fmi import fused
    from pysweep.toolchain.ccache import CompileError

    reference = _run(nvai_ssp)

    def broken(*args, **kwargs):
        raise CompileError("compiling the fused composed system failed: no such luck")

    monkeypatch.setattr(fused, "compiled_sources_library", broken)
    monkeypatch.setattr(fused, "_built", {})  # the process's built library forgotten: built (and failing) anew
    out = _run(nvai_ssp)
    assert "the fused build failed: compiling the fused composed system failed" in out[3]["integrator_reason"]
    assert "fused" not in out[3]["integrator"]
    assert np.array_equal(out[0], reference[0]) and np.array_equal(out[2], reference[2])


def test_a_unit_that_fails_to_instantiate_from_the_library_falls_back(nvai_ssp, monkeypatch):
    from pysweep.fmi.fused import FusedLibrary

    with ComposedSystem(nvai_ssp) as s:
        path = s._fused.path
    wrong = FusedLibrary(path, ("no_such_prefix_",) * 3, None)
    monkeypatch.setattr("pysweep.fmi.composed.fused_library", lambda units, ops: wrong)
    with ComposedSystem(nvai_ssp) as s:
        assert "does not instantiate" in s.settings["integrator_reason"]
        assert all(inst.library is None for inst in s._insts)
        s.advance_to(T)
        assert np.all(np.isfinite(s.state))


def _unit(**info):
    base = dict(fmi_version="2.0", is_pysweep=True, me_sources=("model.c",))
    return SimpleNamespace(name="absorber", info=SimpleNamespace(**{**base, **info}))


@pytest.mark.parametrize("info, why", [
    (dict(fmi_version="3.0"), "is an FMI 3.0 FMU"),
    (dict(is_pysweep=False), "was not built by pysweep"),
    (dict(me_sources=()), "lists no Model Exchange source files"),
    (dict(me_sources=("../../etc/evil.c",)), "outside its sources folder"),
    (dict(me_sources=("sub/x.c",)), "outside its sources folder"),
])
def test_which_units_are_fused(info, why):
    from pysweep.fmi.fused import _unfusable

    assert _unfusable(_unit()) is None
    assert why in _unfusable(_unit(**info))


def test_a_foreign_fmi3_absorber_runs_through_the_binaries(tmp_path):
    from pysweep.app.compose import compose
    from pysweep.fmi.ssp import write_ssp
    from tests.fmi.ssp.casadi_absorber import tmd_me_fmu

    ssp = write_ssp(compose(absorber=tmd_me_fmu(tmp_path)), tmp_path / "tmd.ssp")
    with ComposedSystem(ssp) as s:
        assert not s._fused.available and "FMI 3.0" in s._fused.reason
        assert "through their binaries" in s.settings["integrator_reason"]


def test_two_units_of_the_same_model_run_through_the_binaries_without_a_build(tmp_path, monkeypatch):
    """Their glue's names would be defined twice: said before any compilation, and no clone of the
    system compiles (the build used to fail at the link, seconds for every clone)."""
    from pysweep.fmi import fused
    from pysweep.fmi.ssp import write_ssp
    from pysweep.fmi.ssp.interface import read_interface
    from pysweep.fmi.ssp.system import Component, Connection, SystemDescription
    from pysweep.toolchain import build_fmu

    itf = read_interface(build_fmu("duffing").path)
    system = SystemDescription("TwoDuffing", (Component("A", "resources/A.fmu", itf), Component("B", "resources/B.fmu", itf)),
                               (Connection("A", "x", "B", "u", 0.1), Connection("B", "x", "A", "u", 0.1)))
    ssp = write_ssp(system, tmp_path / "two.ssp")

    def no_build(*args, **kwargs):
        raise AssertionError("the fused library was compiled")

    monkeypatch.setattr(fused, "compiled_sources_library", no_build)
    with ComposedSystem(ssp) as s:
        assert "A and B are the same model (Oracles_Duffing)" in s.settings["integrator_reason"]
        s.advance_to(1.0)
        twin = s.clone()
        twin.advance_to(1.0)
        assert np.array_equal(twin.state, s.state) and np.all(np.isfinite(s.state))
        twin.close()


def _tampered(fmu, dest):
    """The FMU with one coefficient of its sources changed (1 + 1e-7) and its binary kept."""
    import zipfile

    with zipfile.ZipFile(fmu) as zin, zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "sources/model_rhs.c":
                assert data.count(b"__out[0] = __r0;") == 1
                data = data.replace(b"__out[0] = __r0;", b"__out[0] = 1.0000001 * __r0;")
            zout.writestr(item, data)
    return dest


def test_sources_that_are_not_the_binarys_are_not_fused(tmp_path, monkeypatch):
    """An FMU whose sources/ were edited after its binary was built: the fused build would compute
    the sources' model; the probe finds it and the system runs the binary's."""
    from pysweep.app.compose import component_fmu, compose
    from pysweep.fmi.ssp import write_ssp

    fmu = _tampered(component_fmu("Absorber"), tmp_path / "Absorber.fmu")
    ssp = write_ssp(compose(absorber=fmu), tmp_path / "tampered.ssp")
    out = _run(ssp)
    assert "Absorber computes other derivatives or outputs from its sources than from its binary" in (
        out[3]["integrator_reason"])
    monkeypatch.setenv("PYSWEEP_NO_FUSED", "1")
    binaries = _run(ssp)
    assert np.array_equal(out[0], binaries[0]) and np.array_equal(out[2], binaries[2])

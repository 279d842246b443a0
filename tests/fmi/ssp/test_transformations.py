"""SSP connections with an ``ssc:LinearTransformation`` (target = factor * source + offset): read
from the SSD under any prefix bound to the SSP Common namespace, applied in every path that uses
the connections (ME composition: Python and compiled; the CS master; the HBM functions), and
refused where pysweep cannot apply them (non-finite numbers, mapping transformations).

The oracle for the time-domain paths is the machine's equation (MODEL.md): FN enters as ``- FN``
and Fext as ``+ Fext``, so a connection Absorber.FN -> Machine.FN with factor 0 and offset c is the
system without absorber driven by Fext = -c. The oracle for the right-hand side is the machine's
equation too: factor f and offset c on HandArm.Fha -> Machine.Fha change only vH' and by
``-((f - 1) * Fha + c)``.
"""
import math
import zipfile
from dataclasses import replace

import numpy as np
import pytest

from pysweep.app.compose import compose
from pysweep.cli import main
from pysweep.errors import InputError
from pysweep.fmi.composed import ComposedSystem
from pysweep.fmi.me_native import native_me_available
from pysweep.fmi.ssp import read_ssp, write_ssp

OMEGA = 1.6903
T = 2 * math.pi / OMEGA
SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"


def _transformed(tmp_path, name, start, factor, offset, **kw):
    system = compose(form="nondimensional", **kw)
    conns = tuple(replace(c, factor=factor, offset=offset) if c.start_element == start else c
                  for c in system.connections)
    return write_ssp(replace(system, connections=conns), tmp_path / f"{name}.ssp")


def _edit_ssd(ssp, out, edit):
    with zipfile.ZipFile(ssp) as src, zipfile.ZipFile(out, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            dst.writestr(item, edit(data.decode()).encode() if item.filename == "SystemStructure.ssd" else data)
    return out


@pytest.fixture(scope="module")
def fha2(tmp_path_factory):
    """Fha -> Machine.Fha through factor 2, offset 0.5."""
    return _transformed(tmp_path_factory.mktemp("fha2"), "fha2", "HandArm", 2.0, 0.5)


def test_a_written_transformation_reads_back(fha2):
    conn = next(c for c in read_ssp(fha2).connections if c.start_element == "HandArm")
    assert (conn.factor, conn.offset) == (2.0, 0.5)


def test_any_prefix_of_the_common_namespace_is_read(fha2, tmp_path):
    other = _edit_ssd(fha2, tmp_path / "prefix.ssp", lambda s: s.replace(
        "<ssc:LinearTransformation", f'<t:LinearTransformation xmlns:t="{SSC}"'))
    assert "<t:LinearTransformation" in zipfile.ZipFile(other).read("SystemStructure.ssd").decode()
    conn = next(c for c in read_ssp(other).connections if c.start_element == "HandArm")
    assert (conn.factor, conn.offset) == (2.0, 0.5)


@pytest.mark.parametrize("attrs", ['factor="NaN"', 'factor="INF"', 'factor="-INF"', 'factor="1e999"',
                                   'offset="NaN"', 'factor="2" offset="1e999"'])
def test_a_non_finite_transformation_is_refused(fha2, tmp_path, attrs):
    bad = _edit_ssd(fha2, tmp_path / "bad.ssp",
                    lambda s: s.replace('factor="2.0" offset="0.5"', attrs))
    with pytest.raises(InputError, match="HandArm.Fha -> Machine.Fha has a linear transformation"):
        read_ssp(bad)


def test_a_mapping_transformation_is_refused(fha2, tmp_path):
    mapping = '<ssc:BooleanMappingTransformation><ssc:MapEntry source="true" target="false"/>' \
              '</ssc:BooleanMappingTransformation>'
    bad = _edit_ssd(fha2, tmp_path / "map.ssp", lambda s: s.replace(
        s[s.index("<ssc:LinearTransformation"):s.index("/>", s.index("<ssc:LinearTransformation")) + 2], mapping))
    with pytest.raises(InputError, match="HandArm.Fha -> Machine.Fha has an ssc:BooleanMappingTransformation"):
        read_ssp(bad)


def test_the_cli_refuses_a_nan_factor_in_one_line(fha2, tmp_path, capsys):
    bad = _edit_ssd(fha2, tmp_path / "nan.ssp", lambda s: s.replace('factor="2.0"', 'factor="NaN"'))
    rc = main(["simulate", "--ssp", str(bad), "--stop-time", "0.1", "--out", str(tmp_path / "never.nc")])
    out, err = capsys.readouterr()
    assert rc == 2 and len(err.strip().splitlines()) == 1 and "linear transformation" in err, err
    assert not (tmp_path / "never.nc").exists()


def _state_at(system, x):
    system.set_state(x, 0.3)
    return system.state_and_derivative()[system.n_states:]


def test_the_right_hand_side_applies_factor_and_offset(fha2, ssp_files):
    x = np.array([0.02, -0.1, 0.01, 0.05, -0.03, 0.2])
    with ComposedSystem(fha2) as s, ComposedSystem(ssp_files[("nondimensional", True)]) as plain:
        assert s.state_names == plain.state_names
        dx, dx0 = _state_at(s, x), _state_at(plain, x)
        fha = plain.read(["HandArm.Fha"])[0]
        assert s.read(["Machine.Fha"])[0] == 2.0 * fha + 0.5 and plain.read(["Machine.Fha"])[0] == fha
        expected = dx0.copy()
        expected[s.state_index("vH")] -= fha + 0.5
        assert abs(fha) > 1e-3
        np.testing.assert_allclose(dx, expected, rtol=0, atol=1e-12 * max(1.0, np.max(np.abs(dx0))))


def _trajectory(system, names):
    system.reinit()
    out = np.empty((16 * 20, 2 * system.n_states))
    system.record(T * np.arange(1, 16 * 20 + 1) / 16, out)
    return out[:, [system.state_index(n) for n in names]]


@pytest.mark.parametrize("native", [True, False])
def test_factor_zero_offset_c_on_the_absorber_force_is_fext_minus_c(tmp_path, ssp_files, monkeypatch, native):
    if native and not native_me_available():
        pytest.skip("no C compiler: the compiled loop is not built")
    if not native:
        monkeypatch.setenv("PYSWEEP_NO_NATIVE", "1")
    cut = _transformed(tmp_path, "cut", "Absorber", 0.0, 0.25, with_absorber=True)
    names = ("xH", "vH", "xa", "va")
    with ComposedSystem(cut) as a, ComposedSystem(ssp_files[("nondimensional", False)],
                                                   parameters={"Fext": -0.25}) as b, \
            ComposedSystem(ssp_files[("nondimensional", False)]) as c:
        ta, tb, tc = _trajectory(a, names), _trajectory(b, names), _trajectory(c, names)
    scale = np.max(np.abs(tb), axis=0)
    assert np.max(np.abs(ta - tb) / scale) < 1e-9
    assert np.max(np.abs(tc - tb) / scale) > 1e-4  # the offset matters: the oracle can fail


def test_the_co_simulation_master_applies_the_transformation(tmp_path, ssp_files):
    from pysweep.fmi.composed_cs import CoSimulatedSystem

    cut = _transformed(tmp_path, "cut", "Absorber", 0.0, 0.25, with_absorber=True)
    names = ("xH", "xa")
    times = T * np.arange(1, 161) / 16
    with CoSimulatedSystem(cut, macro_step=T / 64) as cs, ComposedSystem(ssp_files[("nondimensional", False)],
                                                                          parameters={"Fext": -0.25}) as me, \
            CoSimulatedSystem(ssp_files[("nondimensional", True)], macro_step=T / 64) as plain:
        results = []
        for s in (cs, me, plain):
            s.reinit()
            out = np.empty((len(times), 2 * s.n_states))
            s.record(times, out)
            results.append(out[:, [s.state_index(n) for n in names]])
    scale = np.max(np.abs(results[1]), axis=0)
    coupled = np.max(np.abs(results[0] - results[1]) / scale)
    untransformed = np.max(np.abs(results[2] - results[1]) / scale)
    print(f"\nCS with the transformation vs its ME oracle: {coupled:.1e}; without: {untransformed:.1e}")
    assert coupled < 5e-3 and untransformed > 5e-2  # the coupling error of the macro step, against 0.1


def test_the_hbm_functions_apply_the_transformation(fha2, ssp_files):
    from pysweep.equations.composedfunctions import ComposedModelFunctions

    x = np.array([0.02, -0.1, 0.01, 0.05, -0.03, 0.2])
    with ComposedSystem(fha2) as s:
        perm_dx = _state_at(s, x)
        names = s.state_names
    f = ComposedModelFunctions(fha2)
    f0 = ComposedModelFunctions(ssp_files[("nondimensional", True)])
    try:
        assert tuple(f.state_names) == tuple(names)
        p = f.parameter_vector()
        dx = np.asarray(f.rhs(0.3, x, p))
        dx0 = np.asarray(f0.rhs(0.3, x, f0.parameter_vector()))
    finally:
        f.close()
        f0.close()
    np.testing.assert_allclose(dx, perm_dx, rtol=0, atol=1e-12 * np.max(np.abs(perm_dx)))
    assert np.max(np.abs(dx - dx0)) > 1e-3


def test_an_ssv_value_of_1e999_is_refused(ssp_files, tmp_path):
    src = ssp_files[("nondimensional", True)]
    bad = tmp_path / "inf.ssp"
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(bad, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item)
            if item.filename == "resources/Machine.ssv":
                data = data.decode().replace('value="100.0"', 'value="1e999"', 1).encode()
                assert b"1e999" in data
            zout.writestr(item, data)
    with pytest.raises(InputError, match="Machine.F the value 1e999"):
        read_ssp(bad)


def test_an_fmu_inside_an_ssp_gets_the_archive_checks(ssp_files, tmp_path):
    import io

    src = ssp_files[("nondimensional", True)]
    with zipfile.ZipFile(src) as zin:
        files = {i.filename: zin.read(i) for i in zin.infolist()}
    inner = io.BytesIO()
    with zipfile.ZipFile(io.BytesIO(files["resources/Machine.fmu"])) as zi, zipfile.ZipFile(inner, "w") as zo:
        for item in zi.infolist():
            zo.writestr(item, zi.read(item))
        zo.writestr(zipfile.ZipInfo("../../inner_evil.txt"), b"x")
    files["resources/Machine.fmu"] = inner.getvalue()
    bad = tmp_path / "dotdot.ssp"
    with zipfile.ZipFile(bad, "w") as zout:
        for name, data in files.items():
            zout.writestr(name, data)
    with pytest.raises(InputError, match=r"component Machine: its FMU Machine.fmu holds an entry with an unsafe path"):
        read_ssp(bad, tmp_path / "unpacked")
    assert not (tmp_path / "inner_evil.txt").exists() and not (tmp_path.parent / "inner_evil.txt").exists()


def test_libcosim_applies_the_transformation_and_fmpy_is_refused(tmp_path, ssp_files):
    """libcosim applies ssc:LinearTransformation (FN = 0 * FN + 0.25 at every step); FMPy's runner
    ignores it (measured: the same trajectory as without), so ``run_fmpy`` refuses such a file."""
    from pysweep.fmi.ssp.masters import run_fmpy, run_libcosim

    cut = _transformed(tmp_path, "cut", "Absorber", 0.0, 0.25, with_absorber=True)
    r = run_libcosim(cut, stop_time=1.0, step_size=0.01, variables=["Machine.FN", "Absorber.FN"])
    assert np.all(r.values["Machine.FN"][1:] == 0.25) and np.max(np.abs(r.values["Absorber.FN"])) > 1e-3
    with pytest.raises(InputError, match="Absorber.FN -> Machine.FN has a linear transformation .* FMPy"):
        run_fmpy(cut, stop_time=1.0, step_size=0.01)

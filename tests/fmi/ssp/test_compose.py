"""pysweep compose and the SSP files: what is written (checked by FMPy's SSD reader and the SSP 1.0
schemas), read back, swapped components, and each bad input's one-line error."""
import zipfile

import pytest

from pysweep.app.compose import compose
from pysweep.cli import main
from pysweep.errors import InputError
from pysweep.fmi.ssp import read_interface, read_ssp, write_ssp
from pysweep.fmi.ssp.ssd import SSD_XSD, SSV_XSD, validate_xml

STANDARD = {"HandArm.Fha -> Machine.Fha", "Absorber.FN -> Machine.FN", "Machine.xH -> HandArm.xH",
            "Machine.vH -> HandArm.vH", "Machine.xH -> Absorber.xH", "Machine.vH -> Absorber.vH"}


def _connections(system):
    return {f"{c.start} -> {c.end}" for c in system.connections}


@pytest.mark.parametrize("form", ["nondimensional", "dimensional"])
def test_the_composed_ssp_validates_and_reads_back(ssp_files, form, tmp_path):
    from fmpy.ssp.ssd import read_ssd

    path = ssp_files[(form, True)]
    with zipfile.ZipFile(path) as zf:
        names = set(zf.namelist())
        assert {"SystemStructure.ssd", "resources/Machine.fmu", "resources/HandArm.fmu", "resources/Absorber.fmu",
                "resources/Machine.ssv", "resources/HandArm.ssv", "resources/Absorber.ssv"} <= names
        assert validate_xml(zf.read("SystemStructure.ssd"), SSD_XSD) == []
        assert all(validate_xml(zf.read(n), SSV_XSD) == [] for n in names if n.endswith(".ssv"))
    ssd = read_ssd(str(path), validate=True)  # FMPy's reader, with its own schema check
    assert [e.name for e in ssd.system.elements] == ["Machine", "HandArm", "Absorber"]
    system = read_ssp(path, tmp_path)
    assert _connections(system) == STANDARD
    assert system.parameter_sets[0].name == ("Table 1 (scaled)" if form == "nondimensional" else "Table 1 (SI)")
    assert system.experiment == ((0.0, 200.0) if form == "nondimensional" else (0.0, 0.25))
    assert system.step_size == (0.01 if form == "nondimensional" else 2.5e-5)


def test_the_parameter_sets_are_table_1(ssp_files, tmp_path):
    scaled = read_ssp(ssp_files[("nondimensional", True)], tmp_path / "a").parameters
    assert {k: scaled[k] for k in ("Machine.zeta1", "Machine.F", "Machine.Omega", "HandArm.alpha2", "Absorber.krnl2",
                                   "Absorber.alpha", "Machine.Fext")} == {
        "Machine.zeta1": 0.034, "Machine.F": 100.0, "Machine.Omega": 1.6903, "HandArm.alpha2": 1.12,
        "Absorber.krnl2": 1.9e-8, "Absorber.alpha": 17.15, "Machine.Fext": 0.0}
    si = read_ssp(ssp_files[("dimensional", True)], tmp_path / "b").parameters
    assert {k: si[k] for k in ("Machine.mH", "Machine.kH", "HandArm.ks", "Absorber.mN", "Absorber.b", "Absorber.kN",
                               "Machine.Fref")} == {
        "Machine.mH": 1.7, "Machine.kH": 3e8, "HandArm.ks": 62804.0, "Absorber.mN": 0.034, "Absorber.b": 0.068,
        "Absorber.kN": 2.5e6, "Machine.Fref": 300.0}
    # fixed by the scaling: not in the set, not settable
    assert not {"Machine.mH", "Machine.kHL", "Machine.omegaRef", "Absorber.b"} & set(scaled)


def test_without_absorber_the_machine_force_from_it_is_zero(ssp_files, tmp_path):
    system = read_ssp(ssp_files[("nondimensional", False)], tmp_path)
    assert [c.name for c in system.components] == ["Machine", "HandArm"]
    assert _connections(system) == {"HandArm.Fha -> Machine.Fha", "Machine.xH -> HandArm.xH", "Machine.vH -> HandArm.vH"}
    assert system.parameters["Machine.FN"] == 0.0 and system.name == "HIM-HAS"


def test_overrides_by_component_name_or_unambiguous_name(tmp_path):
    system = compose(parameters={"F": 300, "Absorber.krnl2": 2.7e-8})
    assert system.parameters["Machine.F"] == 300.0 and system.parameters["Absorber.krnl2"] == 2.7e-8
    back = read_ssp(write_ssp(system, tmp_path / "s.ssp"), tmp_path / "x")
    assert back.parameters == system.parameters


def test_a_foreign_absorber_and_hand_arm_are_wired_by_port_name(foreign_fmus, tmp_path):
    system = compose(absorber=foreign_fmus["TunedMassDamper"], hand_arm=foreign_fmus["LinearHandArm"],
                     parameters={"Absorber.k": 0.05})
    assert _connections(system) == STANDARD
    assert system.parameters["Absorber.k"] == 0.05 and system.parameters["HandArm.m"] == pytest.approx(1 / 1.12)
    assert "PythonFMU" in system.component("Absorber").description
    back = read_ssp(write_ssp(system, tmp_path / "s.ssp"), tmp_path / "x")
    assert back.component("Absorber").interface.model_name == "TunedMassDamper"


def test_the_component_fmus_declare_their_feedthrough(ssp_files, tmp_path):
    """ModelStructure: outputs that are states do not depend on inputs; Fha, FN and aH do."""
    system = read_ssp(ssp_files[("nondimensional", True)], tmp_path)
    ft = {c.name: c.interface.feedthrough for c in system.components}
    assert ft["Machine"]["xH"] == () and ft["Machine"]["vH"] == ()
    assert set(ft["Machine"]["aH"]) == {"Fha", "FN", "Fext"}
    assert set(ft["HandArm"]["Fha"]) == {"xH", "vH"} and ft["HandArm"]["xa"] == ()
    assert set(ft["HandArm"]["aa"]) == {"xH", "vH"}
    assert set(ft["Absorber"]["FN"]) == {"xH", "vH"} and ft["Absorber"]["vN"] == ()


# ------------------------------------------------------------------------------------------------
# bad input: one line, exit 2, nothing written

def _cli_error(capsys, argv, tmp_path):
    out = tmp_path / "bad.ssp"
    rc = main(["compose", *argv, "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and not out.exists(), err
    assert len(err.splitlines()) == 1 and err.startswith("pysweep compose: error: "), err
    return err


def test_missing_fmu(capsys, tmp_path):
    err = _cli_error(capsys, ["--absorber", str(tmp_path / "nowhere.fmu")], tmp_path)
    assert "nowhere.fmu' does not exist" in err


def test_unit_mismatched_ports(capsys, tmp_path):
    from pysweep.app.compose import component_fmu

    err = _cli_error(capsys, ["--absorber", str(component_fmu("Absorber", "dimensional"))], tmp_path)
    assert "Machine.FN joins unit 'N' to unit '1'" in err and "same unit" in err


def test_unconnected_input_and_its_fix(capsys, foreign_fmus, tmp_path):
    err = _cli_error(capsys, ["--absorber", str(foreign_fmus["ActiveMassDamper"])], tmp_path)
    assert "the input Absorber.u is connected to nothing" in err and "--set Absorber.u=VALUE" in err
    assert main(["compose", "--absorber", str(foreign_fmus["ActiveMassDamper"]), "--set", "Absorber.u=0",
                 "--out", str(tmp_path / "ok.ssp")]) == 0
    capsys.readouterr()


def test_ambiguous_parameter_name(capsys, foreign_fmus, tmp_path):
    err = _cli_error(capsys, ["--absorber", str(foreign_fmus["TunedMassDamper"]), "--hand-arm",
                              str(foreign_fmus["LinearHandArm"]), "--set", "k=0.1"], tmp_path)
    assert "the name k is ambiguous: HandArm.k, Absorber.k" in err and "COMPONENT.NAME" in err


def test_algebraic_loop(capsys, foreign_fmus, tmp_path):
    err = _cli_error(capsys, ["--absorber", str(foreign_fmus["RigidMass"])], tmp_path)
    assert "algebraic loop: " in err and "Machine.aH" in err and "Absorber.FN" in err


@pytest.mark.parametrize("argv, message", [
    (["--set", "xH=1"], "xH is not settable: Machine.xH is an output; HandArm.xH is an input connected to Machine.xH"),
    (["--set", "Machine.mH=2"], "Machine.mH is a calculatedParameter, not settable"),
    (["--set", "zeta9=1"], "unknown parameter name 'zeta9'"),
    (["--absorber", "x.fmu", "--no-absorber"], "not allowed with argument"),
])
def test_other_bad_settings(capsys, tmp_path, argv, message):
    assert message in _cli_error(capsys, argv, tmp_path)


def test_a_component_without_its_role_ports(capsys, tmp_path):
    from pysweep.toolchain import build_fmu

    err = _cli_error(capsys, ["--absorber", str(build_fmu("duffing").path)], tmp_path)
    assert "has no input xH (its inputs: u)" in err


def test_an_fmi3_component_runs_in_pysweep_only_with_the_reason(tmp_path, caplog):
    """An FMI 3.0 (or Model-Exchange-only) component makes an SSP that pysweep's composition runs;
    FMPy's and libcosim's runners refuse it, saying why."""
    from pysweep.app.compose import component_fmu
    from pysweep.fmi.ssp.masters import run_fmpy, run_libcosim

    path = write_ssp(compose(absorber=component_fmu("Absorber", fmi_version=3)), tmp_path / "fmi3.ssp")
    assert "not in FMPy's or libcosim's SSP runners" in caplog.text
    for run in (run_fmpy, run_libcosim):
        with pytest.raises(InputError, match="SSP components are FMI 2.0 here"):
            run(path, stop_time=1.0, step_size=0.1, variables=["Machine.xH"])


def test_an_ssp_with_a_missing_fmu_is_reported(ssp_files, tmp_path):
    from pysweep.fmi.ssp import check_system

    broken = tmp_path / "broken.ssp"
    with zipfile.ZipFile(ssp_files[("nondimensional", True)]) as src, zipfile.ZipFile(broken, "w") as dst:
        for item in src.infolist():
            if item.filename != "resources/Absorber.fmu":
                dst.writestr(item, src.read(item))
    system = read_ssp(broken, tmp_path / "x")
    with pytest.raises(InputError, match="component Absorber: its FMU resources/Absorber.fmu is missing"):
        check_system(system)


def test_a_hostile_member_name_is_refused(tmp_path):
    evil = tmp_path / "evil.ssp"
    with zipfile.ZipFile(evil, "w") as zf:
        zf.writestr("SystemStructure.ssd", "<x/>")
        zf.writestr("../outside.txt", "x")
    with pytest.raises(InputError, match="refusing the member '../outside.txt'"):
        read_ssp(evil, tmp_path / "x")
    assert not (tmp_path / "outside.txt").exists()


def test_interface_of_a_foreign_fmu_without_dependencies_is_conservative(foreign_fmus):
    itf = read_interface(foreign_fmus["TunedMassDamper"])
    assert itf.feedthrough["FN"] == ("xH", "vH") and itf.feedthrough["x"] == ("xH", "vH")
    assert [p.name for p in itf.inputs] == ["xH", "vH"] and itf.ports["m"].unit is None


def test_a_parameter_set_naming_an_unknown_variable_is_reported(tmp_path):
    from dataclasses import replace

    from pysweep.fmi.ssp import ParameterSet, check_system

    system = compose()
    values = {c: dict(v) for c, v in system.parameter_sets[0].values.items()}
    values["Absorber"]["kappa"] = 1.0
    with pytest.raises(InputError, match="gives Absorber.kappa a value, but Absorber has no parameter or input kappa"):
        check_system(replace(system, parameter_sets=(ParameterSet("x", values),)))

"""``--ssp FILE`` on the command line: every time-domain command, frf/stability and exposure run
on the composed system; a foreign absorber goes from ``pysweep compose`` through ``chart`` and
``exposure``; each broken SSP is refused in one line (exit 2) before anything is computed."""
import json
import zipfile
from dataclasses import replace

import numpy as np
import pytest

from pysweep.app.compose import compose as _compose
from pysweep.cli import main
from pysweep.fmi.ssp import write_ssp

TIME_DOMAIN = ("simulate", "bifurcation", "jumps", "lyapunov", "phase", "chart", "study")


@pytest.fixture(scope="module")
def tmd_fmu(tmp_path_factory):
    from tests.fmi.ssp.casadi_absorber import tmd_me_fmu

    return tmd_me_fmu(tmp_path_factory.mktemp("tmd"))


def compose(**kw):
    """``pysweep.fmi.ssp.compose`` without its warnings (no units on foreign ports): a handler an
    earlier ``main`` call left on the logger would write them to a closed capture stream."""
    import logging

    log = logging.getLogger("pysweep.fmi.ssp.compose")
    level, log.level = log.level, logging.ERROR
    try:
        return _compose(**kw)
    finally:
        log.setLevel(level)


def _run(capsys, argv):
    rc = main(argv)
    out, err = capsys.readouterr()
    return rc, out, err


def _refused(capsys, argv, tmp_path):
    rc, out, err = _run(capsys, [*argv, "--out", str(tmp_path / "never.nc")])
    err = err.strip()
    assert rc == 2 and not out and not (tmp_path / "never.nc").exists(), err
    assert len(err.splitlines()) == 1 and err.startswith(f"pysweep {argv[0]}: error: "), err
    return err


def test_every_time_domain_command_and_the_hbm_take_ssp():
    from pysweep.cli import make_parser

    parser = make_parser()
    for command in (*TIME_DOMAIN, "frf", "stability", "exposure"):
        assert "--ssp" in {s for a in parser.commands[command]._actions for s in a.option_strings}, command


# ------------------------------------------------------------------------------ bad SSPs
def _without(ssp, member, tmp_path):
    broken = tmp_path / "broken.ssp"
    with zipfile.ZipFile(ssp) as src, zipfile.ZipFile(broken, "w") as dst:
        for item in src.infolist():
            if item.filename != member:
                dst.writestr(item, src.read(item))
    return broken


def test_an_ssp_with_a_missing_fmu(ssp_files, capsys, tmp_path):
    broken = _without(ssp_files[("nondimensional", True)], "resources/Absorber.fmu", tmp_path)
    err = _refused(capsys, ["simulate", "--ssp", str(broken)], tmp_path)
    assert "component Absorber: its FMU resources/Absorber.fmu is missing" in err


def test_unit_mismatched_ports(capsys, tmp_path):
    from pysweep.app.compose import component_fmu
    from pysweep.fmi.ssp import read_interface

    system = compose()
    si = read_interface(component_fmu("Absorber", "dimensional"))
    comps = tuple(replace(c, interface=si) if c.name == "Absorber" else c for c in system.components)
    path = write_ssp(replace(system, components=comps, parameter_sets=()), tmp_path / "units.ssp")
    err = _refused(capsys, ["bifurcation", "--ssp", str(path)], tmp_path)
    assert "joins unit" in err and "connected ports have the same unit" in err


def test_an_algebraic_loop(foreign_fmus, capsys, tmp_path):
    from pysweep.fmi.ssp import read_interface
    from pysweep.fmi.ssp.compose import wire_by_name

    system = compose()
    rigid = read_interface(foreign_fmus["RigidMass"])  # takes the machine's acceleration aH, returns FN
    comps = tuple(replace(c, interface=rigid) if c.name == "Absorber" else c for c in system.components)
    values = {c: v for c, v in system.parameter_sets[0].values.items() if c != "Absorber"}
    path = write_ssp(replace(system, components=comps, connections=tuple(wire_by_name(list(comps))),
                             parameter_sets=(replace(system.parameter_sets[0], values=values),)), tmp_path / "loop.ssp")
    err = _refused(capsys, ["lyapunov", "--ssp", str(path)], tmp_path)
    assert "algebraic loop: " in err and "Machine.aH" in err


def test_an_unconnected_input(ssp_files, capsys, tmp_path):
    system = compose()
    path = write_ssp(replace(system, connections=tuple(c for c in system.connections if c.end != "Machine.FN")),
                     tmp_path / "open.ssp")
    err = _refused(capsys, ["phase", "--ssp", str(path)], tmp_path)
    assert "the input Machine.FN is connected to nothing" in err


def test_an_ambiguous_parameter_name(foreign_fmus, capsys, tmp_path):
    path = write_ssp(compose(absorber=foreign_fmus["TunedMassDamper"], hand_arm=foreign_fmus["LinearHandArm"]),
                     tmp_path / "two.ssp")
    err = _refused(capsys, ["simulate", "--ssp", str(path), "--set", "k=0.1"], tmp_path)
    assert "the name k is ambiguous: HandArm.k, Absorber.k" in err and "COMPONENT.NAME" in err


@pytest.mark.parametrize("argv, message", [
    (["simulate", "--ssp", "nowhere.ssp"], "--ssp 'nowhere.ssp' does not exist"),
    (["frf", "--ssp", "nowhere.ssp"], "--ssp 'nowhere.ssp' does not exist"),
    (["exposure", "--ssp", "nowhere.ssp"], "--ssp 'nowhere.ssp' does not exist"),
])
def test_a_missing_ssp(capsys, tmp_path, argv, message):
    assert message in _refused(capsys, argv, tmp_path)


def test_ssp_and_fmu_together(ssp_files, fmus, capsys, tmp_path):
    err = _refused(capsys, ["simulate", "--ssp", str(ssp_files[("nondimensional", True)]), "--fmu",
                            str(fmus["nondimensional"])], tmp_path)
    assert "--ssp and --fmu both name the system" in err


# ------------------------------------------------------------------------------ runs
def test_simulate_drives_the_open_input_as_the_monolithic_fmu(ssp_files, fmus, capsys, tmp_path):
    """--input Fext=... on the composed system (the machine's open input) and on the monolithic FMU
    through Model Exchange: the same samples."""
    common = ["--set", "F=0", "--input", "Fext=100*1.6903^2*sin(1.6903*t)", "--stop-time", "30", "--json",
              "--interface", "model-exchange"]
    runs = {}
    for name, model in (("ssp", ["--ssp", str(ssp_files[("nondimensional", True)])]),
                        ("fmu", ["--fmu", str(fmus["nondimensional"])])):
        out = tmp_path / f"{name}.csv"
        rc, text, _ = _run(capsys, ["simulate", *model, *common, "--out", str(out)])
        assert rc == 0 and json.loads(text)["interface"] == "model-exchange"
        runs[name] = np.loadtxt(out, delimiter=",", skiprows=1)
    a, b = runs["ssp"], runs["fmu"]
    assert a.shape == b.shape and np.max(np.abs(a - b)) <= 1e-9 * np.max(np.abs(b))


@pytest.mark.parametrize("command, extra", [
    ("bifurcation", ["--F", "0:200:5", "--n-transient", "30", "--n-periods", "10"]),
    ("jumps", ["--F", "0:200:5", "--n-transient", "30", "--n-periods", "10"]),
    ("phase", ["--F", "150", "--n-transient", "30", "--n-periods", "20"]),
])
def test_time_domain_commands_run_on_an_ssp(ssp_files, capsys, tmp_path, command, extra):
    out = tmp_path / f"{command}.nc"
    rc, text, err = _run(capsys, [command, "--ssp", str(ssp_files[("nondimensional", True)]), *extra, "--out",
                                  str(out), "--json"])
    assert rc == 0, err
    import xarray as xr

    with xr.open_dataset(out) as ds:
        assert ds.attrs["model_name"] == "HIM-HAS-NVAI" and ds.attrs["fmu_name"].endswith(".ssp")
        settings = json.loads(ds.attrs["settings"]) if "settings" in ds.attrs else {}
        if settings:
            assert settings.get("interface") == "model-exchange"


def test_stability_on_an_ssp_equals_the_monolithic_fmu(ssp_files, fmus, capsys, tmp_path):
    summaries = {}
    for name, model in (("ssp", ["--ssp", str(ssp_files[("nondimensional", True)])]),
                        ("fmu", ["--fmu", str(fmus["nondimensional"])])):
        rc, text, err = _run(capsys, ["stability", *model, "--F", "0:500:11", "--Omega", "1.5:1.9:5", "--json",
                                      "--out", str(tmp_path / f"{name}.nc")])
        assert rc == 0, err
        summaries[name] = json.loads(text)
    a, b = summaries["ssp"], summaries["fmu"]
    assert a["no_stable_fraction"] == b["no_stable_fraction"] and a["boundary_min_F"] == pytest.approx(
        b["boundary_min_F"], rel=1e-6)


def test_a_foreign_me_absorber_through_compose_chart_and_exposure(tmd_fmu, capsys, tmp_path):
    """Another tool's absorber (CasADi, FMI 3.0 Model Exchange) composed on the command line, then a
    Lyapunov chart and the exposure at the handle; the exposure's HBM and time-domain methods agree."""
    ssp = tmp_path / "tmd.ssp"
    rc, _, err = _run(capsys, ["compose", "--absorber", str(tmd_fmu), "--out", str(ssp)])
    assert rc == 0 and "not in FMPy's or libcosim's SSP runners" in err
    rc, text, err = _run(capsys, ["chart", "--ssp", str(ssp), "--Omega", "1.5:1.9:2", "--F", "0:300:3",
                                  "--n-lyapunov", "200", "--out", str(tmp_path / "chart"), "--json"])
    assert rc == 0, err
    chart = json.loads(text)
    assert chart["success"] and chart["lyapunov_methods"]["floquet"] + chart["lyapunov_methods"]["twin"] == 12
    import xarray as xr

    with xr.open_zarr(chart["store"]) as ds:
        assert ds.attrs["model_name"] == "HIM-HAS-NVAI" and json.loads(ds.attrs["settings"])["states"] == [
            "xH", "vH", "xa", "va", "x", "v"]
    a_hw = {}
    for method in ("hbm", "time-domain"):
        rc, text, err = _run(capsys, ["exposure", "--ssp", str(ssp), "--set", "F=100", "--set", "Omega=1.6903",
                                      "--method", method, "--json", "--out", str(tmp_path / f"exposure-{method}.nc")])
        assert rc == 0, err
        summary = json.loads(text)
        a_hw[method] = summary["absorber"]["a_hw"]
        assert summary["absorber"]["method"] == method and summary["no-absorber"]["success"]
    assert a_hw["hbm"] == pytest.approx(a_hw["time-domain"], rel=0.01)  # within the record's uncertainty
    assert summary["ratio_with_without"] != 1.0


def test_study_runs_on_an_ssp(ssp_files, capsys, tmp_path):
    rc, text, err = _run(capsys, ["study", "--ssp", str(ssp_files[("nondimensional", True)]), "--vary",
                                  "krnl2=1.9e-8,2.7e-8", "--Omega", "1.6:1.7:2", "--F", "100:200:2", "--n-transient", "50",
                                  "--n-lyapunov", "50", "--n-periods", "10", "--bifurcation-Omega", "1.65",
                                  "--bifurcation-F", "0:200:3", "--out", str(tmp_path / "study"), "--json"])
    assert rc == 0, err
    assert json.loads(text)["success"]


def test_simulate_on_the_co_simulation_master(ssp_files, capsys, tmp_path):
    """--interface co-simulation: the master with the SSP's macro step (0.01) and order-1 extrapolation;
    an open input is driven the same way."""
    out = tmp_path / "cs.csv"
    rc, text, err = _run(capsys, ["simulate", "--ssp", str(ssp_files[("nondimensional", True)]), "--interface",
                                  "co-simulation", "--input", "Fext=10*sin(t)", "--stop-time", "20", "--json",
                                  "--out", str(out)])
    assert rc == 0, err
    assert json.loads(text)["interface"] == "co-simulation" and np.loadtxt(out, delimiter=",", skiprows=1).shape[0] > 100

"""The FMU as an exchange artefact: ports, units, DefaultExperiment, ModelStructure, documentation.

Oracles: an independent SciPy right-hand side of the dimensional model (written here from the
equations in modelica/NVAI/MODEL.md, not from the compiled code), finite differences of the FMU's
own outputs for the dependency lists, and the numbers declared in the .mo files.
"""
import ctypes
import math
import xml.etree.ElementTree as ET
import zipfile

import fmpy
import numpy as np
import pytest
from fmpy import read_model_description
from scipy.integrate import solve_ivp

from pysweep.toolchain.annotations import base_unit, model_sources, read_experiment
from pysweep.toolchain.builder import MODELS
from pysweep.toolchain.resources import MODELICA_DIR

TABLE1 = dict(mH=1.7, ms=0.049, ma=1.55, kHL=3e5, kH=3e8, cH=50, ks=62804, cs=192.9, ka=4279, ca=76,
              kNL=13280, kN=2.5e6, cN=9.3, Fref=300, omegaRef=164.0, omega=700.05)
OUTPUTS = ("xH", "vH", "xa", "va", "xN", "vN", "aH", "aa", "aN", "Fha")


def _rhs(t, y, fext, p=TABLE1):
    xH, vH, xa, va, xN, vN = y
    m2 = 0.06 * p["mH"]
    aH = (-p["cH"] * vH - p["kHL"] * xH - p["kH"] * xH**3 - p["cs"] * (vH - va) - p["ks"] * (xH - xa)
          - p["cN"] * (vH - vN) - p["kNL"] * (xH - xN) - p["kN"] * (xH - xN) ** 3
          + p["Fref"] * (p["omega"] / p["omegaRef"]) ** 2 * np.sin(p["omega"] * t) + fext) / (p["mH"] + p["ms"])
    aa = (-p["ca"] * va - p["ka"] * xa - p["cs"] * (va - vH) - p["ks"] * (xa - xH)) / p["ma"]
    aN = (-p["cN"] * (vN - vH) - p["kNL"] * (xN - xH) - p["kN"] * (xN - xH) ** 3) / m2
    return np.array([vH, aH, va, aa, vN, aN])


def test_outputs_and_input_are_declared(fmus):
    md = read_model_description(str(fmus["dimensional"]))
    by = {v.name: v for v in md.modelVariables}
    assert [v.name for v in md.modelVariables if v.causality == "output"] == list(OUTPUTS)
    assert by["Fext"].causality == "input" and float(by["Fext"].start) == 0.0 and by["Fext"].unit == "N"
    assert [u.variable.name for u in md.outputs] == list(OUTPUTS)
    assert {by["aH"].unit, by["Fha"].unit, by["xH"].unit, by["xH"].displayUnit} == {"m/s2", "N", "m", "mm"}


def test_default_simulation_records_every_output(fmus):
    r = fmpy.simulate_fmu(str(fmus["dimensional"]))
    assert set(OUTPUTS) <= set(r.dtype.names)
    exp = read_experiment(MODELICA_DIR / MODELS["dimensional"][0])
    assert r["time"][-1] == pytest.approx(exp.stop_time)


def test_driving_the_input_reproduces_scipy_with_that_force(fmus):
    fext = 80.0  # N, held from t = 0: fmpy's zero-order hold and SciPy see the same force
    inp = np.array([(0.0, fext), (1.0, fext)], dtype=[("time", float), ("Fext", float)])
    r = fmpy.simulate_fmu(str(fmus["dimensional"]), input=inp, stop_time=0.04, output_interval=2e-4,
                          relative_tolerance=1e-11)
    ref = solve_ivp(_rhs, (0, 0.04), np.zeros(6), args=(fext,), method="DOP853", rtol=1e-12, atol=1e-16,
                    dense_output=True)
    y = ref.sol(r["time"])
    for i, name in enumerate(OUTPUTS[:6]):
        scale = np.max(np.abs(y[i]))
        assert np.max(np.abs(r[name] - y[i])) < 1e-7 * scale, name
    acc = np.array([_rhs(t, y[:, k], fext) for k, t in enumerate(r["time"])]).T
    for i, name in ((1, "aH"), (3, "aa"), (5, "aN")):
        assert np.max(np.abs(r[name] - acc[i])) < 1e-7 * np.max(np.abs(acc[i])), name
    fha = TABLE1["cs"] * (y[1] - y[3]) + TABLE1["ks"] * (y[0] - y[2])
    assert np.max(np.abs(r["Fha"] - fha)) < 1e-7 * np.max(np.abs(fha))
    # and the force matters: without it the machine's mean displacement differs by about F/k
    r0 = fmpy.simulate_fmu(str(fmus["dimensional"]), stop_time=0.04, output_interval=2e-4, relative_tolerance=1e-11)
    assert abs(np.mean(r["xH"] - r0["xH"])) > 0.1 * fext / (TABLE1["kHL"] + TABLE1["ka"])


def _dependencies_by_fd(fmu, name, knowns):
    """Which knowns change the unknown `name` (central differences through fmi2GetReal)."""
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    from fmpy import extract
    from fmpy.fmi2 import FMU2Model

    d = extract(str(fmu))
    m = FMU2Model(guid=md.guid, unzipDirectory=d, modelIdentifier=md.modelExchange.modelIdentifier, instanceName="fd")
    m.instantiate()
    m.setupExperiment(startTime=0.3)
    m.enterInitializationMode()
    m.exitInitializationMode()
    rng = np.random.default_rng(1)
    base = {k: float(rng.uniform(0.2, 0.9)) for k in knowns}
    m.enterContinuousTimeMode()
    x = np.array([base.get(s, 0.0) for s in ("xH", "vH", "xa", "va", "xN", "vN")])
    dep = set()
    for k in knowns:
        vals = []
        for sign in (1, -1):
            xx = x.copy()
            if k == "Fext":
                m.setReal([vr["Fext"]], [sign * 1e-3])
            else:
                i = ("xH", "vH", "xa", "va", "xN", "vN").index(k)
                xx[i] += sign * 1e-4
            m.setContinuousStates((ctypes.c_double * len(xx))(*xx), len(xx))
            vals.append(m.getReal([vr[name]])[0])
            m.setReal([vr["Fext"]], [0.0])
        if vals[0] != vals[1]:
            dep.add(k)
    m.terminate()
    m.freeInstance()
    return dep


@pytest.mark.parametrize("unknown", ["der(vH)", "der(va)", "der(vN)", "aH", "aa", "Fha"])
def test_model_structure_dependencies_match_finite_differences(fmus, unknown):
    fmu = fmus["nondimensional"]
    md = read_model_description(str(fmu))
    knowns = ["xH", "vH", "xa", "va", "xN", "vN", "Fext"]
    declared = next(u for u in (*md.outputs, *md.derivatives) if u.variable.name == unknown)
    assert {v.name for v in declared.dependencies} == _dependencies_by_fd(fmu, unknown, knowns)


def test_nondimensional_fmu_is_unit_1_and_exposes_the_scales(fmus):
    md = read_model_description(str(fmus["nondimensional"]))
    by = {v.name: v for v in md.modelVariables}
    scales = {"x0", "omega1", "m1SI", "kHLSI", "g"}
    for v in md.modelVariables:
        if v.name not in scales and not v.name.startswith("der("):
            assert v.unit == "1", v.name
    assert by["x0"].causality == by["omega1"].causality == "calculatedParameter"
    assert (by["x0"].unit, by["omega1"].unit) == ("m", "rad/s")
    # their values (Table 1: omega1 = sqrt(kHL/m1) = 414.16 rad/s, x0 = g/omega1^2 = 5.72e-5 m)
    from fmpy.fmi2 import FMU2Slave

    s = FMU2Slave(guid=md.guid, unzipDirectory=fmpy.extract(str(fmus["nondimensional"])),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="scales")
    s.instantiate()
    s.setupExperiment()
    s.enterInitializationMode()
    s.exitInitializationMode()
    x0, w1 = s.getReal([by["x0"].valueReference, by["omega1"].valueReference])
    s.terminate()
    s.freeInstance()
    assert w1 == pytest.approx(math.sqrt(3e5 / 1.749), rel=1e-12) and w1 == pytest.approx(414.16, abs=0.01)
    assert x0 == pytest.approx(9.81 / w1**2, rel=1e-12) and x0 == pytest.approx(5.72e-5, rel=2e-3)


def test_every_unit_has_its_base_unit(fmus):
    for name, fmu in fmus.items():
        xml = ET.fromstring(zipfile.ZipFile(fmu).read("modelDescription.xml"))
        units = {u.get("name"): u for u in xml.iter("Unit")}
        used = {r.get("unit") for r in xml.iter("Real") if r.get("unit")}
        assert used <= set(units), name
        for uname, u in units.items():
            b = u.find("BaseUnit")
            assert b is not None, (name, uname)
            exps, _ = base_unit(uname)
            assert {k: int(v) for k, v in b.attrib.items() if k != "factor"} == exps


def test_base_unit_reader():
    assert base_unit("N.s/m") == ({"kg": 1, "s": -1}, 1.0)
    assert base_unit("N/m3") == ({"kg": 1, "m": -2, "s": -2}, 1.0)
    assert base_unit("1") == ({}, 1.0)
    assert base_unit("mm")[1] == pytest.approx(1e-3)
    from pysweep.errors import ModelicaError

    with pytest.raises(ModelicaError, match="unknown symbol"):
        base_unit("furlong/s")


def test_default_experiment_is_the_annotation_and_the_fmu_default_tolerance(fmus):
    for name, fmu in fmus.items():
        exp = read_experiment(MODELICA_DIR / MODELS[name][0])
        de = read_model_description(str(fmu)).defaultExperiment
        assert (float(de.startTime), float(de.stopTime), float(de.tolerance)) == (
            exp.start_time, exp.stop_time, exp.tolerance), name
        assert (de.stepSize and float(de.stepSize)) == exp.step_size
    # the FMU's own default (no tolerance passed) is the declared one: same numbers as passing it
    fmu = str(fmus["nondimensional"])
    tol = float(read_model_description(fmu).defaultExperiment.tolerance)
    a = fmpy.simulate_fmu(fmu, stop_time=20)
    b = fmpy.simulate_fmu(fmu, stop_time=20, relative_tolerance=tol)
    c = fmpy.simulate_fmu(fmu, stop_time=20, relative_tolerance=100 * tol)
    assert np.array_equal(a["xa"], b["xa"]) and not np.array_equal(a["xa"], c["xa"])


def test_documentation_index_and_only_the_models_own_sources(fmus):
    names = zipfile.ZipFile(fmus["nondimensional"]).namelist()
    html = zipfile.ZipFile(fmus["nondimensional"]).read("documentation/index.html").decode()
    assert "x0 = g/omega1^2" in html and "<td><code>Fext</code></td><td>input</td>" in html
    mo = sorted(n for n in names if n.endswith(".mo"))
    assert mo == ["documentation/modelica/HIMHASNVAI.mo", "documentation/modelica/HIMHASNVAINondimensional.mo",
                  "documentation/modelica/package.mo"]
    assert [p.name for p in model_sources(MODELICA_DIR / "Oracles/Duffing.mo")] == ["Duffing.mo", "package.mo"]


def test_input_is_settable_in_continuous_time_mode_but_outputs_are_not_settable(fmus):
    fmu = str(fmus["dimensional"])
    md = read_model_description(fmu)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import FMU2Model

    m = FMU2Model(guid=md.guid, unzipDirectory=fmpy.extract(fmu), modelIdentifier=md.modelExchange.modelIdentifier,
                  instanceName="io")
    m.instantiate()
    m.setupExperiment()
    m.enterInitializationMode()
    m.exitInitializationMode()
    m.enterContinuousTimeMode()
    a0 = m.getReal([vr["aH"]])[0]
    m.setReal([vr["Fext"]], [1.749])  # 1.749 N on m1 = 1.749 kg: +1 m/s2
    assert m.getReal([vr["aH"]])[0] - a0 == pytest.approx(1.0, rel=1e-12)
    with pytest.raises(FMICallException):
        m.setReal([vr["aH"]], [0.0])


def test_fmutool_check_is_clean_for_every_shipped_model(fmus):
    import shutil
    import subprocess
    import sys
    from pathlib import Path

    fmutool = shutil.which("fmutool") or str(Path(sys.executable).parent / "fmutool")
    if not Path(fmutool).exists():
        pytest.skip("fmutool (fmu-manipulation-toolbox, a test extra) is not installed")
    for name, fmu in fmus.items():
        out = subprocess.run([fmutool, "-input", str(fmu), "-check"], capture_output=True, text=True)
        text = out.stdout + out.stderr
        assert "No semantic error against the FMI-2 standard" in text and "ERROR" not in text, (name, text)

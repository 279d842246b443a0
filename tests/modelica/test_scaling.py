"""issue 27: the scaled FMUs cannot be set into an inconsistent state. mH, ms, kHL, b and omegaRef
are fixed by the scaling (final in Modelica: calculated parameters of the FMU, refused by it and
by pysweep); the scales m1SI, kHLSI, g are free and omega1, x0 follow them (MODEL.md)."""
import math
import xml.etree.ElementTree as ET
import zipfile

import numpy as np
import pytest

from pysweep import simulate
from pysweep.errors import UnknownNameError
from pysweep.toolchain import MODELICA_DIR, build_fmu

FIXED = {"nondimensional": ("mH", "ms", "kHL", "b", "omegaRef"), "no-absorber": ("mH", "ms", "kHL", "omegaRef"),
         "NVAI.Components.MachineNondimensional": ("mH", "ms", "kHL", "omegaRef"),
         "NVAI.Components.AbsorberNondimensional": ("b",)}


def _fmu(name):
    return build_fmu(name, mo_path=MODELICA_DIR if name.startswith("NVAI.Components") else None).path


def _variables(path):
    with zipfile.ZipFile(path) as zf:
        root = ET.fromstring(zf.read("modelDescription.xml"))
    return {v.get("name"): v for v in root.iter("ScalarVariable")}


@pytest.mark.parametrize("name", list(FIXED))
def test_scaling_parameters_are_calculated_not_settable(name):
    path = _fmu(name)
    variables = _variables(path)
    for p in FIXED[name]:
        assert variables[p].get("causality") == "calculatedParameter", p
        with pytest.raises(UnknownNameError, match=f"unknown parameter name '{p}'"):
            simulate(path, stop_time=1.0, parameters={p: 2.0})


def test_the_fmu_itself_refuses_to_set_them(tmp_path):
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    path = _fmu("nondimensional")
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path), str(tmp_path / "u")),
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="s")
    slave.instantiate()
    try:
        for name in FIXED["nondimensional"]:
            with pytest.raises(Exception, match="fmi2SetReal"):
                slave.setReal([vr[name]], [2.0])
            slave.reset()  # a refused call puts the instance in the error state
        slave.setupExperiment()
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        assert slave.getReal([vr[p] for p in FIXED["nondimensional"]]) == [1.0, 0.0, 1.0, 0.0, 1.0]
    finally:
        slave.freeInstance()


def test_the_scales_are_free_and_the_physical_outputs_follow():
    path = _fmu("nondimensional")
    ref = simulate(path, stop_time=20.0, output=["xH", "omega1", "x0"], output_interval=0.5)
    m1 = 2 * 1.749
    moved = simulate(path, stop_time=20.0, parameters={"m1SI": m1, "g": 9.80665}, output=["xH", "omega1", "x0"],
                     output_interval=0.5)
    omega1 = math.sqrt(3.0e5 / m1)
    assert moved.values["omega1"][-1] == pytest.approx(omega1, rel=1e-15)
    assert moved.values["x0"][-1] == pytest.approx(9.80665 / omega1 ** 2, rel=1e-15)
    assert ref.values["omega1"][-1] == pytest.approx(math.sqrt(3.0e5 / 1.749), rel=1e-15)
    # the scales do not enter the scaled equations: the scaled motion is unchanged
    assert np.array_equal(moved.values["xH"], ref.values["xH"])


def test_model_md_says_which():
    text = (MODELICA_DIR / "NVAI" / "MODEL.md").read_text()
    assert "final" in text and "m1SI" in text
    for p in ("mH", "ms", "kHL", "b", "omegaRef"):
        assert f"`{p}`" in text

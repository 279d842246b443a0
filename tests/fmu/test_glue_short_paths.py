"""The glue's short paths (fmu/common/glue_core.c): a SetReal of inputs only and a GetReal of
outputs only, which a master makes at every right-hand side, behave as the general path does.

Oracles: the general path itself (the same quantities read or set in a call that mixes in a
state or a parameter, which takes it) and the model's equation for the input (aH of the
dimensional model moves by Fext / (mH + ms)).
"""
import ctypes
import math

import fmpy
import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Model


@pytest.fixture
def me(fmus):
    fmu = str(fmus["dimensional"])
    md = read_model_description(fmu)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    m = FMU2Model(guid=md.guid, unzipDirectory=fmpy.extract(fmu), modelIdentifier=md.modelExchange.modelIdentifier,
                  instanceName="short")
    m.instantiate()
    m.setupExperiment()
    m.enterInitializationMode()
    m.exitInitializationMode()
    m.enterContinuousTimeMode()
    x = (ctypes.c_double * 6)(1e-4, 0.02, -3e-5, 0.01, 2e-4, -0.03)  # not the start: outputs all differ
    m.setContinuousStates(x, 6)
    yield m, vr
    m.freeInstance()


def test_outputs_only_read_equals_the_general_path(me):
    m, vr = me
    outs = [vr[n] for n in ("aH", "Fha", "xH", "vN")]
    short = m.getReal(outs)
    general = m.getReal(outs + [vr["mH"]])  # a parameter in the call: the general path
    assert short == general[:-1]
    m.setReal([vr["Fext"]], [5.0])
    assert m.getReal(outs) == m.getReal(outs + [vr["mH"]])[:-1]


def test_inputs_only_set_moves_the_derivative_and_a_refused_one_changes_nothing(me):
    m, vr = me
    a0 = m.getReal([vr["aH"]])[0]
    m.setReal([vr["Fext"]], [0.0])  # the same value: nothing to invalidate
    assert m.getReal([vr["aH"]])[0] == a0
    m.setReal([vr["Fext"]], [1.749])  # 1.749 N on mH + ms = 1.749 kg: +1 m/s2
    a1 = m.getReal([vr["aH"]])[0]
    assert a1 - a0 == pytest.approx(1.0, rel=1e-12)
    with pytest.raises(FMICallException):
        m.setReal([vr["Fext"]], [math.nan])  # refused (non-finite), by the general path's check
    assert m.getReal([vr["Fext"], vr["aH"]]) == [1.749, a1]
    m.setReal([vr["Fext"]], [0.0])
    assert m.getReal([vr["aH"]])[0] == a0
    m.setReal([vr["Fext"]], [1.749])
    with pytest.raises(FMICallException):  # with a parameter not tunable in this mode: the general path
        m.setReal([vr["Fext"], vr["mH"]], [0.0, 2.0])
    assert m.getReal([vr["Fext"], vr["mH"], vr["aH"]]) == [1.749, 1.7, a1]  # nothing changed (now in error)


def test_a_refused_second_input_leaves_the_first_as_it_was():
    """The short path writes each input as it checks it: a refused one puts the earlier ones back
    (the machine component has two inputs, Fha and FN; its der(vH) moves with both)."""
    from pysweep.app.compose import compose

    fmu = str(next(c.interface.path for c in compose().components if c.name == "Machine"))
    md = read_model_description(fmu)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    m = FMU2Model(guid=md.guid, unzipDirectory=fmpy.extract(fmu), modelIdentifier=md.modelExchange.modelIdentifier,
                  instanceName="two-inputs")
    m.instantiate()
    m.setupExperiment()
    m.enterInitializationMode()
    m.exitInitializationMode()
    m.enterContinuousTimeMode()
    try:
        m.setReal([vr["Fha"], vr["FN"]], [0.5, -0.25])
        d0 = m.getReal([vr["der(vH)"]])[0]
        for values in ([7.0, math.nan], [7.0, math.inf], [math.nan, 7.0]):
            with pytest.raises(FMICallException):
                m.setReal([vr["Fha"], vr["FN"]], values)
            assert m.getReal([vr["Fha"], vr["FN"], vr["der(vH)"]]) == [0.5, -0.25, d0]
        with pytest.raises(FMICallException):  # a repeated reference, then a refusal: as it was too
            m.setReal([vr["Fha"], vr["Fha"], vr["FN"]], [1.0, 2.0, math.nan])
        assert m.getReal([vr["Fha"], vr["FN"], vr["der(vH)"]]) == [0.5, -0.25, d0]
        m.setReal([vr["FN"], vr["Fha"]], [1.0, 2.0])  # accepted in any order: the derivative moves
        assert m.getReal([vr["Fha"], vr["FN"]]) == [2.0, 1.0] and m.getReal([vr["der(vH)"]])[0] != d0
    finally:
        m.freeInstance()

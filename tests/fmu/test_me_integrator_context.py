"""A Model Exchange instance's fmi2SetTime / fmi2SetContinuousStates drop only the cached
derivatives (fmu/common/glue_core.c, me_state_changed): the Co-Simulation integrator's context,
part of every FMU state, is never used by an ME instance and stays as initialisation left it.

Identity: the serialized FMU state (every byte of the core data, the integrator context included)
at the same time and states, before and after a run of right-hand sides, and the derivatives at
that point recomputed after the run, equal the first ones bit for bit.
"""
import ctypes

import fmpy
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Model


def test_me_calls_leave_the_fmu_state_as_it_was(fmus):
    fmu = str(fmus["nondimensional"])
    md = read_model_description(fmu)
    m = FMU2Model(guid=md.guid, unzipDirectory=fmpy.extract(fmu), modelIdentifier=md.modelExchange.modelIdentifier,
                  instanceName="me-context")
    m.instantiate()
    m.setupExperiment(tolerance=1e-8)
    m.enterInitializationMode()
    m.exitInitializationMode()
    m.enterContinuousTimeMode()
    n = md.numberOfContinuousStates
    x0 = (ctypes.c_double * n)(*[1e-3 * (k + 1) for k in range(n)])
    m.setTime(0.25)
    m.setContinuousStates(x0, n)
    dx = (ctypes.c_double * n)()
    m.getDerivatives(dx, n)
    dx0 = list(dx)
    first = bytes(m.serializeFMUstate(m.getFMUstate()))
    for k in range(50):  # what an integrator does: new times and states, derivatives
        m.setTime(0.25 + 0.01 * k)
        m.setContinuousStates((ctypes.c_double * n)(*[0.01 * k - 2e-3 * j for j in range(n)]), n)
        m.getDerivatives(dx, n)
    m.setTime(0.25)
    m.setContinuousStates(x0, n)
    m.getDerivatives(dx, n)
    assert list(dx) == dx0
    assert bytes(m.serializeFMUstate(m.getFMUstate())) == first
    m.terminate()
    m.freeInstance()

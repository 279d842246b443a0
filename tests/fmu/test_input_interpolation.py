"""Co-Simulation input interpolation: the nondimensional NVAI model forced through its input Fext
(internal forcing amplitude F = 0) by a master loop in this test, with the sine F0 Omega^2
sin(Omega t) sampled at macro steps h, against the same model forced internally (F = F0) as the
reference. The coupling error must fall like h^1 with held inputs, h^2 with the first derivative
and h^3 with the first two (FMI 2.0 fmi2SetRealInputDerivatives); FMI 3.0 has no input
derivatives (its replacement is intermediate update: the importer sets the inputs inside
fmi3DoStep), and a linear or quadratic approximation set there gives the same orders."""
import re
import zipfile

import fmpy
import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave

from pysweep.toolchain import build_fmu

F0, OMEGA = 100.0, 1.6903  # a periodic (stable) response: errors do not grow exponentially
PERIOD = 2 * np.pi / OMEGA
STEPS = [PERIOD / 16, PERIOD / 32, PERIOD / 64, PERIOD / 128]
STATES = ("xH", "vH", "xa", "va", "xN", "vN")
TOLERANCE = 1e-12  # the FMU's own integration error stays far below the coupling error


def forcing(t: float, order: int) -> float:
    """The order-th time derivative of F0 Omega^2 sin(Omega t)."""
    return F0 * OMEGA ** (2 + order) * np.sin(OMEGA * t + order * np.pi / 2)


def taylor(t0: float, t: float, order: int) -> float:
    """The master's approximation of the forcing on a step from t0: its Taylor polynomial."""
    return sum(forcing(t0, k) * (t - t0) ** k / np.prod(range(1, k + 1)) for k in range(order + 1))


class Slave:
    """The NVAI FMU (FMI 2.0 or 3.0 Co-Simulation) driven by hand, as a master would."""

    def __init__(self, fmi_version: int, F: float, intermediate=None):
        fmu = build_fmu("nondimensional", fmi_version=fmi_version).path
        md = read_model_description(str(fmu))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        kw = dict(guid=md.guid, unzipDirectory=fmpy.extract(str(fmu)), instanceName="master",
                  modelIdentifier=md.coSimulation.modelIdentifier)
        self.v = fmi_version
        if fmi_version == 2:
            self.s = FMU2Slave(**kw)
            self.s.instantiate()
            self.s.setupExperiment(tolerance=TOLERANCE, startTime=0.0)
            self.s.setReal([self.vr["F"], self.vr["Omega"]], [F, OMEGA])
            self.s.enterInitializationMode()
        else:
            self.s = FMU3Slave(**kw)
            if intermediate is None:
                self.s.instantiate()
            else:
                self.s.instantiate(intermediateUpdate=intermediate, requiredIntermediateVariables=[self.vr["Fext"]])
            self.s.setFloat64([self.vr["F"], self.vr["Omega"]], [F, OMEGA])
            self.s.enterInitializationMode(tolerance=TOLERANCE, startTime=0.0)
        self.s.exitInitializationMode()

    def get(self, names):
        return np.array((self.s.getReal if self.v == 2 else self.s.getFloat64)([self.vr[n] for n in names]))

    def set(self, name, value):
        (self.s.setReal if self.v == 2 else self.s.setFloat64)([self.vr[name]], [value])

    def close(self):
        self.s.terminate()
        self.s.freeInstance()


def trajectory(s: Slave, h: float, drive=None) -> np.ndarray:
    """The states at every communication point of two forcing periods; ``drive(s, t)`` sets the
    inputs before each step."""
    out = []
    for k in range(int(round(2 * PERIOD / h))):
        if drive:
            drive(s, k * h)
        s.s.doStep(k * h, h)
        out.append(s.get(STATES))
    s.close()
    return np.array(out)


def reference(h: float) -> np.ndarray:
    return trajectory(Slave(2, F0), h)


def error(got: np.ndarray, ref: np.ndarray) -> float:
    return float(np.max(np.abs(got - ref)) / np.max(np.abs(ref)))


def order_of(errors) -> float:
    return float(np.polyfit(np.log(STEPS), np.log(errors), 1)[0])


@pytest.fixture(scope="module")
def references():
    return [reference(h) for h in STEPS]


def fmi2_drive(order: int):
    def drive(s: Slave, t: float):
        s.set("Fext", forcing(t, 0))
        for k in range(1, order + 1):
            s.s.setRealInputDerivatives([s.vr["Fext"]], [k], [forcing(t, k)])
    return drive


@pytest.mark.parametrize(("order", "expected"), [(0, 1.0), (1, 2.0), (2, 3.0)])
def test_fmi2_input_derivatives_raise_the_order_of_the_coupling(references, order, expected):
    errors = [error(trajectory(Slave(2, 0.0), h, fmi2_drive(order)), ref) for h, ref in zip(STEPS, references)]
    print(f"FMI 2.0, input derivatives up to order {order}: errors {[f'{e:.2e}' for e in errors]}, "
          f"order {order_of(errors):.2f}")
    assert order_of(errors) == pytest.approx(expected, abs=0.15)
    assert errors[-1] < 0.1 ** (order + 1)  # and they are small, not merely converging


def test_fmi3_intermediate_update_gives_the_same_orders(references):
    """The importer sets Fext in intermediate update from its Taylor polynomial of the step, at
    times inside the step only (between the communication points)."""
    for order, expected in ((0, 1.0), (1, 2.0), (2, 3.0)):
        errors, times, requested = [], [], set()
        for h, ref in zip(STEPS, references):
            box = {}

            def update(env, t, set_requested, get_allowed, finished, can_return_early, early, early_time):
                times.append((t - box["t0"]) / h)  # (an exception here would be lost in ctypes)
                requested.add(bool(set_requested))
                box["s"].set("Fext", taylor(box["t0"], t, order))

            s = Slave(3, 0.0, intermediate=update)
            box["s"] = s

            def drive(s, t, box=box):
                box["t0"] = t
                s.set("Fext", forcing(t, 0))

            errors.append(error(trajectory(s, h, drive), ref))
        print(f"FMI 3.0, intermediate update with a Taylor polynomial of order {order}: "
              f"errors {[f'{e:.2e}' for e in errors]}, order {order_of(errors):.2f}")
        assert order_of(errors) == pytest.approx(expected, abs=0.15)
        assert times and min(times) >= 0.0 and max(times) <= 1.0 + 1e-12 and requested == {True}


def test_the_derivatives_apply_to_one_step_and_travel_with_the_fmu_state():
    a = Slave(2, 0.0)
    vr = a.vr["Fext"]
    a.set("Fext", 2.0)
    a.s.setRealInputDerivatives([vr], [1], [3.0])
    state = a.s.serializeFMUstate(a.s.getFMUstate())
    a.s.doStep(0.0, 0.5)
    assert a.get(["Fext"])[0] == 2.0 + 3.0 * 0.5  # the input ends at u(t1) ...
    a.s.doStep(0.5, 0.5)
    assert a.get(["Fext"])[0] == 3.5  # ... and is held there: the derivative was used up
    x_a = a.get(STATES)
    b = Slave(2, 0.0)
    b.s.setFMUstate(b.s.deSerializeFMUstate(state))  # the derivative is part of the state
    b.s.doStep(0.0, 0.5)
    b.s.doStep(0.5, 0.5)
    assert np.array_equal(b.get(STATES), x_a)
    with pytest.raises(fmpy.fmi1.FMICallException):
        b.s.setRealInputDerivatives([vr], [3], [1.0])  # orders 1 and 2 only
    a.close()
    b.close()


def test_capabilities_are_declared():
    md2 = read_model_description(str(build_fmu("nondimensional").path))
    md3 = read_model_description(str(build_fmu("nondimensional", fmi_version=3).path))
    assert md2.coSimulation.canInterpolateInputs and md3.coSimulation.providesIntermediateUpdate
    xml = zipfile.ZipFile(build_fmu("nondimensional", fmi_version=3).path).read("modelDescription.xml").decode()
    assert re.search(r'<Float64 name="Fext"[^>]* causality="input"[^>]* intermediateUpdate="true"', xml)
    no_inputs = read_model_description(str(build_fmu("lorenz").path))  # outputs only, no input
    assert not no_inputs.coSimulation.canInterpolateInputs


def test_the_callback_is_not_used_without_registered_inputs():
    """An importer that passes a callback but registers no variable is never called back, and
    its numbers are those of held inputs."""
    fmu = build_fmu("nondimensional", fmi_version=3).path
    md = read_model_description(str(fmu))
    calls = []
    s = FMU3Slave(guid=md.guid, unzipDirectory=fmpy.extract(str(fmu)), modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName="nothing registered")
    s.instantiate(intermediateUpdate=lambda *args: calls.append(args))
    s.enterInitializationMode(tolerance=1e-8)
    s.exitInitializationMode()
    s.doStep(0.0, 1.0)
    s.terminate()
    s.freeInstance()
    assert calls == []

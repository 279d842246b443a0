"""The component models (modelica/NVAI/Components) connected are the monolithic models: their
compiled right-hand sides and outputs, wired as the SSP wires them, equal the monolithic model's
at random states, inputs and parameters. Their FMUs build for FMI 2.0 and 3.0, validate, and meet
an analytic oracle (the hand-arm system's static equilibrium) through every interface."""
import numpy as np
import pytest

from pysweep.toolchain import MODELICA_DIR, compile_model, resolve_model
from pysweep.toolchain.calculated import evaluate_calculated
from pysweep.toolchain.safe_codegen import casadi_module

FOLDER = MODELICA_DIR / "NVAI" / "Components"


def _compiled(name):
    if "." in name:
        return compile_model(FOLDER / f"{name.split('.')[-1]}.mo", name)
    return compile_model(*resolve_model(name))


class Evaluated:
    """One compiled model as a function (t, x, settable values) -> (dx, outputs by name)."""

    def __init__(self, model):
        self.model = model
        self.rhs = casadi_module(model.casadi_rhs_source, model.identifier).rhs
        self.out = casadi_module(model.casadi_out_source, model.identifier + "__out").rhs if model.outputs else None

    def __call__(self, t, x, values):
        p = evaluate_calculated(self.model, values)
        pv = np.array([p[n] for n in self.model.parameter_names])
        dx = np.array(self.rhs(t, x, np.zeros(0), pv)).ravel()
        y = {}
        if self.out is not None:
            yv = np.array(self.out(t, np.zeros(len(self.model.outputs)), np.zeros(0), np.concatenate([pv, x, dx]))).ravel()
            y = dict(zip((o.name for o in self.model.outputs), yv))
        states = dict(zip(self.model.state_names, x))
        return dx, {**{n: states[n] for n in self.model.output_states}, **y}


FORMS = {
    "nondimensional": ("nondimensional", "no-absorber", "NVAI.Components.MachineNondimensional",
                       "NVAI.Components.HandArmNondimensional", "NVAI.Components.AbsorberNondimensional"),
    "dimensional": ("dimensional", "no-absorber-dimensional", "NVAI.Components.Machine",
                    "NVAI.Components.HandArm", "NVAI.Components.Absorber"),
}


def _split(values, model):
    names = {v.name for v in model.parameters if v.settable}
    return {k: v for k, v in values.items() if k in names}


def _random_point(rng, mono, scale):
    values = {v.name: v.value * (1 + 0.3 * rng.uniform(-1, 1)) for v in mono.parameters
              if v.settable and v.kind == "parameter" and v.value}
    values["Fext"] = scale * rng.normal()
    return values, rng.normal(size=6) * scale, rng.uniform(0, 100 / scale)


@pytest.mark.parametrize("form", ["nondimensional", "dimensional"])
def test_connected_components_are_the_monolithic_model(form):
    mono_name, noabs_name, *parts = FORMS[form]
    mono, noabs = Evaluated(_compiled(mono_name)), Evaluated(_compiled(noabs_name))
    machine, hand, absorber = (Evaluated(_compiled(n)) for n in parts)
    rng = np.random.default_rng(7)
    scale = 1.0 if form == "nondimensional" else 1e-4
    worst = 0.0
    for _ in range(300):
        values, x, t = _random_point(rng, mono.model, scale)
        xH, vH, xa, va, xN, vN = x
        if form == "dimensional":  # the monolithic model binds mN = 0.02 mH, b = 0.04 mH
            values_abs = {"mN": 0.02 * values["mH"], "b": 0.04 * values["mH"]}
        else:
            values_abs = {}
        dxa, ya = hand(t, np.array([xa, va]), {**_split(values, hand.model), "xH": xH, "vH": vH})
        dxn, yn = absorber(t, np.array([xN, vN]), {**_split(values, absorber.model), **values_abs, "xH": xH, "vH": vH})
        m_in = {**_split(values, machine.model), "Fha": ya["Fha"], "FN": yn["FN"]}
        dxh, yh = machine(t, np.array([xH, vH]), m_in)
        dx_mono, y_mono = mono(t, x, values)
        composed = np.concatenate([dxh, dxa, dxn])
        assert mono.model.state_names == ["xH", "vH", "xa", "va", "xN", "vN"]
        tol = 1e-12 * (np.abs(dx_mono) + np.max(np.abs(dx_mono)) * 1e-3)
        assert np.all(np.abs(composed - dx_mono) <= tol), (composed, dx_mono)
        for name, value in (("aH", yh["aH"]), ("aa", ya["aa"]), ("aN", yn["aN"]), ("Fha", ya["Fha"])):
            assert abs(value - y_mono[name]) <= 1e-12 * max(abs(y_mono[name]), np.max(np.abs(dx_mono)) * 1e-3), name
        worst = max(worst, np.max(np.abs(composed - dx_mono) / (np.abs(dx_mono) + 1e-300)))
        # without the absorber (FN = 0): the no-absorber model
        dxh0, _ = machine(t, np.array([xH, vH]), {**m_in, "FN": 0.0})
        dx_noabs, _ = noabs(t, x[:4], _split(values, noabs.model))
        assert np.allclose(np.concatenate([dxh0, dxa]), dx_noabs, rtol=1e-12, atol=1e-12 * np.max(np.abs(dx_noabs)))
    print(f"{form}: worst relative difference of the derivatives {worst:.2e}")


def test_components_package_layout_documentation_and_units():
    import re

    order = (FOLDER / "package.order").read_text().split()
    assert sorted(order) == sorted(p.stem for p in FOLDER.glob("*.mo") if p.name != "package.mo")
    assert re.search(r"^within NVAI;\s*package Components\b", (FOLDER / "package.mo").read_text(), re.M)
    for name in order:
        text = (FOLDER / f"{name}.mo").read_text()
        assert text.startswith("within NVAI.Components;") and "Documentation(info" in text and "experiment(" in text
        model = _compiled(f"NVAI.Components.{name}")
        assert not [v.name for v in (*model.states, *model.parameters, *model.outputs) if not v.unit], name
        assert model.inputs and model.outputs and model.output_states, name


@pytest.fixture(scope="module")
def component_fmus():
    from pysweep.app.compose import component_fmu

    return {(e, form, v): component_fmu(e, form, fmi_version=v) for e in ("Machine", "HandArm", "Absorber")
            for form in ("nondimensional", "dimensional") for v in (2, 3)}


def test_component_fmus_validate(component_fmus):
    from fmpy.validation import validate_fmu

    for key, path in component_fmus.items():
        assert validate_fmu(str(path)) == [], key


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("interface", ["co-simulation", "model-exchange"])
def test_hand_arm_fmu_meets_its_static_equilibrium(component_fmus, version, interface):
    """Inputs held at xH = 1, vH = 0: xa -> ks/(ks + ka), Fha -> ka xa (analytic), for SI units."""
    from pysweep import simulate

    path = component_fmus[("HandArm", "dimensional", version)]
    r = simulate(path, stop_time=0.5, parameters={"xH": 1e-3, "vH": 0.0}, output=["xa", "Fha"],
                 output_interval=0.01, interface=interface)
    ks, ka = 62804.0, 4279.0
    xa = ks / (ks + ka) * 1e-3
    assert abs(r.values["xa"][-1] - xa) < 1e-9 * 1e-3 + 1e-6 * xa
    assert abs(r.values["Fha"][-1] - ka * xa) < 1e-5 * ka * xa


def test_feedthrough_in_the_fmi3_model_structure(component_fmus):
    """FMI 3.0 lists the same dependencies as FMI 2.0 (outputs on inputs, directly)."""
    from pysweep.fmi.ssp import read_interface

    for form in ("nondimensional", "dimensional"):
        for e in ("Machine", "HandArm", "Absorber"):
            two = read_interface(component_fmus[(e, form, 2)]).feedthrough
            three = read_interface(component_fmus[(e, form, 3)]).feedthrough
            assert {k: set(v) for k, v in two.items()} == {k: set(v) for k, v in three.items()}, (e, form)


def test_component_fmus_pass_the_second_checker(component_fmus):
    """fmu-manipulation-toolbox's checker (looser than fmpy validate, but independent of it)."""
    import os
    import shutil
    import subprocess
    from pathlib import Path

    exe = shutil.which("fmutool") or str(Path(os.sys.executable).parent / "fmutool")
    for key, path in component_fmus.items():
        if key[2] != 2:
            continue
        proc = subprocess.run([exe, "-input", str(path), "-check"], capture_output=True, text=True)
        out = proc.stdout + proc.stderr
        assert proc.returncode == 0 and "No semantic error" in out, (key, out)

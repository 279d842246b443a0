"""The library builds no default model; the command line falls back to the application's
(pysweep.app.defaults.MODEL), and with --mo FILE.mo to the class the file is named after."""
import types

import pytest

from pysweep.app.defaults import MODEL
from pysweep.errors import InputError
from pysweep.toolchain import MODELS, resolve_model


def test_resolve_model_needs_a_name_or_a_file(tmp_path):
    with pytest.raises(InputError, match="no model given") as err:
        resolve_model(None)
    assert "mo_path" in err.value.fix and all(name in err.value.fix for name in MODELS)
    mo = tmp_path / "Pendulum.mo"
    mo.write_text("model Pendulum\nend Pendulum;\n")
    assert resolve_model(None, mo) == (mo.resolve(), "Pendulum")
    assert resolve_model("duffing")[1] == MODELS["duffing"][1]


@pytest.fixture
def recorded(monkeypatch):
    """build_fmu and export_fmu replaced by recorders of the model they are asked for."""
    import pysweep.toolchain
    import pysweep.toolchain.export
    from pysweep.equations.modelfunctions import ModelFunctions

    calls = []

    def build(model=None, **kw):
        calls.append((model, kw.get("mo_path")))
        return types.SimpleNamespace(path="/nowhere.fmu", model=model, reused=True)

    def export(model, out, **kw):
        calls.append((model, kw.get("mo_path")))
        return types.SimpleNamespace(directory=out)

    def from_name(model, mo_path=None):
        calls.append((model, mo_path))

    monkeypatch.setattr(pysweep.toolchain, "build_fmu", build)
    monkeypatch.setattr(pysweep.toolchain.export, "export_fmu", export)
    monkeypatch.setattr(ModelFunctions, "from_name", staticmethod(from_name))
    return calls


def test_the_command_line_names_the_application_default(recorded, tmp_path):
    from pysweep.cli.common import fmu_path
    from pysweep.cli.export import run
    from pysweep.cli.hbm import _functions

    mo = tmp_path / "Pendulum.mo"
    mo.write_text("model Pendulum\nend Pendulum;\n")
    fmu_path(types.SimpleNamespace(model=None, mo=None, fmu=None))
    fmu_path(types.SimpleNamespace(model=None, mo=str(mo), fmu=None))
    fmu_path(types.SimpleNamespace(model="duffing", mo=None, fmu=None))
    args = dict(set=None, input=None, stop_time=None, step_size=None, out=str(tmp_path / "x"), fmi_version=2,
                interface="co-simulation", tolerance=None, cache_dir=None, budget=None, json=False)
    run(types.SimpleNamespace(model=None, mo=None, **args))
    run(types.SimpleNamespace(model=None, mo=str(mo), **args))
    for model, mo_path in ((None, None), (None, str(mo)), ("duffing", None)):  # frf / stability
        _functions(types.SimpleNamespace(model=model, mo=mo_path, fmu=None, ssp=None))
    assert recorded == [(MODEL, None), (None, str(mo)), ("duffing", None), (MODEL, None), (None, str(mo)),
                        (MODEL, None), (None, str(mo)), ("duffing", None)]

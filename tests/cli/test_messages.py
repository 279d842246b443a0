"""What a user reads: errors that point at the right place, results said in user terms, figures
that name the model and carry units, an export that holds data."""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pytest

from pysweep.cli import main


def test_an_undefined_name_is_reported_where_it_is_used(tmp_path, capsys):
    mo = tmp_path / "Undef.mo"
    mo.write_text('model Undef "uses an undefined variable c"\n'
                  '  Real x(start = 1) "position: not c";\n'
                  '  Real v(start = 0);\n'
                  '  parameter Real k = 2;\n'
                  '  /* c appears in this comment,\n'
                  '     and c again */\n'
                  'equation\n'
                  '  der(x) = v; // c in a line comment\n'
                  '  der(v) = -k * x - c * v;\n'
                  'end Undef;\n')
    assert main(["build", "--mo", str(mo), "--model", "Undef", "--cache-dir", str(tmp_path / "cache")]) == 2
    err = capsys.readouterr().err
    assert f"{mo}:9:21: unknown name 'c'" in err, err


def test_phase_says_what_the_stroboscopic_period_means():
    from pysweep.cli.timedomain import _period_text

    assert _period_text(0).startswith("not periodic") and "0" not in _period_text(0)
    assert _period_text(1).startswith("period-1 orbit") and _period_text(3).startswith("period-3 orbit")


def test_continuation_ends_in_words():
    from pysweep.hbm.continuation import continuation

    # y^3 + y = lam from (0, 0): the branch crosses lam = 1 and stops there
    def fun(y, lam):
        return y**3 + y - lam, np.diag(3 * y**2 + 1), -np.ones(1)

    br = continuation(fun, np.zeros(1), 0.0, (-1.0, 1.0), h_max=0.2)
    assert br.success and "lam" not in br.message and "end of the parameter range [-1, 1]" in br.message


def test_lyapunov_and_sweep_titles_state_the_forcing(nvai):
    from pysweep.cli.timedomain import _figure_title

    args = argparse.Namespace(title=None, set=["F=300", "krnl2=2e-08"])
    nvai.set_parameters(F=300.0)
    title = _figure_title(args, nvai, "Lyapunov spectrum: chaotic", 1.6903)
    assert "F = 300" in title and "Ω = 1.69" in title and "krnl2 = 2e-08" in title
    sweep_title = _figure_title(args, nvai, "bifurcation diagram in F", 1.6903, "F")
    assert "F = " not in sweep_title and "Ω = 1.69" in sweep_title


def test_simulate_figure_names_the_model_and_carries_units(fmus):
    from pysweep.app.simulate import simulate
    from pysweep.plots.timedomain import simulation_figure

    r = simulate(fmus["dimensional"], stop_time=0.02, parameters={"Fref": 200.0, "omega": 700.0},
                 output=["xH", "vH", "aH", "Fha"])
    fig = simulation_figure(r)
    title = fig._suptitle.get_text()
    assert title.startswith("NVAI.HIMHASNVAI: ") and "Fref = 200" in title and "omega = 700" in title
    assert ".fmu" not in title
    labels = [ax.get_ylabel() for ax in fig.axes]
    assert labels == ["xH (m)", "vH (m/s)", "aH (m/s2)", "Fha (N)"] and fig.axes[-1].get_xlabel() == "time (s)"
    nd = simulation_figure(simulate(fmus["nondimensional"], stop_time=1.0))
    assert nd.axes[0].get_ylabel() == "xH (nondimensional)" and "(default parameters)" in nd._suptitle.get_text()
    import matplotlib.pyplot as plt

    plt.close("all")


def test_a_parameter_set_to_its_default_is_not_called_changed(fmus):
    from pysweep.app.simulate import simulate
    from pysweep.metadata import parameter_defaults
    from pysweep.plots.timedomain import simulation_title

    default_F = parameter_defaults(fmus["nondimensional"])["F"]
    r = simulate(fmus["nondimensional"], stop_time=1.0, parameters={"F": default_F, "zeta1": 0.5})
    title = simulation_title(r)
    assert "zeta1 = 0.5" in title and "F =" not in title


@pytest.mark.parametrize("model, columns", [("duffing", ["time", "x", "v"]), ("linear", None)])
def test_export_records_the_outputs_or_else_the_states(model, columns, tmp_path, capsys):
    from fmpy import read_model_description
    from fmpy.cross_check.validate_vendor_repo import validate_test_fmu
    from fmpy.util import read_csv

    assert main(["export", "--model", model, "--out", str(tmp_path), "--stop-time", "2", "--json"]) == 0
    folder = json.loads(capsys.readouterr().out)["out"]
    assert validate_test_fmu(folder) == []
    (ref,) = Path(folder).glob("*_ref.csv")
    data = read_csv(str(ref))
    (fmu,) = Path(folder).glob("*.fmu")
    md = read_model_description(str(fmu))
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    states = [u.variable.derivative.name for u in md.derivatives]
    expected = ["time", *(outputs or states)]
    assert list(data.dtype.names) == expected and len(expected) > 1
    if columns is not None and not outputs:
        assert expected == columns
    readme = (Path(folder) / "ReadMe.md").read_text()
    assert ("the FMU has no outputs" in readme) == (not outputs)
    assert np.all(np.isfinite(data[expected[1]])) and np.ptp(data[expected[1]]) > 0


def test_export_refuses_an_fmu_with_nothing_to_record(tmp_path, monkeypatch):
    # rumoca builds no model without states; an FMU without outputs and states is made by
    # hiding them from the export's reading of the model description
    import pysweep.toolchain.export as export
    from pysweep.errors import InputError

    real = export.read_model_description

    def without_outputs_or_states(path, *a, **kw):
        md = real(path, *a, **kw)
        md.derivatives = []
        for v in md.modelVariables:
            if v.causality == "output":
                v.causality = "local"
        return md

    monkeypatch.setattr(export, "read_model_description", without_outputs_or_states)
    with pytest.raises(InputError, match="no outputs and no continuous states"):
        export.export_fmu("duffing", tmp_path / "out", stop_time=1.0)
    assert not list(tmp_path.rglob("*_ref.csv"))

"""The forcing frequency by name: read from the model where it declares it (the parameter's
description, ``pysweep.dynamics.forcing``), otherwise given (``forcing_frequency=``,
``--forcing-frequency``); a model whose frequency is called ``w`` runs like the shipped ones."""
from __future__ import annotations

import contextlib
import io
import json
import math

import numpy as np
import pytest

from pysweep.dynamics.forcing import declared_amplitude, declared_frequency
from pysweep.errors import InputError, UnknownNameError
from pysweep.fmi.system import FMUSystem

MODEL = """model {name} "a forced oscillator whose forcing frequency is called w"
  parameter Real w(unit = "1") = 1.3 "{wdesc}";
  parameter Real A(unit = "1") = 0.2 "{adesc}";
  parameter Real zeta(unit = "1") = 0.1 "damping ratio";
  Real x(unit = "1", start = 0, fixed = true) "displacement";
  Real v(unit = "1", start = 0, fixed = true) "velocity";
equation
  der(x) = v;
  der(v) = A*cos(w*time) - 2*zeta*v - x;
end {name};
"""


def _fmu(tmp_path, name, wdesc, adesc):
    from pysweep.toolchain import build_fmu

    mo = tmp_path / f"{name}.mo"
    mo.write_text(MODEL.format(name=name, wdesc=wdesc, adesc=adesc))
    return build_fmu(name, mo_path=mo, cache_dir=tmp_path / "cache").path


@pytest.fixture(scope="module")
def fmus_w(tmp_path_factory):
    d = tmp_path_factory.mktemp("forcing")
    return {"declared": _fmu(d, "ForcedW", "forcing frequency", "forcing amplitude"),
            "silent": _fmu(d, "SilentW", "a frequency", "an amplitude")}


def test_the_rule():
    assert declared_frequency({"w": "Forcing frequency (rad/s)", "A": "forcing amplitude"}) == "w"
    assert declared_frequency({"Omega": "excitation frequency omega/omega_1", "omegaRef": "reference "
                               "excitation frequency"}) == "Omega"
    assert declared_amplitude({"w": "forcing frequency", "A": "Excitation amplitude"}) == "A"
    assert declared_frequency({"a": "forcing frequency", "b": "forcing frequency"}) is None  # ambiguous
    assert declared_frequency({"w": None, "Omega": ""}) is None  # no guess by name


def test_shipped_models_declare_their_forcing(fmus):
    with FMUSystem(fmus["nondimensional"]) as s:
        assert (s.omega_name, s.amplitude_name) == ("Omega", "F")
    with FMUSystem(fmus["dimensional"]) as s:
        assert s.omega_name == "omega"
    with FMUSystem(fmus["lorenz"]) as s:
        assert s.omega_name is None and s.amplitude_name is None


def test_a_model_whose_frequency_is_w(fmus_w):
    from pysweep.timedomain.lyapunov import lyapunov_spectrum
    from pysweep.timedomain.sweep import sweep

    with FMUSystem(fmus_w["declared"], parameters={"w": 1.3}) as s:
        assert (s.omega_name, s.amplitude_name) == ("w", "A")
        r = sweep(s, [0.1, 0.3], n_transient=80, n_periods=10)  # in A, at T = 2π/w
        assert r.success and r.parameter == "A" and (r.period == 1).all()
        assert r.settings["omega_name"] == "w"
        # linear oscillator: amplitude A/|1 - w^2 + 2i zeta w|
        expect = 0.3 / abs(1 - 1.3 ** 2 + 2j * 0.1 * 1.3)
        assert abs(r.amplitude[1, 0] - expect) < 1e-6 * expect
        spec = lyapunov_spectrum(s, n_transient=50, n_periods=100)
        assert spec.settings["omega"] == 1.3 and spec.classification == "periodic"


def test_a_model_that_declares_nothing_needs_the_name(fmus_w):
    from pysweep.timedomain.sweep import sweep

    with FMUSystem(fmus_w["silent"]) as s:
        assert s.omega_name is None and s.amplitude_name is None
        with pytest.raises(InputError, match="forcing_frequency"):
            sweep(s, [0.1], "A", n_transient=5, n_periods=2)
    with FMUSystem(fmus_w["silent"], forcing_frequency="w", forcing_amplitude="A") as s:
        assert s.period() == 2 * math.pi / 1.3 and s.clone().omega_name == "w"
        assert sweep(s, [0.1], n_transient=20, n_periods=2).success
    with pytest.raises(UnknownNameError):
        FMUSystem(fmus_w["silent"], forcing_frequency="Omega")


def test_cli_forcing_frequency(fmus_w, tmp_path, monkeypatch):
    from pysweep.cli import main

    monkeypatch.chdir(tmp_path)
    argv = ["bifurcation", "--fmu", str(fmus_w["silent"]), "--vary", "A=0.1,0.2", "--set", "w=1.3",
            "--n-transient", "40", "--n-periods", "5", "--forcing-frequency", "w", "--json", "--no-progress"]
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(argv)
    summary = json.loads(buf.getvalue())
    assert rc == 0 and summary["Omega"] == 1.3
    ds_path = tmp_path / "results" / "bifurcation" / "bifurcation.nc"
    import xarray as xr

    with xr.open_dataset(ds_path) as ds:
        assert np.all(ds["stroboscopic_period"].values == 1)


def test_cli_F_and_Omega_sweep_the_declared_forcing(fmus_w, tmp_path, monkeypatch, capsys):
    # one flag vocabulary: --F/--Omega name the forcing amplitude/frequency on every command, as on chart
    from pysweep.cli import main

    monkeypatch.chdir(tmp_path)
    common = ["--n-transient", "20", "--n-periods", "4", "--json", "--no-progress"]
    for flag, grid, declared in (("--F", "0.1,0.3", "A"), ("--Omega", "1.1,1.3", "w")):
        capsys.readouterr()
        assert main(["bifurcation", "--fmu", str(fmus_w["declared"]), flag, grid, *common]) == 0
        assert json.loads(capsys.readouterr().out)["parameter"] == declared
    # without a declaration there is nothing to name: the missing frequency is refused in one line,
    # and with it named the unknown amplitude F
    assert main(["bifurcation", "--fmu", str(fmus_w["silent"]), "--F", "0.1,0.3", *common]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--forcing-frequency NAME" in err
    assert main(["bifurcation", "--fmu", str(fmus_w["silent"]), "--F", "0.1,0.3", "--forcing-frequency", "w",
                 *common]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "unknown parameter name 'F';" in err


@pytest.fixture(scope="module")
def fmu_amplitude_only(tmp_path_factory):
    """A model that declares its forcing amplitude A but not its frequency w."""
    return _fmu(tmp_path_factory.mktemp("forcing_a"), "AmplitudeOnlyW", "a frequency", "forcing amplitude")


def _run(argv, capsys):
    from pysweep.cli import main

    capsys.readouterr()
    rc = main(argv)
    out, err = capsys.readouterr()
    return rc, out, err.strip()


def test_frf_and_stability_take_the_forcing_frequency_by_name(fmu_amplitude_only, tmp_path, monkeypatch, capsys):
    """--forcing-frequency w on the harmonic balance of an --fmu: the linear oscillator's response
    A/|1 - w² + 2iζw| (A = 0.2 by --set F, ζ = 0.1), all stable; without the flag one line names it."""
    monkeypatch.chdir(tmp_path)
    fmu = str(fmu_amplitude_only)
    frf = ["frf", "--fmu", fmu, "--Omega", "1.2:1.6:5", "--set", "F=0.2", "--n-harmonics", "1", "--no-sweep",
           "--json", "--no-progress"]
    rc, out, _ = _run([*frf, "--forcing-frequency", "w"], capsys)
    assert rc == 0
    import xarray as xr

    with xr.open_dataset(json.loads(out)["out"]) as ds:
        w = ds[ds.attrs["parameter"]].values
        amp = ds["amplitude"].values
    expect = 0.2 / np.abs(1 - w ** 2 + 2j * 0.1 * w)
    assert ds.attrs["parameter"] == "w" and np.max(np.abs(amp - expect) / expect) < 1e-6
    stab = ["stability", "--fmu", fmu, "--F", "0:0.3:3", "--Omega", "1.2:1.6:3", "--json", "--no-progress"]
    rc, out, _ = _run([*stab, "--forcing-frequency", "w"], capsys)
    assert rc == 0 and json.loads(out)["no_stable_fraction"] == 0.0
    for argv in (frf, stab):
        rc, _, err = _run(argv, capsys)
        assert rc == 2 and len(err.splitlines()) == 1 and "--forcing-frequency NAME" in err, err
    rc, _, err = _run([*stab, "--forcing-frequency", "nope"], capsys)
    assert rc == 2 and "unknown parameter name 'nope'" in err


def test_time_domain_commands_name_the_flag_when_the_model_declares_no_frequency(fmus_w, tmp_path, monkeypatch,
                                                                                 capsys):
    monkeypatch.chdir(tmp_path)
    rc, _, err = _run(["bifurcation", "--fmu", str(fmus_w["silent"]), "--vary", "A=0.1,0.2", "--n-transient", "5",
                       "--n-periods", "2", "--no-progress"], capsys)
    assert rc == 2 and len(err.splitlines()) == 1 and "--forcing-frequency NAME" in err, err


def test_frf_on_a_users_model_takes_its_own_amplitude_or_the_one_set_by_its_name(fmu_amplitude_only, tmp_path,
                                                                                  monkeypatch, capsys):
    """Without --set the response is at the model's own A (0.2), not the paper's F = 100; --set A=0.5
    (the model's name) is the amplitude too (it was overridden by F = 100)."""
    monkeypatch.chdir(tmp_path)
    import xarray as xr

    base = ["frf", "--fmu", str(fmu_amplitude_only), "--forcing-frequency", "w", "--Omega", "1.2:1.6:5",
            "--n-harmonics", "1", "--no-sweep", "--json", "--no-progress"]
    for extra, A in (([], 0.2), (["--set", "A=0.5"], 0.5)):
        rc, out, _ = _run([*base, *extra], capsys)
        assert rc == 0
        with xr.open_dataset(json.loads(out)["out"]) as ds:
            w, amp = ds["w"].values, ds["amplitude"].values
        expect = A / np.abs(1 - w ** 2 + 2j * 0.1 * w)
        assert np.max(np.abs(amp - expect) / expect) < 1e-6, (A, amp.max())

"""pysweep.timedomain.inputs: signals that drive an FMU's inputs (CSV tables, expressions read without eval),
and their order of convergence against the FMU's internal forcing."""
import math

import numpy as np
import pytest

from pysweep import simulate
from pysweep.cli import main
from pysweep.errors import InputError, UnknownNameError
from pysweep.timedomain.inputs import parse_expression, parse_inputs, parse_signal
from pysweep.toolchain import build_fmu

FORCING = "100*1.6903^2*sin(1.6903*t)"  # the nondimensional model's internal forcing at F = 100


def test_expressions_evaluate_like_numpy():
    t = np.linspace(0, 10, 101)
    cases = {FORCING: 100 * 1.6903 ** 2 * np.sin(1.6903 * t),
             "-2^2 + 3 % 2": np.full_like(t, -4.0 + 1.0),
             "exp(-t/5)*cos(2*pi*t) + max(t, 3) - min(t, 3) + step(t - 5)":
                 np.exp(-t / 5) * np.cos(2 * np.pi * t) + np.maximum(t, 3) - np.minimum(t, 3) + (t >= 5),
             "2.5": np.full_like(t, 2.5), "sqrt(abs(sin(t))) * e ** 0.5 + tanh(t) + log10(1 + t)":
                 np.sqrt(np.abs(np.sin(t))) * math.e ** 0.5 + np.tanh(t) + np.log10(1 + t)}
    for text, expected in cases.items():
        assert np.allclose(parse_expression(text).values(t), expected, rtol=1e-15, atol=1e-15), text


@pytest.mark.parametrize("text, why", [
    ("__import__('os').system('true')", "is not one of the functions"),
    ("t.real", "Attribute is not allowed"),
    ("[t for t in (1,)]", "ListComp is not allowed"),
    ("(lambda: 1)()", "is not one of the functions"),
    ("'abc'", "is not a number"),
    ("sin(t, 2)", "sin(...) takes 1 argument"),
    ("max(t)", "max(...) takes 2 arguments"),
    ("x + 1", "unknown name 'x'"),
    ("t if t else 1", "IfExp is not allowed"),
    ("t < 1", "Compare is not allowed"),
    ("1 +", "cannot be read"),
    ("+".join(["t"] * 300), "more than 400 terms"),
    ("t" * 1001, "longer than 1000 characters"),
    ("log(t)", "not finite at t = 0"),
])
def test_bad_expressions_are_refused_without_being_run(text, why):
    with pytest.raises(InputError, match=__import__("re").escape(why)):
        parse_expression(text)


def test_csv_tables(tmp_path):
    f = tmp_path / "force.csv"
    f.write_text("time,Fext,other\n0,0,5\n1,10,6\n3,-10,7\n")
    sig = parse_signal(str(f), "Fext")
    assert np.allclose(sig.values([0, 0.5, 2, 3]), [0, 5, 0, -10]) and sig.domain == (0.0, 3.0)
    assert np.allclose(parse_signal(f"{f}:other", "Fext").values([2.0]), [6.5])
    with pytest.raises(InputError, match="covers t = 0 to 3, the run 0 to 10"):
        sig.check_covers("Fext", 0.0, 10.0)
    with pytest.raises(InputError, match="has no column 'u'"):
        parse_signal(str(f), "u")
    (tmp_path / "bad.csv").write_text("time,u\n0,1\n0,2\n1,3\n")
    with pytest.raises(InputError, match="times that do not increase"):
        parse_signal(str(tmp_path / "bad.csv"), "u")
    (tmp_path / "one.csv").write_text("t,anything\n0,1\n2,3\n")
    assert np.allclose(parse_signal(str(tmp_path / "one.csv"), "u").values([1.0]), [2.0])  # the only column
    with pytest.raises(InputError, match="cannot read the input table"):
        parse_signal(str(tmp_path / "missing.csv"), "u")


def test_option_form():
    assert set(parse_inputs(["Fext=1", "u=sin(t)"])) == {"Fext", "u"}
    for bad, match in ((["Fext"], "NAME=SIGNAL"), (["Fext="], "NAME=SIGNAL"), (["a=1", "a=2"], "given twice")):
        with pytest.raises(InputError, match=match):
            parse_inputs(bad)


def _driven_error(fmu, h, interface, stop_time=40.0):
    ref = simulate(fmu, stop_time=stop_time, output_interval=h, interface=interface)
    drv = simulate(fmu, stop_time=stop_time, output_interval=h, parameters={"F": 0.0},
                   inputs=parse_inputs([f"Fext={FORCING}"]), interface=interface)
    return np.max(np.abs(drv.values["xH"] - ref.values["xH"])) / np.max(np.abs(ref.values["xH"])), drv.settings


@pytest.mark.parametrize("interface", ["co-simulation", "model-exchange"])
def test_order_against_the_internal_forcing(interface):
    """The machine forced through its input Fext instead of its internal forcing: the difference
    shrinks at first order with the output interval when the input is held over each step, at
    second order when the FMU integrates the slope it is given (FMI canInterpolateInputs)."""
    fmu = build_fmu("nondimensional").path
    results = [_driven_error(fmu, h, interface) for h in (0.04, 0.02, 0.01)]
    errs = np.array([e for e, _ in results])
    orders = np.log2(errs[:-1] / errs[1:])
    mode = results[0][1]["input_interpolation"]
    print(f"\n{interface}: {mode}: errors {errs}, orders {orders}")
    expected = 2.0 if mode.startswith("linear") else 1.0
    assert np.all(np.abs(orders - expected) < 0.15), (mode, orders)
    assert results[0][1]["inputs"] == {"Fext": FORCING}


def test_a_table_drives_like_the_expression(tmp_path):
    fmu = build_fmu("nondimensional").path
    t = np.arange(0, 20.0005, 0.0005)
    f = tmp_path / "force.csv"
    np.savetxt(f, np.column_stack([t, 100 * 1.6903 ** 2 * np.sin(1.6903 * t)]), delimiter=",", header="time,Fext",
               comments="")
    kw = dict(stop_time=20.0, output_interval=0.01, parameters={"F": 0.0})
    table = simulate(fmu, inputs=parse_inputs([f"Fext={f}"]), **kw)
    expr = simulate(fmu, inputs=parse_inputs([f"Fext={FORCING}"]), **kw)
    # the table's linear interpolation error (dt^2/8 |u''| = 1e-5 relative) is all that differs
    assert np.max(np.abs(table.values["xH"] - expr.values["xH"])) < 1e-4 * np.max(np.abs(expr.values["xH"]))


def test_names_that_are_not_inputs():
    fmu = build_fmu("nondimensional").path
    with pytest.raises(InputError, match="F is a parameter of .* not an input"):
        simulate(fmu, stop_time=1.0, inputs=parse_inputs(["F=1"]))
    with pytest.raises(UnknownNameError, match="unknown input name 'Fx'"):
        simulate(fmu, stop_time=1.0, inputs=parse_inputs(["Fx=1"]))
    with pytest.raises(InputError, match="given a value and a signal"):
        simulate(fmu, stop_time=1.0, parameters={"Fext": 1.0}, inputs=parse_inputs(["Fext=1"]))


def test_cli_input_option(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["simulate", "--set", "F=0", "--input", f"Fext={FORCING}", "--stop-time", "10",
                 "--output-interval", "0.01", "--variables", "Fext", "--out", "s.csv", "--json"]) == 0
    data = np.genfromtxt(tmp_path / "s.csv", delimiter=",", names=True)
    assert np.allclose(data["Fext"], 100 * 1.6903 ** 2 * np.sin(1.6903 * data["time"]), rtol=0, atol=1e-9)
    capsys.readouterr()
    rc = main(["simulate", "--input", "Fext=open('x')", "--out", "t.nc"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1 and "not one of the functions" in err
    assert not (tmp_path / "t.nc").exists()

"""Start-up: ``pysweep --version`` and ``--help`` import no numerical library, one command's parser
imports only its own module, and bad arguments are refused before the analyses are imported.

Measured by the modules a fresh interpreter has loaded (``sys.modules``), not by wall time: the
times are in ``benchmarks/bench_startup.py``."""
from __future__ import annotations

import json
import subprocess
import sys

import pytest

from pysweep.cli import COMMAND_MODULES, COMMANDS, make_parser

# what a command's start must not load: the numerical stack, FMPy, and pysweep's layers above the CLI
HEAVY = ("numpy", "scipy", "matplotlib", "xarray", "fmpy", "casadi", "zarr", "h5py", "dask", "distributed",
         "pymoo", "tqdm", "pysweep.toolchain", "pysweep.fmi", "pysweep.fmi.system", "pysweep.timedomain.sweep", "pysweep.hbm",
         "pysweep.results", "pysweep.plots", "pysweep.charts.lyapunov_chart", "pysweep.runner.execution", "pysweep.app.simulate")
# an argument error may parse a grid with numpy, but nothing above it
HEAVY_FOR_AN_ERROR = tuple(m for m in HEAVY if m != "numpy")


def _loaded_after(argv: list[str], prelude: str = "") -> tuple[int, list[str], str]:
    """(exit code, modules loaded, stderr) of ``pysweep ARGV`` in a fresh interpreter (``prelude``
    run first)."""
    code = (f"import json, sys\n{prelude}\nfrom pysweep.cli import main\nrc = main({argv!r})\n"
            "sys.stdout.write('\\n@@' + json.dumps([rc, sorted(sys.modules)]))\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert "@@" in proc.stdout, proc.stderr[-2000:]
    rc, modules = json.loads(proc.stdout.rsplit("@@", 1)[1])
    return rc, modules, proc.stderr


def _heavy(modules, names=HEAVY) -> list[str]:
    return [m for m in modules if any(m == h or m.startswith(h + ".") for h in names)]


@pytest.mark.parametrize("argv", [["--version"], ["--help"], []], ids=["version", "help", "no-command"])
def test_version_and_help_load_no_numerical_library(argv):
    rc, modules, _ = _loaded_after(argv)
    assert rc == (2 if not argv else 0)
    assert _heavy(modules) == [], f"pysweep {' '.join(argv)} loads {_heavy(modules)}"
    assert not [m for m in modules if m.startswith("pysweep.cli.") and m != "pysweep.cli.__main__"]


def test_the_check_itself_sees_a_heavy_import():
    # the oracle of the tests above: an analysis imported before the command does show up
    rc, modules, _ = _loaded_after(["exposure", "--help"], prelude="import pysweep.app.exposure")
    assert rc == 0 and "numpy" in _heavy(modules)


LAZY_COMMANDS = sorted(c for cs in COMMANDS.values() for c in cs)


@pytest.mark.parametrize("command", LAZY_COMMANDS)
def test_a_commands_help_loads_only_its_module(command):
    rc, modules, _ = _loaded_after([command, "--help"])
    assert rc == 0
    assert _heavy(modules) == [], f"pysweep {command} --help loads {_heavy(modules)}"
    own = next(m for m, cs in COMMANDS.items() if command in cs)
    others = [m for m in modules if m.startswith("pysweep.cli.") and m not in (own, "pysweep.cli.common",
                                                                               "pysweep.cli.budget")]
    assert others == [], others


BAD_ARGUMENTS = [
    ["stability", "--F", "0:500:100000", "--Omega", "1.4:2:100000"],
    ["bifurcation", "--F", "0:500:100001"],
    ["bifurcation", "--F", "0:300:5", "--set", "F=3"],
    ["simulate", "--tolerance", "1"],
    ["export", "--stop-time", "100", "--step-size", "1e-12"],
    ["chart", "--F", "0:500:100000", "--Omega", "1.4:2:100000"],
    ["frf", "--Omega", "0:2:5"],
    ["lyapunov", "--set", "F=inf"],
    ["phase", "--F", "1,x"],
    ["study", "--vary", "krnl2"],
    ["exposure", "--hours", "1e308"],
    ["exposure", "--set", "Omega=-1"],
    ["exposure", "--axis-factor", "9"],
    ["optimise", "--popsize", "0"],
    ["optimise", "--seed", "-1"],
    ["optimise", "--population", "1e9"],
    ["optimise", "--bound", "zeta3=0.03:0.004"],
    ["compose", "--set", "F=inf"],
]


@pytest.mark.parametrize("argv", BAD_ARGUMENTS, ids=[" ".join(a) for a in BAD_ARGUMENTS])
def test_bad_arguments_are_refused_before_any_heavy_import(argv, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    rc, modules, err = _loaded_after(argv)
    assert rc == 2 and len(err.strip().splitlines()) == 1, err
    assert _heavy(modules, HEAVY_FOR_AN_ERROR) == [], f"{' '.join(argv)} loads {_heavy(modules, HEAVY_FOR_AN_ERROR)}"
    assert list(tmp_path.iterdir()) == []


def test_the_command_table_matches_the_modules():
    """``COMMANDS`` (what `pysweep --help` lists without importing the modules) is what the modules
    register, with the same help line; update it in pysweep/cli/__init__.py when a command changes."""
    import argparse
    import importlib

    assert set(COMMANDS) == set(COMMAND_MODULES)
    for module in COMMAND_MODULES:
        sub = argparse.ArgumentParser().add_subparsers()
        importlib.import_module(module).add_parser(sub)
        assert {a.dest: a.help for a in sub._choices_actions} == COMMANDS[module], module
    assert set(make_parser().commands) == {c for cs in COMMANDS.values() for c in cs}


def test_model_names_match_the_build():
    from pysweep.cli.common import MODEL_NAMES
    from pysweep.toolchain import MODELS

    assert MODEL_NAMES == tuple(MODELS)


def test_help_texts_speak_to_users(capsys):
    from pysweep.cli import main

    assert main(["--help"]) == 0
    top = capsys.readouterr().out
    description = top.split("\n\n")[1]
    assert "argument parsing" not in top and "public API" not in top
    assert description.startswith("Nonlinear-vibration analysis")
    parser = make_parser()
    for command in ("simulate", "bifurcation", "build", "export"):
        help_text = {a.dest: a.help for a in parser.commands[command]._actions}["model"]
        assert "no-absorber" in help_text and "no-absorber-dimensional" in help_text, command
    options = {s for a in parser.commands["paper"]._actions for s in a.option_strings}
    paper_help = " ".join(a.help or "" for a in parser.commands["paper"]._actions)
    assert "--n-transient" not in options and "--n-transient" not in paper_help
    assert "--n-transient" in " ".join(a.help or "" for a in parser.commands["bifurcation"]._actions)

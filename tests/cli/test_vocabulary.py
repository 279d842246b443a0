"""One CLI vocabulary (README "Using it"), enforced by walking every subcommand's parser."""
import argparse
import io
import json
import sys

import pytest

from pysweep.cli import make_parser
from pysweep.cli.common import check_outputs, show_progress

PARSER = make_parser()
COMMANDS = PARSER.commands
ANALYSES = sorted(set(COMMANDS) - {"build", "export", "compose"})  # these write FMUs or SSPs, not results
TIME_DOMAIN = ("simulate", "bifurcation", "jumps", "lyapunov", "phase", "chart", "study")
FOLDER_OUTPUT = ("chart", "study", "paper", "exposure", "optimise")
OLD_DIALECT = ("--output", "--plot", "--omega", "--grid", "--values", "--parameter", "--fmi-type",
               "--bifurcation-omega")


def options(command):
    return {s: a for a in COMMANDS[command]._actions for s in a.option_strings}


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_every_option_has_help_and_the_shared_flags(command):
    opts = options(command)
    for flag in ("--no-progress", "--quiet", "--verbose", "--debug"):
        assert flag in opts, f"{command} lacks {flag}"
    for flag, action in opts.items():
        assert action.help and action.help.strip() and action.help != argparse.SUPPRESS, f"{command} {flag}: no help"
    assert not set(opts) & set(OLD_DIALECT), f"{command} speaks the old dialect: {set(opts) & set(OLD_DIALECT)}"


def test_no_abbreviations():
    # an abbreviation would let the old --output silently mean --output-interval
    assert not PARSER.allow_abbrev and not any(p.allow_abbrev for p in COMMANDS.values())


@pytest.mark.parametrize("command", ANALYSES)
def test_analyses_write_under_results_by_default(command):
    opts = options(command)
    assert "--out" in opts and "--json" in opts
    default = opts["--out"].default
    if command == "paper":  # the mode chooses the folder (quick and full keep their stores apart)
        from pysweep.cli.paper import default_out

        assert default is None and default_out("quick") == "results/paper" != default_out("full")
        default = default_out("full")
    assert default.replace("\\", "/").startswith(f"results/{command}")
    assert "--figure" in opts or "--format" in opts
    args = COMMANDS[command].parse_args(["--vary", "krnl2=1,2"] if command == "study" else [])
    args.command = command
    if command != "paper":
        check_outputs(args, folder=command in FOLDER_OUTPUT, out_suffixes=(".nc", ".zarr", ".csv"))
    figure = getattr(args, "figure", None)
    if figure is not None:
        assert figure.replace("\\", "/").startswith(f"results/{command}/") and figure.endswith(".png")


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_grids_are_named_after_the_swept_variable(command):
    opts = options(command)
    for name in ("--F", "--Omega"):
        if name in opts:
            assert "start:stop:count" in opts[name].help or "range" in opts[name].help, (command, name)
            assert opts[name].type is None or opts[name].type.__name__ == "grid_option"
    if "--set" in opts:
        assert opts["--set"].metavar == "NAME=VALUE"


@pytest.mark.parametrize("command", TIME_DOMAIN)
def test_time_domain_commands_choose_interface_and_states(command):
    opts = options(command)
    assert tuple(opts["--interface"].choices) == ("co-simulation", "model-exchange")
    assert opts["--interface"].default is None  # passed to the API only when given
    assert "--states" in opts
    args = COMMANDS[command].parse_args(["--states", "xH,vH"] + (["--vary", "k=1"] if command == "study" else []))
    assert args.states == ["xH", "vH"]


def test_frf_defaults_to_both_resonances():
    args = COMMANDS["frf"].parse_args(["--set", "F=100"])
    start, stop, count = args.Omega.split(":")
    assert (float(start), float(stop)) == (0.5, 2.5) and int(count) > 1


def test_negative_grids_parse(capsys):
    from pysweep.cli import main

    assert main(["stability", "--Omega", "-1:1:3"]) == 2
    assert "<= 0" in capsys.readouterr().err  # reached the rule Ω > 0, not an argparse failure


def test_progress_only_on_a_terminal(monkeypatch):
    args = argparse.Namespace(no_progress=False, quiet=False)

    class Tty(io.StringIO):
        def isatty(self):
            return True

    monkeypatch.setattr(sys, "stderr", io.StringIO())
    assert not show_progress(args)
    monkeypatch.setattr(sys, "stderr", Tty())
    assert show_progress(args)
    assert not show_progress(argparse.Namespace(no_progress=True, quiet=False))


def test_json_parses_when_the_fmu_logs(tmp_path, monkeypatch, capsys):
    """A diverging run: the FMU logs [DISCARD]; stdout is still one JSON document, the run is a
    failure (exit 1) that says where it stopped."""
    from pysweep.cli import main

    monkeypatch.chdir(tmp_path)
    rc = main(["simulate", "--set", "zeta1=-5", "--stop-time", "200", "--json"])
    out, err = capsys.readouterr()
    summary = json.loads(out)
    assert "[DISCARD] fmi2DoStep: integration from t = " in err and "%" not in err  # formatted, even after probes
    assert rc == 1 and summary["success"] is False and summary["t_end"] < 200
    assert "stopped at t = 4.4 " in summary["message"]  # the last output point before the divergence


def test_text_output_is_rounded(tmp_path, monkeypatch, capsys):
    from pysweep.cli import main

    monkeypatch.chdir(tmp_path)
    assert main(["simulate", "--model", "linear", "--stop-time", "0.7", "--output-interval", "0.0123"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].endswith("samples") and "0.7" in out[0] and "None" not in out[0]
    assert out[1:] == ["results/simulate/simulate.nc", "results/simulate/simulate.png"]


def test_the_readme_examples_parse():
    """The command lines of the README's "Using it" section are valid for this parser."""
    import re
    import shlex
    from pathlib import Path

    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text(encoding="utf-8")
    section = readme.split("## Using it", 1)[1].split("```text", 1)[1].split("```", 1)[0]
    lines = [ln for ln in section.splitlines() if ln.startswith("pysweep ")]
    assert len(lines) >= 10
    for line in lines:
        line = re.sub(r"\s*\[[^\]]*\]", "", line)  # optional parts shown in brackets
        argv = shlex.split(re.split(r"\s{2,}", line)[0])[1:]  # the command, without the description column
        if argv[:1] == ["build"]:
            continue
        PARSER.parse_args(argv)


def test_quiet_and_verbose_set_the_log_level(tmp_path, monkeypatch, capsys):
    from pysweep.cli import main

    monkeypatch.chdir(tmp_path)
    argv = ["simulate", "--set", "zeta1=-5000", "--stop-time", "10"]
    assert main(argv + ["--verbose"]) == 1
    err = capsys.readouterr().err
    assert "INFO: FMU of NVAI.HIMHASNVAINondimensional" in err and "WARNING: [DISCARD]" in err
    assert main(argv + ["--quiet"]) == 1
    out, err = capsys.readouterr()
    assert err == "" and "the FMU stopped at t = " in out


@pytest.mark.parametrize("sweep, cap", [(["--F", "100:300:3"], 0.5), (["--Omega", "1.5:1.8:3"], None)])
def test_jumps_refines_F_to_the_applications_cap_and_other_parameters_to_the_grid(tmp_path, monkeypatch, sweep,
                                                                                   cap):
    """The paper's 0.5 cap on a refined bracket in F is the application's (``app.defaults``); the
    command passes it for F only."""
    import pysweep.charts.refine as refine
    from pysweep.cli import main

    seen = []
    real = refine.refine_jumps

    def spy(system, result, **kw):
        seen.append(kw.get("tolerance_cap"))
        return real(system, result, **kw)

    monkeypatch.setattr(refine, "refine_jumps", spy)
    monkeypatch.chdir(tmp_path)
    assert main(["jumps", *sweep, "--direction", "forward", "--n-transient", "20", "--n-periods", "5",
                 "--no-progress"]) == 0
    assert seen == [cap]

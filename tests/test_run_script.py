"""The README's two commands: ``./run --help`` answers, unknown commands are refused, and the main
job passes ``--full`` through instead of adding ``--quick`` (checked without running the job, by
reading the command it would execute)."""
from __future__ import annotations

import os
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_help_exits_0_and_names_both_commands():
    proc = subprocess.run([str(ROOT / "run"), "--help"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert "./run tests" in proc.stdout and "--full" in proc.stdout


def test_unknown_command_is_refused_with_usage():
    proc = subprocess.run([str(ROOT / "run"), "bogus"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert "unknown command 'bogus'" in proc.stderr and "usage:" in proc.stderr


def _dry(*args):
    proc = subprocess.run([str(ROOT / "run"), *args], capture_output=True, text=True, timeout=120,
                          env={**os.environ, "RUN_DRY": "1"})
    assert proc.returncode == 0, proc.stderr
    return proc.stdout.split()


def test_main_job_modes():
    assert _dry()[1:] == ["paper", "--quick", "--out", "results/paper"]
    assert _dry("--full")[1:] == ["paper", "--out", "results/paper-full", "--full"]  # not the quick run's stores
    assert _dry("main", "--quick", "--workers", "2")[1:] == ["paper", "--out", "results/paper", "--quick", "--workers", "2"]


def _stub_venv(root: Path) -> Path:
    """A stand-in for .venv whose python and pysweep log their arguments and take 0.2 s."""
    venv = root / "venv"
    (venv / "bin").mkdir(parents=True)
    log = root / "calls.log"
    for name in ("python", "pysweep", "ruff"):
        script = venv / "bin" / name
        script.write_text(f"#!/usr/bin/env bash\necho \"{name} $*\" >> {log}\nsleep 0.2\n"
                          f"[ \"$1\" = -m ] && [ \"$2\" = pytest ] && echo '1 passed in 0.2s'\nexit 0\n")
        script.chmod(0o755)
    return venv


def _run_with(venv: Path, *args):
    # stdout and stderr are pipes, not terminals: the stage lines must be there all the same
    return subprocess.run([str(ROOT / "run"), *args], capture_output=True, text=True, timeout=120,
                          env={**os.environ, "RUN_VENV": str(venv)})


def test_every_stage_prints_one_line_with_its_time_when_redirected(tmp_path):
    venv = _stub_venv(tmp_path)
    proc = _run_with(venv, "--only", "frf")
    assert proc.returncode == 0, proc.stderr
    import re

    for stage in ("installed", "FMUs ready", "paper finished"):
        m = re.search(rf"^run: {stage} in (\d+\.\d) s", proc.stderr, re.M)
        assert m and float(m.group(1)) >= 0.2, (stage, proc.stderr)


def test_the_main_job_installs_without_the_test_extras_and_tests_add_them(tmp_path):
    venv = _stub_venv(tmp_path)
    log = tmp_path / "calls.log"
    assert _run_with(venv, "--only", "frf").returncode == 0
    installs = [ln for ln in log.read_text().splitlines() if " install " in ln and "--upgrade" not in ln]
    assert installs == ["python -m pip install -q -e ."], installs
    assert _run_with(venv, "--only", "frf").returncode == 0  # the stamp holds: no second install
    assert len([ln for ln in log.read_text().splitlines() if "-e ." in ln]) == 1
    assert _run_with(venv, "tests", "-q").returncode == 0
    installs = [ln for ln in log.read_text().splitlines() if " install " in ln and "--upgrade" not in ln]
    assert installs[-1] == "python -m pip install -q -e .[test]", installs
    assert (venv / ".pysweep-installed").is_file() and (venv / ".pysweep-installed-test").is_file()
    log.write_text("")
    assert _run_with(venv, "--only", "frf").returncode == 0  # the test install serves the main job
    assert not [ln for ln in log.read_text().splitlines() if " install " in ln]


def test_pysweep_paper_reports_each_stage_on_stderr(tmp_path, monkeypatch, capsys):
    import pysweep.app.paper as paper
    from pysweep.cli import main

    for runner in ("_run_parts", "_run_parts_together"):  # serial (--workers 1) and one task graph (default)
        monkeypatch.setattr(paper, runner, lambda run, parts, fmu, timed: timed("fig2_frf", lambda: None))
    assert main(["paper", "--only", "frf", "--out", str(tmp_path / "p")]) == 0
    out, err = capsys.readouterr()
    assert "pysweep paper: fig2_frf done in 0.0 s" in err.splitlines() and "fig2_frf done" not in out
    assert main(["paper", "--only", "frf", "--out", str(tmp_path / "p"), "--quiet"]) == 0
    assert "done in" not in capsys.readouterr().err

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
    assert _dry("--full")[1:] == ["paper", "--out", "results/paper", "--full"]
    assert _dry("main", "--quick", "--workers", "2")[1:] == ["paper", "--out", "results/paper", "--quick", "--workers", "2"]

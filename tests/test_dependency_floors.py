"""The lower ends of the tested dependency ranges (pyproject.toml) work: FMPy and CasADi at their
floors, installed beside this environment's other packages (``pip install --no-deps --target``,
first on ``PYTHONPATH``), drive what pysweep uses them for. FMPy: loading, probing and stepping
FMI 2.0 and 3.0 FMUs through both interfaces, the cross-check export. CasADi: the model functions
and the harmonic balance on them, against the closed-form response of the linear oscillator.

Cheap enough for every run (two wheels from pip's cache or the registry, ~20 s each); the full
suite at the floors is not run."""
from __future__ import annotations

import re
import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

FMPY_CHECK = r"""
import tempfile, fmpy
from pysweep.toolchain import build_fmu
from pysweep.toolchain.export import export_fmu
from pysweep.cli.common import check_fmu
from pysweep.app.simulate import simulate
from fmpy.cross_check.validate_vendor_repo import validate_test_fmu
print("version", fmpy.__version__, fmpy.__file__)
ends = []
for v in (2, 3):
    fmu = build_fmu("linear", fmi_version=v).path
    check_fmu(fmu)
    for interface in ("co-simulation", "model-exchange"):
        r = simulate(fmu, stop_time=2.0, interface=interface)
        assert r.success, (v, interface, r.message)
        ends.append(r.values[list(r.values)[0]][-1])
assert max(ends) - min(ends) < 1e-6, ends
r = export_fmu("duffing", tempfile.mkdtemp(), stop_time=2.0)
assert validate_test_fmu(str(r.directory)) == []
print("ok")
"""

CASADI_CHECK = r"""
import casadi, numpy as np
from pysweep.equations.modelfunctions import ModelFunctions
from pysweep.hbm.frf import frequency_response
print("version", casadi.__version__, casadi.__file__)
b = frequency_response(ModelFunctions.from_name("linear"), F=1.0, omega_range=(1.0, 3.0), n_harmonics=1,
                       forcing_frequency="omega", state="x")
m, c, k = 1.0, 0.2, 4.0  # Oracles.LinearOscillator: |X| = F / sqrt((k - m w^2)^2 + (c w)^2)
w = np.asarray(b.values)
exact = 1.0 / np.sqrt((k - m * w**2) ** 2 + (c * w) ** 2)
err = float(np.max(np.abs(np.asarray(b.amplitude) - exact) / exact))
assert b.success and len(w) > 10 and err < 1e-8 and np.all(b.stable), (b.message, len(w), err)
print("ok")
"""


def _floor(name: str) -> str:
    deps = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["dependencies"]
    spec = next(d for d in deps if re.match(rf"{name}\b", d, re.I))
    m = re.search(r">=\s*([\w.]+)", spec)
    assert m, f"{spec}: no lower bound"
    return m.group(1)


def _at_floor(name: str, script: str, tmp_path: Path) -> str:
    version = _floor(name)
    target = tmp_path / f"{name}-{version}"
    pip = subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(target),
                          f"{name}=={version}"], capture_output=True, text=True, timeout=900)
    assert pip.returncode == 0, pip.stderr[-2000:]
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=900,
                          env={"PYTHONPATH": str(target), "PATH": "/usr/bin:/bin", "HOME": str(Path.home())})
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-3000:]
    line = next(ln for ln in proc.stdout.splitlines() if ln.startswith("version "))
    assert line.split()[1] == version and line.split()[2].startswith(str(target)), line  # the floor ran
    return proc.stdout


def test_fmpy_at_its_floor(tmp_path):
    assert _at_floor("fmpy", FMPY_CHECK, tmp_path).rstrip().endswith("ok")


def test_casadi_at_its_floor(tmp_path):
    assert _at_floor("casadi", CASADI_CHECK, tmp_path).rstrip().endswith("ok")


def test_the_floor_check_sees_which_version_runs(tmp_path):
    # the oracle: the check runs the floor, not this environment's copy, so a floor older than what
    # pysweep needs fails it (FMPy 0.3.5 lacks fmi2.defaultCallbacks, which the FMU probe uses)
    import pysweep.cli.common  # noqa: F401  (the probe's module imports cleanly here)

    target = tmp_path / "old"
    pip = subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(target),
                          "fmpy==0.3.5"], capture_output=True, text=True, timeout=900)
    assert pip.returncode == 0, pip.stderr[-2000:]
    proc = subprocess.run([sys.executable, "-c", FMPY_CHECK], capture_output=True, text=True, timeout=900,
                          env={"PYTHONPATH": str(target), "PATH": "/usr/bin:/bin", "HOME": str(Path.home())})
    assert proc.returncode != 0 and "defaultCallbacks" in proc.stderr, proc.stdout[-1000:] + proc.stderr[-2000:]

"""The sources of two pysweep FMUs compile and link into one C program with different
``FMI2_FUNCTION_PREFIX`` (no duplicate symbol: the FMI functions carry the prefix, the glue's
internal symbols the model identifier), and each runs as its shared-object FMU does in fmpy."""
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

HERE = Path(__file__).resolve().parent


def _objects(cc, fmu: Path, prefix: str, dest: Path) -> list[str]:
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(dest)
    objs = []
    for c in sorted((dest / "sources").glob("*.c")):
        o = dest / (c.stem + ".o")
        subprocess.run([cc, "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", f"-DFMI2_FUNCTION_PREFIX={prefix}",
                        "-I", str(dest / "sources"), "-c", str(c), "-o", str(o)], check=True, capture_output=True,
                       text=True)
        objs.append(str(o))
    return objs


def _fmpy_states(fmu: Path, tmp: Path, n: int) -> np.ndarray:
    md = read_model_description(str(fmu))
    s = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(fmu), str(tmp)),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="ref")
    s.instantiate()
    s.setupExperiment(tolerance=1e-8, startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    t = 0.0
    for _ in range(10):
        s.doStep(t, 0.1)
        t += 0.1
    x = np.array(s.getReal(list(range(n))))
    s.terminate()
    s.freeInstance()
    return x


def test_two_source_fmus_link_into_one_program_with_different_prefixes(fmus, tmp_path):
    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        pytest.skip("no C compiler")
    a, b = fmus["duffing"], fmus["nondimensional"]
    objs = _objects(cc, a, "A_", tmp_path / "a") + _objects(cc, b, "B_", tmp_path / "b")
    exe = tmp_path / "two_fmus"
    link = subprocess.run([cc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-I", str(tmp_path / "a" / "sources"),
                           "-o", str(exe), str(HERE / "two_fmus_main.c"), *objs, "-lm"],
                          capture_output=True, text=True)
    assert link.returncode == 0, link.stderr  # e.g. "multiple definition of ..."
    nm = subprocess.run(["nm", "--defined-only", str(exe)], capture_output=True, text=True, check=True).stdout
    names = {line.split()[-1] for line in nm.splitlines()}
    assert "A_fmi2DoStep" in names and "B_fmi2DoStep" in names and "fmi2DoStep" not in names
    na, nb = (len(read_model_description(str(f)).derivatives) for f in (a, b))
    md_a, md_b = read_model_description(str(a)), read_model_description(str(b))
    proc = subprocess.run([str(exe), md_a.guid, md_b.guid, str(na), str(nb)], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 0, proc.stderr
    rows = {line.split()[0]: np.array([float(v) for v in line.split()[1:]]) for line in proc.stdout.splitlines()}
    ref_a = _fmpy_states(a, tmp_path / "ra", na)
    ref_b = _fmpy_states(b, tmp_path / "rb", nb)
    diff = max(np.max(np.abs(rows["A"] - ref_a)), np.max(np.abs(rows["B"] - ref_b)))
    print(f"linked program vs shared-object FMUs in fmpy: max difference {diff:.1e}")
    assert diff <= 1e-12

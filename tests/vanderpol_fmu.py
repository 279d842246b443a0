"""Build the hand-written third-party Van der Pol FMU of ``tests/data/vanderpol_fmu/`` (FMI 2.0,
Model Exchange and Co-Simulation in one binary, forward-Euler co-simulation step h = 0.01):
gcc with the FMI 2.0 headers of FMPy's ``c-code`` folder, zipped as ``VanDerPol.fmu``."""
from __future__ import annotations

import os
import shutil
import subprocess
import zipfile
from pathlib import Path

import fmpy

SOURCE = Path(__file__).parent / "data" / "vanderpol_fmu"
IDENTIFIER = "vanderpol"


def build_vanderpol_fmu(out_dir: Path) -> Path:
    """build_vanderpol_fmu(out_dir) -> path of ``VanDerPol.fmu`` (needs gcc on linux64)."""
    gcc = shutil.which("gcc")
    if gcc is None:
        raise RuntimeError("gcc is needed to build the Van der Pol test FMU")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    lib = out_dir / f"{IDENTIFIER}.so"
    include = os.path.join(os.path.dirname(fmpy.__file__), "c-code")
    subprocess.run([gcc, "-shared", "-fPIC", "-O2", "-Wall", "-Werror", "-I", include,
                    str(SOURCE / f"{IDENTIFIER}.c"), "-o", str(lib), "-lm"],
                   check=True, capture_output=True, text=True)
    path = out_dir / "VanDerPol.fmu"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        z.write(SOURCE / "modelDescription.xml", "modelDescription.xml")
        z.write(lib, f"binaries/linux64/{IDENTIFIER}.so")
        z.write(SOURCE / f"{IDENTIFIER}.c", f"sources/{IDENTIFIER}.c")
    return path

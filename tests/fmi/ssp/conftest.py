import subprocess
import sys
from pathlib import Path

import pytest

DATA = Path(__file__).resolve().parents[2] / "data"
FOREIGN = ("TunedMassDamper", "LinearHandArm", "RigidMass", "ActiveMassDamper")


@pytest.fixture(scope="session")
def foreign_fmus(tmp_path_factory):
    """FMUs from another tool (PythonFMU 0.7.0): name -> path."""
    out = tmp_path_factory.mktemp("foreign")
    exe = Path(sys.executable).parent / "pythonfmu"
    for name in FOREIGN:
        subprocess.run([str(exe), "build", "-f", str(DATA / f"{name}.py"), "-d", str(out)], check=True,
                       capture_output=True)
    return {name: out / f"{name}.fmu" for name in FOREIGN}


@pytest.fixture(scope="session")
def ssp_files(tmp_path_factory):
    """The composed systems: (form, with absorber) -> .ssp path."""
    from pysweep.app.compose import compose
    from pysweep.fmi.ssp import write_ssp

    out = tmp_path_factory.mktemp("ssp")
    return {(form, absorber): write_ssp(compose(form=form, with_absorber=absorber),
                                        out / f"{form}-{'nvai' if absorber else 'no-absorber'}.ssp")
            for form in ("nondimensional", "dimensional") for absorber in (True, False)}

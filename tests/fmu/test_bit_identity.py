"""The glue's numbers do not change when its code is reorganised: 200 forcing periods of the
nondimensional NVAI model at F = 300, Omega = 1.6903 (FMI 2.0 and 3.0, Co-Simulation with the FMU's
own Dormand–Prince 5(4) at 16 communication points per period, and Model Exchange under FMPy's
CVODE), sampled once per period, against the reference CSVs in ``tests/fmu/data`` written by the FMUs
of commit 6ccbbbe (before the FMI 2.0 and 3.0 glues shared one core).

The comparison is exact (maximum difference 0) with the toolchain that wrote the references (its C
compiler and glibc are recorded in ``nvai_F300_toolchain.txt``); another compiler or libm may round
exp/log/pow differently, so there the test allows 1e-9 of each column's range and says so.
Regenerate with ``python tests/fmu/test_bit_identity.py FMU2 FMU3`` (only when the numbers are meant
to change)."""
import platform
import subprocess
import sys
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.util import read_csv

DATA = Path(__file__).resolve().parent / "data"
OMEGA, F, PERIODS, POINTS = 1.6903, 300.0, 200, 16
COLUMNS = ("xH", "vH", "xa", "va", "xN", "vN", "aH", "aa", "aN", "Fha")


def toolchain() -> str:
    cc = subprocess.run(["gcc", "--version"], capture_output=True, text=True).stdout.splitlines()[0]
    return f"{cc}; glibc {platform.libc_ver()[1]}; {platform.machine()}"


def _cs(fmu: Path) -> np.ndarray:
    """Co-Simulation through FMPy's FMU2Slave/FMU3Slave: 16 fmi2DoStep/fmi3DoStep per period."""
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    kw = dict(guid=md.guid, unzipDirectory=fmpy.extract(str(fmu)), modelIdentifier=md.coSimulation.modelIdentifier,
              instanceName="bit-identity")
    if md.fmiVersion == "2.0":
        from fmpy.fmi2 import FMU2Slave

        s = FMU2Slave(**kw)
        s.instantiate()
        s.setupExperiment(startTime=0.0)
        get, put = s.getReal, s.setReal
        s.setReal([vr["F"], vr["Omega"]], [F, OMEGA])
        s.enterInitializationMode()
    else:
        from fmpy.fmi3 import FMU3Slave

        s = FMU3Slave(**kw)
        s.instantiate()
        get, put = s.getFloat64, s.setFloat64
        put([vr["F"], vr["Omega"]], [F, OMEGA])
        s.enterInitializationMode(startTime=0.0)
    s.exitInitializationMode()
    period = 2 * np.pi / OMEGA
    refs = [vr[c] for c in COLUMNS]
    rows = [[0.0, *get(refs)]]
    t = 0.0
    for k in range(1, PERIODS + 1):
        for j in range(1, POINTS + 1):
            tn = (k - 1) * period + j * period / POINTS
            s.doStep(t, tn - t)
            t = tn
        rows.append([t, *get(refs)])
    s.terminate()
    s.freeInstance()
    return np.array(rows)


def _me(fmu: Path) -> np.ndarray:
    """Model Exchange under FMPy's CVODE, output once per period."""
    period = 2 * np.pi / OMEGA
    r = fmpy.simulate_fmu(str(fmu), fmi_type="ModelExchange", stop_time=PERIODS * period, output_interval=period,
                          start_values={"F": F, "Omega": OMEGA}, output=list(COLUMNS))
    return np.column_stack([r["time"], *[r[c] for c in COLUMNS]])


RECORD = {"cs": _cs, "me": _me}


def _write(path: Path, data: np.ndarray) -> None:
    lines = [",".join(f'"{n}"' for n in ("time", *COLUMNS))]
    lines += [",".join(repr(float(v)) for v in row) for row in data]
    path.write_text("\n".join(lines) + "\n")


@pytest.fixture(scope="module")
def fmus23(fmus):
    from pysweep.toolchain import build_fmu

    return {2: fmus["nondimensional"], 3: build_fmu("nondimensional", fmi_version=3).path}


@pytest.mark.parametrize("fmi_type", ["cs", "me"])
@pytest.mark.parametrize("fmi_version", [2, 3])
def test_trajectory_equals_the_stored_reference_bit_for_bit(fmus23, fmi_version, fmi_type):
    ref = read_csv(str(DATA / f"nvai_F300_{fmi_type}_ref.csv"))
    got = RECORD[fmi_type](fmus23[fmi_version])
    assert got.shape == (len(ref), 1 + len(COLUMNS))
    diff = max(float(np.max(np.abs(got[:, j] - ref[n]))) for j, n in enumerate(("time", *COLUMNS)))
    same_toolchain = (DATA / "nvai_F300_toolchain.txt").read_text().strip() == toolchain()
    print(f"FMI {fmi_version} {fmi_type}: max |difference| from the stored reference {diff:.3g} "
          f"({'same' if same_toolchain else 'another'} toolchain)")
    if same_toolchain:
        assert diff == 0.0
    else:
        for j, n in enumerate(("time", *COLUMNS)):
            assert np.max(np.abs(got[:, j] - ref[n])) <= 1e-9 * max(1.0, np.ptp(ref[n])), n


if __name__ == "__main__":  # python tests/fmu/test_bit_identity.py FMI2.fmu FMI3.fmu
    fmu2, fmu3 = map(Path, sys.argv[1:3])
    for kind, record in RECORD.items():
        a, b = record(fmu2), record(fmu3)
        print(kind, "FMI 2 vs FMI 3: max |difference|", np.max(np.abs(a - b)))
        _write(DATA / f"nvai_F300_{kind}_ref.csv", a)
    (DATA / "nvai_F300_toolchain.txt").write_text(toolchain() + "\n")

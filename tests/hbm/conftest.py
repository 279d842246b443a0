import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))


def spec_rhs(t, y, P):
    """Independent oracle: the spec's corrected Eq. 4 (docs/model-spec.md), states
    (yH, yH', ya, ya', yN, yN'), written from the spec, not from the .mo file."""
    yH, vH, ya, va, yN, vN = y
    d = yH - yN
    aH = (-2 * P["zeta1"] * vH - yH - 2 * P["zeta2"] * (vH - va) - P["kr1"] * (yH - ya)
          - 2 * P["zeta3"] * (vH - vN) - P["kr2"] * d - P["krnl1"] * yH ** 3 - P["krnl2"] * d ** 3
          + P["F"] * P["Omega"] ** 2 * np.sin(P["Omega"] * t))
    aa = -P["alpha2"] * (P["kr3"] * ya + 2 * P["zeta4"] * va + P["kr1"] * (ya - yH) + 2 * P["zeta2"] * (va - vH))
    aN = -P["alpha"] * (2 * P["zeta3"] * (vN - vH) + P["kr2"] * (yN - yH) + P["krnl2"] * (yN - yH) ** 3)
    return np.array([vH, aH, va, aa, vN, aN])


def spec_jac(t, y, P):
    yH, vH, ya, va, yN, vN = y
    d = yH - yN
    J = np.zeros((6, 6))
    J[0, 1] = J[2, 3] = J[4, 5] = 1.0
    c = 3 * P["krnl2"] * d ** 2
    J[1] = [-1 - P["kr1"] - P["kr2"] - 3 * P["krnl1"] * yH ** 2 - c,
            -2 * (P["zeta1"] + P["zeta2"] + P["zeta3"]), P["kr1"], 2 * P["zeta2"], P["kr2"] + c, 2 * P["zeta3"]]
    a2 = P["alpha2"]
    J[3] = [a2 * P["kr1"], a2 * 2 * P["zeta2"], -a2 * (P["kr3"] + P["kr1"]), -a2 * 2 * (P["zeta4"] + P["zeta2"]), 0, 0]
    a = P["alpha"]
    J[5] = [a * (P["kr2"] + c), a * 2 * P["zeta3"], 0, 0, -a * (P["kr2"] + c), -a * 2 * P["zeta3"]]
    return J


SPEC = dict(zeta1=0.034, zeta2=0.13, zeta3=0.0083, zeta4=0.052, kr1=0.21, kr2=0.052, kr3=0.014,
            krnl1=3.27e-6, krnl2=1.90e-8, alpha=17.15, alpha2=1.12, F=100.0, Omega=1.6)


@pytest.fixture(scope="session")
def nvai():
    from pysweep.modelfunctions import ModelFunctions

    return ModelFunctions.from_name("nondimensional")


@pytest.fixture(scope="session")
def duffing():
    from pysweep.modelfunctions import ModelFunctions

    return ModelFunctions.from_name("duffing")

"""A foreign absorber with Model Exchange: a linear Den Hartog-tuned mass damper exported by CasADi
(``DaeBuilder.export_fmu``: FMI 3.0, Model Exchange only), with the absorber's ports (inputs xH,
vH, output FN). The PythonFMU tuned mass damper of ``tests/data/TunedMassDamper.py`` is
co-simulation only; this one can be integrated in pysweep's Model Exchange composition. Its
ports declare no units (the exporter writes none)."""
from __future__ import annotations

import math
from pathlib import Path

MU = 0.05  # mass ratio to the machine (m1 = 1 in the scaled model)
F_OPT = 1 / (1 + MU)  # Den Hartog: tuning ratio
ZETA_OPT = math.sqrt(3 * MU / (8 * (1 + MU) ** 3))  # Den Hartog: optimal damping ratio
# the values as the exporter writes them into the XML (6 significant digits): the FMU's own
TMD = {"m": float(f"{MU:.6g}"), "k": float(f"{MU * F_OPT ** 2:.6g}"), "c": float(f"{2 * ZETA_OPT * MU * F_OPT:.6g}")}


def tmd_me_fmu(out_dir: Path) -> Path:
    """m x'' = c (vH - x') + k (xH - x); FN = c (vH - x') + k (xH - x), the force the machine
    transmits into it (pysweep's absorber port convention); states x, v."""
    import casadi as ca

    from tests.casadi_fmus import _pack

    dae = ca.DaeBuilder("TMDcasadi")
    x = dae.add("x", {"start": 0.0, "initial": "exact"})
    v = dae.add("v", {"start": 0.0, "initial": "exact"})
    xH = dae.add("xH", "input", {"start": 0.0})
    vH = dae.add("vH", "input", {"start": 0.0})
    m = dae.add("m", "parameter", "tunable", {"start": MU})
    k = dae.add("k", "parameter", "tunable", {"start": MU * F_OPT ** 2})
    c = dae.add("c", "parameter", "tunable", {"start": 2 * ZETA_OPT * MU * F_OPT})
    FN = dae.add("FN", "output", {})
    force = c * (vH - v) + k * (xH - x)
    dae.eq(dae.der(x), v)
    dae.eq(dae.der(v), force / m)
    dae.eq(FN, force)
    return _pack(dae, Path(out_dir).resolve(), "TMDcasadi")

"""FMI 3.0 Model Exchange FMUs made by another exporter (CasADi's ``DaeBuilder.export_fmu``), for
the tests of the FMI access layer: the same NVAI model as our FMI 2.0 FMU (its right-hand side is
the CasADi graph of the Modelica model, ``pysweep.equations.modelfunctions.ModelFunctions``) and an
autonomous Van der Pol oscillator.

CasADi 3.8's exporter is experimental: it writes FMI 3.0 ME only; states need
``initial="exact"``; its helper variables (``__assign__der(x)__``) need
``variableNamingConvention="flat"`` to pass FMPy's validation; compiling needs the FMI 3.0
headers, taken from FMPy's ``c-code`` folder.
"""
from __future__ import annotations

import os
import zipfile
from pathlib import Path

import casadi as ca
import fmpy


def _pack(dae, out_dir: Path, name: str) -> Path:
    cwd = os.getcwd()
    out_dir.mkdir(parents=True, exist_ok=True)
    os.chdir(out_dir)
    try:
        files = dae.export_fmu({"no_warning": True})
        include = os.path.join(os.path.dirname(fmpy.__file__), "c-code")
        files = dae.compile_fmu(files, {"include_dirs": [include]})
        path = out_dir / f"{name}.fmu"
        with zipfile.ZipFile(path, "w") as z:
            for local, arc in files.items():
                data = Path(local).read_bytes()
                if local == "modelDescription.xml":
                    data = data.replace(b'variableNamingConvention="structured"', b'variableNamingConvention="flat"')
                z.writestr(arc.removeprefix("./"), data)
    finally:
        os.chdir(cwd)
    return path


def van_der_pol_fmu(out_dir: Path, mu: float = 1.0) -> Path:
    """x'' − μ(1 − x²)x' + x = 0 as states x, v (start 2, 0), parameter mu."""
    dae = ca.DaeBuilder("VanDerPol")
    x = dae.add("x", {"start": 2.0, "initial": "exact"})
    v = dae.add("v", {"start": 0.0, "initial": "exact"})
    m = dae.add("mu", "parameter", "tunable", {"start": float(mu)})
    dae.eq(dae.der(x), v)
    dae.eq(dae.der(v), m * (1 - x**2) * v - x)
    return _pack(dae, Path(out_dir), "VanDerPol")


def nvai_fmu(out_dir: Path) -> Path:
    """The nondimensional HIM–HAS–NVAI model, states and settable parameters named as in our FMU."""
    from pysweep.equations.modelfunctions import ModelFunctions

    mf = ModelFunctions.from_name("nondimensional")
    dae = ca.DaeBuilder("NVAIcasadi")
    t = dae.add("time", "independent", "continuous", {})
    xs = [dae.add(n, {"start": 0.0, "initial": "exact"}) for n in mf.state_names]
    ps = []
    for n in mf.parameter_names:
        if n in mf.settable_names:
            ps.append(dae.add(n, "parameter", "tunable", {"start": float(mf.defaults[n])}))
        else:  # a calculated parameter: substituted inside the graph, its entry is not used
            ps.append(ca.MX(float(mf.defaults.get(n, 0.0))))
    f = mf.casadi_function(t, ca.vertcat(*xs), ca.vertcat(*ps))[0]
    for i, xi in enumerate(xs):
        dae.eq(dae.der(xi), f[i])
    return _pack(dae, Path(out_dir), "NVAIcasadi")

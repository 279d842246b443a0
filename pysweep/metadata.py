"""CF-style ``units`` and ``long_name`` for every variable and coordinate of a result dataset, and
the model's identity (FMU sha256, model name) in its attributes.

``describe(ds, fmu=None)`` is applied by the writers (``pysweep.results.write_dataset``). Units
come from the model: a name the FMU declares (state, parameter, ``der(x)``) takes the FMU's
``unit`` (Modelica ``unit=``) and description; a quantity pysweep derives takes its unit from the
model's time and state units (``time`` is in s when the model declares SI units on its states,
otherwise the model is nondimensional and every quantity is "1"). A variable along the ``state``
(or ``variable``) axis whose states have different units gets the units in axis order, separated by
", " (CF has no per-element units; ``units_along`` names the axis). Attributes already present are
kept. Conventions: CF 1.10 (the ``Conventions`` attribute), section 3.1 (``units``, UDUNITS syntax;
"1" = dimensionless); every global attribute is a string or a number, structured ones JSON.

The FMU is identified by its file name and sha256 (``fmu_name``, ``fmu_sha256``), never by its
path: a file sent to someone else must not carry the writer's directory layout. The path is
logged (``pysweep.results``, level INFO) when a file is written.
"""
from __future__ import annotations

import json
from pathlib import Path

from pysweep._version import __version__
from pysweep.dynamics.forcing import declared_frequency
from pysweep.fmi.check import read_info
from pysweep.provenance import file_sha256

CF_CONVENTIONS = "CF-1.10"

# what pysweep derives: name -> (long_name, kind); kind picks the unit (see _unit_of_kind)
DERIVED = {
    "time": ("time", "time"),
    "t": ("time", "time"),
    "point": ("index of the sweep point", "1"),
    "period": ("index of the recorded forcing period", "1"),
    "extremum": ("index of the extremum", "1"),
    "exponent": ("index of the Lyapunov exponent (descending)", "1"),
    "state_exponent": ("index of the exponent of the non-autonomous part", "1"),
    "interval": ("index of the renormalisation interval", "1"),
    "block": ("index of the averaging block", "1"),
    "multiplier": ("index of the Floquet multiplier (modulus descending)", "1"),
    "coefficient": ("Fourier coefficient name (a0, a1, b1, ...)", "1"),
    "state": ("state name", "1"),
    "variable": ("recorded variable name", "1"),
    "coordinate": ("state whose extrema are recorded", "1"),
    "direction": ("sweep direction", "1"),
    "done": ("the point was computed (1) or not (0)", "1"),
    "column_done": ("the column was computed (1) or not (0)", "1"),
    "transient_state": ("state after the transient", "state"),
    "final_state": ("state at the end of the recording", "state"),
    "maxima": ("local maxima of the coordinate", "coordinate"),
    "minima": ("local minima of the coordinate", "coordinate"),
    "n_maxima": ("number of maxima found", "1"),
    "n_minima": ("number of minima found", "1"),
    "poincare": ("stroboscopic Poincare points (one per forcing period)", "state"),
    "amplitude": ("amplitude (half peak-to-peak)", "coordinate"),
    "stroboscopic_period": ("stroboscopic period in forcing periods (0 = not periodic)", "1"),
    "floquet_multiplier": ("largest Floquet multiplier modulus of the orbit found by shooting", "1"),
    "wall_time": ("wall-clock time", "s"),
    "exponents": ("Lyapunov exponents", "rate"),
    "lyapunov_spread": ("spread of the running Lyapunov estimate", "rate"),
    "spread": ("spread of the running Lyapunov estimate", "rate"),
    "uncertainty": ("expanded uncertainty of the Lyapunov exponent", "rate"),
    "lyapunov_uncertainty": ("expanded uncertainty of the Lyapunov exponent", "rate"),
    "uncertainty_statistical": ("statistical part of the Lyapunov uncertainty (batch means)", "rate"),
    "uncertainty_window": ("finite-window part of the Lyapunov uncertainty", "rate"),
    "uncertainty_d0": ("twin-separation part of the Lyapunov uncertainty", "rate"),
    "uncertainty_tolerance": ("integration-tolerance part of the Lyapunov uncertainty", "rate"),
    "uncertainty_floquet": ("difference-quotient part of the Floquet exponent uncertainty", "rate"),
    "block_exponents": ("Lyapunov exponents of each averaging block", "rate"),
    "history": ("running Lyapunov estimate after each renormalisation", "rate"),
    "lyapunov_class": ("class from the Lyapunov spectrum", "1"),
    "lyapunov_method": ("how the point's Lyapunov spectrum was computed", "1"),
    "classification": ("class code of the point", "1"),
    "lambda_max": ("largest Lyapunov exponent of the states", "rate"),
    "trajectory": ("trajectory samples of the states and their time derivatives", "trajectory"),
    "coefficients": ("harmonic balance Fourier coefficients", "state"),
    "multiplier_real": ("Floquet multiplier, real part", "1"),
    "multiplier_imag": ("Floquet multiplier, imaginary part", "1"),
    "hill_multiplier_real": ("Floquet multiplier by Hill's method, real part", "1"),
    "hill_multiplier_imag": ("Floquet multiplier by Hill's method, imaginary part", "1"),
    "dominant_modulus": ("modulus of the dominant Floquet multiplier", "1"),
    "stable": ("the periodic solution is stable (1) or not (0)", "1"),
    "n_solutions": ("number of periodic solutions on the continued branch", "1"),
    "n_stable": ("number of stable periodic solutions", "1"),
    "bifurcation": ("code of the bifurcation at the boundary (bifurcation_codes attribute)", "1"),
    "sweep_bifurcation": ("code of the first loss of stability along the forward-sweep path", "1"),
    "column_status": ("column status (0 ok, 1 step limit, 2 step below h_min)", "1"),
    "status": ("status", "1"),
    "message": ("message", "1"),
    "n_done": ("number of points computed", "1"),
    "n_steps": ("number of doStep calls", "1"),
    "success": ("the analysis succeeded (1) or not (0)", "1"),
    "settings": ("settings (JSON)", "1"),
}
# quantities in the unit of a parameter (the F axis): boundary F and jump F of the stability chart
PARAMETER_VALUED = {"boundary": "F", "sweep_boundary": "F", "first_jump": "F", "onset": "F"}


def _parameter_starts(path: str, mtime_ns: int) -> dict:
    info = read_info(path)  # the FMI layer's rule of what a parameter is
    return {n: info.variables[n].start for n in info.parameters if info.variables[n].start is not None}


def _model_units(path: str, mtime_ns: int) -> tuple[dict, dict, str, bool, tuple]:
    info = read_info(path)
    units = {n: v.unit or "1" for n, v in info.variables.items()}
    names = {n: v.description for n, v in info.variables.items() if v.description}
    states = info.states
    frequency = declared_frequency({n: info.variables[n].description for n in info.settable})
    if frequency is not None and units[frequency] == "1":
        units = dict.fromkeys(units, "1")
    dimensional = any(units.get(s, "1") not in ("1", "") for s in states)
    return units, names, info.model_name, dimensional, states


def _declared_units(path: str, mtime_ns: int) -> dict:
    info = read_info(path)  # its own unit or its declared type's (pysweep.fmi.file.Variable)
    return {n: v.unit for n, v in info.variables.items() if v.unit is not None}


def declared_units(fmu) -> dict:
    """The unit the FMU declares for each variable that declares one (``model_info`` gives "1" to
    the others)."""
    p = Path(fmu).resolve()
    return dict(_declared_units(str(p), p.stat().st_mtime_ns))


def parameter_defaults(fmu) -> dict:
    """The FMU's start value of every real parameter, by name."""
    p = Path(fmu).resolve()
    return dict(_parameter_starts(str(p), p.stat().st_mtime_ns))


def model_info(fmu) -> tuple[dict, dict, str, bool, tuple]:
    """(units by variable name, descriptions by name, model name, declares SI units, state names)."""
    p = Path(fmu).resolve()
    return _model_units(str(p), p.stat().st_mtime_ns)


def _unit_of_kind(kind: str, units: dict, dimensional: bool, labels: list[str] | None) -> tuple[str, str | None]:
    time_unit = "s" if dimensional else "1"
    if kind in ("1", "s"):
        return kind, None
    if kind == "time":
        return time_unit, None
    if kind == "rate":
        return ("s-1" if dimensional else "1"), None
    if labels:  # along the state / coordinate / variable axis
        per = [units.get(n, _derivative_unit(n, units, time_unit)) for n in labels]
        if len(set(per)) == 1:
            return per[0], None
        return ", ".join(per), kind
    return "1", None


def _derivative_unit(name: str, units: dict, time_unit: str) -> str:
    if name.startswith("der(") and name.endswith(")"):
        base = units.get(name[4:-1], "1")
        if time_unit == "1":
            return base
        return f"({base})/s" if base != "1" else "s-1"
    return "1"


def _global_attributes(ds) -> None:
    what = str(ds.attrs.get("kind", "result")).replace("_", " ")
    model = ds.attrs.get("model_name")
    ds.attrs.setdefault("Conventions", CF_CONVENTIONS)
    ds.attrs.setdefault("title", f"pysweep {what}" + (f" of {model}" if model else ""))
    ds.attrs.setdefault("source", f"pysweep {__version__}")
    ds.attrs.setdefault("history", f"written by pysweep {__version__}")


def describe(ds, fmu=None):
    """describe(ds, fmu=None) -> the dataset with ``units``/``long_name`` on every variable and
    coordinate, ``model_name``/``fmu_name``/``fmu_sha256`` and the CF global attributes
    (``Conventions``, ``title``, ``source``, ``history``) in its attributes, and no ``fmu_path``.

    ``fmu``: the FMU the result comes from (default: the dataset's ``fmu_path`` attribute, which is
    then removed). Without an FMU every quantity is taken as nondimensional ("1") except wall-clock
    times (s).
    """
    ds = ds.copy()
    fmu = fmu if fmu is not None else ds.attrs.get("fmu_path")
    ds.attrs.pop("fmu_path", None)
    units, names, dimensional, states = {}, {}, False, ()
    if fmu is not None and Path(fmu).is_file():
        units, names, model_name, dimensional, states = model_info(fmu)
        ds.attrs.setdefault("model_name", model_name)
        ds.attrs.setdefault("fmu_name", Path(fmu).name)
        ds.attrs.setdefault("fmu_sha256", file_sha256(fmu))
        if isinstance(ds.attrs.get("parameters"), str):
            # every parameter's value in the run: the ones set, and the FMU's start values of the rest
            # (not of an axis or variable of the dataset: a swept F has no single value)
            p = Path(fmu).resolve()
            starts = {k: v for k, v in _parameter_starts(str(p), p.stat().st_mtime_ns).items() if k not in ds.variables}
            ds.attrs["parameters"] = json.dumps({**starts, **json.loads(ds.attrs["parameters"])}, sort_keys=True)
    _global_attributes(ds)
    axis_of_kind = {"state": "state", "coordinate": "coordinate", "trajectory": "variable"}
    for name in list(ds.variables):
        var = ds[name]
        attrs = dict(var.attrs)
        if name == "period" and name not in ds.coords:  # a chart's data variable, not the period index
            long_name, unit = "stroboscopic period in forcing periods (0 = not periodic)", "1"
        elif name in DERIVED:
            long_name, kind = DERIVED[name]
            axis = axis_of_kind.get(kind)
            if kind == "coordinate" and "coordinate" not in var.dims and "state" in var.dims:
                axis = "state"
            labels = None
            if axis in ds.coords and axis in var.dims:
                labels = [str(x) for x in ds[axis].values]
            elif axis == "state" and "state" in var.dims and ds.sizes["state"] == len(states):
                labels = list(states)  # a dataset without the state coordinate: the FMU's order
            unit, along = _unit_of_kind(kind, units, dimensional, labels)
            if along is not None:
                attrs.setdefault("units_along", axis)
        elif name in PARAMETER_VALUED:
            long_name = f"{PARAMETER_VALUED[name]} at the {name.replace('_', ' ')}"
            unit = units.get(PARAMETER_VALUED[name], "1")
        else:  # a model variable (parameter axis, recorded output) or a name we do not know
            long_name = names.get(name, name.replace("_", " "))
            unit = units.get(name) or _derivative_unit(name, units, "s" if dimensional else "1")
        attrs.setdefault("long_name", long_name)
        attrs.setdefault("units", unit)
        ds[name].attrs.update(attrs)
    return ds

"""One time simulation of an FMU (any FMI 2.0 FMU; ours or someone else's), with parameters and
start values set by name, written as CSV or NetCDF and plotted."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import fmpy
import numpy as np
import xarray as xr
from fmpy import read_model_description

from pysweep.errors import InputError, UnknownNameError
from pysweep.plotting import pyplot, save_figure
from pysweep.provenance import provenance_attrs
from pysweep.results import atomic_output, write_dataset


@dataclass(frozen=True)
class SimulationResult:
    """Result of ``simulate``.

    Attributes:
        time: shape (n_samples,).
        values: name -> array of shape (n_samples,), for each recorded variable.
        fmu_path, fmi_type, parameters (the values set), start_values (the values set), settings.
        success, status, message: as in scipy.integrate (status 0: finished).
    """

    time: np.ndarray
    values: dict[str, np.ndarray]
    fmu_path: Path
    fmi_type: str
    parameters: dict[str, float]
    start_values: dict[str, float]
    settings: dict = field(default_factory=dict)
    success: bool = True
    status: int = 0
    message: str = "the simulation reached stop_time"

    def to_dataset(self):


        ds = xr.Dataset({k: ("time", v) for k, v in self.values.items()}, coords={"time": self.time})
        ds.attrs.update(provenance_attrs({**self.settings, "start_values": self.start_values},
                                         self.fmu_path, self.parameters))
        return ds

    def write(self, path: str | Path) -> Path:
        """Write as CSV (``.csv``), NetCDF (``.nc``) or Zarr (``.zarr``), atomically (a kill
        during the write keeps the previous file)."""
        path = Path(path)
        if path.suffix == ".csv":
            names = list(self.values)
            data = np.column_stack([self.time] + [self.values[n] for n in names])
            with atomic_output(path) as tmp:
                np.savetxt(tmp, data, delimiter=",", header=",".join(["time"] + names), comments="")
        elif path.suffix in (".nc", ".zarr"):
            write_dataset(self.to_dataset(), path)
        else:
            raise InputError(f"unknown result format {path.suffix!r} for {path}", value=str(path),
                             rule="the file ends in .csv, .nc or .zarr", fix="e.g. --output result.nc")
        return path


def variable_names(model_description) -> dict[str, object]:
    return {v.name: v for v in model_description.modelVariables}


def state_names(model_description) -> list[str]:
    """The continuous states, in the order of the ModelStructure's <Derivatives>."""
    return [u.variable.derivative.name for u in model_description.derivatives]


def check_names(model_description, parameters: dict, start_values: dict) -> None:
    """Raise UnknownNameError for a parameter or start value the FMU does not have (or cannot set)."""
    variables = variable_names(model_description)
    settable_params = [n for n, v in variables.items() if v.causality in ("parameter", "input")]
    for name in parameters:
        if name not in settable_params:
            raise UnknownNameError(name, "parameter", settable_params)
    states = state_names(model_description)
    startable = states + [n for n, v in variables.items()
                          if v.initial in ("exact", "approx") and v.causality not in ("parameter",) and n not in states]
    for name in start_values:
        if name not in startable:
            raise UnknownNameError(name, "start value", startable)


def simulate(
    fmu_path: str | Path,
    *,
    stop_time: float = 100.0,
    start_time: float = 0.0,
    parameters: dict[str, float] | None = None,
    start_values: dict[str, float] | None = None,
    output: list[str] | None = None,
    output_interval: float | None = None,
    tolerance: float = 1e-8,
    fmi_type: str = "CoSimulation",
) -> SimulationResult:
    """simulate(fmu_path; stop_time=100, parameters=None, start_values=None, output=None,
    output_interval=None, tolerance=1e-8, fmi_type="CoSimulation") -> SimulationResult

    Run one simulation of an FMU with FMPy. With ``fmi_type="CoSimulation"`` the FMU's own
    integrator runs (ours: Dormand–Prince 5(4) at ``tolerance``); with ``"ModelExchange"`` FMPy's
    CVODE does. ``output`` defaults to the continuous states.

    Raises:
        UnknownNameError: a parameter or start value the FMU does not have.
        InputError: stop_time not after start_time, a non-positive output_interval.
    """

    fmu_path = Path(fmu_path)
    parameters, start_values = dict(parameters or {}), dict(start_values or {})
    if not stop_time > start_time:
        raise InputError(f"stop_time {stop_time} is not after start_time {start_time}", value=stop_time,
                         rule="stop_time > start_time", fix="give a later --stop-time")
    if not tolerance > 0:
        raise InputError(f"tolerance {tolerance!r} is not positive", value=tolerance,
                         rule="the integrator's relative tolerance is > 0", fix="e.g. --tolerance 1e-8")
    if output_interval is not None and not output_interval > 0:
        raise InputError(f"output_interval {output_interval} is not positive", value=output_interval,
                         rule="output_interval > 0", fix="e.g. --output-interval 0.01")
    md = read_model_description(str(fmu_path))
    check_names(md, parameters, start_values)
    if output is None:
        output = state_names(md)
    else:
        known = list(variable_names(md))
        for name in output:
            if name not in known:
                raise UnknownNameError(name, "variable", known)
    if output_interval is None:
        output_interval = (stop_time - start_time) / 2000
    rec = fmpy.simulate_fmu(
        str(fmu_path), start_time=start_time, stop_time=stop_time, relative_tolerance=tolerance,
        output_interval=output_interval, start_values={**parameters, **start_values}, output=output,
        fmi_type=fmi_type, validate=False,
    )
    return SimulationResult(
        time=np.asarray(rec["time"], dtype=float),
        values={n: np.asarray(rec[n], dtype=float) for n in output},
        fmu_path=fmu_path, fmi_type=fmi_type, parameters=parameters, start_values=start_values,
        settings={"stop_time": stop_time, "start_time": start_time, "tolerance": tolerance,
                  "output_interval": output_interval, "fmi_type": fmi_type},
    )


def plot_simulation(result: SimulationResult, path: str | Path, variables: list[str] | None = None) -> Path:

    plt = pyplot()
    names = variables or list(result.values)
    fig, axes = plt.subplots(len(names), 1, sharex=True, figsize=(8, 1.6 * len(names) + 1), squeeze=False)
    for ax, name in zip(axes[:, 0], names):
        ax.plot(result.time, result.values[name], lw=0.7)
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("time")
    fig.suptitle(f"{result.fmu_path.name} ({result.fmi_type})", fontsize=9)
    fig.tight_layout()
    return save_figure(fig, path, dpi=120)

"""One time simulation of an FMU (any FMI 2.0 or 3.0 FMU; ours or someone else's), with parameters
and start values set by name, written as CSV or NetCDF and plotted. It stands on the FMI access
layer (``pysweep.fmi.system.FMUSystem``), so the states, parameters and interface follow the same
rule as every other analysis."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import xarray as xr

from pysweep.errors import FMICallError, InputError, UnknownNameError
from pysweep.fmi import FMUFile
from pysweep.fmi.system import FMUSystem, open_system
from pysweep.provenance import provenance_attrs
from pysweep.results import atomic_output, write_dataset
from pysweep.timedomain.inputs import InputDriver


@dataclass(frozen=True)
class SimulationResult:
    """Result of ``simulate``.

    Attributes:
        time: shape (n_samples,).
        values: name -> array of shape (n_samples,), for each recorded variable.
        fmu_path, fmi_type (the interface used), parameters (the values set), start_values (the
        values set), settings (with ``interface``, ``interface_reason``, ``t_reached``).
        success, status, message: as in scipy.integrate (status 0: finished; 1: the FMU stopped
        early, at ``settings["t_reached"]``).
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


def _interface_of(fmi_type: str | None, interface: str | None) -> str | None:
    legacy = {"CoSimulation": "co-simulation", "ModelExchange": "model-exchange"}
    if interface is None and fmi_type is not None:
        if fmi_type not in legacy:
            raise InputError(f"fmi_type {fmi_type!r} is not CoSimulation or ModelExchange", value=fmi_type,
                             rule="fmi_type = CoSimulation | ModelExchange (or interface=...)",
                             fix="interface='co-simulation'")
        return legacy[fmi_type]
    return interface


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
    interface: str | None = None,
    states: list[str] | None = None,
    fmi_type: str | None = None,
    inputs: dict | None = None,
) -> SimulationResult:
    """simulate(fmu_path; stop_time=100, start_time=0, parameters=None, start_values=None,
    output=None, output_interval=None, tolerance=1e-8, interface=None, states=None)
    -> SimulationResult

    One simulation of an FMU through ``FMUSystem`` (the FMI access layer): co-simulation steps the
    FMU's own solver (ours: Dormand–Prince 5(4) at ``tolerance``), model exchange integrates the
    FMU's derivatives with pysweep's DOP853 at ``tolerance``; ``interface=None`` follows
    ``FMUSystem``'s rule (``settings["interface_reason"]`` says which). ``output`` defaults to the
    continuous states, sampled every ``output_interval`` (default (stop − start)/2000).
    ``fmi_type`` ("CoSimulation" / "ModelExchange") is the older name of ``interface``.
    ``inputs`` ({name: ``pysweep.timedomain.inputs.Signal``}) drives inputs of the FMU over the run, updated at
    every output point (``pysweep.timedomain.inputs.InputDriver``: held, or interpolated where the FMU can).

    A run the FMU stops early (a Discard/Error, a non-finite state) is returned with
    ``success=False``, ``status=1``, the samples up to the time reached and the FMU's message.

    Raises:
        UnknownNameError: a parameter, start value or output the FMU does not have.
        InputError: stop_time not after start_time, non-finite times or a non-positive
            output_interval or tolerance.
    """
    parameters, start_values = dict(parameters or {}), dict(start_values or {})
    for name, v in (("start_time", start_time), ("stop_time", stop_time)):
        if not isinstance(v, (int, float, np.floating)) or not math.isfinite(v):
            raise InputError(f"{name} = {v!r} is not a finite number", value=v, rule=f"{name} is finite",
                             fix="e.g. --stop-time 200")
    if not stop_time > start_time:
        raise InputError(f"stop_time {stop_time} is not after start_time {start_time}", value=stop_time,
                         rule="stop_time > start_time", fix="give a later --stop-time")
    if not (tolerance > 0 and math.isfinite(tolerance)):
        raise InputError(f"tolerance {tolerance!r} is not positive", value=tolerance,
                         rule="the integrator's relative tolerance is > 0", fix="e.g. --tolerance 1e-8")
    if output_interval is not None and not (output_interval > 0 and math.isfinite(output_interval)):
        raise InputError(f"output_interval {output_interval} is not positive", value=output_interval,
                         rule="output_interval > 0", fix="e.g. --output-interval 0.01")
    if output_interval is None:
        output_interval = (stop_time - start_time) / 2000
    n_out = int(math.floor((stop_time - start_time) / output_interval + 1e-9))
    if n_out > 10_000_000:
        raise InputError(f"{n_out} output points are too many", value=output_interval,
                         rule="at most 1e7 samples", fix="a larger --output-interval")
    if str(fmu_path).lower().endswith(".ssp"):  # a system of component FMUs (pysweep.fmi.composed)
        system = open_system(fmu_path, tolerance=tolerance, interface=_interface_of(fmi_type, interface), states=states)
        fmu = system.file
    else:
        fmu = FMUFile(fmu_path)
        if states is None and not fmu.info.states:  # a co-simulation FMU without declared derivatives
            states = [n for n in start_values if n in fmu.info.startable] or None
        system = FMUSystem(fmu, tolerance=tolerance, interface=_interface_of(fmi_type, interface), states=states)
    try:
        variables = list(fmu.info.variables)
        for name in parameters:  # each refused as the system names its parameters (an SSP: Component.name too)
            system.parameter_value(name)
        startable = list(system.state_names) + [n for n in fmu.info.startable if n not in system.state_names]
        for name in start_values:
            if name not in startable:
                raise UnknownNameError(name, "start value", startable)
        output = list(system.state_names) if output is None else list(output)
        for name in output:
            if name not in variables:
                raise UnknownNameError(name, "variable", variables)
        state_starts = {n: v for n, v in start_values.items() if n in system.state_names}
        system.configure(parameters, {n: v for n, v in start_values.items() if n not in state_starts})
        driver = InputDriver(system, inputs, start_time, stop_time) if inputs else None
        x0 = system.default_state.copy()
        for n, v in state_starts.items():
            x0[system.state_index(n)] = v
        times = start_time + output_interval * np.arange(n_out + 1)
        if times[-1] < stop_time - 1e-12 * max(1.0, abs(stop_time)):
            times = np.append(times, stop_time)
        times[-1] = min(times[-1], stop_time)
        values = np.full((len(times), len(output)), np.nan)
        success, status, message, k_done = True, 0, "the simulation reached stop_time", 0
        try:
            system.reinit(x0, start_time)
            if driver:  # u(t_k) at each output point t_k, held (or interpolated) up to t_k+1
                driver.step(float(times[0]), float(times[min(1, len(times) - 1)]))
            values[0] = system.read(output)
            k_done = 1
            for k in range(1, len(times)):
                system.advance_to(float(times[k]))
                if driver:
                    driver.step(float(times[k]), float(times[min(k + 1, len(times) - 1)]))
                row = system.read(output)
                if not np.all(np.isfinite(row)):
                    raise FMICallError("GetReal", 2, f"non-finite values at t = {times[k]:.17g}")
                values[k] = row
                k_done = k + 1
        except FMICallError as exc:
            success, status = False, 1
            message = (f"the FMU stopped at t = {times[k_done - 1] if k_done else start_time:.6g} (the last "
                       f"output point reached) of stop_time {stop_time:g}: {exc.message}")
        settings = {"stop_time": stop_time, "start_time": start_time, "tolerance": tolerance,
                    "output_interval": output_interval, **system.settings, **(driver.settings if driver else {}),
                    "t_reached": float(times[k_done - 1]) if k_done else float(start_time)}
    finally:
        system.close()
    return SimulationResult(
        time=times[:k_done].copy(), values={n: values[:k_done, i].copy() for i, n in enumerate(output)},
        fmu_path=Path(fmu.path), fmi_type=settings["interface"], parameters=parameters, start_values=start_values,
        settings=settings, success=success, status=status, message=message,
    )


def plot_simulation(result: SimulationResult, path: str | Path, variables: list[str] | None = None) -> Path:
    """The time series of a result, with units and a title naming the model (``pysweep.plots.timedomain``)."""
    from pysweep.plots.timedomain import plot_simulation as plot

    return plot(result, path, variables=variables)

"""Run an ``.ssp`` in existing co-simulation masters, as their users would, and return the
samples as arrays: FMPy's fixed-step SSP runner (``fmpy.ssp.simulation.simulate_ssp``) and OSP
libcosim (``libcosimpy``, ``CosimExecution.from_ssp_file``).

Both are fixed-step Jacobi masters: every component steps over [t, t + h] with its inputs held
at the values its sources had at t, so the coupling error is first order in the macro step h
(unless a master passes input derivatives to components that can interpolate them). libcosim
runs in a child process: libcosimpy 0.0.6 crashes the process on some FMUs (any FMI 3.0 one),
and a crash must be a reported failure, not the end of the caller. OMSimulator, the
OpenModelica SSP master, reads the same files where it is installed (it is not installable
here, so it is not run by the tests).

Two facts about the masters these functions correct for, each tested:

- FMPy labels each recorded row with the start of the step but records the outputs at its end;
  ``run_fmpy`` reports the end time. It also applies no parameter binding of the SSD itself
  (only a ``parameter_set`` argument); ``run_fmpy`` passes the SSP's default set.
- libcosim's step sizes and times are integer nanoseconds of the model's time axis;
  ``run_libcosim`` takes the step in model time units and refuses one that is not a whole number
  of nanoseconds.
"""
from __future__ import annotations

import json
import math
import subprocess
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pysweep.errors import InputError, PysweepError, ToolchainError
from pysweep.fmi.ssp.ssd import read_ssp


@dataclass(frozen=True)
class MasterResult:
    """Samples of a co-simulation run: ``values["Component.name"]`` at ``time`` (the ends of the
    macro steps), with the master's name and the macro step. Pure data, without
    success/status/message: a run that fails raises (``PysweepError``), so a result is a whole run."""

    master: str
    time: np.ndarray
    values: dict
    step_size: float
    settings: dict = field(default_factory=dict)


def _check_times(stop_time: float, step_size: float) -> int:
    if not (math.isfinite(step_size) and step_size > 0):
        raise InputError(f"macro step {step_size!r} is not positive", value=step_size, rule="0 < step size",
                         fix="e.g. step_size=0.01")
    if not (math.isfinite(stop_time) and stop_time > 0):
        raise InputError(f"stop time {stop_time!r} is not positive", value=stop_time, rule="0 < stop time",
                         fix="e.g. stop_time=100")
    n = round(stop_time / step_size)
    if abs(n * step_size - stop_time) > 1e-9 * stop_time or n < 1:
        raise InputError(f"stop time {stop_time} is not a whole number of macro steps {step_size}",
                         value=stop_time, rule="stop_time = n * step_size", fix="choose a step that divides it")
    return n


def _require_masters(system) -> None:
    """FMPy's and libcosim's SSP runners execute FMI 2.0 co-simulation components only."""
    from pysweep.fmi.ssp.interface import require_co_simulation

    for c in system.components:
        if c.interface is not None:
            require_co_simulation(c.interface, c.name)


def _fmpy_parameter_set(system):
    from fmpy.ssp.ssd import Parameter
    from fmpy.ssp.ssd import ParameterSet as FMPyParameterSet

    ps = FMPyParameterSet(name="pysweep")
    ps.parameters = [Parameter(name=k, type="Real", value=v) for k, v in system.parameters.items()]
    return ps


def run_fmpy(ssp_path, *, stop_time: float, step_size: float, variables=None) -> MasterResult:
    """``fmpy.ssp.simulation.simulate_ssp`` over [0, stop_time] with macro step ``step_size`` and
    the SSP's default parameter set; ``variables`` ("Component.name", default: every connector)."""
    from fmpy.ssp.simulation import simulate_ssp

    n = _check_times(stop_time, step_size)
    with tempfile.TemporaryDirectory(prefix="pysweep-ssp-") as tmp:
        system = read_ssp(ssp_path, tmp)
        _require_masters(system)
    transformed = next((c for c in system.connections if (c.factor, c.offset) != (1.0, 0.0)), None)
    if transformed is not None:  # FMPy 0.3's reader looks for it in the wrong namespace, its runner never applies it
        raise InputError(f"the connection {transformed.start} -> {transformed.end} has a linear transformation "
                         f"(factor {transformed.factor!r}, offset {transformed.offset!r}), which FMPy's SSP runner "
                         "ignores", value=f"{transformed.start} -> {transformed.end}",
                         rule="FMPy runs SSPs whose connections copy values unchanged",
                         fix="run it in libcosim (run_libcosim) or in pysweep (--ssp), which apply it")
    # FMPy steps while time < stop_time with time += h: stop half a step early to get n steps
    rows = simulate_ssp(str(ssp_path), start_time=0.0, stop_time=(n - 0.5) * step_size, step_size=step_size,
                        parameter_set=_fmpy_parameter_set(system))
    names = [c for c in rows.dtype.names if c != "time"] if variables is None else list(variables)
    missing = [v for v in names if v not in rows.dtype.names]
    if missing:
        raise InputError(f"{missing[0]} is not a connector of the SSP", value=missing[0],
                         rule="variables are Component.connector names of the SSD",
                         fix=f"one of {', '.join(c for c in rows.dtype.names if c != 'time')}")
    if len(rows) != n:
        raise PysweepError(f"FMPy ran {len(rows)} macro steps instead of {n}")
    time = step_size * np.arange(1, n + 1)  # the rows hold the values at the end of each step
    return MasterResult("fmpy", time, {v: np.asarray(rows[v], float) for v in names}, step_size,
                        {"parameter_set": "the SSP's default set, passed as parameter_set"})


_LIBCOSIM_CHILD = r"""
import json, sys
import numpy as np
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver

args = json.loads(sys.argv[1])
log_output_level(CosimLogLevel.ERROR)
ex = CosimExecution.from_ssp_file(ssp_path=args["ssp"], step_size=args["step_ns"])
observer = CosimObserver.create_last_value()
ex.add_observer(observer)
slaves = {s.name.decode(): s.index for s in ex.slave_infos()}
refs = []
for name in args["variables"]:
    element, _, var = name.partition(".")
    index = slaves[element]
    vr = {v.name.decode(): v.reference for v in ex.slave_variables(index)}[var]
    refs.append((index, vr))
out = np.empty((args["n"], len(refs)))
for k in range(args["n"]):
    if not ex.step():
        raise SystemExit(f"libcosim failed at step {k + 1}")
    for j, (index, vr) in enumerate(refs):
        out[k, j] = observer.last_real_values(index, [vr])[0]
np.save(args["out"], out)
"""


def run_libcosim(ssp_path, *, stop_time: float, step_size: float, variables, timeout: float = 600) -> MasterResult:
    """libcosim (``libcosimpy``) over [0, stop_time] with macro step ``step_size``, in a child
    process; ``variables`` are "Component.name". Its default parameter set is the first binding
    of each component, which is the SSP's default set.

    Raises:
        ToolchainError: libcosimpy is not installed.
        PysweepError: the run failed or the child process crashed (its exit status and stderr).
    """
    import importlib.util

    if importlib.util.find_spec("libcosimpy") is None:
        raise ToolchainError("libcosimpy is not installed", missing="libcosimpy",
                             fix="pip install libcosimpy (a test extra of pysweep)")
    n = _check_times(stop_time, step_size)
    step_ns = round(step_size * 1e9)
    if step_ns < 1 or abs(step_ns - step_size * 1e9) > 1e-6 * step_size * 1e9:
        raise InputError(f"macro step {step_size} is not a whole number of nanoseconds", value=step_size,
                         rule="libcosim counts time in integer nanoseconds", fix="round the step to 1e-9")
    variables = list(variables)
    with tempfile.TemporaryDirectory(prefix="pysweep-ssp-") as tmp:
        _require_masters(read_ssp(ssp_path, tmp))
    with tempfile.TemporaryDirectory(prefix="pysweep-libcosim-") as tmp:
        out = Path(tmp) / "values.npy"
        args = {"ssp": str(Path(ssp_path).resolve()), "step_ns": step_ns, "n": n, "variables": variables,
                "out": str(out)}
        proc = subprocess.run([sys.executable, "-c", _LIBCOSIM_CHILD, json.dumps(args)], capture_output=True,
                              text=True, timeout=timeout)
        if proc.returncode != 0 or not out.is_file():
            tail = (proc.stderr or proc.stdout).strip().splitlines()[-1:] or [""]
            raise PysweepError(f"libcosim failed on {Path(ssp_path).name} (exit status {proc.returncode}"
                               f"{', a crash' if proc.returncode < 0 else ''}): {tail[0][:300]}")
        data = np.load(out)
    time = step_ns * 1e-9 * np.arange(1, n + 1)
    return MasterResult("libcosim", time, {v: data[:, j].copy() for j, v in enumerate(variables)}, step_size,
                        {"step_ns": step_ns})

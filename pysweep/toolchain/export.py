"""An exchange package: an FMU with its reference result, options file and README, laid out as the
FMI cross-check repository lays out a tool's FMUs, so that a colleague can run it in their importer
and compare.

Layout (``fmi_version`` "2.0"/"3.0", ``fmi_type`` "cs"/"me", platform "linux64")::

    <out>/fmus/<fmi_version>/<fmi_type>/<platform>/pysweep/<version>/<Model>/
        <Model>.fmu        the FMU (pysweep build)
        <Model>_ref.csv    the reference result: time and every output, quoted names, comma-separated
        <Model>_ref.opt    StartTime, StopTime, StepSize, RelTol of the reference run
        <Model>_in.csv     the input signals (only if inputs are given)
        ReadMe.md          how the reference was computed and how to compare against it

The reference is computed by FMPy (a different importer from the FMU's authors' own code path:
FMPy drives the FMU through its C API) with the FMU's own Co-Simulation integrator (``cs``) or FMPy's
CVODE on Model Exchange (``me``), at the stated tolerance and output step. Files are written to a
temporary folder and moved into place, so a failed export leaves no partial package.
``fmpy.cross_check.validate_vendor_repo.validate_test_fmu`` checks the layout (a test does).
"""
from __future__ import annotations

import contextlib
import io
import logging
import math
import os
import shutil
import tempfile
from dataclasses import dataclass
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import fmpy
import numpy as np
from fmpy import read_model_description

from pysweep.errors import InputError
from pysweep.toolchain.builder import build_fmu
from pysweep.toolchain.untrusted import markdown_text

PLATFORM = "linux64"


def _pysweep_version() -> str:
    try:
        return version("pysweep-fmu")
    except PackageNotFoundError:  # a source tree on sys.path, not installed
        return "0+unknown"


__version__ = _pysweep_version()
#: the cross-check rules limit a reference CSV to 1 MB; this many rows stay well below it
MAX_ROWS = 2000
#: bytes per value of the reference while it is computed and written (FMPy's record, the CSV text)
BYTES_PER_VALUE = 40
DEFAULT_BUDGET = 4e9


@dataclass(frozen=True)
class ExportResult:
    """Where ``export_fmu`` wrote the package (``directory``) and its files. Pure data, without
    success/status/message: an export that fails raises, so a result names files that were written."""

    directory: Path
    fmu: Path
    reference: Path
    options: Path
    readme: Path
    inputs: Path | None
    start_time: float
    stop_time: float
    step_size: float
    tolerance: float


def _fmt(x: float) -> str:
    return repr(float(x))


def export_fmu(
    model: str | None,
    out_dir: str | Path = "results/export",
    *,
    mo_path: str | Path | None = None,
    fmi_version: int = 2,
    fmi_type: str = "cs",
    parameters: dict[str, float] | None = None,
    inputs: dict[str, float] | None = None,
    stop_time: float | None = None,
    step_size: float | None = None,
    tolerance: float | None = None,
    cache_dir: str | Path | None = None,
    budget: float | None = DEFAULT_BUDGET,
) -> ExportResult:
    """Build the FMU of ``model`` and lay it out with a reference result in the FMI cross-check
    layout under ``out_dir``.

    Args:
        model, mo_path, cache_dir: as for ``pysweep.toolchain.build_fmu``.
        fmi_version: 2 or 3.
        fmi_type: "cs" (the FMU's own integrator) or "me" (FMPy's CVODE).
        parameters: start values of parameters for the reference run (listed in the README: the
            cross-check layout has no parameter file).
        inputs: constant values of inputs (``{"Fext": 10.0}``), written to ``<Model>_in.csv``.
        stop_time, step_size, tolerance: default: the model's DefaultExperiment (the output step is
            coarsened, if needed, so that the reference has at most ``MAX_ROWS`` rows).
        budget: the most bytes the reference may take in memory or on disk, by its estimate
            (``BYTES_PER_VALUE`` per value) made before the simulation; None: no limit.

    The reference records every output of the FMU; an FMU without outputs gets its continuous
    states instead (the README says which), and one with neither is refused.

    Returns:
        ExportResult with the paths written.

    Raises:
        InputError: unknown fmi_type, a bad time grid, a name that is not a parameter/input, nothing
            to record, or an estimate above ``budget``.
    """
    if fmi_type not in ("cs", "me"):
        raise InputError(f"unknown FMI type {fmi_type!r}", value=fmi_type, rule="fmi_type is 'cs' or 'me'",
                         fix="use --fmi-type cs or --fmi-type me")
    built = build_fmu(model, mo_path=mo_path, cache_dir=cache_dir, fmi_version=fmi_version)
    md = read_model_description(str(built.path))
    by = {v.name: v for v in md.modelVariables}
    for what, values, causality in (("parameter", parameters, "parameter"), ("input", inputs, "input")):
        for name in values or {}:
            if name not in by or by[name].causality != causality:
                known = sorted(v.name for v in md.modelVariables if v.causality == causality)
                raise InputError(f"{name!r} is not a {what} of {md.modelName}", value=name,
                                 rule=f"a {what} of the model", fix=f"one of {', '.join(known)}")
    de = md.defaultExperiment
    start = float(de.startTime) if de and de.startTime is not None else 0.0
    stop = float(stop_time if stop_time is not None else (de.stopTime if de and de.stopTime else 1.0))
    tol = float(tolerance if tolerance is not None else (de.tolerance if de and de.tolerance else 1e-8))
    if not (stop > start and tol > 0):
        raise InputError(f"stop time {stop} / tolerance {tol} are not usable", value=stop,
                         rule="stop_time > start time and tolerance > 0", fix="e.g. --stop-time 100 --tolerance 1e-8")
    step = step_size if step_size is not None else (float(de.stepSize) if de and de.stepSize else (stop - start) / 500)
    if step_size is None and (stop - start) / step > MAX_ROWS:
        step = (stop - start) / MAX_ROWS
    if not (0 < step <= stop - start):
        raise InputError(f"step size {step} does not fit in [{start}, {stop}]", value=step,
                         rule="0 < step_size <= stop_time - start_time", fix="choose a smaller --step-size")

    name = md.coSimulation.modelIdentifier if md.coSimulation else md.modelExchange.modelIdentifier
    version_dir = "2.0" if fmi_version == 2 else "3.0"
    target = Path(out_dir) / "fmus" / version_dir / fmi_type / PLATFORM / "pysweep" / __version__ / name
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    recorded = outputs or [u.variable.derivative.name for u in md.derivatives if u.variable.derivative is not None]
    if not recorded:
        raise InputError(f"{md.modelName} has no outputs and no continuous states: a reference result would hold "
                         "only the time", value=md.modelName, rule="the reference records the outputs (or the states)",
                         fix="declare outputs in the model (Modelica `output Real y`)")
    rows = math.floor((stop - start) / step + 1e-9) + 2
    size = float(rows) * (1 + len(recorded)) * BYTES_PER_VALUE
    if budget is not None and size > budget:
        raise InputError(f"the reference result of {rows:.3g} rows x {1 + len(recorded)} columns needs about "
                         f"{size / 1e9:.3g} GB of memory or output, above the budget of {budget / 1e9:.3g} GB",
                         value=size, rule="a run's estimated size is at most --budget",
                         fix=f"use a larger --step-size or a shorter --stop-time, or allow it with --budget "
                         f"{size * 1.1 / 1e9:.2g}GB")
    input_signal = None
    if inputs:
        input_signal = np.array([tuple([start, *inputs.values()]), tuple([stop, *inputs.values()])],
                                dtype=[("time", float)] + [(k, float) for k in inputs])
    result = _simulate_logged(str(built.path), start_time=start, stop_time=stop, output_interval=step,
                               relative_tolerance=tol, start_values=dict(parameters or {}), input=input_signal,
                               output=recorded, fmi_type="CoSimulation" if fmi_type == "cs" else "ModelExchange")

    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{name}.", dir=target.parent))
    try:
        shutil.copy(built.path, tmp / f"{name}.fmu")
        _write_csv(tmp / f"{name}_ref.csv", result)
        (tmp / f"{name}_ref.opt").write_text(
            f"StartTime, {_fmt(start)}\nStopTime, {_fmt(stop)}\nStepSize, {_fmt(step)}\nRelTol, {_fmt(tol)}\n")
        if input_signal is not None:
            _write_csv(tmp / f"{name}_in.csv", input_signal)
        (tmp / "ReadMe.md").write_text(_readme(md, name, fmi_type, start, stop, step, tol, parameters, inputs, outputs,
                                               recorded))
        if target.exists():
            shutil.rmtree(target)
        os.replace(tmp, target)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp)
    return ExportResult(target, target / f"{name}.fmu", target / f"{name}_ref.csv", target / f"{name}_ref.opt",
                        target / "ReadMe.md", target / f"{name}_in.csv" if inputs else None, start, stop, step, tol)


def _write_csv(path: Path, data: np.ndarray) -> None:
    names = data.dtype.names
    lines = [",".join(f'"{n}"' for n in names)]
    lines += [",".join(repr(float(row[n])) for n in names) for row in data]
    path.write_text("\n".join(lines) + "\n")


def _simulate_logged(*args, **kwargs):
    """fmpy.simulate_fmu with the FMU's log messages (which fmpy's default callback prints) sent to
    ``logging`` (stderr) instead of stdout. Not through ``simulate_fmu(logger=...)``: fmpy installs
    that callback as its one process-wide logger proxy, which dangles once the run's callback is
    freed and crashes the next FMU that logs through fmpy's default callbacks."""
    out = io.StringIO()
    try:
        with contextlib.redirect_stdout(out):
            return fmpy.simulate_fmu(*args, **kwargs)
    finally:
        _log_fmu_lines(out.getvalue())


def _log_fmu_lines(text: str) -> None:
    log = logging.getLogger("pysweep.fmu")
    for line in text.splitlines():
        if line.strip():
            log.log(logging.INFO if line.startswith("[OK]") else logging.WARNING, "export reference run: %s", line)


def _readme(md, name, fmi_type, start, stop, step, tol, parameters, inputs, outputs, recorded) -> str:
    kind = ("Co-Simulation, the FMU's own Dormand–Prince 5(4) integrator" if fmi_type == "cs"
            else "Model Exchange, FMPy's CVODE")
    changed = ", ".join(f"{markdown_text(k)} = {v:g}" for k, v in (parameters or {}).items()) or "none (the declared start values)"
    inp = ", ".join(f"{markdown_text(k)} = {v:g} (constant, `{name}_in.csv`)" for k, v in (inputs or {}).items()) or "none"
    return f"""# {markdown_text(md.modelName)}

{markdown_text(md.description or "")}

Exported by pysweep {__version__} (FMI {md.fmiVersion}, {'cs' if fmi_type == 'cs' else 'me'}, {PLATFORM}).
The FMU carries its Modelica sources and documentation in `documentation/`.

## Reference result

`{name}_ref.csv` was computed with FMPy {fmpy.__version__} ({kind}):
start {start:g}, stop {stop:g}, output step {step:g}, relative tolerance {tol:g} (see `{name}_ref.opt`).
Parameters changed from their start values: {changed}. Inputs: {inp}.
Columns: time and {f"every output ({', '.join(map(markdown_text, outputs))})" if outputs else
                   f"the continuous states ({', '.join(map(markdown_text, recorded))}): the FMU has no outputs"}.

## Comparing your importer

Simulate `{name}.fmu` over the same interval, with the same output step and tolerance, record the
same variables, and compare, e.g. with FMPy's cross-check rule
(`fmpy.cross_check.validate_result(result, reference, t_start, t_stop)`), or directly: importers that
call the FMU's Co-Simulation interface with the same tolerance and step reproduce these numbers to
about 1e-12 (the integrator is inside the FMU).
"""

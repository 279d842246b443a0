"""Can this FMU load here? One check before an analysis starts, and the model description of an
FMU as data without opening it (``read_info``).

``check_fmu(path)`` refuses, with one ``InputError`` naming the file, the rule and the fix, an FMU
that pysweep cannot run: missing, a folder, not a zip, no or unreadable modelDescription.xml, no
binary for this platform, an entry with an unsafe path (absolute, a drive letter or ``..``), or a
binary that does not instantiate with the description's GUID (FMI 2.0) or instantiation token
(FMI 3.0), through co-simulation where the FMU has it, else model exchange. It is what ``--fmu`` of every command calls, before anything is
computed.

``read_info(path)`` is the ``ModelInfo`` of ``pysweep.fmi.file`` (the one description rule: states,
parameters, units), read without validating the XML and cached per file and modification time:
for callers that only describe an FMU's results (``pysweep.metadata``) or need its model name.
"""
from __future__ import annotations

import os
import re
import shutil
import tempfile
import zipfile
from functools import lru_cache
from pathlib import Path

import fmpy
from fmpy import read_model_description

from pysweep.errors import InputError
from pysweep.fmi.file import ModelInfo, _describe
from pysweep.toolchain.archive import check_fmu_archive

RULE = "an FMI 2.0/3.0 .fmu file (a zip with modelDescription.xml and binaries/)"


def read_info(path) -> ModelInfo:
    """read_info(path) -> ModelInfo of the FMU at ``path`` (not validated against the schema;
    cached per resolved path and modification time). Errors are fmpy's (see ``check_fmu``). For an
    ``.ssp``: the ``ModelInfo`` of its composed system (``pysweep.fmi.composed_base``)."""
    p = Path(path).resolve()
    if p.suffix.lower() == ".ssp":
        from pysweep.fmi.composed_base import read_composed_info

        return read_composed_info(p)
    return _info(str(p), p.stat().st_mtime_ns)


@lru_cache(maxsize=32)
def _info(path: str, mtime_ns: int) -> ModelInfo:
    return _describe(read_model_description(path, validate=False))


def check_fmu(path, *, what: str = "--fmu") -> Path:
    """check_fmu(path, *, what="--fmu") -> Path: the FMU at ``path`` if pysweep can load it here, or
    one InputError (``what`` names the argument in the message); see the module docstring."""
    p = Path(path)
    if not p.exists():
        raise InputError(f"{what} {str(p)!r} does not exist", value=str(p), rule=RULE, fix="build one with pysweep build")
    if not p.is_file():
        raise InputError(f"{what} {str(p)!r} is not a file", value=str(p), rule=RULE, fix="give the .fmu file itself")
    if not zipfile.is_zipfile(p):
        raise InputError(f"{what} {str(p)!r} is not a zip archive", value=str(p), rule=RULE, fix="check the file")
    check_fmu_archive(p)  # a zip bomb is refused before anything is read or unpacked
    try:
        md = read_model_description(str(p), validate=False)
    except Exception as exc:  # fmpy raises bare Exceptions, lxml XMLSyntaxError, KeyError for a missing XML
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise InputError(f"{what} {str(p)!r} has no readable modelDescription.xml ({msg})", value=str(p),
                         rule=RULE, fix="check the file; `fmpy validate` reports what is wrong") from None
    ids = _check_binary(p, md, what)
    if ids:
        _probe_instance(p, md, what)
    return p


def _check_binary(p: Path, md, what: str) -> list[str]:
    with zipfile.ZipFile(p) as z:
        names = set(z.namelist())
    unsafe = sorted(n for n in names if n.startswith(("/", "\\")) or ".." in n.replace("\\", "/").split("/")
                    or (len(n) > 1 and n[1] == ":"))
    if unsafe:
        raise InputError(f"{what} {str(p)!r} holds an entry with an unsafe path ({unsafe[0]!r})", value=unsafe[0],
                         rule="every file of an FMU lies inside it: no absolute path, drive letter or '..'",
                         fix="do not use this file; ask its author for a clean FMU") from None
    ids = [i.modelIdentifier for i in (md.coSimulation, md.modelExchange) if i is not None]
    plat = fmpy.platform if md.fmiVersion.startswith("2") else fmpy.platform_tuple
    ext = {"win64": ".dll", "linux64": ".so", "darwin64": ".dylib"}.get(fmpy.platform, ".so")
    if ids and not any(f"binaries/{plat}/{i}{ext}" in names for i in ids):
        raise InputError(f"{what} {str(p)!r} has no binary for {plat} (binaries/{plat}/{ids[0]}{ext})",
                         value=str(p), rule="the FMU carries a binary for this platform",
                         fix="rebuild the FMU on this platform (pysweep build)")
    return ids


def _probe_instance(p: Path, md, what: str) -> None:
    # a broken binary or a GUID / instantiation token the binary does not know only shows when it
    # is instantiated; the FMU's messages are collected into the error line instead of being logged
    from fmpy import fmi2, fmi3

    messages: list[str] = []
    fmi3_fmu = md.fmiVersion.startswith("3")
    slave = md.coSimulation is not None
    interface = md.coSimulation if slave else md.modelExchange
    if fmi3_fmu:
        def collect3(environment, status, category, message):
            messages.append(message.decode("utf-8", "replace") if message else "")

        instantiate = dict(logMessage=collect3)
        cls = fmi3.FMU3Slave if slave else fmi3.FMU3Model
    else:
        def collect(component, instance, status, category, message):
            messages.append(message.decode("utf-8", "replace") if message else "")

        callbacks = fmi2.fmi2CallbackFunctions()
        callbacks.logger = fmi2.fmi2CallbackLoggerTYPE(collect)
        callbacks.allocateMemory = fmi2.defaultCallbacks.allocateMemory
        callbacks.freeMemory = fmi2.defaultCallbacks.freeMemory
        instantiate = dict(callbacks=callbacks)
        cls = fmi2.FMU2Slave if slave else fmi2.FMU2Model
    token = "instantiation token" if fmi3_fmu else "GUID"
    # no fmpy.logging.addLoggerProxy: it keeps one process-wide target, which would then dangle
    # for every later FMU; the printf arguments are missing from the messages instead
    tmp = tempfile.mkdtemp(prefix="pysweep-probe-")
    cwd = os.getcwd()  # fmpy changes into the binaries folder to load them and, if that fails, stays there
    try:
        fmpy.extract(str(p), unzipdir=tmp)
        try:
            instance = cls(guid=md.guid, unzipDirectory=tmp, modelIdentifier=interface.modelIdentifier,
                           instanceName="probe")
            instance.instantiate(**instantiate)
        except Exception as exc:  # OSError of a bad ELF, fmpy's bare Exception of a NULL instance
            # a printf argument the callback cannot see reads "…" (deleting it lost the words it held)
            why = "; ".join(re.sub(r"%[-#0-9.]*l*[sdgfeiuxc]", "…", m) for m in messages if m)
            if why or "GUID" in str(exc) or "instantiationToken" in str(exc):
                why = (why or str(exc).splitlines()[0]) + f"; modelDescription.xml's {token} is {md.guid}"
            why = why or (str(exc).splitlines()[0] if str(exc) else repr(exc))
            raise InputError(f"{what} {str(p)!r} cannot be instantiated ({why})",
                             value=str(p), rule=f"the FMU's binary loads and accepts its modelDescription.xml's {token}",
                             fix="rebuild the FMU (pysweep build --force)") from None
        instance.freeInstance()  # also unloads the library
    finally:
        os.chdir(cwd)
        shutil.rmtree(tmp, ignore_errors=True)

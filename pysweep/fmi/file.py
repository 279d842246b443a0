"""An FMU file: its path, content hash, unzip cache and model description as pure data.

One rule, used by every part of pysweep, decides what a state, a derivative, a parameter, an input
and an output is (``ModelInfo``):

- states: the variables whose derivatives the ``ModelStructure/Derivatives`` list names, in that
  order (FMI 2.0); the ``ModelStructure/ContinuousStateDerivative`` order (FMI 3.0). This is the
  order of the Model Exchange continuous-state vector.
- parameters: Real/Float64 variables of causality ``parameter`` with variability ``fixed`` or
  ``tunable`` (what may be set before initialisation); inputs: causality ``input``. Both are
  "settable" (``settable``), in description order.
- outputs: causality ``output``.
- startable: variables that are neither parameters nor independent and carry a start value with
  ``initial`` exact/approx (or none): what a co-simulation FMU without declared derivatives may
  name as its states.

The unzip cache is keyed by the file's SHA-256, so an FMU replaced in place is unzipped (and its
binary loaded) afresh; the directories are removed at exit.
"""
from __future__ import annotations

import atexit
import shutil
import tempfile
import threading
from dataclasses import dataclass
from pathlib import Path

from fmpy import extract, read_model_description

from pysweep.errors import InputError
from pysweep.toolchain.archive import check_fmu_archive
from pysweep.toolchain.cache import file_sha256 as sha256_of

PROJECT_TOOL = "pysweep"  # prefix of the generationTool our builder writes
INTERFACES = ("co-simulation", "model-exchange")

_UNZIPPED: dict[str, str] = {}
_LOCK = threading.Lock()


@atexit.register
def _cleanup() -> None:
    for d in list(_UNZIPPED.values()):
        shutil.rmtree(d, ignore_errors=True)


@dataclass(frozen=True)
class Variable:
    """One model variable: name, value reference, causality, variability, initial, start (float or
    None), type ("Real"/"Float64"/...), unit (its own or its declared type's; None if neither) and
    description."""

    name: str
    vr: int
    causality: str | None
    variability: str | None
    initial: str | None
    start: float | None
    type: str
    unit: str | None = None
    description: str | None = None


@dataclass(frozen=True)
class ModelInfo:
    """The model description as pure data (see the module docstring for the rule)."""

    fmi_version: str
    model_name: str
    generation_tool: str
    token: str  # FMI 2 guid / FMI 3 instantiationToken
    identifiers: dict  # interface -> modelIdentifier
    can_get_set_state: dict  # interface -> bool
    can_serialize_state: dict
    variables: dict  # name -> Variable
    states: tuple
    derivatives: tuple
    parameters: tuple
    inputs: tuple
    outputs: tuple
    startable: tuple
    n_event_indicators: int
    # the C files the Model Exchange interface is built from (SourceFiles; () if none, or if they
    # need preprocessor definitions or include folders: pysweep.fmi.fused then leaves the FMU alone)
    me_sources: tuple = ()

    @property
    def settable(self) -> tuple:
        return self.parameters + self.inputs

    @property
    def interfaces(self) -> tuple:
        return tuple(i for i in INTERFACES if i in self.identifiers)

    @property
    def is_pysweep(self) -> bool:
        """True for an FMU made by pysweep's builder (its co-simulation solver is the project's own
        adaptive Dormand–Prince 5(4))."""
        return self.generation_tool.startswith(PROJECT_TOOL)


def _real(v) -> bool:
    return v.type in ("Real", "Float64")


def _describe(md) -> ModelInfo:
    variables = {}
    for v in md.modelVariables:
        try:
            start = None if v.start is None else float(v.start)
        except (TypeError, ValueError):
            start = None
        unit = getattr(v, "unit", None) or (getattr(v.declaredType, "unit", None) if v.declaredType else None)
        variables[v.name] = Variable(v.name, int(v.valueReference), v.causality, v.variability, v.initial,
                                     start, v.type, unit, v.description)
    pairs = [(u.variable.derivative.name, u.variable.name) for u in md.derivatives
             if u.variable.derivative is not None]
    states = tuple(s for s, _ in pairs)
    derivatives = tuple(d for _, d in pairs)
    params = tuple(v.name for v in md.modelVariables if _real(v) and v.causality == "parameter"
                   and v.variability in ("fixed", "tunable"))
    inputs = tuple(v.name for v in md.modelVariables if _real(v) and v.causality == "input")
    outputs = tuple(v.name for v in md.modelVariables if v.causality == "output")
    startable = tuple(v.name for v in md.modelVariables
                      if _real(v) and v.causality not in ("parameter", "calculatedParameter", "independent")
                      and v.start is not None and v.initial in (None, "exact", "approx"))
    ids, gs, ser = {}, {}, {}
    for key, iface in (("co-simulation", md.coSimulation), ("model-exchange", md.modelExchange)):
        if iface is not None:
            ids[key] = iface.modelIdentifier
            gs[key] = bool(iface.canGetAndSetFMUstate)
            ser[key] = bool(iface.canSerializeFMUstate)
    token = getattr(md, "guid", None) or getattr(md, "instantiationToken", None) or ""
    me_sources = next((tuple(f for s in b.sourceFileSets for f in s.sourceFiles)
                       for b in (md.buildConfigurations or ()) if b.modelIdentifier == ids.get("model-exchange")
                       and not any(s.preprocessorDefinitions or s.includeDirectories for s in b.sourceFileSets)), ())
    return ModelInfo(fmi_version=str(md.fmiVersion), model_name=md.modelName or "",
                     generation_tool=md.generationTool or "", token=token, identifiers=ids,
                     can_get_set_state=gs, can_serialize_state=ser, variables=variables, states=states,
                     derivatives=derivatives, parameters=params, inputs=inputs, outputs=outputs,
                     startable=startable, n_event_indicators=int(md.numberOfEventIndicators or 0),
                     me_sources=me_sources)


class FMUFile:
    """FMUFile(path): an FMU on disk, read once.

    Attributes:
        path (Path, resolved), sha256 (of the file's bytes), info (``ModelInfo``),
        unzip_dir (str, shared by every instance of the same content).

    Raises:
        InputError: no file at ``path``, or not a readable FMI 2.0/3.0 FMU.
    """

    def __init__(self, path):
        p = Path(path) if path is not None else None
        if p is None or not p.is_file():
            raise InputError(f"no FMU file at {str(path)!r}", value=str(path),
                             rule="the path of an existing .fmu file",
                             fix="build one with pysweep build / pysweep.build_fmu, or fix the path")
        self.path = p.resolve()
        check_fmu_archive(self.path)  # declared sizes: nothing is unpacked past the limits
        self.sha256 = sha256_of(self.path)
        try:
            md = read_model_description(str(self.path))
        except Exception as exc:  # not a zip, no XML, XSD failure
            raise InputError(f"{str(path)!r} is not a readable FMU: {exc}", value=str(path),
                             rule="an FMI 2.0/3.0 .fmu (zip with modelDescription.xml)",
                             fix="check the file; `fmpy validate` reports what is wrong") from exc
        if not str(md.fmiVersion).startswith(("2", "3")):
            raise InputError(f"FMI version {md.fmiVersion} of {self.path.name} is not supported",
                             value=md.fmiVersion, rule="FMI 2.0 or 3.0", fix="export an FMI 2.0 or 3.0 FMU")
        self.model_description = md  # fmpy's object, for callers that need more than ModelInfo
        self.info = _describe(md)

    @property
    def unzip_dir(self) -> str:
        with _LOCK:
            d = _UNZIPPED.get(self.sha256)
            if d is None or not Path(d).is_dir():
                d = extract(str(self.path), unzipdir=tempfile.mkdtemp(prefix="pysweep-fmu-"))
                _UNZIPPED[self.sha256] = d
        return d

    def __repr__(self) -> str:
        return f"FMUFile({self.path.name}, FMI {self.info.fmi_version}, {self.sha256[:12]})"

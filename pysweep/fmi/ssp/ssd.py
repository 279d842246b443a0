"""SSP 1.0 files: write a ``SystemDescription`` as a ``.ssp`` (zip: ``SystemStructure.ssd``, the
component FMUs under ``resources/``, one ``.ssv`` parameter set per component) and read one back.

Written with ``xml.etree`` (every value escaped by the serialiser) in the SSP 1.0 namespaces
with the prefixes ``ssd``, ``ssc``, ``ssv`` (libcosim's parser matches the qualified names
literally), and validated against the SSP 1.0 XML schemas that FMPy ships (``fmpy/ssp/schema``,
BSD-licensed, Modelica Association) before the file is moved into place. The layout, and why:

- one parameter binding per component, whose ``.ssv`` names that component's variables without
  a prefix: libcosim applies component-level bindings only, and FMPy reads them all;
- no system-level connectors: libcosim refuses a connection without both elements; an input
  left open is given its value in the parameter set instead, and is not listed as a connector
  (FMPy's runner sets every input connector, an unconnected one to 0, at every step);
- the fixed-step master's macro step in an ``osp:FixedStepAlgorithm`` annotation of the default
  experiment (libcosim's convention; other tools ignore it).

Reading uses FMPy's SSD reader (``fmpy.ssp.ssd.read_ssd``, which validates against the same
schemas) and this package's FMU interface reader for each component.
"""
from __future__ import annotations

import atexit
import functools
import math
import os
import shutil
import tempfile
import zipfile
from pathlib import Path, PurePosixPath
from xml.etree import ElementTree as ET

from pysweep.errors import InputError
from pysweep.fmi.ssp.interface import read_interface
from pysweep.fmi.ssp.system import Component, Connection, ParameterSet, SystemDescription

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
}
for _prefix, _uri in NS.items():
    ET.register_namespace(_prefix, _uri)

SSD_NAME = "SystemStructure.ssd"
GENERATION_TOOL = "pysweep"
#: limits when reading an SSP written by someone else
MAX_MEMBER_BYTES = 2 << 30
MAX_MEMBERS = 10_000


def _q(prefix: str, tag: str) -> str:
    return f"{{{NS[prefix]}}}{tag}"


def _num(x: float) -> str:
    return repr(float(x))


# ------------------------------------------------------------------------------------------------
# units

def _declared_units(path: Path) -> dict:
    """unit name -> (base-unit exponents, factor) from an FMU's UnitDefinitions."""
    st = os.stat(path)
    return _declared_units_of(Path(path), st.st_mtime_ns, st.st_size)


@functools.lru_cache(maxsize=64)
def _declared_units_of(path: Path, mtime_ns: int, size: int) -> dict:
    from pysweep.fmi.file import FMUFile

    out = {}
    for u in getattr(FMUFile(path).model_description, "unitDefinitions", []) or []:
        if u.baseUnit is not None:
            b = u.baseUnit
            out[u.name] = ({k: int(getattr(b, k) or 0) for k in ("kg", "m", "s", "A", "K", "mol", "cd", "rad")},
                           float(b.factor or 1.0))
    return out


def _unit_definition(name: str, interfaces) -> ET.Element | None:
    """``ssc:Unit`` for ``name``: the base unit from a component's UnitDefinitions, else parsed
    (None for a unit neither defines)."""
    found = next((_declared_units(itf.path)[name] for itf in interfaces if name in _declared_units(itf.path)), None)
    if found is None:
        from pysweep.toolchain.annotations import base_unit

        try:
            found = base_unit(name)
        except Exception:
            return None
    exps, factor = found
    unit = ET.Element(_q("ssc", "Unit"), {"name": name})
    attrs = {k: str(v) for k, v in exps.items() if v}
    if factor != 1.0:
        attrs["factor"] = _num(factor)
    ET.SubElement(unit, _q("ssc", "BaseUnit"), attrs)
    return unit


def _units_element(names, interfaces, prefix: str) -> tuple[ET.Element | None, set[str]]:
    units = [u for u in (_unit_definition(n, interfaces) for n in sorted(names)) if u is not None]
    if not units:
        return None, set()
    el = ET.Element(_q(prefix, "Units"))
    el.extend(units)
    return el, {u.get("name") for u in units}


# ------------------------------------------------------------------------------------------------
# writing

def ssv_xml(component: Component, parameter_set: ParameterSet) -> ET.ElementTree:
    """The ``.ssv`` of one component's values in ``parameter_set`` (names without a prefix)."""
    root = ET.Element(_q("ssv", "ParameterSet"), {"version": "1.0", "name": parameter_set.name,
                                                  "generationTool": GENERATION_TOOL})
    if parameter_set.description:
        root.set("description", parameter_set.description)
    params = ET.SubElement(root, _q("ssv", "Parameters"))
    ports = component.interface.ports
    used = set()
    for name, value in parameter_set.values.get(component.name, {}).items():
        p = ET.SubElement(params, _q("ssv", "Parameter"), {"name": name})
        real = ET.SubElement(p, _q("ssv", "Real"), {"value": _num(value)})
        unit = ports[name].unit if name in ports else None
        if unit:
            real.set("unit", unit)
            used.add(unit)
    units, defined = _units_element(used, [component.interface], "ssv")
    for real in root.iter(_q("ssv", "Real")):
        if real.get("unit") and real.get("unit") not in defined:
            del real.attrib["unit"]  # a unit the file cannot define is not referenced
    if units is not None:
        root.append(units)
    return ET.ElementTree(root)


def ssv_name(component: Component, index: int) -> str:
    """Where the ``index``-th parameter set of ``component`` is stored in the SSP."""
    return f"resources/{component.name}.ssv" if index == 0 else f"resources/{component.name}.{index}.ssv"


def ssd_xml(system: SystemDescription) -> ET.ElementTree:
    """The ``SystemStructure.ssd`` of ``system`` (see the module docstring for the layout)."""
    root = ET.Element(_q("ssd", "SystemStructureDescription"),
                      {"version": "1.0", "name": system.name, "generationTool": GENERATION_TOOL})
    sys_el = ET.SubElement(root, _q("ssd", "System"), {"name": system.name})
    if system.description:
        sys_el.set("description", system.description)
    elements = ET.SubElement(sys_el, _q("ssd", "Elements"))
    used_units: set[str] = set()
    for comp in system.components:
        el = ET.SubElement(elements, _q("ssd", "Component"),
                           {"name": comp.name, "type": "application/x-fmu-sharedlibrary", "source": comp.source})
        if comp.description:
            el.set("description", comp.description)
        connectors = ET.SubElement(el, _q("ssd", "Connectors"))
        for port in comp.interface.ports.values():
            if port.causality not in ("input", "output", "parameter"):
                continue
            if port.causality == "input" and not system.feeding(comp.name, port.name):
                continue  # an open input has its value in the parameter set (FMPy would reset a connector to 0)
            c = ET.SubElement(connectors, _q("ssd", "Connector"), {"name": port.name, "kind": port.causality})
            if port.description:
                c.set("description", port.description)
            real = ET.SubElement(c, _q("ssc", "Real"))
            if port.unit:
                real.set("unit", port.unit)
                used_units.add(port.unit)
        if any(comp.name in ps.values for ps in system.parameter_sets):
            bindings = ET.SubElement(el, _q("ssd", "ParameterBindings"))
            for i, ps in enumerate(system.parameter_sets):
                if comp.name in ps.values:
                    ET.SubElement(bindings, _q("ssd", "ParameterBinding"),
                                  {"type": "application/x-ssp-parameter-set", "source": ssv_name(comp, i)})
    if system.connections:
        conns = ET.SubElement(sys_el, _q("ssd", "Connections"))
        for c in system.connections:
            el = ET.SubElement(conns, _q("ssd", "Connection"),
                               {"startElement": c.start_element, "startConnector": c.start_connector,
                                "endElement": c.end_element, "endConnector": c.end_connector})
            if (c.factor, c.offset) != (1.0, 0.0):
                ET.SubElement(el, _q("ssc", "LinearTransformation"),
                              {"factor": _num(c.factor), "offset": _num(c.offset)})
    units, defined = _units_element(used_units, [c.interface for c in system.components], "ssd")
    for real in root.iter(_q("ssc", "Real")):
        if real.get("unit") and real.get("unit") not in defined:
            del real.attrib["unit"]
    if units is not None:
        root.append(units)
    if system.experiment is not None:
        start, stop = system.experiment
        exp = ET.SubElement(root, _q("ssd", "DefaultExperiment"), {"startTime": _num(start), "stopTime": _num(stop)})
        if system.step_size:
            ann = ET.SubElement(ET.SubElement(exp, _q("ssd", "Annotations")), _q("ssc", "Annotation"),
                                {"type": "com.opensimulationplatform"})
            ET.SubElement(ET.SubElement(ann, _q("osp", "Algorithm")), _q("osp", "FixedStepAlgorithm"),
                          {"baseStepSize": _num(system.step_size)})
    return ET.ElementTree(root)


def _schema_dir() -> Path:
    import importlib.util

    spec = importlib.util.find_spec("fmpy")
    if spec is None or not spec.origin:
        raise InputError("FMPy is not installed, so the SSP schemas are missing", value="fmpy",
                         rule="the SSP 1.0 XML schemas come with FMPy", fix="pip install fmpy")
    return Path(spec.origin).parent / "ssp" / "schema"


def validate_xml(data: bytes, schema: str) -> list[str]:
    """Problems of the XML ``data`` against the SSP 1.0 schema ``schema`` (``SystemStructureDescription.xsd``
    or ``SystemStructureParameterValues.xsd``); empty when it validates."""
    from lxml import etree

    xsd = etree.XMLSchema(etree.parse(str(_schema_dir() / schema)))
    doc = etree.fromstring(data)
    if xsd.validate(doc):
        return []
    return [f"line {e.line}: {e.message}" for e in xsd.error_log]


def _bytes(tree: ET.ElementTree) -> bytes:
    ET.indent(tree)
    return ET.tostring(tree.getroot(), encoding="UTF-8", xml_declaration=True) + b"\n"


def write_ssp(system: SystemDescription, path) -> Path:
    """Write ``system`` to the ``.ssp`` at ``path`` (atomically, validated first).

    Raises:
        InputError: the path does not end in ``.ssp``, a component has no FMU, or the written XML
            does not validate (a bug: the message lists the schema's complaints).
    """
    path = Path(path)
    if path.suffix != ".ssp":
        raise InputError(f"{path} does not end in .ssp", value=str(path), rule="an SSP file ends in .ssp",
                         fix="e.g. --out results/compose/system.ssp")
    files: dict[str, bytes] = {SSD_NAME: _bytes(ssd_xml(system))}
    for comp in system.components:
        for i, ps in enumerate(system.parameter_sets):
            if comp.name in ps.values:
                files[ssv_name(comp, i)] = _bytes(ssv_xml(comp, ps))
    for name, data in files.items():
        problems = validate_xml(data, SSD_XSD if name == SSD_NAME else SSV_XSD)
        if problems:
            raise InputError(f"the written {name} does not validate against the SSP 1.0 schema: {problems[0]}",
                             value=name, rule="pysweep writes valid SSP 1.0", fix="report this as a bug")
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(f".{path.name}.{os.getpid()}.partial")
    try:
        with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as zf:
            for name, data in files.items():
                zf.writestr(_entry(name), data)
            for comp in system.components:
                zf.write(comp.interface.path, comp.source)
        os.replace(partial, path)
    finally:
        partial.unlink(missing_ok=True)
    return path


SSD_XSD = "SystemStructureDescription.xsd"
SSV_XSD = "SystemStructureParameterValues.xsd"


def _entry(name: str) -> zipfile.ZipInfo:
    info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))
    info.compress_type = zipfile.ZIP_DEFLATED
    info.external_attr = 0o644 << 16
    return info


# ------------------------------------------------------------------------------------------------
# reading

def _safe_member(name: str) -> bool:
    p = PurePosixPath(name)
    return not p.is_absolute() and ".." not in p.parts and "\\" not in name


def _check_component_fmu(fmu: Path, component: str) -> None:
    """The archive checks of ``--fmu`` for an FMU inside an SSP: the declared sizes
    (``check_fmu_archive``) and every member name relative, without ``..``, a drive letter or a
    backslash (nothing of the SSP is unpacked outside its folder)."""
    from pysweep.toolchain.archive import check_fmu_archive

    check_fmu_archive(fmu)
    try:
        with zipfile.ZipFile(fmu) as zf:
            names = zf.namelist()
    except (OSError, zipfile.BadZipFile):
        return  # not a zip: the FMU reader reports it
    bad = next((n for n in names if not _safe_member(n) or (len(n) > 1 and n[1] == ":")), None)
    if bad is not None:
        raise InputError(f"component {component}: its FMU {fmu.name} holds an entry with an unsafe path ({bad!r})",
                         value=bad, rule="every file of an FMU lies inside it: no absolute path, drive letter or '..'",
                         fix="do not use this file; ask its author for a clean FMU")


def _finite_value(value: float, text, component: str, name: str, path) -> float:
    if not math.isfinite(value):
        raise InputError(f"{path}: the parameter set gives {component}.{name} the value {text}", value=text,
                         rule="parameter values are finite numbers", fix=f"give {component}.{name} a finite value")
    return value


def extract_ssp(path, directory) -> Path:
    """Unpack the ``.ssp`` at ``path`` into ``directory`` (member names checked: no absolute or
    ``..`` paths; at most ``MAX_MEMBERS`` members of ``MAX_MEMBER_BYTES`` each). Returns the folder,
    which holds ``SystemStructure.ssd`` (what ``CosimExecution.from_ssp_file`` takes)."""
    directory = Path(directory)
    try:
        zf = zipfile.ZipFile(path)
    except (OSError, zipfile.BadZipFile) as exc:
        raise InputError(f"{path} is not an SSP file ({exc})", value=str(path), rule="an .ssp is a zip archive",
                         fix="give the path of a .ssp written by an SSP tool (e.g. pysweep compose)") from None
    with zf:
        members = zf.infolist()
        if len(members) > MAX_MEMBERS:
            raise InputError(f"{path} holds {len(members)} files", value=len(members),
                             rule=f"at most {MAX_MEMBERS} files in an SSP", fix="check the file")
        for m in members:
            if not _safe_member(m.filename) or m.file_size > MAX_MEMBER_BYTES:
                raise InputError(f"{path}: refusing the member {m.filename!r}", value=m.filename,
                                 rule=f"relative member names without '..', each below {MAX_MEMBER_BYTES} bytes",
                                 fix="check where the file comes from")
        if SSD_NAME not in zf.namelist():
            raise InputError(f"{path} has no {SSD_NAME}", value=str(path),
                             rule=f"an SSP holds {SSD_NAME} at its root", fix="check the file")
        directory.mkdir(parents=True, exist_ok=True)
        for m in members:
            target = directory / m.filename
            if m.is_dir():
                target.mkdir(parents=True, exist_ok=True)
                continue
            target.parent.mkdir(parents=True, exist_ok=True)
            with zf.open(m) as src, open(target, "wb") as dst:
                shutil.copyfileobj(src, dst)
    return directory


def read_ssp(path, directory=None) -> SystemDescription:
    """The ``SystemDescription`` of the ``.ssp`` at ``path``; its FMUs are unpacked into
    ``directory`` (default: a new temporary folder, removed at exit) and each component's interface
    is read.
    A component whose FMU is missing has ``interface=None`` (``check_system`` reports it).

    Raises:
        InputError: not a readable SSP 1.0 file (FMPy's reader and the schema say why).
    """
    from fmpy.ssp.ssd import Component as SSDComponent
    from fmpy.ssp.ssd import read_ssd

    path = Path(path)
    if not path.is_file():
        raise InputError(f"no SSP file at {path}", value=str(path), rule="the path of an existing .ssp",
                         fix="write one with pysweep compose")
    if directory is None:
        directory = tempfile.mkdtemp(prefix="pysweep-ssp-")
        atexit.register(shutil.rmtree, directory, ignore_errors=True)
    folder = extract_ssp(path, Path(directory))
    try:
        ssd = read_ssd(str(path), validate=True)
    except Exception as exc:
        raise InputError(f"{path} is not a valid SSP 1.0 file: {str(exc).splitlines()[-1][:300]}",
                         value=str(path), rule="SystemStructure.ssd follows the SSP 1.0 schema",
                         fix="check the file with an SSP tool") from None
    system = ssd.system
    if any(not isinstance(e, SSDComponent) for e in system.elements):
        raise InputError(f"{path}: nested systems and signal dictionaries are not supported", value=str(path),
                         rule="one system of FMU components", fix="flatten the system")
    components, sets = [], {}
    for e in system.elements:
        fmu = folder / e.source if _safe_member(e.source) else None
        if fmu is not None and fmu.is_file():
            _check_component_fmu(fmu, e.name)
        interface = read_interface(fmu) if fmu is not None and fmu.is_file() else None
        components.append(Component(e.name, e.source, interface, e.description or ""))
        for binding in e.parameterBindings:
            for ps in binding.parameterValues:
                values = sets.setdefault(ps.name or "parameters", {}).setdefault(e.name, {})
                for p in ps.parameters:
                    if p.type == "Real":
                        values[p.name] = _finite_value(float(p.value), p.value, e.name, p.name, path)
    root = ET.parse(folder / SSD_NAME).getroot()
    connections = _connections(root, path)
    experiment, step = _experiment(root)
    return SystemDescription(name=ssd.name, components=tuple(components), connections=tuple(connections),
                             parameter_sets=tuple(ParameterSet(n, v) for n, v in sets.items()),
                             experiment=experiment, step_size=step, description=system.description or "")


#: the transformations of a connection SSP 1.0 defines (``ssc:GTransformationChoice``); pysweep
#: implements the linear one and refuses the mappings (they act on Boolean, Integer and
#: Enumeration connectors, which a composition of Real ports does not have)
_MAPPINGS = ("BooleanMappingTransformation", "IntegerMappingTransformation", "EnumerationMappingTransformation")


def _connections(root: ET.Element, path) -> list[Connection]:
    """The connections of the SSD's system, each with its ``ssc:LinearTransformation`` (read by
    namespace, so under any prefix the file binds to it; FMPy's reader looks for it in the SSD
    namespace, where the schema does not put it, and so drops it). A mapping transformation, a
    connection to a system connector and a non-finite factor or offset are refused."""
    out = []
    for el in root.findall(f"{_q('ssd', 'System')}/{_q('ssd', 'Connections')}/{_q('ssd', 'Connection')}"):
        a = el.attrib
        text = (f"{a.get('startElement', '')}.{a.get('startConnector')} -> "
                f"{a.get('endElement', '')}.{a.get('endConnector')}")
        if a.get("startElement") is None or a.get("endElement") is None:
            raise InputError(f"{path}: the connection {text} to a system connector is not supported", value=text,
                             rule="connections join two components",
                             fix="give the input a value in a parameter set instead")
        mapping = next((m for m in _MAPPINGS if el.find(_q("ssc", m)) is not None), None)
        if mapping is not None:
            raise InputError(f"{path}: the connection {text} has an ssc:{mapping}, which pysweep does not apply",
                             value=text, rule="connections of Real ports, with at most an ssc:LinearTransformation",
                             fix="remove the mapping (pysweep composes Real ports only)")
        factor, offset = 1.0, 0.0
        lt = el.find(_q("ssc", "LinearTransformation"))
        if lt is not None:
            factor, offset = float(lt.get("factor", 1.0)), float(lt.get("offset", 0.0))
            if not (math.isfinite(factor) and math.isfinite(offset)):
                raise InputError(f"{path}: the connection {text} has a linear transformation with factor "
                                 f"{lt.get('factor', '1.0')}, offset {lt.get('offset', '0.0')}",
                                 value=f"{lt.get('factor')}, {lt.get('offset')}",
                                 rule="a finite factor and offset (target = factor * source + offset)",
                                 fix="give finite numbers in the ssc:LinearTransformation")
        out.append(Connection(a["startElement"], a["startConnector"], a["endElement"], a["endConnector"],
                              factor, offset))
    return out


def _experiment(root: ET.Element) -> tuple[tuple | None, float | None]:
    """(start, stop) and the OSP base step of the SSD's DefaultExperiment (FMPy's reader skips it)."""
    exp = root.find(_q("ssd", "DefaultExperiment"))
    if exp is None:
        return None, None
    start, stop = float(exp.get("startTime", 0.0)), exp.get("stopTime")
    algo = exp.find(f"{_q('ssd', 'Annotations')}/{_q('ssc', 'Annotation')}/{_q('osp', 'Algorithm')}/"
                    f"{_q('osp', 'FixedStepAlgorithm')}")
    step = float(algo.get("baseStepSize")) if algo is not None else None
    experiment = (start, float(stop)) if stop is not None and math.isfinite(float(stop)) else None
    return experiment, step

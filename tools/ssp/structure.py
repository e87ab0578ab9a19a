"""Reading an .ssp: the system structure (.ssd) and the parameter sets (.ssv) it binds, checked."""

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple
from xml.etree import ElementTree as ET

from . import IDENTIFIER, NS, ROBOT_ANNOTATION, VALUE_TAGS, SspError, archive, q, shallow, shown, unsafe_path
from .archive import extract_archive, member_label

ARCHIVE_FOLDER = "archive"  # open_system extracts an .ssp into workdir/ARCHIVE_FOLDER
_REAL = re.compile(r"[+-]?([0-9]+(\.[0-9]*)?|\.[0-9]+)([eE][+-]?[0-9]+)?")
_INTEGER = re.compile(r"[+-]?[0-9]+")


@dataclass
class ComponentSpec:
    name: str
    fmu: Path
    step_size: float  # s
    parameters: dict = field(default_factory=dict)  # {variable: (type, value)}
    fmu_label: str = ""  # the FMU as messages name it: "x.ssp: member resources/P.fmu"


@dataclass
class SystemSpec:
    components: list
    connections: list  # [(from, variable, to, variable)]
    stop_time: float | None
    parameter_set: str | None
    robot: str | None = None  # the robot its parameter sets name


def _xml_root(path, where, missing):
    """The root element of an XML file; an SspError naming it (`where`) if missing, too big or broken."""
    if not path.is_file():
        raise SspError(f"{where}: {missing}")
    size = path.stat().st_size
    if size > archive.MAX_XML_BYTES:
        raise SspError(f"{where}: {size} bytes, more than the limit of {archive.MAX_XML_BYTES} for an XML file")
    try:
        return shallow(ET.parse(path).getroot(), where)
    except (ET.ParseError, ValueError) as error:
        raise SspError(f"{where}: not well-formed XML ({error})") from None


def _real(text):
    """A finite float from an xs:double text, or None."""
    if text is None or not _REAL.fullmatch(text.strip()):
        return None
    value = float(text)
    return value if math.isfinite(value) else None


def _value(kind, text):
    """The value of a typed ssv element, or None if it does not parse."""
    if text is None:
        return None
    if kind == "Real":
        return _real(text) if len(text) < 64 else None
    if kind == "Integer":
        value = int(text) if len(text) < 40 and _INTEGER.fullmatch(text.strip()) else None
        return value if value is not None and -(2**31) <= value < 2**31 else None
    if kind == "Boolean":
        return {"true": True, "1": True, "false": False, "0": False}.get(text.strip())
    return text  # String


def _source(base, source, where, what):
    """The file a source attribute of the .ssd names: a relative path inside `base` that exists."""
    if source is None:
        raise SspError(f"{where}: {what} has no source")
    reason = unsafe_path(source)
    if reason:
        raise SspError(f"{where}: {what} {source!r} {reason}: a source is a relative path inside the archive")
    path = base / source
    if not path.resolve().is_relative_to(base.resolve()):
        raise SspError(f"{where}: {what} {source!r} leads outside the folder")
    if not path.is_file():
        raise SspError(f"{where}: {what} {source!r} not found")
    return path


def read_system(ssd_path, label=None):
    """Read the .ssd (and the .ssv files it binds) into a SystemSpec, checking it as untrusted input.

    label(path) -> str names a file in messages (member_label for an extracted archive); by default
    the path itself."""
    ssd_path, label = Path(ssd_path), label or str
    where = label(ssd_path)
    root = _xml_root(ssd_path, where, "no such file (an .ssp holds SystemStructure.ssd at its top level)")
    if root.tag != q("ssd", "SystemStructureDescription"):
        raise SspError(f"{where}: the root element is not ssd:SystemStructureDescription")
    base = ssd_path.parent
    components, sets, robots = [], set(), set()
    for node in root.iter(q("ssd", "Component")):
        name = node.get("name")
        if name is None or not IDENTIFIER.fullmatch(name):
            raise SspError(f"{where}: component name {name!r} is not a plain identifier ([A-Za-z_][A-Za-z0-9_]*)")
        if any(c.name == name for c in components):
            raise SspError(f"{where}: two components named {name}")
        fmu = _source(base, node.get("source"), where, f"component {name}: FMU")
        hint = node.find("ssd:Annotations/ssc:Annotation/osp:StepSizeHint", NS)
        if hint is None:
            raise SspError(f"{where}: component {name} has no osp:StepSizeHint")
        step = _real(hint.get("value"))
        if step is None or not step > 0:
            raise SspError(f"{where}: component {name}: step size {hint.get('value')!r} is not a finite number > 0")
        spec = ComponentSpec(name, fmu, step, fmu_label=label(fmu))
        for binding in node.iterfind("ssd:ParameterBindings/ssd:ParameterBinding", NS):
            if binding.get("source") is None:
                raise SspError(
                    f"{where}: component {name}: a ParameterBinding without a source "
                    f"(inline parameter values) is not supported"
                )
            ssv = _source(base, binding.get("source"), where, f"component {name}: parameter binding")
            parameter_set = read_parameter_set(ssv, label)
            sets.add(parameter_set.name)
            robots.add(parameter_set.robot)
            spec.parameters.update(parameter_set.values)
        components.append(spec)
    if not components:
        raise SspError(f"{where}: the system has no components")
    names = {c.name for c in components}
    connections = []
    for node in root.iter(q("ssd", "Connection")):
        a, x, b, y = (node.get(k) for k in ("startElement", "startConnector", "endElement", "endConnector"))
        connection = f"connection {a}.{shown(x or '')} -> {b}.{shown(y or '')}"
        for element in (a, b):
            if element not in names:
                raise SspError(f"{where}: {connection}: no component {element!r}")
        if not x or not y:
            raise SspError(f"{where}: {connection}: a connector name is missing")
        connections.append((a, x, b, y))
    experiment = root.find("ssd:DefaultExperiment", NS)
    stop = None
    if experiment is not None:
        start = experiment.get("startTime")
        if start is not None and _real(start) != 0:
            raise SspError(f"{where}: DefaultExperiment startTime {start!r}: the master starts at 0")
        if experiment.get("stopTime") is not None:
            stop = _real(experiment.get("stopTime"))
            if stop is None or not stop > 0:
                raise SspError(
                    f"{where}: DefaultExperiment stopTime {experiment.get('stopTime')!r} is not a finite number > 0"
                )
    return SystemSpec(
        components,
        connections,
        stop,
        sets.pop() if len(sets) == 1 else None,
        robots.pop() if len(robots) == 1 else None,
    )


class ParameterSet(NamedTuple):
    name: str | None
    values: dict  # {parameter: (type, value)}
    robot: str | None  # the robot it describes (the fwmav annotation), if it names one
    fitted_to: str | None = None  # a calibration's: the digest of the robot's parameters it was fitted to


def read_parameter_set(path, label=None) -> ParameterSet:
    """An .ssv file's ParameterSet; label as for read_system."""
    path = Path(path)
    where = (label or str)(path)
    root = _xml_root(path, where, "parameter file not found")
    if root.tag != q("ssv", "ParameterSet"):
        raise SspError(f"{where}: the root element is not ssv:ParameterSet")
    values = {}
    for node in root.iterfind("ssv:Parameters/ssv:Parameter", NS):
        name = node.get("name")
        if not name:
            raise SspError(f"{where}: a parameter has no name")
        if name in values:
            raise SspError(f"{where}: parameter {shown(name)} is given twice")
        typed = [child for child in node if child.tag in VALUE_TAGS]
        if len(typed) != 1:
            raise SspError(
                f"{where}: parameter {shown(name)}: {len(typed)} value elements, expected exactly one "
                f"of ssv:Real, ssv:Integer, ssv:Boolean, ssv:String"
            )
        kind, text = VALUE_TAGS[typed[0].tag], typed[0].get("value")
        if kind not in ("Real", "Integer", "Boolean", "String"):
            raise SspError(f"{where}: parameter {shown(name)}: ssv:{kind} values are not supported")
        value = _value(kind, text)
        if value is None:
            raise SspError(f"{where}: parameter {shown(name)}: {text!r} is not a valid {kind}")
        values[name] = (kind, value)
    robot = root.find(f"ssv:Annotations/ssc:Annotation[@type='{ROBOT_ANNOTATION}']/fwmav:Robot", NS)
    if robot is None:
        return ParameterSet(root.get("name"), values, None)
    return ParameterSet(root.get("name"), values, robot.get("name"), robot.get("fittedTo"))


def open_system(path, workdir):
    """A SystemSpec from an .ssp archive (extracted into workdir/ARCHIVE_FOLDER, so that nothing
    else in workdir meets its members) or an .ssd file. Messages name the archive and the member."""
    path = Path(path)
    if path.suffix == ".ssp":
        folder = Path(workdir) / ARCHIVE_FOLDER
        return read_system(extract_archive(path, folder), member_label(path, folder))
    return read_system(path)

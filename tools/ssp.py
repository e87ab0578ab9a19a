"""SSP 1.0 files of the rig: write the system structure and parameter sets, pack and read archives.

One `SystemStructure.ssd` serves every host (docs/ssp.md says why each choice is made):
- prefixes literally `ssd:`, `ssc:`, `ssv:` and `version="1.0"` (ecos needs both);
- each component's step size as an `osp:StepSizeHint` annotation after its ParameterBindings
  (ecos and libcosim read it; our master too);
- parameters bound at component level, one complete `.ssv` per component and parameter set,
  named relative to the component, its ParameterSet named after the set (ecos selects by that
  name; hosts that apply every binding get the same values because an archive binds one set).
"""
import io
import math
import os
import re
import shutil
import stat
import tempfile
import zipfile
import zlib
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath
from xml.etree import ElementTree as ET

from components import actuation, controller, mocap, plant
from components.parameters import BASE_UNITS

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
}
for _prefix, _uri in NS.items():
    ET.register_namespace(_prefix, _uri)

# component name in the system -> (FMU model identifier, its parameter declarations)
COMPONENTS = {
    "plant": ("Plant", plant.PARAMETERS),
    "actuation": ("Actuation", actuation.PARAMETERS),
    "mocap": ("Mocap", mocap.PARAMETERS),
    "controller": ("Controller", controller.PARAMETERS),
}

# (from component, from variable, to component, to variable): the rig's wiring
CONNECTIONS = (
    [("plant", f"r{i}", "mocap", f"r{i}") for i in (1, 2, 3)]
    + [("plant", f"q{i}", "mocap", f"q{i}") for i in (0, 1, 2, 3)]
    + [("mocap", f"r{i}_meas", "controller", f"r{i}") for i in (1, 2, 3)]
    + [("mocap", f"v{i}_est", "controller", f"v{i}") for i in (1, 2, 3)]
    + [("mocap", f"q{i}_meas", "controller", f"q{i}") for i in (0, 1, 2, 3)]
    + [("mocap", f"w{i}_est", "controller", f"w{i}") for i in (1, 2, 3)]
    + [("controller", "f", "actuation", "f")]
    + [("controller", f"tau{i}", "actuation", f"tau{i}") for i in (1, 2, 3)]
    + [("actuation", f"a{i}", "plant", f"a{i}") for i in (1, 2, 3, 4)]
    + [("actuation", f"u{i}", "plant", f"u{i}") for i in (1, 2, 3, 4)]
)


def _q(prefix, tag):
    return f"{{{NS[prefix]}}}{tag}"


def ssv_path(parameter_set, component):
    """Path of a parameter file inside the ssp folder or an archive."""
    return f"parameters/{parameter_set}/{component}.ssv"


# -- writing ------------------------------------------------------------------------------
def write_parameter_set(path, set_name, declared, values):
    """One component's parameter values as an .ssv file."""
    root = ET.Element(_q("ssv", "ParameterSet"), version="1.0", name=set_name)
    parameters = ET.SubElement(root, _q("ssv", "Parameters"))
    for p in declared:
        node = ET.SubElement(parameters, _q("ssv", "Parameter"), name=p.name)
        if p.integer:
            ET.SubElement(node, _q("ssv", "Integer"), value=str(int(values[p.name])))
        else:
            ET.SubElement(node, _q("ssv", "Real"), value=repr(float(values[p.name])))
    _write(root, path)


def write_system_structure(path, connectors, parameter_set, step_sizes, stop_time):
    """The .ssd: components with their connectors, bindings and step-size hints; connections.

    connectors: {component: [(name, kind, unit)]}, from the FMUs' model descriptions.
    """
    root = ET.Element(_q("ssd", "SystemStructureDescription"), version="1.0", name="fwmav")
    system = ET.SubElement(root, _q("ssd", "System"), name="rig")
    elements = ET.SubElement(system, _q("ssd", "Elements"))
    for name, (identifier, _) in COMPONENTS.items():
        component = ET.SubElement(elements, _q("ssd", "Component"), name=name,
                                  type="application/x-fmu-sharedlibrary", source=f"resources/{identifier}.fmu")
        nodes = ET.SubElement(component, _q("ssd", "Connectors"))
        for variable, kind, unit in connectors[name]:
            connector = ET.SubElement(nodes, _q("ssd", "Connector"), name=variable, kind=kind)
            ET.SubElement(connector, _q("ssc", "Real"), unit=unit)
        bindings = ET.SubElement(component, _q("ssd", "ParameterBindings"))
        ET.SubElement(bindings, _q("ssd", "ParameterBinding"), source=ssv_path(parameter_set, name))
        annotations = ET.SubElement(component, _q("ssd", "Annotations"))
        annotation = ET.SubElement(annotations, _q("ssc", "Annotation"), type="com.opensimulationplatform")
        ET.SubElement(annotation, _q("osp", "StepSizeHint"), value=repr(step_sizes[name]))
    connections = ET.SubElement(system, _q("ssd", "Connections"))
    for a, x, b, y in CONNECTIONS:
        ET.SubElement(connections, _q("ssd", "Connection"), startElement=a, startConnector=x,
                      endElement=b, endConnector=y)
    units = ET.SubElement(root, _q("ssd", "Units"))
    for unit in sorted({unit for c in connectors.values() for _, _, unit in c}):
        node = ET.SubElement(units, _q("ssc", "Unit"), name=unit)
        ET.SubElement(node, _q("ssc", "BaseUnit"), {k: str(e) for k, e in BASE_UNITS[unit].items()})
    ET.SubElement(root, _q("ssd", "DefaultExperiment"), startTime="0.0", stopTime=repr(stop_time))
    _write(root, path)


def _write(root, path):
    ET.indent(root)
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    Path(path).write_bytes(ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n")


def write_ssp_folder(folder, fmu_dir, parameter_sets, default_set, stop_time):
    """Write SystemStructure.ssd (binding `default_set`) and every parameter set into `folder`."""
    from fmpy import read_model_description

    connectors = {}
    for name, (identifier, _) in COMPONENTS.items():
        description = read_model_description(str(Path(fmu_dir) / f"{identifier}.fmu"))
        connectors[name] = [(v.name, v.causality, v.unit or "1") for v in description.modelVariables
                            if v.causality in ("input", "output")]
    folder = Path(folder)
    for set_name, values in parameter_sets.items():
        for name, (_, declared) in COMPONENTS.items():
            write_parameter_set(folder / ssv_path(set_name, name), set_name, declared, values[name])
    steps = {name: parameter_sets[default_set][name]["period"] for name in COMPONENTS}
    write_system_structure(folder / "SystemStructure.ssd", connectors, default_set, steps, stop_time)


def pack_archive(archive, ssp_folder, fmu_dir, parameter_set, parameters, stop_time):
    """A self-contained .ssp: the .ssd bound to `parameter_set`, its .ssv files, the four FMUs."""
    ssp_folder = Path(ssp_folder)
    tree = ET.parse(ssp_folder / "SystemStructure.ssd")
    root = tree.getroot()
    for component in root.iter(_q("ssd", "Component")):
        name = component.get("name")
        component.find("ssd:ParameterBindings/ssd:ParameterBinding", NS).set("source", ssv_path(parameter_set, name))
        hint = component.find("ssd:Annotations/ssc:Annotation/osp:StepSizeHint", NS)
        hint.set("value", repr(parameters[name]["period"]))
    root.find("ssd:DefaultExperiment", NS).set("stopTime", repr(stop_time))
    Path(archive).parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(archive, "w", zipfile.ZIP_DEFLATED) as z:
        ET.indent(root)
        z.writestr("SystemStructure.ssd", ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n")
        for name, (identifier, _) in COMPONENTS.items():
            z.write(ssp_folder / ssv_path(parameter_set, name), ssv_path(parameter_set, name))
            z.write(Path(fmu_dir) / f"{identifier}.fmu", f"resources/{identifier}.fmu")


# -- reading ------------------------------------------------------------------------------
# An archive is untrusted input: its members are streamed to disk within these limits, counted on
# the bytes actually read (not only the sizes the zip declares). Module constants, read at each
# call, so that a test can lower them.
MAX_MEMBERS = 10_000                # members of one zip (an .ssp, an FMU)
MAX_MEMBER_BYTES = 1 << 30          # one member
MAX_TOTAL_BYTES = 4 << 30           # all members of one zip together
MAX_XML_BYTES = 16 << 20            # a member or file that is parsed: .ssd, .ssv, modelDescription.xml
CHUNK_BYTES = 1 << 20               # what is read and written at a time
ARCHIVE_FOLDER = "archive"          # open_system extracts an .ssp into workdir/ARCHIVE_FOLDER

_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_REAL = re.compile(r"[+-]?([0-9]+(\.[0-9]*)?|\.[0-9]+)([eE][+-]?[0-9]+)?")
_INTEGER = re.compile(r"[+-]?[0-9]+")
_VALUE_TYPES = ("Real", "Integer", "Boolean", "String", "Enumeration", "Binary")
_VALUE_TAGS = {_q("ssv", kind): kind for kind in _VALUE_TYPES}


class SspError(Exception):
    """A structural problem in an .ssp, .ssd or .ssv file; the message names the file (for an
    archive: the archive as the user gave it and the member)."""


@dataclass
class ComponentSpec:
    name: str
    fmu: Path
    step_size: float                                    # s
    parameters: dict = field(default_factory=dict)      # {variable: (type, value)}
    fmu_label: str = ""             # the FMU as messages name it: "x.ssp: member resources/P.fmu"


@dataclass
class SystemSpec:
    components: list
    connections: list                                   # [(from, variable, to, variable)]
    stop_time: float | None
    parameter_set: str | None


def _shown(text):
    """A name from a file, as a message shows it: as it is if plain, else quoted."""
    return text if text and text.isprintable() and text.strip() == text else repr(text)


def _unsafe(path):
    """Why a path from an archive or an .ssd is not a plain relative path inside its folder; or None."""
    if not path:
        return "is empty"
    if "\\" in path:
        return "has a backslash (paths use '/')"
    if path.startswith("/") or ":" in path:
        return "is absolute (or names a drive or a URI scheme)"
    if "\0" in path:
        return "has a NUL character"
    if ".." in path.split("/"):
        return "has a '..' component"
    return None


def member_label(archive, folder):
    """label(path) for read_system: a path under `folder` (where `archive` is extracted) as
    "<archive>: member <name inside the archive>"."""
    folder = Path(folder).resolve()

    def label(path):
        path = Path(path)
        for candidate in (path, path.resolve()):
            if candidate.is_relative_to(folder):
                return f"{archive}: member {_shown(candidate.relative_to(folder).as_posix())}"
        return str(path)
    return label


def _members(z, where, parsed):
    """The members of an open zip, checked before any is read: their number, their names (relative,
    inside the folder, no symbolic link, no duplicate) and their declared sizes."""
    infos = z.infolist()
    if len(infos) > MAX_MEMBERS:
        raise SspError(f"{where}: {len(infos)} members, more than the limit of {MAX_MEMBERS}")
    seen, total = set(), 0
    for info in infos:
        name = info.filename
        reason = _unsafe(name[:-1] if name.endswith("/") else name)
        if reason:
            raise SspError(f"{where}: member {_shown(name)} would be extracted outside the folder: its path {reason}")
        if stat.S_ISLNK(info.external_attr >> 16):
            raise SspError(f"{where}: member {_shown(name)} is a symbolic link")
        key = PurePosixPath(name).as_posix()
        if key in seen:
            raise SspError(f"{where}: member {_shown(name)} appears twice")
        seen.add(key)
        limit = _limit(name, parsed)
        if info.file_size > limit:
            raise SspError(f"{where}: member {_shown(name)}: {info.file_size} bytes, more than the limit of {limit}")
        total += info.file_size
    if total > MAX_TOTAL_BYTES:
        raise SspError(f"{where}: {total} bytes in all, more than the limit of {MAX_TOTAL_BYTES}")
    return infos


def _limit(name, parsed):
    return MAX_XML_BYTES if parsed(name) else MAX_MEMBER_BYTES


def _stream(z, info, sink, where, parsed, total):
    """Copy one member into the file object `sink`, in chunks, within the limits counted on the
    bytes read; `total`: bytes of the zip already read. Returns the new total."""
    name, limit = info.filename, _limit(info.filename, parsed)
    size = 0
    with z.open(info) as source:
        while chunk := source.read(CHUNK_BYTES):
            size += len(chunk)
            if size > limit:
                raise SspError(f"{where}: member {_shown(name)}: more than the limit of {limit} bytes")
            if total + size > MAX_TOTAL_BYTES:
                raise SspError(f"{where}: more than the limit of {MAX_TOTAL_BYTES} bytes in all "
                               f"(at member {_shown(name)})")
            sink.write(chunk)
    return total + size


# what reading a damaged member can raise: bad CRC, truncated or corrupt data, encryption,
# an unsupported compression method, a file that cannot be written
_MEMBER_ERRORS = (zipfile.BadZipFile, zlib.error, EOFError, RuntimeError, NotImplementedError, OSError)


def _extract(archive, folder, where, kind, parsed):
    """Stream every member of the zip `archive` into `folder`; nothing is written unless every
    member passes the checks of _members."""
    archive, folder = Path(archive), Path(folder)
    if not archive.is_file():
        raise SspError(f"{where}: no such file")
    folder.mkdir(parents=True, exist_ok=True)
    folder = folder.resolve()
    try:
        with zipfile.ZipFile(archive) as z:
            total = 0
            for info in _members(z, where, parsed):
                target = folder.joinpath(*PurePosixPath(info.filename).parts)
                if not target.resolve().is_relative_to(folder):     # a symbolic link already there
                    raise SspError(f"{where}: member {_shown(info.filename)} would be extracted outside the folder")
                try:
                    if info.is_dir():
                        target.mkdir(parents=True, exist_ok=True)
                        continue
                    target.parent.mkdir(parents=True, exist_ok=True)
                    flags = os.O_WRONLY | os.O_CREAT | os.O_TRUNC | getattr(os, "O_NOFOLLOW", 0)
                    with os.fdopen(os.open(target, flags, 0o666), "wb") as sink:
                        total = _stream(z, info, sink, where, parsed, total)
                except SspError:
                    target.unlink(missing_ok=True)
                    raise
                except _MEMBER_ERRORS as error:
                    if target.is_file() and not target.is_symlink():
                        target.unlink()
                    raise SspError(f"{where}: member {_shown(info.filename)} cannot be extracted ({error})") from None
    except zipfile.BadZipFile as error:
        raise SspError(f"{where}: not a valid {kind} ({error})") from None
    return folder


def _ssp_parsed(name):
    return name.lower().endswith((".ssd", ".ssv"))


def extract_archive(archive, folder):
    """Unzip an .ssp into `folder`, streamed and within the limits; refuses members whose paths would
    land outside it and symbolic links. Returns the path of its SystemStructure.ssd."""
    return _extract(archive, folder, str(archive), "SSP archive", _ssp_parsed) / "SystemStructure.ssd"


def extract_fmu(fmu_path, folder, label=None):
    """Unzip an FMU into `folder` with the checks and limits of extract_archive, for FMU2Slave
    (instead of fmpy.extract, which has no limits and silently renames '..' members). label: the
    FMU as messages name it (ComponentSpec.fmu_label), else its path. Returns the folder."""
    where = label or str(fmu_path)
    folder = _extract(fmu_path, folder, where, "FMU (zip) archive", lambda name: name == "modelDescription.xml")
    if not (folder / "modelDescription.xml").is_file():
        raise SspError(f"{where}: no modelDescription.xml at its top level")
    return folder


def _xml_root(path, where, missing):
    """The root element of an XML file; an SspError naming it (`where`) if missing, too big or broken."""
    if not path.is_file():
        raise SspError(f"{where}: {missing}")
    size = path.stat().st_size
    if size > MAX_XML_BYTES:
        raise SspError(f"{where}: {size} bytes, more than the limit of {MAX_XML_BYTES} for an XML file")
    try:
        return ET.parse(path).getroot()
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
        return _real(text)
    if kind == "Integer":
        value = int(text) if _INTEGER.fullmatch(text.strip()) else None
        return value if value is not None and -2**31 <= value < 2**31 else None
    if kind == "Boolean":
        return {"true": True, "1": True, "false": False, "0": False}.get(text.strip())
    return text                                                         # String


def _source(base, source, where, what):
    """The file a source attribute of the .ssd names: a relative path inside `base` that exists."""
    if source is None:
        raise SspError(f"{where}: {what} has no source")
    reason = _unsafe(source)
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
    if root.tag != _q("ssd", "SystemStructureDescription"):
        raise SspError(f"{where}: the root element is not ssd:SystemStructureDescription")
    base = ssd_path.parent
    components, sets = [], set()
    for node in root.iter(_q("ssd", "Component")):
        name = node.get("name")
        if name is None or not _IDENTIFIER.fullmatch(name):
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
                raise SspError(f"{where}: component {name}: a ParameterBinding without a source "
                               f"(inline parameter values) is not supported")
            ssv = _source(base, binding.get("source"), where, f"component {name}: parameter binding")
            set_name, values = read_parameter_set(ssv, label)
            sets.add(set_name)
            spec.parameters.update(values)
        components.append(spec)
    if not components:
        raise SspError(f"{where}: the system has no components")
    names = {c.name for c in components}
    connections = []
    for node in root.iter(_q("ssd", "Connection")):
        a, x, b, y = (node.get(k) for k in ("startElement", "startConnector", "endElement", "endConnector"))
        shown = f"connection {a}.{_shown(x or '')} -> {b}.{_shown(y or '')}"
        for element in (a, b):
            if element not in names:
                raise SspError(f"{where}: {shown}: no component {element!r}")
        if not x or not y:
            raise SspError(f"{where}: {shown}: a connector name is missing")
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
                raise SspError(f"{where}: DefaultExperiment stopTime {experiment.get('stopTime')!r} "
                               f"is not a finite number > 0")
    return SystemSpec(components, connections, stop, sets.pop() if len(sets) == 1 else None)


def read_parameter_set(path, label=None):
    """(ParameterSet name, {parameter: (type, value)}) of an .ssv file; label as for read_system."""
    path = Path(path)
    where = (label or str)(path)
    root = _xml_root(path, where, "parameter file not found")
    if root.tag != _q("ssv", "ParameterSet"):
        raise SspError(f"{where}: the root element is not ssv:ParameterSet")
    values = {}
    for node in root.iterfind("ssv:Parameters/ssv:Parameter", NS):
        name = node.get("name")
        if not name:
            raise SspError(f"{where}: a parameter has no name")
        if name in values:
            raise SspError(f"{where}: parameter {_shown(name)} is given twice")
        typed = [child for child in node if child.tag in _VALUE_TAGS]
        if len(typed) != 1:
            raise SspError(f"{where}: parameter {_shown(name)}: {len(typed)} value elements, expected exactly one "
                           f"of ssv:Real, ssv:Integer, ssv:Boolean, ssv:String")
        kind, text = _VALUE_TAGS[typed[0].tag], typed[0].get("value")
        if kind not in ("Real", "Integer", "Boolean", "String"):
            raise SspError(f"{where}: parameter {_shown(name)}: ssv:{kind} values are not supported")
        value = _value(kind, text)
        if value is None:
            raise SspError(f"{where}: parameter {_shown(name)}: {text!r} is not a valid {kind}")
        values[name] = (kind, value)
    return root.get("name"), values


def open_system(path, workdir):
    """A SystemSpec from an .ssp archive (extracted into workdir/ARCHIVE_FOLDER, so that nothing
    else in workdir meets its members) or an .ssd file. Messages name the archive and the member."""
    path = Path(path)
    if path.suffix == ".ssp":
        folder = Path(workdir) / ARCHIVE_FOLDER
        return read_system(extract_archive(path, folder), member_label(path, folder))
    return read_system(path)


def temporary_folder():
    return tempfile.mkdtemp(prefix="fwmav_")


def remove_folder(folder):
    shutil.rmtree(folder, ignore_errors=True)


def _read_xml_member(z, infos, name, where):
    """The root element of a member that is parsed, read within MAX_XML_BYTES."""
    if name not in infos:
        raise SspError(f"{where}: no member {_shown(name)}")
    sink = io.BytesIO()
    try:
        _stream(z, infos[name], sink, where, _ssp_parsed, 0)
        return ET.fromstring(sink.getvalue())
    except _MEMBER_ERRORS as error:
        raise SspError(f"{where}: member {_shown(name)} cannot be read ({error})") from None
    except ET.ParseError as error:
        raise SspError(f"{where}: member {_shown(name)}: not well-formed XML ({error})") from None


def _typed_value(parameter):
    return next((child for child in parameter if child.tag in _VALUE_TAGS), None)


def repack(archive, target, overrides=None, step_sizes=None):
    """A copy of an .ssp with parameter values changed in its bound sets and step-size hints
    changed: overrides {"component.parameter": value}, step_sizes {component: s}.

    Only SystemStructure.ssd and the .ssv files changed are parsed (within MAX_XML_BYTES); every
    other member is copied over in chunks, byte for byte, within the limits of extract_archive."""
    overrides, step_sizes = dict(overrides or {}), dict(step_sizes or {})
    where = str(archive)
    if not Path(archive).is_file():
        raise SspError(f"{where}: no such file")
    try:
        with zipfile.ZipFile(archive) as zin:
            members = _members(zin, where, _ssp_parsed)
            infos = {info.filename: info for info in members}
            root = _read_xml_member(zin, infos, "SystemStructure.ssd", where)
            bound = {}
            for component in root.iter(_q("ssd", "Component")):
                name = component.get("name")
                bound[name] = [b.get("source") for b in
                               component.iterfind("ssd:ParameterBindings/ssd:ParameterBinding", NS)]
                if name in step_sizes:
                    hint = component.find("ssd:Annotations/ssc:Annotation/osp:StepSizeHint", NS)
                    if hint is None:
                        raise SspError(f"{where}: member SystemStructure.ssd: component {name} has no osp:StepSizeHint")
                    hint.set("value", repr(step_sizes.pop(name)))
            if step_sizes:
                raise SspError(f"{where}: no component {next(iter(step_sizes))!r}")
            parsed, changed = {"SystemStructure.ssd": root}, {"SystemStructure.ssd"}
            for key, value in overrides.items():
                component, _, parameter = key.partition(".")
                if component not in bound:
                    raise SspError(f"--set {key}: no component {component!r} (components: {', '.join(bound)})")
                for source in bound[component]:
                    if source is None or _unsafe(source):
                        raise SspError(f"{where}: member SystemStructure.ssd: component {component}: "
                                       f"parameter binding {source!r} is not a relative path inside the archive")
                    member = PurePosixPath(source).as_posix()
                    if member not in parsed:
                        parsed[member] = _read_xml_member(zin, infos, member, where)
                    node = next((p for p in parsed[member].iterfind("ssv:Parameters/ssv:Parameter", NS)
                                 if p.get("name") == parameter), None)
                    typed = None if node is None else _typed_value(node)
                    if typed is not None:
                        kind = _VALUE_TAGS[typed.tag]
                        typed.set("value", str(int(value)) if kind == "Integer" else
                                  ("true" if value else "false") if kind == "Boolean" else repr(float(value)))
                        changed.add(member)
                        break
                else:
                    raise SspError(f"--set {key}: component {component} has no parameter {parameter!r} "
                                   f"in its parameter set")
            with zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as zout:
                total = 0
                for info in members:
                    if info.filename in changed:
                        zout.writestr(info.filename, ET.tostring(parsed[info.filename], encoding="UTF-8",
                                                                 xml_declaration=True))
                        continue
                    copy = zipfile.ZipInfo(info.filename, date_time=info.date_time)
                    copy.compress_type, copy.external_attr = zipfile.ZIP_DEFLATED, info.external_attr
                    if info.is_dir():
                        zout.writestr(copy, b"")
                        continue
                    try:
                        with zout.open(copy, "w", force_zip64=info.file_size >= zipfile.ZIP64_LIMIT) as sink:
                            total = _stream(zin, info, sink, where, _ssp_parsed, total)
                    except _MEMBER_ERRORS as error:
                        raise SspError(f"{where}: member {_shown(info.filename)} cannot be copied ({error})") from None
    except zipfile.BadZipFile as error:
        raise SspError(f"{where}: not a valid SSP archive ({error})") from None
    return Path(target)

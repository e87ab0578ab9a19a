"""Zip archives (an .ssp, the FMUs inside it) as untrusted input: extracted and rewritten in
streamed chunks within size limits, every member's path checked first (docs/ssp.md)."""

import errno
import hashlib
import io
import os
import stat
import zipfile
import zlib
from contextlib import contextmanager
from pathlib import Path, PurePosixPath
from xml.etree import ElementTree as ET

from . import IDENTIFIER, NS, VALUE_TAGS, SspError, q, shallow, shown, unsafe_path
from .write import parameter_set

MAX_MEMBERS = 10_000  # members of one zip (an .ssp, an FMU)
MAX_MEMBER_BYTES = 1 << 30  # one member
MAX_TOTAL_BYTES = 4 << 30  # all members of one zip together
MAX_XML_BYTES = 16 << 20  # a member or file that is parsed: .ssd, .ssv, modelDescription.xml
CHUNK_BYTES = 1 << 20  # what is read and written at a time


def member_label(archive, folder):
    """label(path) for read_system: a path under `folder` (where `archive` is extracted) as
    "<archive>: member <name inside the archive>"."""
    folder = Path(folder).resolve()

    def label(path):
        path = Path(path)
        for candidate in (path, path.resolve()):
            if candidate.is_relative_to(folder):
                return f"{archive}: member {shown(candidate.relative_to(folder).as_posix())}"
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
        reason = unsafe_path(name[:-1] if name.endswith("/") else name)
        if reason:
            raise SspError(f"{where}: member {shown(name)} would be extracted outside the folder: its path {reason}")
        if stat.S_ISLNK(info.external_attr >> 16):
            raise SspError(f"{where}: member {shown(name)} is a symbolic link")
        key = PurePosixPath(name).as_posix()
        if key in seen:
            raise SspError(f"{where}: member {shown(name)} appears twice")
        seen.add(key)
        limit = _limit(name, parsed)
        if info.file_size > limit:
            raise SspError(f"{where}: member {shown(name)}: {info.file_size} bytes, more than the limit of {limit}")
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
                raise SspError(f"{where}: member {shown(name)}: more than the limit of {limit} bytes")
            if total + size > MAX_TOTAL_BYTES:
                raise SspError(
                    f"{where}: more than the limit of {MAX_TOTAL_BYTES} bytes in all (at member {shown(name)})"
                )
            sink.write(chunk)
    return total + size


# what reading a damaged member can raise: bad CRC, truncated or corrupt data, encryption,
# an unsupported compression method, a file that cannot be written
_MEMBER_ERRORS = (zipfile.BadZipFile, zlib.error, EOFError, RuntimeError, NotImplementedError, OSError)
MACHINE_ERRNOS = (errno.ENOSPC, errno.EDQUOT, errno.EIO)  # a full or failing disk: no fault of the archive


def _member_error(error, where, name, doing, target):
    """What a member that cannot be extracted or copied raises: an OSError naming the file written
    when the disk is full (the machine's failure), else an SspError naming the member."""
    if isinstance(error, OSError) and error.errno in MACHINE_ERRNOS:
        return OSError(error.errno, error.strerror, str(target))
    return SspError(f"{where}: member {shown(name)} cannot be {doing} ({error})")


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
                if not target.resolve().is_relative_to(folder):  # a symbolic link already there
                    raise SspError(f"{where}: member {shown(info.filename)} would be extracted outside the folder")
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
                    raise _member_error(error, where, info.filename, "extracted", target) from None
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


def _read_xml_member(z, infos, name, where):
    """The root element of a member that is parsed, read within MAX_XML_BYTES."""
    if name not in infos:
        raise SspError(f"{where}: no member {shown(name)}")
    sink = io.BytesIO()
    try:
        _stream(z, infos[name], sink, where, _ssp_parsed, 0)
        return shallow(ET.fromstring(sink.getvalue()), f"{where}: member {shown(name)}")
    except _MEMBER_ERRORS as error:
        raise SspError(f"{where}: member {shown(name)} cannot be read ({error})") from None
    except ET.ParseError as error:
        raise SspError(f"{where}: member {shown(name)}: not well-formed XML ({error})") from None


def _typed_value(parameter):
    return next((child for child in parameter if child.tag in VALUE_TAGS), None)


@contextmanager
def _system_of(archive):
    """(the open zip, its members checked, {name: member}, its SystemStructure.ssd parsed) of an .ssp;
    a zip that is not one is an SspError naming it."""
    where = str(archive)
    if not Path(archive).is_file():
        raise SspError(f"{where}: no such file")
    try:
        with zipfile.ZipFile(archive) as zin:
            members = _members(zin, where, _ssp_parsed)
            infos = {info.filename: info for info in members}
            yield zin, members, infos, _read_xml_member(zin, infos, "SystemStructure.ssd", where)
    except zipfile.BadZipFile as error:
        raise SspError(f"{where}: not a valid SSP archive ({error})") from None


def repack(archive, target, overrides=None, step_sizes=None):
    """A copy of an .ssp with parameter values changed in its bound sets and step-size hints
    changed: overrides {"component.parameter": value}, step_sizes {component: s}.

    Only SystemStructure.ssd and the .ssv files changed are parsed (within MAX_XML_BYTES); every
    other member is copied over in chunks, byte for byte, within the limits of extract_archive."""
    overrides, step_sizes = dict(overrides or {}), dict(step_sizes or {})
    where = str(archive)
    with _system_of(archive) as (zin, members, infos, root):
        bound = {}
        for component in root.iter(q("ssd", "Component")):
            name = component.get("name")
            bound[name] = [
                b.get("source") for b in component.iterfind("ssd:ParameterBindings/ssd:ParameterBinding", NS)
            ]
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
                if source is None or unsafe_path(source):
                    raise SspError(
                        f"{where}: member SystemStructure.ssd: component {component}: "
                        f"parameter binding {source!r} is not a relative path inside the archive"
                    )
                member = PurePosixPath(source).as_posix()
                if member not in parsed:
                    parsed[member] = _read_xml_member(zin, infos, member, where)
                node = next(
                    (
                        p
                        for p in parsed[member].iterfind("ssv:Parameters/ssv:Parameter", NS)
                        if p.get("name") == parameter
                    ),
                    None,
                )
                typed = None if node is None else _typed_value(node)
                if typed is not None:
                    kind = VALUE_TAGS[typed.tag]
                    typed.set(
                        "value",
                        str(int(value))
                        if kind == "Integer"
                        else ("true" if value else "false")
                        if kind == "Boolean"
                        else repr(float(value)),
                    )
                    changed.add(member)
                    break
            else:
                raise SspError(
                    f"--set {key}: component {component} has no parameter {parameter!r} in its parameter set"
                )
        _write(zin, members, target, where, {name: _xml_bytes(parsed[name]) for name in changed})
    return Path(target)


# an FMU flown in place of a component's own: resources/replaced/<component>.fmu (a container host
# names a component after its FMU's file), its parameters parameters/replaced/<component>.ssv
REPLACED = "replaced"


def is_replaced(fmu_path) -> bool:
    """Whether a component's FMU (its path in an extracted archive) was put there by replace_fmus."""
    return Path(fmu_path).parent.name == REPLACED


def replace_fmus(archive, target, fmus, values=None, set_name="replaced"):
    """A copy of an .ssp in which each component named in `fmus` {component: FMU path} flies that
    FMU instead of its own: the FMU as the new member resources/replaced/<component>.fmu, which the
    component's `source` names, and without the component's parameter bindings, since its
    parameter sets are not the other FMU's. values {component: {parameter: (type, value)}} binds
    that FMU's own parameters instead, in parameters/replaced/<component>.ssv (its ParameterSet
    named `set_name`). Members no component needs any more (its own FMU, the parameter files only
    it bound) are left out; every other member is copied byte for byte."""
    values = values or {}
    where = str(archive)
    with _system_of(archive) as (zin, members, infos, root):
        components = {c.get("name"): c for c in root.iter(q("ssd", "Component"))}
        unknown = sorted(set(fmus) - set(components))
        if unknown:
            raise SspError(f"{where}: no component {unknown[0]!r} (components: {', '.join(components)})")
        added, used, unused = {}, set(), set()
        for name, component in components.items():
            bindings = component.find("ssd:ParameterBindings", NS)
            sources = {component.get("source")} | (set() if bindings is None else {b.get("source") for b in bindings})
            if name not in fmus:
                used |= sources
                continue
            if not IDENTIFIER.fullmatch(name):
                raise SspError(f"{where}: component {shown(name)}: not a plain name, so no member is named after it")
            member = f"resources/{REPLACED}/{name}.fmu"
            added[member] = Path(fmus[name]).read_bytes()
            component.set("source", member)
            unused |= sources
            if bindings is not None:
                component.remove(bindings)
            if values.get(name):
                ssv = f"parameters/{REPLACED}/{name}.ssv"
                given = [(parameter, kind, value) for parameter, (kind, value) in values[name].items()]
                added[ssv] = _xml_bytes(parameter_set(set_name, given))
                bindings = ET.Element(q("ssd", "ParameterBindings"))
                ET.SubElement(bindings, q("ssd", "ParameterBinding"), source=ssv)
                connectors = component.find("ssd:Connectors", NS)
                component.insert(0 if connectors is None else list(component).index(connectors) + 1, bindings)
        dropped = unused - used
        kept = [info for info in members if info.filename not in dropped]
        _write(zin, kept, target, where, {"SystemStructure.ssd": _xml_bytes(root)}, added)
    return Path(target)


def file_sha256(path) -> str:
    """The sha256 of a file's bytes, read in chunks."""
    with open(path, "rb") as file:
        return hashlib.file_digest(file, "sha256").hexdigest()


def _xml_bytes(root):
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def _write(zin, members, target, where, changed, added=None):
    """Write the zip `target` with `members` of the open zip `zin`, copied in chunks within the
    limits, except those named in `changed` {member: bytes}, which are written as given, and the
    new members `added` {member: bytes}."""
    with zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as zout:
        for name, data in (added or {}).items():
            zout.writestr(name, data)
        total = 0
        for info in members:
            if info.filename in changed:
                zout.writestr(info.filename, changed[info.filename])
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
                raise _member_error(error, where, info.filename, "copied", target) from None

"""Writing the rig's SSP files: the system structure, the parameter sets, self-contained archives."""

import filecmp
import os
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

from fwmav.components.parameters import BASE_UNITS
from fwmav.components.registry import CONNECTIONS, REGISTRY, complete

from . import NS, ROBOT_ANNOTATION, q, ssv_path


def write_parameter_set(path, set_name, declared, values, robot=None, fitted_to=None):
    """One component's parameter values as an .ssv file, naming the robot they describe if given
    (and the digest of the robot's parameters they were fitted to, for a calibration)."""
    kinds = [(p.name, "Integer" if p.integer else "Real", values[p.name]) for p in declared]
    _write(parameter_set(set_name, kinds, robot, fitted_to), path)


def parameter_set(set_name, values, robot=None, fitted_to=None):
    """An ssv:ParameterSet of values [(parameter, "Real" or "Integer", value)], naming the robot
    they describe if given, and what they were fitted to."""
    root = ET.Element(q("ssv", "ParameterSet"), version="1.0", name=set_name)
    parameters = ET.SubElement(root, q("ssv", "Parameters"))
    for name, kind, value in values:
        node = ET.SubElement(parameters, q("ssv", "Parameter"), name=name)
        ET.SubElement(node, q("ssv", kind), value=str(int(value)) if kind == "Integer" else repr(float(value)))
    if robot is not None:
        annotations = ET.SubElement(root, q("ssv", "Annotations"))
        annotation = ET.SubElement(annotations, q("ssc", "Annotation"), type=ROBOT_ANNOTATION)
        described = ET.SubElement(annotation, q("fwmav", "Robot"), name=robot)
        if fitted_to is not None:
            described.set("fittedTo", fitted_to)
    return root


def write_system_structure(path, connectors, parameter_set, step_sizes, stop_time):
    """The .ssd: components with their connectors, bindings and step-size hints; connections.

    connectors: {component: [(name, kind, unit)]}, from the FMUs' model descriptions.
    """
    root = ET.Element(q("ssd", "SystemStructureDescription"), version="1.0", name="fwmav")
    system = ET.SubElement(root, q("ssd", "System"), name="rig")
    elements = ET.SubElement(system, q("ssd", "Elements"))
    for name, spec in REGISTRY.items():
        component = ET.SubElement(
            elements,
            q("ssd", "Component"),
            name=name,
            type="application/x-fmu-sharedlibrary",
            source=f"resources/{spec.fmu}.fmu",
        )
        nodes = ET.SubElement(component, q("ssd", "Connectors"))
        for variable, kind, unit in connectors[name]:
            connector = ET.SubElement(nodes, q("ssd", "Connector"), name=variable, kind=kind)
            ET.SubElement(connector, q("ssc", "Real"), unit=unit)
        bindings = ET.SubElement(component, q("ssd", "ParameterBindings"))
        ET.SubElement(bindings, q("ssd", "ParameterBinding"), source=ssv_path(parameter_set, name))
        annotations = ET.SubElement(component, q("ssd", "Annotations"))
        annotation = ET.SubElement(annotations, q("ssc", "Annotation"), type="com.opensimulationplatform")
        ET.SubElement(annotation, q("osp", "StepSizeHint"), value=repr(step_sizes[name]))
    connections = ET.SubElement(system, q("ssd", "Connections"))
    for a, x, b, y in CONNECTIONS:
        ET.SubElement(
            connections, q("ssd", "Connection"), startElement=a, startConnector=x, endElement=b, endConnector=y
        )
    units = ET.SubElement(root, q("ssd", "Units"))
    for unit in sorted({unit for c in connectors.values() for _, _, unit in c}):
        node = ET.SubElement(units, q("ssc", "Unit"), name=unit)
        ET.SubElement(node, q("ssc", "BaseUnit"), {k: str(e) for k, e in BASE_UNITS[unit].items()})
    ET.SubElement(root, q("ssd", "DefaultExperiment"), startTime="0.0", stopTime=repr(stop_time))
    _write(root, path)


def _write(root, path):
    ET.indent(root)
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    Path(path).write_bytes(ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n")


def write_ssp_folder(folder, fmu_dir, parameter_sets, default_set, stop_time, robots=None):
    """Write SystemStructure.ssd (binding `default_set`) and every parameter set into `folder`;
    robots: {set: the robot it describes}, written into its parameter files."""
    from fmpy import read_model_description

    connectors = {}
    for name, spec in REGISTRY.items():
        description = read_model_description(str(Path(fmu_dir) / f"{spec.fmu}.fmu"))
        connectors[name] = [
            (v.name, v.causality, v.unit or "1")
            for v in description.modelVariables
            if v.causality in ("input", "output")
        ]
    folder = Path(folder)
    for set_name, values in parameter_sets.items():
        values = complete(values)
        for name, spec in REGISTRY.items():
            write_parameter_set(
                folder / ssv_path(set_name, name), set_name, spec.parameters, values[name], (robots or {}).get(set_name)
            )
    steps = {name: complete(parameter_sets[default_set])[name]["period"] for name in REGISTRY}
    write_system_structure(folder / "SystemStructure.ssd", connectors, default_set, steps, stop_time)


def pack_archive(archive, ssp_folder, fmu_dir, parameter_set, parameters, stop_time):
    """A self-contained .ssp: the .ssd bound to `parameter_set`, its .ssv files, every component's FMU."""
    ssp_folder, parameters = Path(ssp_folder), complete(parameters)
    tree = ET.parse(ssp_folder / "SystemStructure.ssd")
    root = tree.getroot()
    for component in root.iter(q("ssd", "Component")):
        name = component.get("name")
        component.find("ssd:ParameterBindings/ssd:ParameterBinding", NS).set("source", ssv_path(parameter_set, name))
        hint = component.find("ssd:Annotations/ssc:Annotation/osp:StepSizeHint", NS)
        hint.set("value", repr(parameters[name]["period"]))
    root.find("ssd:DefaultExperiment", NS).set("stopTime", repr(stop_time))
    Path(archive).parent.mkdir(parents=True, exist_ok=True)
    writing = Path(f"{archive}.partial")  # renamed when whole: an interrupted build leaves no half archive
    with zipfile.ZipFile(writing, "w", zipfile.ZIP_DEFLATED) as z:
        ET.indent(root)
        z.writestr("SystemStructure.ssd", ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n")
        for name, spec in REGISTRY.items():
            identifier = spec.fmu
            z.write(ssp_folder / ssv_path(parameter_set, name), ssv_path(parameter_set, name))
            z.write(Path(fmu_dir) / f"{identifier}.fmu", f"resources/{identifier}.fmu")
    os.replace(writing, archive)


def differences(folder_a, folder_b, suffixes=(".ssd", ".ssv", ".toml")) -> list[str]:
    """Relative paths of the files of those suffixes that differ between two folders (or exist in one)."""

    def files(folder):
        return {p.relative_to(folder) for p in Path(folder).rglob("*") if p.suffix in suffixes}

    a, b = files(folder_a), files(folder_b)
    return sorted(
        str(p)
        for p in (a ^ b) | {p for p in a & b if not filecmp.cmp(Path(folder_a) / p, Path(folder_b) / p, shallow=False)}
    )

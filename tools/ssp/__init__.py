"""SSP 1.0 files of the rig: write the system structure and parameter sets, pack and read archives.

One `SystemStructure.ssd` serves every host (docs/ssp.md says why each choice is made):
- prefixes literally `ssd:`, `ssc:`, `ssv:` and `version="1.0"` (ecos needs both);
- each component's step size as an `osp:StepSizeHint` annotation after its ParameterBindings
  (ecos and libcosim read it; our master too);
- parameters bound at component level, one complete `.ssv` per component and parameter set,
  named relative to the component, its ParameterSet named after the set (ecos selects by that
  name; hosts that apply every binding get the same values because an archive binds one set).
"""

import re
from xml.etree import ElementTree as ET

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
    "fwmav": "https://fwmav.invalid/SSP/annotations",
}
IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")  # a component name or model identifier: never a path
ROBOT_ANNOTATION = "org.fwmav.robot"  # ssc:Annotation type of the robot a parameter set describes
for _prefix, _uri in NS.items():
    ET.register_namespace(_prefix, _uri)


def q(prefix, tag):
    """The element or attribute name `tag` in the namespace of `prefix` (ElementTree's {uri}tag)."""
    return f"{{{NS[prefix]}}}{tag}"


def ssv_path(parameter_set, component):
    """Path of a parameter file inside the ssp folder or an archive."""
    return f"parameters/{parameter_set}/{component}.ssv"


VALUE_TYPES = ("Real", "Integer", "Boolean", "String", "Enumeration", "Binary")
VALUE_TAGS = {q("ssv", kind): kind for kind in VALUE_TYPES}


class SspError(Exception):
    """A structural problem in an .ssp, .ssd or .ssv file; the message names the file (for an
    archive: the archive as the user gave it and the member)."""


def shown(text):
    """A name from a file, as a message shows it: as it is if plain, else quoted."""
    return text if text and text.isprintable() and text.strip() == text else repr(text)


def unsafe_path(path):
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


MAX_XML_DEPTH = 64  # SSP files are a few levels deep; other hosts' parsers recurse (libcosim crashes)


def shallow(root, where):
    """The root of a parsed XML file, if it is no deeper than MAX_XML_DEPTH; else an SspError."""
    level = [root]
    for _ in range(MAX_XML_DEPTH):
        level = [child for node in level for child in node]
        if not level:
            return root
    raise SspError(f"{where}: XML nested more than {MAX_XML_DEPTH} levels deep")

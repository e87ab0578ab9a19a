"""`fwmav build`: one FMU per registered component, from its wrapper `fmus/<fmu>.py`, each bundling
`components/` in its resources as the package `fwmav.components` (the name it has when fwmav is
installed), the wrappers' base, and the component's own extra sources. The FMUs carry the models'
Python sources, not the modules setup.py compiles from them: a host in a process that has imported
fwmav (our master; ecos and libcosim through their Python packages) runs the compiled ones, any other
the sources, and the two fly alike to the bit (tests/test_compiled.py). Each FMU also carries
Cython's pure-Python shadow module as `cython.py`, which the sources import for their type
declarations, so that they run where Cython is not installed."""

import importlib.util
import json
import shutil
import tempfile
from pathlib import Path

from fwmav.components.registry import REGISTRY
from fwmav.components.rig import DEFAULTS_FILE, defaults

ROOT = Path(__file__).resolve().parent.parent
FMU_SOURCES = ROOT / "fmus"
COMPONENTS = ROOT / "components"
EXAMPLES = FMU_SOURCES / "examples"  # FMUs that are not ours in structure: your own parts, flown with --fmu


def wrapper(component) -> Path:
    """The pythonfmu script of a registered component."""
    return component.wrapper or FMU_SOURCES / f"{component.fmu}.py"


def build_fmus(out, components=None) -> dict[str, Path]:
    """Build the FMU of every registered component (or of `components`) into `out/fmus/`; return
    {model identifier: path}."""
    from pythonfmu import FmuBuilder  # here: a run that builds nothing need not load it

    target = Path(out) / "fmus"
    target.mkdir(parents=True, exist_ok=True)
    built = {}
    with tempfile.TemporaryDirectory(prefix=".building-", dir=target) as staging:  # beside: a rename
        package = Path(staging) / "fwmav"
        shutil.copytree(COMPONENTS, package / "components", ignore=shutil.ignore_patterns("__pycache__", "*.so"))
        values = Path(staging) / DEFAULTS_FILE  # each FMU's defaults, computed once (fmus/fwmav_slave.py)
        values.write_text(json.dumps({name: defaults(name) for name in REGISTRY}))
        shadow = Path(staging) / "cython.py"  # the models' `import cython`, where Cython is not installed
        shutil.copyfile(Path(importlib.util.find_spec("Cython.Shadow").origin), shadow)
        for component in components or REGISTRY.values():  # built aside, then renamed when whole
            fmu = Path(
                FmuBuilder.build_FMU(
                    wrapper(component),
                    dest=Path(staging) / "built",
                    project_files=[package, FMU_SOURCES / "fwmav_slave.py", values, shadow, *component.sources],
                    needsExecutionTool=False,
                )
            )
            built[component.fmu] = target / fmu.name
            shutil.move(fmu, built[component.fmu])
    return built


def build_examples(out) -> dict[str, Path]:
    """Build each example FMU (fmus/examples/*.py, standalone pythonfmu scripts) into `out/examples/`;
    return {model identifier: path}."""
    from pythonfmu import FmuBuilder

    target = Path(out) / "examples"
    target.mkdir(parents=True, exist_ok=True)
    built = {}
    with tempfile.TemporaryDirectory(prefix=".building-", dir=target) as staging:
        for script in sorted(EXAMPLES.glob("*.py")):
            fmu = Path(FmuBuilder.build_FMU(script, dest=Path(staging), needsExecutionTool=False))
            built[fmu.stem] = target / fmu.name
            shutil.move(fmu, built[fmu.stem])
    return built

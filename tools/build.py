"""`fwmav build`: the four FMUs from `fmus/`, each bundling `components/` in its resources as the
package `fwmav.components`, the name it has when fwmav is installed."""
import shutil
import tempfile
from pathlib import Path

from pythonfmu import FmuBuilder

ROOT = Path(__file__).resolve().parent.parent
FMU_SOURCES = ROOT / "fmus"
COMPONENTS = ROOT / "components"
FMU_NAMES = ("Plant", "Actuation", "Mocap", "Controller")


def build_fmus(out):
    """Build every FMU into `out/fmus/`; return {name: path}."""
    target = Path(out) / "fmus"
    target.mkdir(parents=True, exist_ok=True)
    built = {}
    with tempfile.TemporaryDirectory(prefix="fwmav-build-") as staging:
        package = Path(staging) / "fwmav"
        shutil.copytree(COMPONENTS, package / "components", ignore=shutil.ignore_patterns("__pycache__"))
        for name in FMU_NAMES:
            built[name] = Path(FmuBuilder.build_FMU(
                FMU_SOURCES / f"{name}.py", dest=target,
                project_files=[package, FMU_SOURCES / "fwmav_slave.py"],
                needsExecutionTool=False))
    return built

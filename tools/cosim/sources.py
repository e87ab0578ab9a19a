"""Run the models from their Python sources rather than the modules setup.py compiles from them, to
compare the two (tests/test_compiled.py, benchmarks/rig_speed.py)."""

import importlib.machinery
import sys


class _Sources:
    """A finder of fwmav.components' modules in their .py files, never the compiled extensions beside them."""

    @staticmethod
    def find_spec(name, path=None, target=None):
        if name.startswith("fwmav.components.") and path:
            sources = importlib.machinery.FileFinder(path[0], (importlib.machinery.SourceFileLoader, [".py"]))
            return sources.find_spec(name)
        return None


def use_sources():
    """From now on, import fwmav.components' modules from their sources; before anything imports them."""
    if "fwmav.components" in sys.modules:
        raise RuntimeError("fwmav.components is imported already: use_sources() must come first")
    sys.meta_path.insert(0, _Sources)

"""`fwmav env`: what a host that is not a Python process needs to load pythonfmu FMUs.

The pythonfmu binary uses libpython's symbols without declaring libpython as a dependency. Inside
a Python process they are already there; a C++ host (the `ecos` command line, proxy processes)
must preload the shared libpython of the Python that has numpy (LD_PRELOAD; LD_LIBRARY_PATH does
not help), and the FMU's imports then resolve against that libpython's installation, so the host
also needs PYTHONPATH pointing at the site-packages that hold numpy (and, here, the venv's).
"""

import site
import sys
import sysconfig
from pathlib import Path


def shared_libpython():
    """Path of this Python's shared libpython, or an error saying how to get one."""
    name = sysconfig.get_config_var("INSTSONAME") or sysconfig.get_config_var("LDLIBRARY")
    folders = [
        sysconfig.get_config_var("LIBDIR"),
        sysconfig.get_config_var("LIBPL"),
        f"/usr/lib/{sysconfig.get_config_var('MULTIARCH') or ''}",
        "/usr/lib",
        "/usr/local/lib",
    ]
    for folder in filter(None, folders):
        candidate = Path(folder) / name
        if candidate.is_file():
            return candidate
    version = f"{sys.version_info.major}.{sys.version_info.minor}"
    raise FileNotFoundError(
        f"no shared libpython ({name}) found for this Python; Debian: apt-get install libpython{version}"
    )


def environment_lines():
    paths = [p for p in site.getsitepackages() if Path(p).is_dir()]
    return [f"export LD_PRELOAD={shared_libpython()}", f"export PYTHONPATH={':'.join(paths)}"]

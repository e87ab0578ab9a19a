"""Compiles the models' hot modules with Cython. Each stays a plain .py file, the one source: where it
cannot be compiled it runs interpreted, and either way gives the same flight to the bit
(tests/test_compiled.py). The project's metadata is in pyproject.toml."""

import os
import shutil
from pathlib import Path

from Cython.Build import cythonize
from setuptools import Extension, setup

COMPILED = ("air", "quaternion", "drive", "wings", "plant", "actuation", "mocap", "controller")
MASTER = "exchange"  # tools/cosim/exchange.py: the master's inner loop, its FMI calls straight to the FMUs
RECORDER = "csvtext"  # tools/cosim/csvtext.py: result.csv's lines, C++ for std::to_chars

# Cython looks for a module's .pxd under its full name, fwmav/tools/cosim/exchange.pxd, a layout this repository
# does not have (package-dir in pyproject.toml): a copy there
INCLUDE = Path("build/include")
(INCLUDE / "fwmav/tools/cosim").mkdir(parents=True, exist_ok=True)
for name in (MASTER, RECORDER):
    shutil.copy2(f"tools/cosim/{name}.pxd", INCLUDE / f"fwmav/tools/cosim/{name}.pxd")  # its time: no rebuild

setup(
    ext_modules=cythonize(
        [
            # no fused multiply-add, which some targets' defaults allow: CPython's floats round every operation
            Extension(
                f"fwmav.components.{name}",
                [f"components/{name}.py"],
                extra_compile_args=["-ffp-contract=off"],
                optional=True,
            )
            for name in COMPILED
        ]
        + [Extension(f"fwmav.tools.cosim.{MASTER}", [f"tools/cosim/{MASTER}.py"], optional=True)]
        + [
            Extension(
                f"fwmav.tools.cosim.{RECORDER}",
                [f"tools/cosim/{RECORDER}.py"],
                language="c++",
                extra_compile_args=["-std=c++17"],  # std::to_chars of a double: GCC 11 and later
                optional=True,
            )
        ],
        compiler_directives={"language_level": 3, "annotation_typing": False},  # Python semantics
        build_dir="build/cython",
        include_path=[str(INCLUDE)],
        nthreads=os.cpu_count() or 1,
        quiet=True,
    ),
    options={"build_ext": {"parallel": os.cpu_count() or 1}},  # the C compiler on every core
)

#!/usr/bin/env bash
# Set up fwmav in ./.venv: `bash tools/setup.sh` for running, `bash tools/setup.sh test` for the tests too.
# Needs Python 3.11+; installs Debian's python3-venv first where venv is missing.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-python3}
if ! "$PYTHON" -c 'import sys; assert sys.version_info >= (3, 11)' 2>/dev/null; then
    echo "setup: $PYTHON is not Python 3.11 or newer" >&2
    exit 1
fi
if ! "$PYTHON" -m venv --help >/dev/null 2>&1 || ! "$PYTHON" -c 'import ensurepip' 2>/dev/null; then
    if command -v apt-get >/dev/null; then
        apt-get update -q && apt-get install -y -q python3-venv
    else
        echo "setup: Python's venv module is missing; install it (Debian: python3-venv)" >&2
        exit 1
    fi
fi
# The models' modules compile with Cython at install (setup.py): a C and C++ compiler (csvtext.py is
# C++) and Python's headers.
include=$("$PYTHON" -c 'import sysconfig; print(sysconfig.get_paths()["include"])')
if ! command -v cc >/dev/null || ! command -v c++ >/dev/null || [ ! -f "$include/Python.h" ]; then
    if command -v apt-get >/dev/null; then
        apt-get update -q && apt-get install -y -q gcc g++ python3-dev
    else
        echo "setup: C and C++ compilers and Python's headers ($include/Python.h) are needed (Debian: gcc g++ python3-dev)" >&2
        exit 1
    fi
fi
[ -x .venv/bin/python ] || "$PYTHON" -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip
if [ "${1:-}" = "test" ]; then
    .venv/bin/python -m pip install -q -e '.[test]'
    # ecos (the other FMI hosts come with the tests): its library needs Debian's libtbb12, and the
    # wheel's command-line binaries lack their execute bit.
    if ! ldconfig -p | grep -q 'libtbb\.so\.12'; then
        apt-get update -q && apt-get install -y -q libtbb12
    fi
    ecos_bin=$(.venv/bin/python -c 'import importlib.util, pathlib; print(pathlib.Path(importlib.util.find_spec("ecospy").origin).parent / "binaries")')
    chmod +x "$ecos_bin/ecos" "$ecos_bin/proxyfmu"
else
    .venv/bin/python -m pip install -q -e .
fi

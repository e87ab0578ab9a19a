"""tools/lock/: the pinned versions that tools/setup.sh installs satisfy pyproject.toml."""

import re
import tomllib
from pathlib import Path

import pytest
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name
from packaging.version import Version

ROOT = Path(__file__).resolve().parent.parent
PROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
ENVIRONMENTS = {"run": (), "hosts": ("hosts",), "test": ("test",)}  # lock file: the extras it installs
TARGET = {"python_version": "3.11", "python_full_version": "3.11.7", "sys_platform": "linux"}
PIN = re.compile(r"^([A-Za-z0-9._-]+)(\[[^\]]*\])?==(\S+) \\$")


def pins(environment: str) -> dict[str, Version]:
    """{package: version} of tools/lock/<environment>.txt; each pin with at least one sha256 hash."""
    lines = (ROOT / "tools" / "lock" / f"{environment}.txt").read_text().splitlines()
    found = {}
    for number, line in enumerate(lines):
        match = PIN.match(line)
        if match:
            assert lines[number + 1].strip().startswith("--hash=sha256:"), f"{environment}.txt: {line} has no hash"
            found[canonicalize_name(match[1])] = Version(match[3])
        else:
            assert not line or line.startswith((" ", "#")), f"{environment}.txt: {line!r} is not a pin with hashes"
    return found


def required(extras: tuple[str, ...]) -> list[Requirement]:
    """What pyproject.toml asks for an environment: the build's requirements, the dependencies, the extras'."""
    texts = PROJECT["build-system"]["requires"] + PROJECT["project"]["dependencies"]
    for extra in extras:
        texts = texts + PROJECT["project"]["optional-dependencies"][extra]
    return [r for r in map(Requirement, texts) if r.marker is None or r.marker.evaluate(TARGET)]


@pytest.mark.parametrize("environment", ENVIRONMENTS)
def test_each_lock_pins_a_version_that_pyproject_admits(environment):
    locked = pins(environment)
    for requirement in required(ENVIRONMENTS[environment]):
        name = canonicalize_name(requirement.name)
        assert name in locked, f"{environment}.txt lacks {requirement}: run bash tools/setup.sh lock"
        assert requirement.specifier.contains(locked[name], prereleases=True), (
            f"{environment}.txt pins {name}=={locked[name]}, which {requirement} excludes: run bash tools/setup.sh lock"
        )


def test_a_package_has_one_version_in_every_lock():
    test = pins("test")
    for environment in ENVIRONMENTS:
        for name, version in pins(environment).items():
            assert test.get(name) == version, f"{environment}.txt pins {name}=={version}, test.txt {test.get(name)}"

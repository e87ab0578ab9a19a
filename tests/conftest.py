"""Shared fixtures: one build of the FMUs and archives per test session."""
import pytest
from fwmav.tools.experiments.run import build_all


@pytest.fixture(scope="session")
def build_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("build")
    build_all(out)
    return out

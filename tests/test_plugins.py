"""Plugins through the entry points of a package found on the path, as an installed one is found:
a plugin that cannot register is named in one line, and FWMAV_PLUGINS=0 loads none."""

import os
import subprocess
import sys

BROKEN = """
from fwmav.components.parameters import Parameter
from fwmav.components.registry import Component, Port, register

register(Component("gyro", "Gyro", "a part whose input and output share a name", object,
                   (Parameter("period", "s", "sample period", positive=True),),
                   inputs=(Port("w1", "rad/s", "rate"),), outputs=(Port("w1", "rad/s", "rate"),), sampled=True))
"""


def fwmav(tmp_path, *argv, **env):
    """`fwmav ARGV` with tmp_path/site on the path: a package fwmav-gyro whose part is declared wrong."""
    site = tmp_path / "site"
    (site / "fwmav_gyro-0.1.dist-info").mkdir(parents=True, exist_ok=True)
    (site / "fwmav_gyro-0.1.dist-info/METADATA").write_text("Metadata-Version: 2.1\nName: fwmav-gyro\nVersion: 0.1\n")
    (site / "fwmav_gyro-0.1.dist-info/entry_points.txt").write_text("[fwmav.components]\ngyro = fwmav_gyro\n")
    (site / "fwmav_gyro.py").write_text(BROKEN)
    command = [sys.executable, "-c", "import sys; from fwmav.tools.command import main; sys.exit(main())", *argv]
    environment = dict(os.environ, PYTHONPATH=str(site), **env)
    return subprocess.run(command, capture_output=True, text=True, env=environment, cwd=tmp_path)


def test_a_plugin_that_cannot_register_is_named_in_one_line(tmp_path):
    done = fwmav(tmp_path, "list")
    assert done.returncode == 1
    assert done.stderr.splitlines() == [
        "fwmav: error: plugin gyro of fwmav-gyro (fwmav.components = 'fwmav_gyro'): "
        "component gyro: the name 'w1' is used twice, by an input and an output"
    ]


def test_fwmav_plugins_0_loads_no_plugin(tmp_path):
    done = fwmav(tmp_path, "list", FWMAV_PLUGINS="0")
    assert done.returncode == 0, done.stderr
    assert "robobee-hover" in done.stdout

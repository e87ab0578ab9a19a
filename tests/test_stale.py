"""Nothing stale: a build packs its archives from the parameter sets the code gives now, and a
calibration fitted to other parameters than the robot's is fitted anew."""

import dataclasses

import pytest

from fwmav.components.parameters import matrix_values
from fwmav.components.registry import PLUGINS
from fwmav.components.robots import ROBOTS, Robot, winged_robots, with_flapping_wings
from fwmav.tools.experiments import calibrate as calibration
from fwmav.tools.experiments.run import build_all
from fwmav.tools.experiments.scenarios import SCENARIOS
from fwmav.tools.ssp.archive import extract_archive
from fwmav.tools.ssp.structure import read_parameter_set

ROBOT = next(iter(winged_robots()))  # a robot with a calibration
SCENARIO = next(name for name, s in SCENARIOS.items() if s.robot == ROBOT)


def changed(robot: str, component: str, parameter: str, factor: float) -> Robot:
    """The robot with one parameter of its set scaled by `factor`, as an edit of its file would give it."""
    entry = ROBOTS[robot]

    def make():
        values = entry.make()
        values[component][parameter] *= factor
        return values

    return dataclasses.replace(entry, make=make)


def test_a_build_flies_a_changed_mass_and_says_that_ssp_is_older(monkeypatch, tmp_path, capsys):
    mass = ROBOTS[ROBOT].parameters()["plant"]["m"]
    monkeypatch.setitem(ROBOTS, ROBOT, changed(ROBOT, "plant", "m", 1.25))
    build_all(tmp_path)
    packed = extract_archive(tmp_path / "ssp" / f"{SCENARIO}.ssp", tmp_path / "unpacked")
    written, flown = tmp_path / "system/parameters" / ROBOT, packed.parent / "parameters" / SCENARIO
    for plant in (written / "plant.ssv", flown / "plant.ssv"):
        assert read_parameter_set(plant).values["m"] == ("Real", 1.25 * mass), plant
    note = capsys.readouterr().err
    if PLUGINS:  # ssp/ describes the rig without them: not compared
        assert note == ""
    else:
        assert f"ssp/parameters/{ROBOT}" in note and "python -m fwmav.tools.ssp.generate" in note


def test_a_calibration_fitted_to_the_robots_parameters_is_the_committed_one():
    committed = read_parameter_set(calibration.calibration_file(ROBOT))
    assert committed.fitted_to == calibration.digest(with_flapping_wings(ROBOTS[ROBOT].parameters()))
    assert calibration.calibrated_map(ROBOT) == {name: value for name, (_, value) in committed.values.items()}


@pytest.mark.slow
def test_a_robot_changed_since_its_calibration_flies_a_map_fitted_to_its_new_parameters(monkeypatch):
    committed = calibration.calibrated_map(ROBOT)
    monkeypatch.setitem(ROBOTS, ROBOT, changed(ROBOT, "plant", "c_L", 1.1))
    refitted = calibration.calibrated_map(ROBOT)
    parameters = with_flapping_wings(ROBOTS[ROBOT].parameters())
    assert refitted == matrix_values(calibration.calibrate(ROBOT, parameters).fitted, "M_nom")
    assert refitted["M_nom11"] == pytest.approx(1.1 * committed["M_nom11"], rel=0.02)  # lift ~ c_L

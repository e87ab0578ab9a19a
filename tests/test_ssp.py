"""The SSP files: in step with the code, valid against the SSP 1.0 schemas, readable back."""

import os
import subprocess
import sys
import zipfile

import pytest
from fmpy.ssp.ssd import validate_tree
from lxml import etree

from fwmav.components.registry import CONNECTIONS, REGISTRY, complete
from fwmav.components.robots import ROBOTS
from fwmav.tools.experiments.scenarios import SCENARIOS, parameter_sets
from fwmav.tools.ssp import SspError
from fwmav.tools.ssp import generate as sspgen
from fwmav.tools.ssp.archive import extract_archive
from fwmav.tools.ssp.structure import read_system

SSP = sspgen.SSP_FOLDER


@pytest.mark.slow
def test_committed_ssp_folder_is_what_the_code_generates():
    # a process of its own: ssp/ describes the rig of this repository, without the plugins installed here
    check = [sys.executable, "-m", "fwmav.tools.ssp.generate", "--check"]
    done = subprocess.run(check, capture_output=True, text=True, env=dict(os.environ, FWMAV_PLUGINS="0"))
    assert done.returncode == 0, done.stderr


def test_files_validate_against_the_ssp_schemas_fmpy_ships():
    validate_tree(etree.parse(str(SSP / "SystemStructure.ssd")).getroot(), "SystemStructureDescription.xsd")
    for path in [*SSP.glob("parameters/*/*.ssv"), *SSP.glob("calibration/*.ssv")]:
        validate_tree(etree.parse(str(path)).getroot(), "SystemStructureParameterValues.xsd")


def test_every_robot_and_scenario_has_a_complete_parameter_set_in_the_build(build_dir):
    written = build_dir / "system" / "parameters"  # the archives are packed from it (ssp/ is checked above)
    assert set(parameter_sets()) == {*ROBOTS, *SCENARIOS}
    assert {path.name for path in written.iterdir()} == {*ROBOTS, *SCENARIOS}  # none missing, none stale
    for set_name in parameter_sets():
        for component in REGISTRY:
            assert (written / set_name / f"{component}.ssv").is_file()


@pytest.mark.parametrize("scenario", list(SCENARIOS))
def test_archive_binds_its_scenario_and_reads_back(build_dir, tmp_path, scenario):
    archive = build_dir / "ssp" / f"{scenario}.ssp"
    ssd = extract_archive(archive, tmp_path)
    system = read_system(ssd)
    assert system.parameter_set == scenario
    assert system.stop_time == SCENARIOS[scenario].stop_time
    assert system.connections == list(CONNECTIONS)
    values = complete(SCENARIOS[scenario].parameters())
    assert [c.name for c in system.components] == list(REGISTRY)
    assert {c.name: c.step_size for c in system.components} == {name: values[name]["period"] for name in REGISTRY}
    for component in system.components:
        for name, (_, value) in component.parameters.items():
            assert value == values[component.name][name]
    text = (tmp_path / "SystemStructure.ssd").read_text()
    for prefix in ("<ssd:", "<ssc:", 'version="1.0"', "<osp:StepSizeHint"):
        assert prefix in text


def test_every_robot_flies_the_same_fmu_files_only_the_parameter_sets_differ(build_dir):
    """The unifying claim's test: RoboBee, Bee+ and the quadrotor fly byte-identical FMUs."""
    built = {path.name: path.read_bytes() for path in (build_dir / "fmus").glob("*.fmu")}
    assert sorted(built) == sorted(f"{c.fmu}.fmu" for c in REGISTRY.values())
    robots = {SCENARIOS[name].robot for name in SCENARIOS}
    assert {"robobee", "beeplus", "quadrotor"} <= robots <= set(ROBOTS)  # the paper's two and the quadrotor at least
    for name in SCENARIOS:
        with zipfile.ZipFile(build_dir / "ssp" / f"{name}.ssp") as z:
            carried = {n.removeprefix("resources/"): z.read(n) for n in z.namelist() if n.endswith(".fmu")}
            parameters = {n for n in z.namelist() if n.startswith("parameters/")}
        assert carried == built, f"{name}: its archive carries other FMU bytes than the build"
        assert parameters == {f"parameters/{name}/{c}.ssv" for c in REGISTRY}


def test_extraction_refuses_members_outside_the_folder(tmp_path):
    archive = tmp_path / "evil.ssp"
    with zipfile.ZipFile(archive, "w") as z:
        z.writestr("../escaped.txt", "x")
    with pytest.raises(SspError, match="outside the folder"):
        extract_archive(archive, tmp_path / "x")
    assert not (tmp_path / "escaped.txt").exists()

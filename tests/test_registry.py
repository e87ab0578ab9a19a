"""Contract tests over everything registered (fwmav.components.registry), and a throwaway part.

Every registered component: its FMU builds, `fmpy validate` finds no problem, its model
description is its declared interface (names, causality, variability, units, starts), each
parameter out of its range is refused by the FMU by name, and its model keeps the interface.
A component registered here, with no edit anywhere else, is built, written into the SSP, flown
by the master and by the in-process rig, to the same values.
"""

import subprocess
import sys
import textwrap

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from fwmav.components.registry import CONNECTIONS, REGISTRY, unregister
from fwmav.components.rig import defaults
from fwmav.tools.build import build_fmus
from fwmav.tools.cosim.inprocess import fly_in_process
from fwmav.tools.cosim.master import FmuLog, Master
from fwmav.tools.experiments.scenarios import SCENARIOS
from fwmav.tools.ssp.structure import open_system
from fwmav.tools.ssp.write import pack_archive, write_ssp_folder

COMPONENTS = list(REGISTRY.values())


def ids(component):
    return component.name


@pytest.mark.parametrize("component", COMPONENTS, ids=ids)
def test_every_registered_fmu_builds_and_fmpy_validate_finds_no_problem(build_dir, component):
    fmu = build_dir / "fmus" / f"{component.fmu}.fmu"
    assert fmu.is_file()
    done = subprocess.run([sys.executable, "-m", "fmpy", "validate", str(fmu)], capture_output=True, text=True)
    assert done.returncode == 0 and "No problems found" in done.stdout, done.stdout + done.stderr


@pytest.mark.parametrize("component", COMPONENTS, ids=ids)
def test_the_model_description_is_the_declared_interface(build_dir, component):
    description = read_model_description(str(build_dir / "fmus" / f"{component.fmu}.fmu"))
    variables = {v.name: v for v in description.modelVariables}
    declared = [p.name for p in component.parameters] + [p.name for p in component.inputs + component.outputs]
    assert list(variables) == declared  # all of it, nothing else, in this order
    assert description.coSimulation.modelIdentifier == component.fmu
    assert description.description == component.description
    for p in component.parameters:
        v = variables[p.name]
        assert (v.causality, v.variability, v.type) == ("parameter", "fixed", "Integer" if p.integer else "Real")
        assert p.integer or v.unit == p.unit
        assert v.start is not None and float(v.start) == float(defaults(component.name)[p.name])
    for port in component.inputs:
        v = variables[port.name]
        assert (v.causality, v.type, v.unit, float(v.start)) == ("input", "Real", port.unit, port.start)
        assert v.description == port.description
    for port in component.outputs:
        v = variables[port.name]
        assert (v.causality, v.type, v.unit) == ("output", "Real", port.unit)
        assert v.variability == ("continuous" if port.continuous else "discrete")
        assert v.description == port.description


def out_of_range(p):
    """A value outside the declared range of p, or None if every value is in it."""
    if p.minimum is not None:
        return p.minimum - 1
    if p.positive:
        return 0
    if p.maximum is not None:
        return p.maximum + 1
    return None


@pytest.mark.parametrize("component", COMPONENTS, ids=ids)
def test_each_parameter_out_of_its_range_is_refused_by_the_fmu_by_name(build_dir, component, tmp_path):
    fmu = build_dir / "fmus" / f"{component.fmu}.fmu"
    description = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in description.modelVariables}
    unzipped = extract(str(fmu), str(tmp_path / "fmu"))
    bounded = [(p, out_of_range(p)) for p in component.parameters if out_of_range(p) is not None]
    assert bounded, "a component with no bounded parameter is suspicious"
    for p, bad in bounded:
        log = FmuLog()
        slave = FMU2Slave(
            guid=description.guid, unzipDirectory=unzipped, modelIdentifier=component.fmu, instanceName=component.name
        )
        slave.instantiate(callbacks=log.callbacks, loggingOn=True)
        try:
            slave.setupExperiment(startTime=0.0)
            (slave.setInteger if p.integer else slave.setReal)([vr[p.name]], [bad])
            slave.enterInitializationMode()
            slave.exitInitializationMode()
            errors = log.errors(component.name)
            assert errors and f"parameter {p.name} = " in errors[0], (p.name, errors)
        finally:
            slave.terminate()
            slave.freeInstance()


@pytest.mark.parametrize("component", COMPONENTS, ids=ids)
def test_the_model_keeps_the_registry_interface(component):
    model = component.build(defaults(component.name))
    assert len(model.outputs()) == len(component.outputs)
    assert callable(getattr(model, "sample" if component.sampled else "advance"))
    assert any(p.name == "period" for p in component.parameters)  # its rate, the StepSizeHint


def test_connections_join_declared_outputs_to_declared_inputs_once():
    inputs = [(b, y) for _, _, b, y in CONNECTIONS]
    assert len(inputs) == len(set(inputs))  # no input driven twice
    for a, x, b, y in CONNECTIONS:
        assert x in [p.name for p in REGISTRY[a].outputs] and y in [p.name for p in REGISTRY[b].inputs]


PROBE = '''
"""A throwaway part: the highest altitude the plant has reached, sampled every `period`."""
from fwmav.components.parameters import Parameter, check
from fwmav.components.registry import Component, Port, register

PARAMETERS = (Parameter("period", "s", "sample period", positive=True),)


class HighestAltitude:
    def __init__(self, params):
        check(PARAMETERS, params)
        self.highest = 0.0

    def sample(self, t, inputs):
        self.highest = max(self.highest, inputs[0])

    def outputs(self):
        return (self.highest,)


def register_probe(folder):
    from pathlib import Path
    return register(Component("probe", "Probe", "highest altitude so far", HighestAltitude, PARAMETERS,
                              inputs=(Port("z", "m", "altitude"),), outputs=(Port("z_max", "m", "highest altitude"),),
                              sampled=True, defaults={"period": 0.002},
                              sources=(Path(folder) / "probe_model.py",), wrapper=Path(folder) / "Probe.py"),
                    connections=[("plant", "r3", "probe", "z")])
'''

WRAPPER = """
from fwmav_slave import Fmi2Slave

import probe_model  # noqa: F401  (the model; registered by the test, or here in a host of its own)


class Probe(Fmi2Slave):
    component = "probe"
"""


@pytest.fixture
def probe(tmp_path, monkeypatch):
    """Register the probe for one test; unregister it after."""
    (tmp_path / "probe_model.py").write_text(textwrap.dedent(PROBE))
    (tmp_path / "Probe.py").write_text(textwrap.dedent(WRAPPER))
    monkeypatch.syspath_prepend(str(tmp_path))
    import probe_model

    component = probe_model.register_probe(tmp_path)
    yield component
    unregister("probe")
    monkeypatch.delitem(sys.modules, "probe_model")


@pytest.mark.slow
def test_a_registered_part_is_built_written_and_flown_with_no_other_edit(probe, tmp_path):
    built = build_fmus(tmp_path / "build")
    assert set(built) == {"Plant", "Actuation", "Mocap", "Controller", "Probe"}
    parameters = {"robobee-hover": SCENARIOS["robobee-hover"].parameters()}
    write_ssp_folder(tmp_path / "ssp", tmp_path / "build" / "fmus", parameters, "robobee-hover", 3.0)
    archive = tmp_path / "rig.ssp"
    pack_archive(
        archive, tmp_path / "ssp", tmp_path / "build" / "fmus", "robobee-hover", parameters["robobee-hover"], 3.0
    )
    system = open_system(archive, tmp_path / "work")
    assert [c.name for c in system.components] == ["plant", "actuation", "mocap", "controller", "probe"]
    assert ("plant", "r3", "probe", "z") in system.connections
    result = Master(system, tmp_path / "work").run(3.0)
    through_fmus = result.data[:, result.columns.index("probe.z_max")]
    in_process = fly_in_process(parameters["robobee-hover"], 3.0, columns=("probe.z_max",))[:, 0]
    assert through_fmus.max() > 0.02  # it saw the climb
    assert np.array_equal(through_fmus, in_process)

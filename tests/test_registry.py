"""Contract tests over everything registered (fwmav.components.registry), and a throwaway part.

Every registered component: its FMU builds, `fmpy validate` finds no problem, its model
description is its declared interface (names, causality, variability, units, starts), each
parameter out of its range is refused by the FMU by name, and its model keeps the interface.
A component registered here, with no edit anywhere else, is built, written into the SSP, flown
by the master and by the in-process rig, to the same values.
"""

import json
import os
import shutil
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from fwmav.components.parameters import Parameter
from fwmav.components.registry import CONNECTIONS, REGISTRY, Component, Port, register, unregister
from fwmav.components.rig import defaults
from fwmav.tools.build import build_fmus
from fwmav.tools.cosim.inprocess import fly_in_process
from fwmav.tools.cosim.master import FmuLog, Master
from fwmav.tools.experiments.run import RunError, run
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
def test_a_registered_part_is_built_written_and_flown_with_no_other_edit(probe, build_dir, tmp_path):
    """The rig before the probe, and the probe: nothing else changed (the build, the SSP's components,
    connections and columns), and the master and the in-process rig fly every column alike."""
    before = {path.name for path in (build_dir / "fmus").glob("*.fmu")}  # the session's build, without it
    built = build_fmus(tmp_path / "build")
    assert set(built) == {c.fmu for c in REGISTRY.values()}  # one FMU per registered component
    assert {f"{fmu}.fmu" for fmu in built} == before | {"Probe.fmu"}  # the rig's, and the probe's
    parameters = {"robobee-hover": SCENARIOS["robobee-hover"].parameters()}
    write_ssp_folder(tmp_path / "ssp", tmp_path / "build" / "fmus", parameters, "robobee-hover", 3.0)
    archive = tmp_path / "rig.ssp"
    pack_archive(
        archive, tmp_path / "ssp", tmp_path / "build" / "fmus", "robobee-hover", parameters["robobee-hover"], 3.0
    )
    system = open_system(archive, tmp_path / "work")
    old = open_system(build_dir / "ssp" / "robobee-hover.ssp", tmp_path / "old")
    assert [c.name for c in system.components] == [c.name for c in old.components] + ["probe"] == list(REGISTRY)
    assert system.connections == old.connections + [("plant", "r3", "probe", "z")] == CONNECTIONS
    result = Master(system, tmp_path / "work").run(3.0)
    assert result.columns == Master(old, tmp_path / "old").run(0.001).columns + ["probe.z_max"]
    in_process = fly_in_process(parameters["robobee-hover"], 3.0, columns=result.columns[1:])
    assert result.data[:, result.columns.index("probe.z_max")].max() > 0.02  # it saw the climb
    assert np.array_equal(result.data[:, 1:], in_process)


# ---- mistakes refused where they are made, naming the part and the variable ----------------------


PERIOD = (Parameter("period", "s", "sample period", positive=True),)


def part(parameters=PERIOD, inputs=(), outputs=()):
    """A throwaway component's declaration, `bad` (not registered)."""
    return Component("bad", "Bad", "a mistake", object, parameters, inputs, outputs, sampled=True)


@pytest.mark.parametrize(
    "declaration, message",
    [
        (
            dict(inputs=(Port("w1", "rad/s", "in"),), outputs=(Port("w1", "rad/s", "out"),)),
            "component bad: the name 'w1' is used twice, by an input and an output",
        ),
        (
            dict(parameters=(*PERIOD, Parameter("period", "s", "again"))),
            "component bad: the name 'period' is used twice, by a parameter and a parameter",
        ),
        (dict(inputs=(Port("w1", "", "no unit"),)), "component bad: input w1 has no unit"),
        (
            dict(outputs=(Port("w1", "rad/sec", "a unit we do not know"),)),
            "component bad: output w1 has the unit 'rad/sec', which is not in BASE_UNITS",
        ),
        (
            dict(parameters=(Parameter("period", "seconds", "a unit we do not know"),)),
            "component bad: parameter period has the unit 'seconds', which is not in BASE_UNITS",
        ),
    ],
)
def test_a_declaration_with_a_name_twice_or_a_missing_or_unknown_unit_is_refused(declaration, message):
    with pytest.raises(ValueError) as refused:
        part(**declaration)
    assert str(refused.value).startswith(message)


@pytest.mark.parametrize(
    "connection, message",
    [
        (("plant", "w1", "bad", "x"), "connection plant.w1 -> bad.x: incompatible units, output plant.w1 in 'rad/s' "),
        (("plant", "r9", "bad", "z"), "connection plant.r9 -> bad.z: component plant has no output 'r9'"),
        (("plant", "r3", "bad", "y"), "connection plant.r3 -> bad.y: component bad has no input 'y'"),
        (("plnt", "r3", "bad", "z"), "connection plnt.r3 -> bad.z: no component 'plnt' is registered"),
    ],
)
def test_a_connection_of_incompatible_units_or_to_no_port_is_refused_and_registers_nothing(connection, message):
    connections = list(CONNECTIONS)
    bad = part(inputs=(Port("x", "1", "a number"), Port("z", "m", "an altitude")))
    with pytest.raises(ValueError) as refused:
        register(bad, connections=[("plant", "r3", "bad", "z"), connection])
    assert str(refused.value).startswith(message), refused.value
    assert "bad" not in REGISTRY and CONNECTIONS == connections  # as before: not even the good connection
    if connection[1] == "w1":  # by SI exponents, as --fmu checks a unit
        assert "(rad s-1), input bad.x in '1' (1)" in str(refused.value)


FAULTY = '''
"""A throwaway part whose model returns one output fewer than it declares from `missing_from` (s) on."""
from pathlib import Path

from fwmav.components.parameters import Parameter, check
from fwmav.components.registry import REGISTRY, Component, Port, register

PARAMETERS = (
    Parameter("period", "s", "sample period", positive=True),
    Parameter("missing_from", "s", "from when the model returns no value for b", minimum=0.0),
)


class Faulty:
    def __init__(self, params):
        self.p = check(PARAMETERS, params)
        self.values = (0.0, 0.0)
        self.sample(0.0, [0.0])

    def sample(self, t, inputs):
        self.values = (inputs[0], 2 * inputs[0])[: 1 if t >= self.p["missing_from"] else 2]

    def outputs(self):
        return self.values


if "faulty" not in REGISTRY:
    here = Path(__file__).parent
    register(Component("faulty", "Faulty", "loses its output b", Faulty, PARAMETERS,
                       inputs=(Port("z", "m", "altitude"),), outputs=(Port("a", "m", "z"), Port("b", "m", "2 z")),
                       sampled=True, defaults={"period": 0.002, "missing_from": 1e9},
                       sources=(here / "faulty_model.py",), wrapper=here / "Faulty.py"),
             connections=[("plant", "r3", "faulty", "z")])
'''


UNCHECKED = """
    def step(self, t, h):  # as an FMU that does not check the count: the slice shrinks `values`
        for ts in self.clock.instants(t, h):
            self.model.sample(ts, self.values[self.inputs])
        self.values[self.outputs] = self.model.outputs()
"""


UNCHECKED_START = """
    def start(self, parameters):  # as an FMU that does not check the count when it builds its model
        from fwmav_slave import SampleClock

        self.model = self.spec.model(parameters)
        self.clock = SampleClock(parameters["period"])
        self.values[self.outputs] = self.model.outputs()
"""


@pytest.fixture
def faulty(build_dir, tmp_path, monkeypatch, request):
    """An archive of the rig with the faulty part (the session's FMUs, and its own); unregistered after.
    Indirectly parametrized with UNCHECKED, its wrapper steps the model without our base's check."""
    (tmp_path / "faulty_model.py").write_text(FAULTY)
    wrapper = WRAPPER.replace("probe", "faulty").replace("Probe", "Faulty")
    (tmp_path / "Faulty.py").write_text(wrapper + getattr(request, "param", ""))
    monkeypatch.syspath_prepend(str(tmp_path))
    import faulty_model  # noqa: F401  (registers it)

    try:
        fmus = tmp_path / "build" / "fmus"
        shutil.copytree(build_dir / "fmus", fmus)
        build_fmus(tmp_path / "build", [REGISTRY["faulty"]])
        parameters = SCENARIOS["robobee-hover"].parameters()
        write_ssp_folder(tmp_path / "ssp", fmus, {"robobee-hover": parameters}, "robobee-hover", 0.05)
        pack_archive(tmp_path / "faulty.ssp", tmp_path / "ssp", fmus, "robobee-hover", parameters, 0.05)
        yield tmp_path / "faulty.ssp"
    finally:
        unregister("faulty")
        del sys.modules["faulty_model"]  # the next test's import registers it again


def test_a_declared_output_the_model_does_not_return_is_refused_when_it_is_built_and_before_the_run(faulty, tmp_path):
    with pytest.raises(ValueError, match=r"returns 1 outputs for the 2 declared \(a, b\): no value for the output b"):
        REGISTRY["faulty"].build({"period": 0.002, "missing_from": 0.0})
    with pytest.raises(RunError) as refused:
        run(str(faulty), out=tmp_path / "out", overrides={"faulty.missing_from": 0.0})
    assert f"{faulty}: faulty: its model Faulty returns 1 outputs for the 2 declared (a, b)" in str(refused.value)
    assert not (tmp_path / "out").exists()  # refused before time 0


@pytest.mark.parametrize("exchange", ["compiled", "source"])
def test_an_output_lost_mid_flight_ends_the_run_in_error_naming_the_part_and_the_variable(faulty, tmp_path, exchange):
    """The FMU's step refuses the model's outputs, where pythonfmu's fmi2GetReal would have returned fmi2OK with a
    Python exception set, failing a later call of another FMU (compiled exchange) or raising SystemError (source).
    The source run is `fwmav run` in a process of its own (FWMAV_SOURCES=1), which knows the part only from its FMU."""
    out = tmp_path / "out"
    if exchange == "compiled":
        run(str(faulty), out=out, overrides={"faulty.missing_from": 0.01})
    else:
        argv = ["run", str(faulty), "--out", str(out), "--set", "faulty.missing_from=0.01"]
        done = subprocess.run(
            [sys.executable, "-m", "fwmav.tools.cli", *argv],
            capture_output=True,
            text=True,
            env={**os.environ, "FWMAV_SOURCES": "1"},
        )
        assert done.returncode == 1, done.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "error" and summary["end_time"] == 0.01
    assert summary["reason"] == (
        "faulty: fmi2DoStep failed (fmi2Discard) at t = 0.0100 s: faulty at t = 0.010000 s: its model Faulty returns "
        "1 outputs for the 2 declared (a, b): no value for the output b"
    )


@pytest.mark.parametrize("faulty", [UNCHECKED], indirect=True)
@pytest.mark.parametrize("exchange", ["compiled", "source"])
def test_an_exception_out_of_the_exchange_ends_the_run_in_error(faulty, tmp_path, exchange):
    """An FMU that is not ours in this respect: pythonfmu's fmi2GetReal returns fmi2OK with a Python
    exception set, which the exchange raises right after that call (Link.read), naming the FMU and its
    outputs. The run ends with status error, not `running`. In a process of its own: an FMU call made with the
    exception set becomes fmi2Fatal, after which pythonfmu may release an instance twice (docs/fmi.md)."""
    out = tmp_path / "out"
    argv = ["run", str(faulty), "--out", str(out), "--set", "faulty.missing_from=0.01"]
    environment = {**os.environ, "FWMAV_SOURCES": "1" if exchange == "source" else "0"}
    done = subprocess.run(
        [sys.executable, "-m", "fwmav.tools.cli", *argv], capture_output=True, text=True, env=environment
    )
    assert done.returncode == 1, done.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "error" and summary["end_time"] == 0.01
    named = "faulty: fmi2GetReal of its outputs (a, b) failed at t = 0.0100 s: "
    assert summary["reason"].startswith(named), summary["reason"]


@pytest.mark.parametrize("faulty", [UNCHECKED_START], indirect=True)
def test_an_exception_from_the_first_read_of_the_outputs_refuses_the_run_before_time_0(faulty, tmp_path):
    """The FMU initialises, and its first fmi2GetReal leaves a Python exception set (it was a SystemError
    that left summary.json `running`): one line, before time 0, nothing written. In a process of its own."""
    out = tmp_path / "out"
    argv = ["run", str(faulty), "--out", str(out), "--set", "faulty.missing_from=0"]
    done = subprocess.run([sys.executable, "-m", "fwmav.tools.cli", *argv], capture_output=True, text=True)
    assert done.returncode == 1 and len(done.stderr.strip().splitlines()) == 1, done.stderr
    assert f"{faulty}: faulty: fmi2GetReal of its outputs (a, b) failed at t = 0.0000 s: " in done.stderr
    assert not out.exists()

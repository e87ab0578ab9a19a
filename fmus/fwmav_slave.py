"""What every FMU wrapper shares: its variables, model and rate from its registry entry, values
held in one list, units, model structure.

A wrapper is `class Plant(Fmi2Slave): component = "plant"`. pythonfmu's binary takes the class whose
ancestry has a class named `Fmi2Slave` deepest, and this base is a subclass of pythonfmu's under the
same name. It adds what pythonfmu 0.7.0 leaves out (see docs/fmi.md):

- every variable's value lives in `self.values`, indexed by value reference, and
  `get_real`/`set_real` answer from it with one list operation instead of a getter call per
  value reference (one slice for a host's usual call: all the inputs, or all the outputs);
- Real variables carry a unit, declared in `UnitDefinitions`;
- `ModelStructure` lists the outputs with `dependencies=""` (an output changes only in
  doStep, so there is no direct feedthrough and no algebraic loop) and the initial unknowns
  (every output: each is calculated during initialisation from parameters and start values);
- no Python exception ever leaves a slave: pythonfmu 0.7.0 turns one into fmi2Fatal, frees
  the Python instance, and frees it again in fmi2FreeInstance, which crashes the host. So
  parameters are checked in `exit_initialization_mode`; a bad one is logged at fmi2Error with
  its name and value (the call itself returns fmi2OK: pythonfmu ignores the method's result)
  and every later doStep returns fmi2Discard with the same message. A failing step logs why
  at fmi2Error and returns fmi2Discard.
"""

import ctypes
import json
import os
import sys
from math import ceil
from pathlib import Path
from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Fmi2Causality, Fmi2Variability, Integer, Real
from pythonfmu import Fmi2Slave as PythonFmuSlave
from pythonfmu.enums import Fmi2Initial, Fmi2Status

from fwmav.components.parameters import BASE_UNITS
from fwmav.components.registry import REGISTRY
from fwmav.components.rig import DEFAULTS_FILE, defaults


class RealWithUnit(Real):
    def __init__(self, name, unit, **kwargs):
        if unit not in BASE_UNITS:
            raise ValueError(f"variable {name}: unit {unit!r} is not in BASE_UNITS")
        super().__init__(name, **kwargs)
        self.unit = unit

    def to_xml(self):
        node = super().to_xml()
        real = node.find("Real")
        real.set("unit", self.unit)
        if self.start is not None:  # pythonfmu writes %.16g, which does not give the float back
            real.set("start", repr(float(self.start)))
        return node


def _defaults(resources, component):
    """The component's default parameter values (RoboBee's): read from DEFAULTS_FILE, which `fwmav
    build` writes into the FMU, since building RoboBee's parameter set at every instantiation
    imports scipy (0.15 s); while pythonfmu builds the FMU (no resources yet), from the robots."""
    path = Path(resources) / DEFAULTS_FILE if resources else None
    if path is not None and path.is_file():
        return json.loads(path.read_text())[component]
    return defaults(component)


def _release_pythonfmu_interpreter_state(resources, model_identifier):
    """Work around a use-after-free at exit in pythonfmu 0.7.0's binary (docs/fmi.md).

    It keeps a static `shared_ptr<PyState>` and resets it again in finalizePythonInterpreter, its
    `__attribute__((destructor))`. A library still loaded at exit() (the first pythonfmu FMU in a
    process always is: its STB_GNU_UNIQUE symbols make it NODELETE) runs the static destructor
    first, then that reset on the freed block: now and then "corrupted double-linked list". When
    the host started Python (non-empty sys.orig_argv) PyState owns nothing, so drop it now
    through the same exported function; when pythonfmu started Python (a C++ host such as the
    ecos command line: Py_Initialize leaves orig_argv empty) it owns the interpreter: leave it."""
    if not sys.platform.startswith("linux") or not resources or not sys.orig_argv:
        return
    library = Path(resources).parent / "binaries" / "linux64" / f"{model_identifier}.so"
    try:  # RTLD_NOLOAD: only the copy the host has loaded; none while `pythonfmu build` runs
        handle = ctypes.CDLL(str(library), mode=os.RTLD_NOW | os.RTLD_NOLOAD)
    except OSError:
        return
    try:
        reset = getattr(handle, "finalizePythonInterpreter", None)
        if reset is not None:
            reset.restype = None
            reset()
    finally:
        from _ctypes import dlclose

        dlclose(handle._handle)  # give back the reference RTLD_NOLOAD took


def _leave_the_path(resources):
    """Take this FMU's resources off the host's sys.path, where pythonfmu 0.7.0 put them first to import
    the wrapper. Everything is imported by now, and they hold a copy of fwmav: a process the host spawns
    later (a campaign's Dask worker) would import that copy, interpreted and of this build, instead of
    the fwmav installed there. Not while `pythonfmu build` instantiates the class: it puts the folder on the
    path itself, and takes it off after."""
    if not resources or not (Path(resources).parent / "modelDescription.xml").is_file():  # not an FMU's
        return
    while resources in sys.path:
        sys.path.remove(resources)


class Fmi2Slave(PythonFmuSlave):
    """Base of the wrappers: a wrapper names its registry entry (`component = "plant"`), and its
    variables, its model and its rate all come from that entry (components/registry.py)."""

    component = None

    def __init_subclass__(cls, **kwargs):
        """pythonfmu 0.7.0's findClass (PySlaveInstance.cpp) releases the wrapper module's globals
        dict, a borrowed reference, once per instantiation, and executes the wrapper's file again in
        that dict, which defines the class again. One reference taken per definition balances it; a
        thin wrapper, with no function holding its globals, otherwise loses its module at the second
        instance (`module has no attribute 'Plant'`, or a crash)."""
        super().__init_subclass__(**kwargs)
        ctypes.pythonapi.Py_IncRef(ctypes.py_object(vars(sys.modules[cls.__module__])))

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        _release_pythonfmu_interpreter_state(self.resources, self.modelName)
        _leave_the_path(self.resources)
        self.values = []
        self.real_vrs, self.integer_vrs = set(), set()
        self.refusal = None
        self.spec = REGISTRY[self.component]
        self.description = self.spec.description
        self.declare_parameters(self.spec.parameters, _defaults(self.resources, self.component))
        self.inputs = self.declare_ports(self.spec.inputs, Fmi2Causality.input)
        self.outputs = self.declare_ports(self.spec.outputs, Fmi2Causality.output)
        self.input_vrs = list(range(self.inputs.start, self.inputs.stop))
        self.output_vrs = list(range(self.outputs.start, self.outputs.stop))
        self.n_outputs = len(self.output_vrs)

    # -- declaring variables -------------------------------------------------------------
    def _add(self, variable, value):
        vr = len(self.values)
        self.values.append(value)
        (self.integer_vrs if isinstance(variable, Integer) else self.real_vrs).add(vr)
        variable.getter = lambda: self.values[vr]
        variable.setter = lambda x: self.values.__setitem__(vr, x)
        self.register_variable(variable)
        return vr

    def declare_parameters(self, declared, defaults):
        """Every model parameter as an FMI parameter (fixed: settable before initialisation)."""
        self.declared = declared
        self.parameter_vr = {}
        for p in declared:
            kind = dict(
                causality=Fmi2Causality.parameter,
                variability=Fmi2Variability.fixed,
                initial=Fmi2Initial.exact,
                description=p.description,
            )
            if p.integer:
                variable = Integer(p.name, **kind)
            else:
                variable = RealWithUnit(p.name, p.unit, **kind)
            self.parameter_vr[p.name] = self._add(variable, defaults[p.name])

    def declare_ports(self, ports, causality):
        """Ports as Real inputs (continuous, with their start) or outputs (continuous or discrete);
        returns the slice of their values."""
        first = len(self.values)
        for port in ports:
            output = causality == Fmi2Causality.output
            continuous = port.continuous or not output
            kind = dict(variability=Fmi2Variability.continuous if continuous else Fmi2Variability.discrete)
            if not output:
                kind["start"] = port.start
            variable = RealWithUnit(port.name, port.unit, causality=causality, description=port.description, **kind)
            self._add(variable, 0.0 if output else port.start)
        return slice(first, len(self.values))

    # -- the model ------------------------------------------------------------------------
    def start(self, parameters):
        self.model = self.spec.build(parameters)
        self.clock = SampleClock(parameters["period"]) if self.spec.sampled else None
        self.values[self.outputs] = self.model.outputs()

    def step(self, t, h):
        model, inputs = self.model, self.values[self.inputs]
        if self.clock is None:
            model.advance(h, inputs)
        else:
            for ts in self.clock.instants(t, h):
                model.sample(ts, inputs)
        outputs = model.outputs()
        if len(outputs) != self.n_outputs:  # else the slice below would shrink `values`, and fmi2GetReal fail
            self.spec.check_outputs(outputs)
        self.values[self.outputs] = outputs

    # -- FMI ------------------------------------------------------------------------------
    def get_real(self, vrs):
        if vrs == self.output_vrs:  # a host's call after each step: one slice
            return self.values[self.outputs]
        values = self.values
        return [values[vr] for vr in vrs]

    def set_real(self, vrs, values):
        if vrs == self.input_vrs:  # a host's call before each step: one slice
            self.values[self.inputs] = values
            return
        if not self.real_vrs.issuperset(vrs):
            return self.refuse_type(vrs, "fmi2SetReal", self.real_vrs)
        own = self.values
        for vr, x in zip(vrs, values):
            own[vr] = x

    get_integer = get_real

    def set_integer(self, vrs, values):
        if not self.integer_vrs.issuperset(vrs):
            return self.refuse_type(vrs, "fmi2SetInteger", self.integer_vrs)
        own = self.values
        for vr, x in zip(vrs, values):
            own[vr] = int(x)

    def refuse_type(self, vrs, call, accepted):
        """A value of the wrong type is not stored: the FMU logs it and refuses to initialise or step."""
        vr = next(vr for vr in vrs if vr not in accepted)
        variable = self.vars[vr] if vr in self.vars else None
        what = f"{variable.name} (an {type(variable).__name__.replace('WithUnit', '')})" if variable else "no variable"
        self.refusal = f"{self.instance_name}: {call} on value reference {vr}, which is {what}"
        self.log(self.refusal, Fmi2Status.error)

    def exit_initialization_mode(self):
        parameters = {p.name: self.values[self.parameter_vr[p.name]] for p in self.declared}
        if self.refusal:
            self.fail(self.refusal)
            return
        try:
            self.start(parameters)
        except Exception as error:
            self.refusal = f"{self.instance_name}: refused initialisation: {_describe(error)}"
            self.fail(self.refusal)

    def fail(self, message):
        """Log why at fmi2Error and make every output NaN."""
        self.log(message, Fmi2Status.error)
        self.values[self.outputs] = [float("nan")] * (self.outputs.stop - self.outputs.start)

    def do_step(self, current_time, step_size):
        if self.refusal:
            self.fail(self.refusal)
            return False
        try:
            self.step(current_time, step_size)
        except Exception as error:
            self.fail(f"{self.instance_name} at t = {current_time:.6f} s: {_describe(error)}")
            return False
        return True

    # -- model description ----------------------------------------------------------------
    def to_xml(self, model_options=None):
        root = super().to_xml(model_options or {})
        units = Element("UnitDefinitions")
        for unit in sorted({v.unit for v in self.vars.values() if isinstance(v, RealWithUnit)}):
            node = SubElement(units, "Unit", name=unit)
            if BASE_UNITS[unit]:
                SubElement(node, "BaseUnit", {k: str(e) for k, e in BASE_UNITS[unit].items()})
        root.insert(list(root).index(root.find("CoSimulation")) + 1, units)
        structure = root.find("ModelStructure")
        outputs = structure.find("Outputs")
        if outputs is not None:
            initial = SubElement(structure, "InitialUnknowns")
            for unknown in outputs:
                unknown.set("dependencies", "")
                SubElement(initial, "Unknown", index=unknown.get("index"))
        return root


def _describe(error):
    return str(error) if isinstance(error, ValueError) else f"{type(error).__name__}: {error}"


class SampleClock:
    """The sample instants k * period that fall in a host's step [t, t + h).

    A host may step an FMU with a smaller communication step than its period; the FMU still
    samples at its own rate. Instants are found by integer rounding with a tolerance of
    1e-6 period, so float time stamps from any host land on the right sample.
    """

    def __init__(self, period):
        self.period = period

    def instants(self, t, h):
        T = self.period
        first = ceil(t / T - 1e-6)
        end = ceil((t + h) / T - 1e-6)
        if end == first + 1:  # the common case: one sample per host step
            return (first * T,)
        return [k * T for k in range(first, end)]

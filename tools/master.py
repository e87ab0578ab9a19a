"""The multirate co-simulation master, on fmpy's FMU2Slave.

Time is an integer count of base ticks; the base step is the greatest common divisor of the
components' step sizes (in integer nanoseconds), and each component steps every
`decimation = step / base` ticks.

Coupling scheme (Jacobi, the one ecos and libcosim use; docs/coupling.md):
at tick n, every component due at n gets its inputs from the values its sources last
published, then steps from t_n over its own step size; only after all of them have stepped
are their outputs read and published. A reader stepping at tick n therefore sees a writer's
output from the writer's last step that began before n. In the rig that makes the loop
plant -> mocap -> controller -> actuation -> plant one base tick per link, on top of the
mocap's own frame latency.

Per step each FMU costs at most one fmi2SetReal (skipped when its inputs did not change),
one fmi2DoStep and one fmi2GetReal, through ctypes arrays built once.
"""
import math
import operator
import time
from ctypes import byref, c_double, c_uint
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from fmpy import calloc, extract, free, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, printLogMessage)
from fmpy.logging import addLoggerProxy

STATUS_COMPLETED = "completed"
STATUS_SAFETY_CUTOFF = "safety_cutoff"
STATUS_ERROR = "error"
NANOSECONDS = 1_000_000_000


class MasterError(Exception):
    """The system cannot be set up: the message names the component, variable or parameter."""


@dataclass
class Result:
    status: str                 # completed, safety_cutoff or error
    end_time: float             # s, the last recorded instant
    reason: str
    columns: list               # "time", then "component.variable"
    data: np.ndarray            # one row per recorded tick
    wall_time: float            # s


class FmuLog:
    """Collects the FMUs' log messages per instance, for error reports.

    fmpy formats an FMU's variadic log message in a native proxy that holds ONE Python logger
    for the whole process (`addLoggerProxy` replaces it). So there is one callback for the
    process, registered once and never freed: it hands messages to the FmuLog that is
    collecting, else prints them as fmpy's default logger does. A logger per run would leave
    the proxy pointing at a freed callback, and the next fmpy user in the process (fmpy's
    simulate_fmu, for one) would crash.
    """
    collecting = None

    def __init__(self):
        self.messages = {}
        self.callbacks = _CALLBACKS
        FmuLog.collecting = self

    def record(self, instance, status, message):
        self.messages.setdefault(instance, []).append((status, message))

    def last(self, instance):
        """The instance's last message, or "no message"."""
        messages = self.messages.get(instance)
        return messages[-1][1].strip() if messages else "no message"

    def errors(self, instance):
        """The messages the instance logged with status fmi2Error or worse."""
        return [text.strip() for status, text in self.messages.get(instance, ()) if status >= 3]


class _Fmu:
    """One component: its FMU instance and its fixed-size exchange buffers."""

    def __init__(self, spec, workdir, logger, ticks):
        self.name, self.decimation = spec.name, ticks
        self.spec = spec
        try:
            self.description = read_model_description(str(spec.fmu))
            unzipped = extract(str(spec.fmu), unzipdir=str(Path(workdir) / spec.name))
        except Exception as error:
            raise MasterError(f"component {spec.name}: cannot read FMU {spec.fmu}: {error}") from None
        self.variables = {v.name: v for v in self.description.modelVariables}
        self.outputs = [v for v in self.description.modelVariables if v.causality == "output" and v.type == "Real"]
        self.slave = FMU2Slave(guid=self.description.guid, unzipDirectory=unzipped,
                               modelIdentifier=self.description.coSimulation.modelIdentifier,
                               instanceName=spec.name)
        self.slave.instantiate(callbacks=logger.callbacks, loggingOn=True)    # else pythonfmu drops the messages
        self.instantiated, self.initialized = True, False

    def variable(self, name, where):
        if name not in self.variables:
            raise MasterError(f"{where}: component {self.name} has no variable {name!r}")
        return self.variables[name]

    def set_value(self, name, value, where):
        v = self.variable(name, where)
        if v.causality not in ("parameter", "input") or v.variability == "constant":
            raise MasterError(f"{where}: {self.name}.{name} is a {v.causality}, not a parameter")
        try:
            if v.type == "Real":
                self.slave.setReal([v.valueReference], [float(value)])
            elif v.type == "Integer":
                if float(value) != int(float(value)):
                    raise MasterError(f"{where}: {self.name}.{name} is an Integer, got {value!r}")
                self.slave.setInteger([v.valueReference], [int(float(value))])
            elif v.type == "Boolean":
                self.slave.setBoolean([v.valueReference], [bool(value)])
            else:
                raise MasterError(f"{where}: {self.name}.{name} has unsupported type {v.type}")
        except ValueError:
            raise MasterError(f"{where}: {self.name}.{name}: {value!r} is not a number") from None

    def prepare_exchange(self, sources, base):
        """sources: bus index of each input, in input order; outputs go to a contiguous bus slice."""
        self.inputs = list(sources)
        n_in, n_out = len(self.inputs), len(self.outputs)
        self.n_in = n_in
        self.step_size = self.decimation * base
        # gather(bus) -> the input values as a tuple, in C
        self.gather = (operator.itemgetter(*self.inputs) if n_in > 1 else
                       (lambda bus: (bus[self.inputs[0]],)) if n_in else (lambda bus: ()))
        self.in_vr = (c_uint * n_in)(*[self.variables[name].valueReference for name in self.input_names])
        self.in_values = (c_double * n_in)()
        self.out_vr = (c_uint * n_out)(*[v.valueReference for v in self.outputs])
        self.out_values = (c_double * n_out)()
        self.last_inputs = None
        dll, component = self.slave.dll, self.slave.component
        self.do_step = dll.fmi2DoStep
        self.set_real = dll.fmi2SetReal
        self.get_real = dll.fmi2GetReal
        self.component = component

    def free(self):
        if self.instantiated:
            try:
                if self.initialized:
                    self.slave.terminate()
            except FMICallException:
                pass
            self.slave.freeInstance()
            self.instantiated = False


class Master:
    """Compose the FMUs of a SystemSpec and run them; `run` always frees them."""

    def __init__(self, system, workdir, overrides=None, base_step=None, record_every=1, stop_signals=()):
        """overrides: {"component.parameter": value}; stop_signals: bus columns that end the run
        with a safety cut-off when they become nonzero."""
        self.system, self.workdir = system, workdir
        self.overrides = dict(overrides or {})
        self.record_every = int(record_every)
        if self.record_every < 1:
            raise MasterError(f"record decimation {record_every} must be a positive whole number")
        steps = step_sizes_ns(system)
        base = _nanoseconds(base_step, "base step") if base_step else math.gcd(*steps.values())
        for name, step in steps.items():
            if step % base:
                raise MasterError(f"component {name}: step size {step / NANOSECONDS} s is not a multiple "
                                  f"of the base step {base / NANOSECONDS} s")
        self.base_ns = base
        self.decimations = {name: step // base for name, step in steps.items()}
        self.stop_signals = tuple(stop_signals)

    def run(self, stop_time, progress=None):
        """Run from 0 to stop_time (s). Returns a Result; raises MasterError only before time 0."""
        logger = FmuLog()
        fmus = []
        try:
            for spec in self.system.components:
                fmus.append(_Fmu(spec, self.workdir, logger, self.decimations[spec.name]))
            by_name = {f.name: f for f in fmus}
            columns, bus_index = self._wire(by_name)
            self._initialize(fmus, by_name, logger)
            return self._loop(fmus, columns, bus_index, stop_time, logger, progress)
        finally:
            for fmu in fmus:
                fmu.free()
            FmuLog.collecting = None

    def _wire(self, by_name):
        """Check the connections and lay out the bus: every Real output of every FMU."""
        columns, bus_index = [], {}
        for fmu in by_name.values():
            fmu.out_start = len(columns)
            for v in fmu.outputs:
                bus_index[(fmu.name, v.name)] = len(columns)
                columns.append(f"{fmu.name}.{v.name}")
            fmu.out_stop = len(columns)
        sources = {name: [] for name in by_name}
        inputs = {name: [] for name in by_name}
        for a, x, b, y in self.system.connections:
            where = f"connection {a}.{x} -> {b}.{y}"
            for element in (a, b):
                if element not in by_name:
                    raise MasterError(f"{where}: no component {element!r}")
            if by_name[a].variable(x, where).causality != "output":
                raise MasterError(f"{where}: {a}.{x} is not an output")
            if by_name[b].variable(y, where).causality != "input":
                raise MasterError(f"{where}: {b}.{y} is not an input")
            if (a, x) not in bus_index:
                raise MasterError(f"{where}: {a}.{x} is not a Real output")
            sources[b].append(bus_index[(a, x)])
            inputs[b].append(y)
        for name, fmu in by_name.items():
            fmu.input_names = inputs[name]
            fmu.prepare_exchange(sources[name], self.base_ns / NANOSECONDS)
        for signal in self.stop_signals:
            if tuple(signal.split(".", 1)) not in bus_index:
                raise MasterError(f"stop signal {signal}: no such output")
        return ["time"] + columns, bus_index

    def _initialize(self, fmus, by_name, logger):
        for name in self.overrides:
            component = name.split(".", 1)[0]
            if component not in by_name or "." not in name:
                raise MasterError(f"--set {name}: no component {component!r} "
                                  f"(components: {', '.join(by_name)})")
        for fmu in fmus:
            fmu.slave.setupExperiment(startTime=0.0)
            for name, (_, value) in fmu.spec.parameters.items():
                fmu.set_value(name, value, f"parameter set of {fmu.name}")
            for name, value in self.overrides.items():
                component, variable = name.split(".", 1)
                if component == fmu.name:
                    fmu.set_value(variable, value, f"--set {name}")
            try:
                fmu.slave.enterInitializationMode()
                fmu.slave.exitInitializationMode()
            except FMICallException:
                raise MasterError(f"{fmu.name}: initialisation failed: {logger.last(fmu.name)}") from None
            fmu.initialized = True
            if logger.errors(fmu.name):         # our FMUs refuse initialisation by logging an error
                raise MasterError(logger.errors(fmu.name)[0])

    def _loop(self, fmus, columns, bus_index, stop_time, logger, progress):
        base = self.base_ns / NANOSECONDS
        n_ticks = int(round(stop_time * NANOSECONDS)) // self.base_ns
        period = math.lcm(*(f.decimation for f in fmus))
        schedule = [[f for f in fmus if phase % f.decimation == 0] for phase in range(period)]
        bus = [0.0] * (len(columns) - 1)
        for fmu in fmus:
            _read_outputs(fmu, bus)
        stops = [bus_index[tuple(s.split(".", 1))] for s in self.stop_signals]
        rows, times = [], []
        status, reason, tick = STATUS_COMPLETED, "reached the stop time", 0
        every = self.record_every
        started = time.perf_counter()
        report = max(1, n_ticks // 100)
        while tick < n_ticks:
            if tick % every == 0:
                times.append(tick)
                rows.append(bus[:])
            t = tick * base
            due = schedule[tick % period]
            failed = None
            for fmu in due:
                new = fmu.gather(bus)
                if new != fmu.last_inputs:
                    fmu.in_values[:] = new
                    if fmu.set_real(fmu.component, fmu.in_vr, fmu.n_in, fmu.in_values) > 1:
                        failed = "fmi2SetReal"
                        break
                    fmu.last_inputs = new
                if fmu.do_step(fmu.component, t, fmu.step_size, 1) > 1:
                    failed = "fmi2DoStep"
                    break
            if failed:
                status, reason = STATUS_ERROR, f"{fmu.name}: {failed} failed at t = {t:.4f} s: {logger.last(fmu.name)}"
                break
            for fmu in due:
                _read_outputs(fmu, bus)
            tick += 1
            if stops and any(bus[i] != 0.0 for i in stops):
                status = STATUS_SAFETY_CUTOFF
                reason = ", ".join(columns[i + 1] for i in stops if bus[i] != 0.0) + f" at t = {tick * base:.4f} s"
                break
            if progress and tick % report == 0:
                progress(tick / n_ticks)
        if not times or times[-1] != tick:
            times.append(tick)
            rows.append(bus[:])
        wall = time.perf_counter() - started
        data = np.column_stack((np.array(times) * base, np.array(rows)))
        return Result(status, tick * base, reason, columns, data, wall)


def _log_message(environment, instance, status, category, message):
    if FmuLog.collecting is None:
        printLogMessage(environment, instance, status, category, message)
    else:
        FmuLog.collecting.record(instance.decode(), status, message.decode(errors="replace"))


_CALLBACKS = fmi2CallbackFunctions()
_CALLBACKS.logger = fmi2CallbackLoggerTYPE(_log_message)
_CALLBACKS.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
_CALLBACKS.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
addLoggerProxy(byref(_CALLBACKS))


def _read_outputs(fmu, bus):
    fmu.get_real(fmu.component, fmu.out_vr, len(fmu.out_vr), fmu.out_values)
    bus[fmu.out_start:fmu.out_stop] = fmu.out_values[:]      # [:] converts in C, 5x faster


def step_sizes_ns(system):
    """{component: step size in integer nanoseconds}."""
    return {c.name: _nanoseconds(c.step_size, c.name) for c in system.components}


def _nanoseconds(seconds, what):
    ns = round(float(seconds) * NANOSECONDS)
    if ns <= 0 or abs(ns - float(seconds) * NANOSECONDS) > 1e-3 * max(ns, 1):
        raise MasterError(f"{what}: step size {seconds} s is not a whole number of nanoseconds")
    return ns

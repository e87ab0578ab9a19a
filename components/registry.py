"""The rig's parts, each declared once: its model, parameters, ports and rate; and the wiring.

A component module ends with one `register(Component(...))`. Everything else derives from the
registry: each FMU wrapper declares its variables from its entry (fmus/fwmav_slave.py), `fwmav build`
builds one FMU per entry, the SSP files list the entries and CONNECTIONS, the run's pre-check builds
each model from its parameters before any host starts, and the in-process rig steps the models as
the master steps the FMUs. docs/extending.md has the recipe for a new part.

A model (no FMI in it) is built from its parameter values and offers
- `outputs()`: its output values, in the order of its output ports, valid from construction on;
- a sampled model (a discrete FMU, `sampled=True`): `sample(t, inputs)`, called at every instant
  k * period; a continuous one: `advance(h, inputs)`, integrating over a communication step h.
"""

import os
from dataclasses import dataclass, field
from functools import cache
from importlib.metadata import entry_points
from pathlib import Path
from typing import Protocol

from .parameters import BASE_UNITS, Parameter, same_dimension


class Model(Protocol):
    """What a component's model offers the FMU wrapper and the in-process rig (one of sample or advance)."""

    def outputs(self) -> tuple[float, ...]: ...

    def sample(self, t: float, inputs: list[float]) -> None: ...  # a sampled model, at t = k * period

    def advance(self, h: float, inputs: list[float]) -> None: ...  # a continuous model, over h seconds


@dataclass(frozen=True)
class Port:
    """An input or output: a Real with a unit (components.parameters.BASE_UNITS)."""

    name: str
    unit: str
    description: str
    start: float = 0.0  # an input's value before its first exchange
    continuous: bool = False  # an output that varies continuously (else it changes at samples)


@dataclass(frozen=True)
class Component:
    name: str  # in the system: the SSP component and the result columns' prefix
    fmu: str  # the FMU's model identifier; its wrapper is fmus/<fmu>.py
    description: str
    model: type  # model(parameters: dict) -> an object as described above
    parameters: tuple[Parameter, ...]
    inputs: tuple[Port, ...]
    outputs: tuple[Port, ...]
    sampled: bool  # sample(t, inputs) at k * period, else advance(h, inputs)
    defaults: dict = field(default_factory=dict)  # parameter values where no robot gives them
    sources: tuple[Path, ...] = ()  # files its FMU bundles besides fwmav.components and the wrapper base
    wrapper: Path | None = None  # its pythonfmu script, if not fmus/<fmu>.py

    def __post_init__(self):
        """Refuse, naming the part and the variable, a name used twice (its FMU's variables share one
        namespace) and a unit that is missing or not in BASE_UNITS."""
        kinds = {}
        for kind, variables in (("parameter", self.parameters), ("input", self.inputs), ("output", self.outputs)):
            for v in variables:
                if v.name in kinds:
                    twice = f"by {_a(kinds[v.name])} and {_a(kind)}"
                    raise ValueError(f"component {self.name}: the name {v.name!r} is used twice, {twice}")
                kinds[v.name] = kind
                if v.unit not in BASE_UNITS:
                    what = "has no unit" if not v.unit else f"has the unit {v.unit!r}, which is not in BASE_UNITS"
                    raise ValueError(f"component {self.name}: {kind} {v.name} {what} ({', '.join(BASE_UNITS)})")

    def build(self, values: dict) -> Model:
        """The model for these parameter values (its constructor checks them: ValueError naming one);
        ValueError if it does not return one value per declared output."""
        model = self.model(values)
        self.check_outputs(model.outputs())
        return model

    def check_outputs(self, outputs: tuple[float, ...]):
        """ValueError, naming the first output without a value, unless `outputs` has one per declared output."""
        declared = [p.name for p in self.outputs]
        if len(outputs) != len(declared):
            missing = len(outputs) < len(declared)
            which = f"no value for the output {declared[len(outputs)]}" if missing else "more values than outputs"
            raise ValueError(
                f"its model {self.model.__name__} returns {len(outputs)} outputs for the {len(declared)} declared "
                f"({', '.join(declared)}): {which}"
            )


def _a(kind: str) -> str:
    return f"{'an' if kind[0] in 'aeiou' else 'a'} {kind}"


REGISTRY: dict[str, Component] = {}
CONNECTIONS: list[tuple[str, str, str, str]] = []  # (from component, output, to component, input)


def register(component: Component, connections=()) -> Component:
    """Add a component (and connections to or from it) to the rig; a refused connection leaves the
    registry as it was."""
    if component.name in REGISTRY:
        raise ValueError(f"component {component.name!r} is registered twice")
    REGISTRY[component.name] = component
    try:
        connect(*connections)
    except ValueError:
        del REGISTRY[component.name]
        raise
    return component


def unregister(name: str):
    """Remove a component and its connections (a test's throwaway part)."""
    del REGISTRY[name]
    CONNECTIONS[:] = [c for c in CONNECTIONS if name not in (c[0], c[2])]


def connect(*connections):
    """Wire outputs to inputs: (from component, output, to component, input). All are checked before
    any is added: each port exists, and the input's unit has the output's SI exponents."""
    for a, x, b, y in connections:
        where = f"connection {a}.{x} -> {b}.{y}"
        output, input = _port(a, x, "output", where), _port(b, y, "input", where)
        if not same_dimension(input.unit, BASE_UNITS[output.unit]):
            raise ValueError(
                f"{where}: incompatible units, output {a}.{x} in {output.unit!r} ({_si(output.unit)}), "
                f"input {b}.{y} in {input.unit!r} ({_si(input.unit)})"
            )
    CONNECTIONS.extend(connections)


def _port(component: str, name: str, kind: str, where: str) -> Port:
    """The registered component's input or output port `name` (kind "input" or "output"), else ValueError."""
    if component not in REGISTRY:
        raise ValueError(f"{where}: no component {component!r} is registered ({', '.join(REGISTRY)})")
    ports = {p.name: p for p in getattr(REGISTRY[component], f"{kind}s")}
    if name not in ports:
        raise ValueError(f"{where}: component {component} has no {kind} {name!r} ({kind}s: {', '.join(ports)})")
    return ports[name]


def _si(unit: str) -> str:
    """A unit's SI exponents, as "kg m2 s-2" ("1" for none)."""
    return " ".join(f"{k}{'' if e == 1 else e}" for k, e in BASE_UNITS[unit].items()) or "1"


def complete(values: dict) -> dict:
    """{component: {parameter: value}} for every registered component: `values`, and each
    component's defaults where `values` has none for it."""
    return {name: {**c.defaults, **values.get(name, {})} for name, c in REGISTRY.items()}


def shared_parameters() -> dict[str, list[str]]:
    """{parameter: components} for each Parameter that more than one component declares (the same
    object, such as the drive layout): one quantity, so its values must agree."""
    holders = {}
    for name, component in REGISTRY.items():
        for p in component.parameters:
            holders.setdefault(id(p), (p.name, []))[1].append(name)
    return {p: names for p, names in holders.values() if len(names) > 1}


PLUGINS: list[str] = []  # "<group>: <name> (<package>)" of each plugin loaded


@cache
def _installed_entry_points():
    """Every installed package's entry points, read once: each read opens every package's metadata."""
    return entry_points()


def load_plugins(group: str) -> None:
    """Import each module that an installed package names in the entry-point `group`
    (fwmav.components, fwmav.robots, fwmav.scenarios), in the order of their names: each registers
    what it declares, as our own modules do (docs/extending.md, "A plugin"). A plugin that fails
    to load is named with its package. FWMAV_PLUGINS=0 loads none: the rig of this repository."""
    if os.environ.get("FWMAV_PLUGINS") == "0":
        return
    for entry in sorted(_installed_entry_points().select(group=group), key=lambda e: e.name):
        package = entry.dist.name if entry.dist else "unknown package"
        try:
            entry.load()
        except Exception as error:
            raise ImportError(f"plugin {entry.name} of {package} ({group} = {entry.value!r}): {error}") from error
        PLUGINS.append(f"{group}: {entry.name} ({package})")

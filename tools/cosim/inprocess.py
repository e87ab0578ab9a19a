"""The rig's coupling scheme written out over the bare models of the registry, with no FMI in between.

This is the executable form of docs/coupling.md: at each base tick every component that is due
reads the values its sources published after the previous tick, then all step, then all publish.
The master (tools.cosim.master) must give the same flight through the FMUs to the last bit
(tests/test_rig.py), and benchmarks/rig_speed.py times the two against each other. Like the master
it knows no component by name: whatever is registered (fwmav.components.registry) is stepped.
"""

import math

import numpy as np

from fwmav.components.registry import CONNECTIONS, REGISTRY, complete

PLANT_STATE = tuple(
    f"plant.{v}" for v in ("r1", "r2", "r3", "v1", "v2", "v3", "q0", "q1", "q2", "q3", "w1", "w2", "w3")
)
NANOSECONDS = 1_000_000_000


class InProcessRig:
    """The registered components wired as in the SSP. `tick()` advances one base step.

    publish_at_step_end: libcosim's variant (docs/hosts.md), where the outputs of a component's
    step become visible only when that step ends (the mocap's 2-ms step: 4 ticks after it began),
    instead of at the next tick.
    """

    def __init__(self, parameters: dict, publish_at_step_end: bool = False):
        values = complete(parameters)
        self.parts = list(REGISTRY.values())
        self.models = {c.name: c.build(values[c.name]) for c in self.parts}
        periods = {c.name: values[c.name]["period"] for c in self.parts}
        steps = {name: round(period * NANOSECONDS) for name, period in periods.items()}
        base = math.gcd(*steps.values())
        self.base = base / NANOSECONDS
        self.columns = [f"{c.name}.{p.name}" for c in self.parts for p in c.outputs]
        index = {column: i for i, column in enumerate(self.columns)}
        source = {(b, y): index[f"{a}.{x}"] for a, x, b, y in CONNECTIONS}
        self.steps = []  # per part: (model, decimation, period, sampled, inputs, outputs slice)
        first = 0
        for c in self.parts:
            inputs = [(source.get((c.name, p.name)), p.start) for p in c.inputs]
            outputs = slice(first, first + len(c.outputs))
            first = outputs.stop
            self.steps.append((self.models[c.name], steps[c.name] // base, periods[c.name], c.sampled, inputs, outputs))
        self.published = [x for c in self.parts for x in self.models[c.name].outputs()]
        self.publish_at_step_end = publish_at_step_end
        self.ticks = 0

    def tick(self):
        tick, bus = self.ticks, self.published
        due = [s for s in self.steps if tick % s[1] == 0]
        for model, decimation, period, sampled, inputs, _ in due:
            values = [start if i is None else bus[i] for i, start in inputs]
            if sampled:
                model.sample((tick // decimation) * period, values)
            else:
                model.advance(decimation * self.base, values)
        published = bus[:]
        for model, decimation, _, _, _, outputs in self.steps:
            if not self.publish_at_step_end or tick % decimation == decimation - 1:
                published[outputs] = model.outputs()
        self.published = published
        self.ticks += 1

    def fly(self, seconds: float, columns=PLANT_STATE) -> np.ndarray:
        """Advance `seconds`; the chosen columns (default: the plant's 13 states) before each tick and
        at the end."""
        chosen = [self.columns.index(c) for c in columns]
        rows = [[self.published[i] for i in chosen]]
        for _ in range(round(seconds / self.base)):
            self.tick()
            rows.append([self.published[i] for i in chosen])
        return np.array(rows)


def fly_in_process(
    parameters: dict, stop_time: float, publish_at_step_end: bool = False, columns=PLANT_STATE
) -> np.ndarray:
    """Fly one parameter set for stop_time seconds; the chosen columns before each tick and at the end."""
    return InProcessRig(parameters, publish_at_step_end).fly(stop_time, columns)

"""Actuation FMU: wrench to command channels and 100 Hz drive voltages (components.actuation)."""
from fwmav.components import actuation
from fwmav.components.robots import robobee
from fwmav_slave import Fmi2Slave, SampleClock
from pythonfmu import Fmi2Variability


class Actuation(Fmi2Slave):
    description = "Force/torque to actuator map with channel limits, and the piezo driver's waveforms"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.declare_parameters(actuation.PARAMETERS, robobee()["actuation"])
        self.wrench = self.declare_inputs(
            ("f", "N", "commanded thrust along b3", 0.0),
            *((f"tau{i}", "N.m", f"commanded torque about b{i}", 0.0) for i in (1, 2, 3)))
        self.outputs = self.declare_outputs(
            Fmi2Variability.discrete,
            *((f"a{i}", "1", f"command channel {i} after limits (rad for RoboBee, V for Bee+)") for i in (1, 2, 3, 4)),
            *((f"u{i}", "V", f"drive voltage of actuator {i}, held between driver samples") for i in (1, 2, 3, 4)),
            ("saturated", "1", "1 when a channel or a voltage was limited at the last sample, else 0"))

    def start(self, parameters):
        self.model = actuation.Actuation(parameters)
        self.clock = SampleClock(parameters["period"])
        self.sample(0.0)

    def step(self, t, h):
        for ts in self.clock.instants(t, h):
            self.sample(ts)

    def sample(self, t):
        a, saturated = self.model.channels(self.values[self.wrench])
        u, clipped = self.model.voltages(a, t)
        self.values[self.outputs] = (*a, *u, 1.0 if saturated or clipped else 0.0)

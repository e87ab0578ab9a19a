"""Controller FMU: quaternion attitude and position control at 2 kHz, reference and safety (components.controller)."""
from fwmav.components import controller
from fwmav.components.robots import robobee
from fwmav_slave import Fmi2Slave, SampleClock
from pythonfmu import Fmi2Variability

AXES = (1, 2, 3)


class Controller(Fmi2Slave):
    description = "EQ08-EQ14 attitude and position controller with its reference and safety supervisor"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.declare_parameters(controller.PARAMETERS, robobee()["controller"])
        self.measured = self.declare_inputs(
            *((f"r{i}", "m", f"measured position, n{i}", 0.0) for i in AXES),
            *((f"v{i}", "m/s", f"estimated velocity, n{i}", 0.0) for i in AXES),
            *((f"q{i}", "1", f"measured attitude quaternion, component {i}", 1.0 if i == 0 else 0.0) for i in (0, 1, 2, 3)),
            *((f"w{i}", "rad/s", f"estimated angular velocity, b{i}", 0.0) for i in AXES))
        self.outputs = self.declare_outputs(
            Fmi2Variability.discrete,
            ("f", "N", "commanded thrust along b3"),
            *((f"tau{i}", "N.m", f"commanded torque about b{i}") for i in AXES),
            *((f"rd{i}", "m", f"reference position, n{i}") for i in AXES),
            ("safety_cutoff", "1", "1 once the supervisor has cut the power (latched), else 0"),
            ("cutoff_reason", "1", "0 none, 1 left the safety box, 2 tilted past the limit"))

    def start(self, parameters):
        self.model = controller.Controller(parameters)
        self.clock = SampleClock(parameters["period"])
        self.publish()

    def step(self, t, h):
        for ts in self.clock.instants(t, h):
            x = self.values[self.measured]
            self.model.update(ts, x[0:3], x[3:6], x[6:10], x[10:13])
        self.publish()

    def publish(self):
        m = self.model
        cut = m.cutoff
        self.values[self.outputs] = (*m.wrench, *m.rd, 1.0 if cut else 0.0, float(cut))

"""Mocap FMU: 500 Hz motion capture with latency, noise and the EQ15 velocity filter (components.mocap)."""
from fwmav.components import mocap
from fwmav.components.robots import robobee
from fwmav_slave import Fmi2Slave, SampleClock
from pythonfmu import Fmi2Variability

AXES = (1, 2, 3)


class Mocap(Fmi2Slave):
    description = "Motion capture of the true pose, with latency, seeded noise and low-pass derivative filters"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.declare_parameters(mocap.PARAMETERS, robobee()["mocap"])
        self.pose = self.declare_inputs(
            *((f"r{i}", "m", f"true position, n{i}", 0.0) for i in AXES),
            *((f"q{i}", "1", f"true attitude quaternion, component {i}", 1.0 if i == 0 else 0.0) for i in (0, 1, 2, 3)))
        self.outputs = self.declare_outputs(
            Fmi2Variability.discrete,
            *((f"r{i}_meas", "m", f"measured position, n{i}") for i in AXES),
            *((f"q{i}_meas", "1", f"measured attitude quaternion, component {i} (sign-continuous)") for i in (0, 1, 2, 3)),
            *((f"v{i}_est", "m/s", f"estimated velocity, n{i}") for i in AXES),
            *((f"w{i}_est", "rad/s", f"estimated angular velocity, b{i}") for i in AXES),
            ("dropout", "1", "1 when the last frame was missed and the previous one is held, else 0"))

    def start(self, parameters):
        self.model = mocap.MotionCapture(parameters)
        self.clock = SampleClock(parameters["period"])
        self.publish()

    def step(self, t, h):
        for _ in self.clock.instants(t, h):
            pose = self.values[self.pose]
            self.model.frame(pose[:3], pose[3:])
        self.publish()

    def publish(self):
        m = self.model
        self.values[self.outputs] = (*m.r, *m.q, *m.v, *m.w, 1.0 if m.dropout else 0.0)

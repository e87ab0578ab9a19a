"""Plant FMU: the robot's body on its table (components.plant), at any communication step."""
from fwmav.components import plant
from fwmav.components.robots import robobee
from fwmav_slave import Fmi2Slave
from pythonfmu import Fmi2Variability

AXES = (1, 2, 3)


class Plant(Fmi2Slave):
    description = "Rigid body of a flapping-wing robot on a table, with stroke-averaged (level 0) or flapping (level 1) wings"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.declare_parameters(plant.PARAMETERS, robobee()["plant"])
        self.a = self.declare_inputs(*((f"a{i}", "1", f"wing command channel {i} (rad for RoboBee, V for Bee+)", 0.0)
                                       for i in (1, 2, 3, 4)))
        self.u = self.declare_inputs(*((f"u{i}", "V", f"drive voltage of actuator {i} (flapping-resolved wings)", 0.0)
                                       for i in (1, 2, 3, 4)))
        continuous = Fmi2Variability.continuous
        self.state = self.declare_outputs(
            continuous,
            *((f"r{i}", "m", f"position of the centre of mass, n{i}") for i in AXES),
            *((f"v{i}", "m/s", f"velocity, n{i}") for i in AXES),
            *((f"q{i}", "1", f"attitude quaternion, component {i} (scalar first)") for i in (0, 1, 2, 3)),
            *((f"w{i}", "rad/s", f"angular velocity in the body frame, b{i}") for i in AXES))
        self.flags = self.declare_outputs(
            Fmi2Variability.discrete, ("airborne", "1", "1 while off the table, else 0"))

    def start(self, parameters):
        self.model = plant.Plant(parameters)
        self.publish()

    def step(self, t, h):
        self.model.step(self.values[self.a], self.values[self.u], h)
        self.publish()

    def publish(self):
        self.values[self.state] = self.model.state
        self.values[self.flags] = (0.0 if self.model.on_table else 1.0,)

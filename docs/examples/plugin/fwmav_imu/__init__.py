"""An IMU: the body rates at 1 kHz with a constant bias and seeded white noise per axis.

The plant's true body rates w1..w3 (rad/s) come in; w_i + bias_i + sigma n, n drawn from a
normal distribution by a generator seeded with `seed`, go out, sampled every `period`.
"""

import random
from pathlib import Path

from fwmav.components.parameters import Parameter, check
from fwmav.components.registry import Component, Port, register

AXES = (1, 2, 3)
PARAMETERS = (
    *(Parameter(f"bias{i}", "rad/s", f"constant bias of the rate about b{i}") for i in AXES),
    Parameter("sigma", "rad/s", "white noise, standard deviation per axis", minimum=0.0),
    Parameter("seed", "1", "seed of the noise generator", minimum=0, integer=True),
    Parameter("period", "s", "sample period", positive=True),
)


class Imu:
    """The registry's sampled model: `sample(t, inputs)` at every k * period, `outputs()`."""

    def __init__(self, params):
        p = check(PARAMETERS, params)
        self.bias = [p[f"bias{i}"] for i in AXES]
        self.sigma = p["sigma"]
        self.noise = random.Random(int(p["seed"]))
        self.rates = [0.0, 0.0, 0.0]

    def sample(self, t, w):
        self.rates = [wi + bi + self.noise.gauss(0.0, self.sigma) for wi, bi in zip(w, self.bias)]

    def outputs(self):
        return tuple(self.rates)


register(
    Component(
        "imu",
        "Imu",
        "Rate gyroscope: body rates with bias and seeded noise",
        Imu,
        PARAMETERS,
        inputs=tuple(Port(f"w{i}", "rad/s", f"true body rate about b{i}") for i in AXES),
        outputs=tuple(Port(f"w{i}_meas", "rad/s", f"measured body rate about b{i}") for i in AXES),
        sampled=True,
        defaults={"bias1": 0.01, "bias2": -0.02, "bias3": 0.0, "sigma": 0.05, "seed": 7, "period": 0.001},
        sources=(Path(__file__).parent,),  # this package, in the FMU's resources: it runs where it is not installed
        wrapper=Path(__file__).with_name("Imu.py"),
    ),
    connections=[("plant", f"w{i}", "imu", f"w{i}") for i in AXES],
)

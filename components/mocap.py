"""Motion capture (500 Hz, whole-sample latency, seeded noise, dropouts) and the EQ15 filter.

Each frame samples the true pose, adds white noise (sigma_r per axis on position, a random
rotation of sigma_a per body axis on attitude), and reaches the output `latency` frames later.
A dropped frame holds the last output and raises the dropout flag. Velocities come from the
low-pass derivative lambda s / (s + lambda), discretised exactly for the held frames, on
position (v) and on the sign-continuous quaternion (q', then (0, w) = 2 q^-1 * q').
"""

from collections import deque
from math import exp, isfinite

import numpy as np

from . import quaternion as quat
from .parameters import Parameter, check
from .registry import Component, Port, register

PARAMETERS = (
    Parameter("sigma_r", "m", "position noise, standard deviation per axis", minimum=0.0),
    Parameter("sigma_a", "rad", "attitude noise, standard deviation of the rotation per body axis", minimum=0.0),
    Parameter("latency", "1", "delay of a frame, in whole frames", minimum=0, maximum=100, integer=True),
    Parameter("dropout_probability", "1", "probability that a frame is missed", minimum=0.0, maximum=1.0),
    Parameter("seed", "1", "seed of the noise generator (its low 31 bits)", minimum=0, integer=True),
    Parameter(
        "seed_high",
        "1",
        "high part of the seed: the generator's seed is seed + 2^31 seed_high",
        minimum=0,
        integer=True,
    ),
    Parameter("lambda", "rad/s", "bandwidth of the low-pass derivative filter", positive=True),
    Parameter("period", "s", "frame period", positive=True),
)


class DerivativeFilter:
    """y = lambda s / (s + lambda) u per channel, discretised exactly for an input held over each
    period T: y_k is the mean of the continuous filter's output over [kT, (k+1)T).

    With the low-pass state z' = lambda (u - z), that mean is (z_{k+1} - z_k) / T:
    y_k = (1 - a) / T (u_k - z_k), z_{k+1} = a z_k + (1 - a) u_k, a = exp(-lambda T).
    The pole is exact, the zero sits at z = 1 and the low-frequency gain is that of s, so the
    response matches lambda s / (s + lambda) to 0.1 % in gain below a quarter of the Nyquist
    frequency (tests/test_mocap.py); sampling the continuous output at the instants instead
    would overstate every derivative by (lambda T) / (1 - a), 13 % at 500 Hz and lambda = 125.
    It starts at rest on its first input.
    """

    def __init__(self, lam, T):
        self.a = exp(-lam * T)
        self.gain = (1.0 - self.a) / T
        self.z = None

    def update(self, u):
        if self.z is None:
            self.z = list(u)
        a, gain, z = self.a, self.gain, self.z
        y = [gain * (ui - zi) for ui, zi in zip(u, z)]
        self.z = [a * zi + (1.0 - a) * ui for ui, zi in zip(u, z)]
        return y


class MotionCapture:
    """Call `frame(r, q)` once per frame period with the true pose; read `r, q, v, w, dropout`.

    Before its first frame it reports the origin, the identity attitude and rest: constants, so
    that its outputs are valid from the end of initialisation whatever a host has passed to its
    inputs by then (hosts differ there; docs/hosts.md).
    """

    def __init__(self, params):
        p = check(PARAMETERS, params)
        self.sigma_r, self.sigma_a = p["sigma_r"], p["sigma_a"]
        self.dropout_probability = p["dropout_probability"]
        self.rng = np.random.Generator(np.random.PCG64(p["seed"] + 2**31 * p["seed_high"]))
        self.delay_line = deque(maxlen=p["latency"] + 1)
        self.position_filter = DerivativeFilter(p["lambda"], p["period"])
        self.attitude_filter = DerivativeFilter(p["lambda"], p["period"])
        self.r, self.q = (0.0, 0.0, 0.0), quat.IDENTITY
        self.v, self.w = (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
        self.dropout = False

    def frame(self, r_true, q_true):
        """Take one frame of the true pose and update the outputs."""
        if not isfinite(sum(r_true) + sum(q_true)):
            raise ValueError(f"non-finite true pose r={tuple(r_true)} q={tuple(q_true)}")
        if abs(sum(x * x for x in q_true) - 1.0) > 1e-6:
            raise ValueError(f"true attitude q={tuple(q_true)} is not a unit quaternion")
        n = self.rng.standard_normal(6).tolist()
        missed = self.rng.random() < self.dropout_probability
        if missed:
            measured = None
        else:
            r = (r_true[0] + self.sigma_r * n[0], r_true[1] + self.sigma_r * n[1], r_true[2] + self.sigma_r * n[2])
            s = self.sigma_a
            q = quat.normalize(quat.multiply(q_true, quat.from_rotation_vector((s * n[3], s * n[4], s * n[5]))))
            measured = (r, q)
        if not self.delay_line:
            self.delay_line.extend([measured] * self.delay_line.maxlen)
        else:
            self.delay_line.append(measured)
        arrived = self.delay_line[0]
        self.dropout = arrived is None
        if arrived is not None:
            r, q = arrived
            if q[0] * self.q[0] + q[1] * self.q[1] + q[2] * self.q[2] + q[3] * self.q[3] < 0.0:
                q = (-q[0], -q[1], -q[2], -q[3])
            self.r, self.q = r, q
        self.v = tuple(self.position_filter.update(self.r))
        dq = self.attitude_filter.update(self.q)
        self.w = tuple(2.0 * x for x in quat.multiply(quat.conjugate(self.q), dq)[1:])

    def sample(self, t, pose):
        """The registry's interface: one frame of the true pose (r1..r3, q0..q3)."""
        self.frame(pose[:3], pose[3:])

    def outputs(self):
        """(r1..r3_meas, q0..q3_meas, v1..v3_est, w1..w3_est, dropout)."""
        return (*self.r, *self.q, *self.v, *self.w, 1.0 if self.dropout else 0.0)


AXES = (1, 2, 3)
register(
    Component(
        "mocap",
        "Mocap",
        "Motion capture of the true pose, with latency, seeded noise and low-pass derivative filters",
        MotionCapture,
        PARAMETERS,
        inputs=(
            *(Port(f"r{i}", "m", f"true position, n{i}") for i in AXES),
            *(
                Port(f"q{i}", "1", f"true attitude quaternion, component {i}", 1.0 if i == 0 else 0.0)
                for i in (0, 1, 2, 3)
            ),
        ),
        outputs=(
            *(Port(f"r{i}_meas", "m", f"measured position, n{i}") for i in AXES),
            *(
                Port(f"q{i}_meas", "1", f"measured attitude quaternion, component {i} (sign-continuous)")
                for i in (0, 1, 2, 3)
            ),
            *(Port(f"v{i}_est", "m/s", f"estimated velocity, n{i}") for i in AXES),
            *(Port(f"w{i}_est", "rad/s", f"estimated angular velocity, b{i}") for i in AXES),
            Port("dropout", "1", "1 when the last frame was missed and the previous one is held, else 0"),
        ),
        sampled=True,
    )
)

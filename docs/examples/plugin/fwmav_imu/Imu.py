"""The IMU's FMU (pythonfmu's script): the package registers the part, also where it is not installed."""

import fwmav_imu  # noqa: F401
from fwmav_slave import Fmi2Slave


class Imu(Fmi2Slave):
    component = "imu"

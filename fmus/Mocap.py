"""Mocap FMU: the registry's `mocap` (fwmav.components.mocap), its variables, model and rate."""

from fwmav_slave import Fmi2Slave


class Mocap(Fmi2Slave):
    component = "mocap"

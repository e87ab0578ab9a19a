"""Actuation FMU: the registry's `actuation` (fwmav.components.actuation), its variables, model and rate."""

from fwmav_slave import Fmi2Slave


class Actuation(Fmi2Slave):
    component = "actuation"

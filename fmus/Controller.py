"""Controller FMU: the registry's `controller` (fwmav.components.controller), its variables, model and rate."""

from fwmav_slave import Fmi2Slave


class Controller(Fmi2Slave):
    component = "controller"

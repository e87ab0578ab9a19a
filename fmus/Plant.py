"""Plant FMU: the registry's `plant` (fwmav.components.plant), its variables, model and rate."""

from fwmav_slave import Fmi2Slave


class Plant(Fmi2Slave):
    component = "plant"

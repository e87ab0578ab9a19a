"""The rig's math, no FMI in it: one module per component, each registered with its interface
(registry.py); rig.py wires them. Importing the package registers the rig."""

from . import rig  # noqa: F401

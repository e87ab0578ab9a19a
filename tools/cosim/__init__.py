"""The co-simulation: our master, the other hosts, the recorder, the pacer. setup.py compiles the
master's inner loop (exchange.py); a stale compiled module runs from its .py as in fwmav.components."""

from fwmav.components import run_from_sources

run_from_sources(__name__, __path__[0])

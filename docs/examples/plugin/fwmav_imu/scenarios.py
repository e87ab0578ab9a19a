"""The payload RoboBee flies robobee-hover's flight (with a -flapping variant, as its robot has wings)."""

from dataclasses import replace

from fwmav.tools.experiments.scenarios import SCENARIOS, register

register(
    replace(
        SCENARIOS["robobee-hover"],
        name="robobee_payload-hover",
        robot="robobee_payload",
        summary="RoboBee with a 25-mg payload: robobee-hover's take-off, hover 10 cm up and landing; 20 s",
    )
)

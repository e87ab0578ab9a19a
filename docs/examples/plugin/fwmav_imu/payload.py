"""RoboBee carrying a 25-mg payload at its centre of mass: 100 mg in all, the same wings and drive.

Sources: RoboBee's parameter set (fwmav.components.robots.robobee) for every value but the mass;
the payload's 25 mg is this example's choice. The inertia is kept: a point mass at the centre of
mass adds none.
"""

from fwmav.components.robots import ROBOTS, Robot, register

PAYLOAD = 25e-6  # kg


def parameters():
    values = ROBOTS["robobee"].make()
    values["plant"]["m"] += PAYLOAD
    return values


register(
    Robot(
        "robobee_payload",
        "RoboBee with a 25-mg payload (100 mg), two bimorph-driven wings (EQ04)",
        ROBOTS["robobee"].drive,
        parameters,
        ("RoboBee's parameter set", "this example's choice"),
        winged=ROBOTS["robobee"].winged,
    )
)

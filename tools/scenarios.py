"""The paper's three flights (section VI) as scenarios: a robot's parameter set plus overrides.

Each scenario becomes an SSP parameter set (`ssp/parameters/<name>/<component>.ssv`) and an
archive `build/ssp/<name>.ssp`. The robot sets themselves (`robobee`, `beeplus`) are parameter
sets too, with the default flight of `components.robots.FLIGHT`.
"""
from dataclasses import dataclass, field

from components.robots import ROBOTS


@dataclass(frozen=True)
class Scenario:
    name: str
    robot: str
    summary: str
    stop_time: float                                    # s
    overrides: dict = field(default_factory=dict)       # {component: {parameter: value}}

    def parameters(self):
        """The complete parameter set {component: {parameter: value}}."""
        values = ROBOTS[self.robot]()
        for component, changes in self.overrides.items():
            values[component].update(changes)
        return values


# A 10-s Bee+ flight: take off at 0.5 s, climb 1.5 s to 10 cm, land from 8 s.
_BEEPLUS_FLIGHT = {"t_takeoff": 0.5, "t_climb": 1.5, "t_land": 8.0, "t_descent": 1.5, "t_off": 9.8}

SCENARIOS = {s.name: s for s in (
    Scenario("robobee-hover", "robobee",
             "RoboBee (Fig. 4): take off, hover 10 cm up with position and attitude control, land; 20 s",
             20.0),
    Scenario("beeplus-altitude", "beeplus",
             "Bee+ (Fig. 6): altitude and attitude control only, drifts until the safety box cuts the power",
             10.0,
             {"plant": {"tau_offset1": 2e-8, "tau_offset2": -2e-8},     # fabrication asymmetry, estimate
              "controller": {**_BEEPLUS_FLIGHT, "lateral_control": 0, "box1": 0.05, "box2": 0.05}}),
    Scenario("beeplus-hover", "beeplus",
             "Bee+ (Fig. 7): full position control, take off, hover 10 cm up, land; 10 s",
             10.0,
             {"controller": dict(_BEEPLUS_FLIGHT)}),
)}

# Parameter sets written to ssp/: each robot with its default flight, and each scenario.
PARAMETER_SETS = {**{name: make() for name, make in ROBOTS.items()},
                  **{name: s.parameters() for name, s in SCENARIOS.items()}}

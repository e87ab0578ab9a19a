"""The rig's coupling scheme written out over the bare components, with no FMI in between.

This is the executable form of docs/coupling.md: at each 0.5-ms tick every part that is due
reads the values its sources published after the previous tick, then all step. The master
(tools.master) must give the same flight through the FMUs to the last bit
(tests/test_rig.py), and benchmarks/rig_speed.py times the two against each other.
"""
import numpy as np
from fwmav.components.actuation import Actuation
from fwmav.components.controller import Controller
from fwmav.components.mocap import MotionCapture
from fwmav.components.plant import Plant

BASE = 0.0005                      # s, the controller's, the driver's and the plant's step


class InProcessRig:
    """The four components wired as in the SSP. `tick()` advances one base step.

    publish_at_step_end: libcosim's variant (docs/hosts.md), where the mocap's outputs of a 2-ms
    step become visible only when that step ends, 4 ticks after it began, instead of at the next tick.
    """

    def __init__(self, parameters, publish_at_step_end=False):
        self.plant, self.actuation = Plant(parameters["plant"]), Actuation(parameters["actuation"])
        self.mocap, self.controller = MotionCapture(parameters["mocap"]), Controller(parameters["controller"])
        self.channels = self.actuation.channels(self.controller.wrench)[0]
        self.voltages = self.actuation.voltages(self.channels, 0.0)[0]
        self.frame_every = round(parameters["mocap"]["period"] / BASE)
        self.publish_at_step_end = publish_at_step_end
        m = self.mocap
        self.published = (m.r, m.v, m.q, m.w)
        self.ticks = 0

    def tick(self):
        tick, t = self.ticks, self.ticks * BASE
        plant, mocap, controller, actuation = self.plant, self.mocap, self.controller, self.actuation
        # what each part reads: the values published after the previous tick
        pose, measured, wrench = (plant.r, plant.q), self.published, controller.wrench
        plant.step(self.channels, self.voltages, BASE)
        if tick % self.frame_every == 0:
            mocap.frame(*pose)
        controller.update(t, *measured)
        self.channels = actuation.channels(wrench)[0]
        self.voltages = actuation.voltages(self.channels, t)[0]
        if not self.publish_at_step_end or tick % self.frame_every == self.frame_every - 1:
            self.published = (mocap.r, mocap.v, mocap.q, mocap.w)
        self.ticks += 1

    def fly(self, seconds):
        """Advance `seconds`; the plant's 13 states before each tick and at the end."""
        states = [list(self.plant.state)]
        for _ in range(round(seconds / BASE)):
            self.tick()
            states.append(list(self.plant.state))
        return np.array(states)


def fly_in_process(parameters, stop_time, publish_at_step_end=False):
    """Fly one parameter set for stop_time seconds; the plant's 13 states before each tick and at the end."""
    return InProcessRig(parameters, publish_at_step_end).fly(stop_time)

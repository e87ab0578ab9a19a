"""The rig's coupling scheme written out over the bare components, with no FMI in between.

This is the executable form of docs/coupling.md: at each 0.5-ms tick every part that is due
reads the values its sources published after the previous tick, then all step. The master
(tools.master) must give the same flight through the FMUs to the last bit
(tests/test_rig.py), and benchmarks/rig_speed.py times the two against each other.
"""
import numpy as np

from components.actuation import Actuation
from components.controller import Controller
from components.mocap import MotionCapture
from components.plant import Plant

BASE = 0.0005                      # s, the controller's, the driver's and the plant's step


def fly_in_process(parameters, stop_time, publish_at_step_end=False):
    """Fly one parameter set for stop_time seconds; the plant's 13 states before each tick and at the end.

    publish_at_step_end: libcosim's variant (docs/hosts.md), where the mocap's outputs of a 2-ms
    step become visible only when that step ends, 4 ticks after it began, instead of at the next tick.
    """
    plant, actuation = Plant(parameters["plant"]), Actuation(parameters["actuation"])
    mocap, controller = MotionCapture(parameters["mocap"]), Controller(parameters["controller"])
    channels = actuation.channels(controller.wrench)[0]
    frame_every = round(parameters["mocap"]["period"] / BASE)
    published = (mocap.r, mocap.v, mocap.q, mocap.w)
    states = [list(plant.state)]
    for tick in range(round(stop_time / BASE)):
        t = tick * BASE
        # what each part reads: the values published after the previous tick
        pose, measured, wrench, held = (plant.r, plant.q), published, controller.wrench, channels
        plant.step(held, BASE)
        if tick % frame_every == 0:
            mocap.frame(*pose)
        controller.update(t, *measured)
        channels = actuation.channels(wrench)[0]
        actuation.voltages(channels, t)         # the drive signal, unused by the level-0 plant
        if not publish_at_step_end or tick % frame_every == frame_every - 1:
            published = (mocap.r, mocap.v, mocap.q, mocap.w)
        states.append(list(plant.state))
    return np.array(states)

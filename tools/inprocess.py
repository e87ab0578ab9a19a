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


def fly_in_process(parameters, stop_time):
    """Fly one parameter set for stop_time seconds; the plant's 13 states before each tick and at the end."""
    plant, actuation = Plant(parameters["plant"]), Actuation(parameters["actuation"])
    mocap, controller = MotionCapture(parameters["mocap"]), Controller(parameters["controller"])
    mocap.start(plant.r, plant.q)
    channels = actuation.channels(controller.wrench)[0]
    frame_every = round(parameters["mocap"]["period"] / BASE)
    states = [list(plant.state)]
    for tick in range(round(stop_time / BASE)):
        t = tick * BASE
        # what each part reads: the values published after the previous tick
        pose, measured, wrench, held = (plant.r, plant.q), (mocap.r, mocap.v, mocap.q, mocap.w), \
            controller.wrench, channels
        plant.step(held, BASE)
        if tick % frame_every == 0:
            mocap.frame(*pose)
        controller.update(t, *measured)
        channels = actuation.channels(wrench)[0]
        actuation.voltages(channels, t)         # the drive signal, unused by the level-0 plant
        states.append(list(plant.state))
    return np.array(states)

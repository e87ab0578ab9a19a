"""The flapping-resolved wings (level 1): stroke dynamics, wrench, body oscillation, closed loop.

Checked against analytic results (the exact stroke discretisation, the hover trim on the
periodic orbit), the level-0 map near hover, and the paper's section IV and VI observations.
"""

import copy
import math

import numpy as np
import pytest
from scipy.integrate import cumulative_trapezoid, trapezoid

from fwmav.components.actuation import Actuation
from fwmav.components.plant import G, Plant
from fwmav.components.robots import bee_plus, robobee, with_flapping_wings
from fwmav.tools.analysis.wingbeat import amplitude_at
from fwmav.tools.cosim.inprocess import InProcessRig
from fwmav.tools.experiments.calibrate import AXES, LEVELS, mean_body_wrench, mean_wrench, sweeps
from fwmav.tools.experiments.run import run
from fwmav.tools.experiments.scenarios import FLAPPING_STEP, SCENARIOS

BASE = 0.0005  # s, the rig's base step: the driver's, the controller's and the plant's

ROBOTS = {"robobee": robobee, "beeplus": bee_plus}  # the two robots whose wings docs/wings.md derives
FLAPPING = [name for name, scenario in SCENARIOS.items() if scenario.flapping]  # every -flapping scenario


def flapping(make, **plant_changes):
    p = with_flapping_wings(make())
    p["plant"].update(dt_internal=FLAPPING_STEP, **plant_changes)
    return p


def hover_command(p):
    """Channels whose wingbeat-averaged lift is the weight: the nominal trim, rescaled once
    (lift grows with the square of the drive amplitude, so one rescaling is exact)."""
    actuation, m = Actuation(p["actuation"]), p["plant"]["m"]
    a = np.array(actuation.M_inv) @ [m * G, 0.0, 0.0, 0.0]
    return list(a * math.sqrt(m * G / mean_wrench(p, a)[0]))


def test_a_held_voltage_gives_the_analytic_step_response_of_the_stroke():
    p = flapping(robobee)["plant"]
    wings = Plant(p).wings
    wr, zeta, gain, u = 2 * math.pi * p["stroke_frequency"], p["stroke_damping"], p["wing1_gain"], 100.0
    wd = wr * math.sqrt(1 - zeta**2)
    for k in range(1, 41):
        wings.advance([u, u, 0.0, 0.0], BASE, 2)
        t = k * BASE
        phi = gain * u * (1 - math.exp(-zeta * wr * t) * (math.cos(wd * t) + zeta * wr / wd * math.sin(wd * t)))
        assert wings.stroke[0][0] == pytest.approx(phi, rel=1e-10, abs=1e-13)


@pytest.mark.parametrize("robot", ROBOTS)
def test_lift_pulses_twice_per_wingbeat_and_averages_to_the_weight_at_the_nominal_trim(robot):
    p = flapping(ROBOTS[robot])
    actuation, wings = Actuation(p["actuation"]), Plant(p["plant"]).wings
    a = list(np.array(actuation.M_inv) @ [p["plant"]["m"] * G, 0, 0, 0])
    lift = []
    for k in range(60):  # 3 wingbeats; the last one is kept
        lift += [w[2] for w in wings.advance(actuation.voltages(a, k * BASE)[0], BASE, 2)[1:]]
    beat = np.array(lift[-80:])  # 20 ticks of 4 instants each
    peaks = np.flatnonzero((beat > np.roll(beat, 1)) & (beat > np.roll(beat, -1)) & (beat > beat.mean()))
    assert len(peaks) == 2
    # the driver's 2-kHz hold lowers the stroke amplitude by sinc(pi/20): 0.8 % of the lift
    assert mean_wrench(p, a)[0] / (p["plant"]["m"] * G) == pytest.approx(
        math.sin(math.pi / 20) ** 2 / (math.pi / 20) ** 2, abs=2e-3
    )


@pytest.mark.parametrize("robot", ROBOTS)
def test_wingbeat_averaged_thrust_agrees_with_the_level_0_map_near_hover(robot):
    p = flapping(ROBOTS[robot])
    actuation = Actuation(p["actuation"])
    M = np.array(actuation.M_nom)
    for thrust in (0.95, 1.0, 1.05):  # weights
        a = np.array(actuation.M_inv) @ [thrust * p["plant"]["m"] * G, 0, 0, 0]
        assert mean_wrench(p, a)[0] == pytest.approx((M @ a)[0], rel=0.10)


@pytest.mark.parametrize("robot", ROBOTS)
@pytest.mark.parametrize("axis", [1, 2, 3])
def test_wingbeat_averaged_torques_agree_with_the_level_0_map_near_hover(robot, axis):
    """A torque asked on top of the hover trim, a quarter of its channel's range either way: the
    wings give it within 10 %, with the other torques under 10 % of it, the thrust within 10 % and
    the horizontal force (which the maps lack) under 10 % of the thrust. (The level-0 torques are
    these wings' slopes at hover, derived in components/robots/; RoboBee's yaw is the split
    cycle's quasi-steady drag: docs/wings.md.)"""
    p = flapping(ROBOTS[robot])
    actuation = Actuation(p["actuation"])
    M = np.array(actuation.M_nom)
    sweep = sweeps(actuation, p["plant"]["m"])[AXES[axis]]
    for a in (sweep[LEVELS // 2 - LEVELS // 8], sweep[LEVELS // 2 + LEVELS // 8]):
        body = mean_body_wrench(p, a)
        asked, given = M @ a, body[[2, 3, 4, 5]]
        assert abs(asked[axis]) > 0
        assert given[0] == pytest.approx(asked[0], rel=0.10)
        assert np.abs(given[1:] - asked[1:]).max() < 0.10 * abs(asked[axis])
        assert math.hypot(body[0], body[1]) < 0.10 * given[0]


def test_a_bee_plus_pitch_command_leans_its_net_lift_as_the_tilted_stroke_planes_predict():
    """Under a pitch command the horizontal parts of the tilted lift changes add up, at the wings'
    height z_w: F1 = tau2 tan(beta) / (d2 + z_w tan(beta)), a force level 0 does not model."""
    p = flapping(bee_plus)
    plant = p["plant"]
    tan_tilt, d2, z_w = math.tan(plant["wing1_tilt"]), abs(plant["wing1_x"]), plant["wing1_z"]
    sweep = sweeps(Actuation(p["actuation"]), plant["m"])["tau2"]
    for a in (sweep[0], sweep[-1]):
        F1, _, _, _, tau2, _ = mean_body_wrench(p, a)
        assert F1 == pytest.approx(tau2 * tan_tilt / (d2 + z_w * tan_tilt), rel=0.02)


def test_a_mean_stroke_offset_gives_robobee_the_pitch_torque_of_the_map():
    p = flapping(robobee)
    hover = hover_command(p)
    for offset in (-0.05, 0.05):  # rad of theta_pitch
        tau2 = mean_wrench(p, [hover[0], 0.0, offset, 0.0])[2]
        assert np.sign(tau2) == np.sign(p["plant"]["M_true33"] * offset)
        assert tau2 == pytest.approx(p["plant"]["M_true33"] * offset, rel=0.10)


def test_bee_plus_hover_trim_on_its_periodic_orbit_holds_position_open_loop():
    """Open loop and without drag (which destabilises the open loop), the trimmed wings hold
    the body in place once it starts on the wingbeat's periodic orbit: velocity and rates
    minus their wingbeat means, integrated from the wrench over one wingbeat. (RoboBee's
    free body cannot: its pitch oscillation at the wingbeat, times the fore-aft drag that drives
    it, has a mean, a vertical force of about 1 % of the weight that the fixed-body trim lacks.
    It holds its hover in closed loop, below.)"""
    p = flapping(bee_plus, b_w=0.0, c_yaw=0.0)
    actuation, a = Actuation(p["actuation"]), hover_command(p)
    plant = Plant(p["plant"])
    plant.on_table, plant.r = False, (0.0, 0.0, 0.1)
    m, J = p["plant"]["m"], np.array(plant.J)
    beat = round(1 / (p["actuation"]["frequency"] * BASE))
    for k in range(10 * beat):  # settle the strokes with the body held
        plant.wings.advance(actuation.voltages(a, k * BASE)[0], BASE, 2)
    probe, wrench = copy.deepcopy(plant.wings), []
    for k in range(beat):
        wrench += probe.advance(actuation.voltages(a, (10 * beat + k) * BASE)[0], BASE, 2)[k > 0 :]
    wrench = np.array(wrench)
    accelerations = np.hstack([wrench[:, :3] / m - [0, 0, G], wrench[:, 3:] / J])
    velocities = cumulative_trapezoid(accelerations, dx=BASE / 4, axis=0, initial=0)
    start = -trapezoid(velocities, dx=BASE / 4, axis=0) / (beat * BASE)
    plant.v, plant.w = tuple(start[:3]), tuple(start[3:])
    for k in range(10 * beat, 310 * beat):  # 3 s
        plant.step(a, actuation.voltages(a, k * BASE)[0], BASE)
    assert np.linalg.norm(np.subtract(plant.r, (0, 0, 0.1))) < 1e-4
    assert 2 * math.degrees(math.asin(min(1.0, np.linalg.norm(plant.q[1:])))) < 0.01


@pytest.fixture(scope="module")
def hovering():
    """Each robot's flapping hover scenario flown in process to 4 s: {robot: states}."""
    return {
        robot: InProcessRig(SCENARIOS[f"{name}-flapping"].parameters()).fly(4.0)
        for robot, name in (("robobee", "robobee-hover"), ("beeplus", "beeplus-hover"))
    }


@pytest.mark.slow
@pytest.mark.parametrize("robot", ROBOTS)
def test_the_closed_loop_flapping_hover_holds_position(robot, hovering):
    r = hovering[robot][round(3.5 / BASE) :, 0:3]
    assert np.abs(r - (0.0, 0.0, 0.10)).max() < 0.01


def pitch_amplitude(states, frequency=100.0, window=(2.5, 4.0)):
    k = slice(round(window[0] / BASE), round(window[1] / BASE))
    q = states[k, 6:10]
    pitch = np.degrees(np.arcsin(np.clip(2 * (q[:, 0] * q[:, 2] - q[:, 3] * q[:, 1]), -1, 1)))
    return amplitude_at(np.arange(len(pitch)) * BASE, pitch, frequency)


def test_robobee_pitches_at_the_wingbeat_and_symmetric_bee_plus_does_not(hovering):
    robobee_amplitude, bee_amplitude = pitch_amplitude(hovering["robobee"]), pitch_amplitude(hovering["beeplus"])
    assert 0.1 < robobee_amplitude < 5.0  # degrees, at 100 Hz
    assert pitch_amplitude(hovering["robobee"], 37.0) < 0.1 * robobee_amplitude  # a line, not broadband
    assert bee_amplitude < robobee_amplitude / 5


@pytest.mark.slow
@pytest.mark.parametrize("name", FLAPPING)
def test_halving_the_internal_step_changes_an_airborne_flight_by_less_than_the_tolerance(name):
    """The tolerance of tools/experiments/scenarios.py: 1 um in position and 1e-5 in the quaternion over 2 s.
    The flights branch at 2.5 s, airborne: the table's contacts are resolved to an internal step."""
    rig = InProcessRig(SCENARIOS[name].parameters())
    rig.fly(2.5)
    fine = copy.deepcopy(rig)
    fine.models["plant"].dt_internal = FLAPPING_STEP / 2
    coarse, finer = rig.fly(2.0), fine.fly(2.0)
    assert coarse[:, 2].min() > 0.01  # airborne throughout
    assert np.abs(coarse[:, 0:3] - finer[:, 0:3]).max() < 1e-6
    assert np.abs(coarse[:, 6:10] - finer[:, 6:10]).max() < 1e-5


@pytest.mark.slow
@pytest.mark.parametrize("scenario", FLAPPING)
def test_the_flapping_scenarios_stay_within_the_paper_bounds(scenario, build_dir, tmp_path):
    summary, out = run(scenario, out=tmp_path, build_dir=build_dir, draw_figures=True)
    assert (out / "wingbeats.png").stat().st_size > 0
    assert summary["wingbeat_pitch_amplitude_deg"] is not None
    if scenario == "beeplus-altitude-flapping":  # Fig. 6: attitude held, drifts out of the box
        assert summary["status"] == "safety_cutoff" and summary["end_time"] > 3.0
        assert summary["max_roll_deg"] < 10 and summary["max_pitch_deg"] < 10
    else:  # Fig. 4 (and better than Fig. 7)
        assert summary["status"] == "completed"
        assert summary["max_horizontal_error_m"] < 0.07 and summary["max_altitude_error_m"] < 0.06

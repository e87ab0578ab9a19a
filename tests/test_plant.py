"""The plant (EQ01-EQ03, drag, table) against analytic results and invariants."""

import math

import numpy as np
import pytest

from fwmav.components import quaternion as quat
from fwmav.components.plant import G, Plant
from fwmav.components.robots import bee_plus, robobee, with_flapping_wings


def make(robot=robobee, drag=True, **changes):
    p = robot()["plant"]
    if not drag:
        p.update(b_w=0.0, c_yaw=0.0)
    p.update(changes)
    return Plant(p)


def in_air(plant, height=1.0):
    plant.on_table = False
    plant.r = (0.0, 0.0, height)
    return plant


def hover_command(plant):
    """Channels whose true wrench is exactly (m g, 0, 0, 0): RoboBee's amplitude channel alone,
    or Bee+'s four equal amplitudes (their torques cancel exactly, with no round-off)."""
    M = plant.M_true
    if M[1][0] == 0.0:
        return [plant.m * G / M[0][0], 0.0, 0.0, 0.0]
    return [plant.m * G / (4 * M[0][0])] * 4


def run(plant, a, seconds, h=0.0005):
    for _ in range(round(seconds / h)):
        plant.step(a, (0.0,) * 4, h)


def test_free_fall_is_a_parabola():
    plant = in_air(make(drag=False))
    run(plant, [0, 0, 0, 0], 0.3)
    assert plant.r[2] == pytest.approx(1.0 - 0.5 * G * 0.3**2, abs=1e-12)
    assert plant.v[2] == pytest.approx(-G * 0.3, abs=1e-12)


@pytest.mark.parametrize("robot", [robobee, bee_plus])
def test_hover_trim_holds_still(robot):
    plant = in_air(make(robot), 0.1)
    run(plant, hover_command(plant), 2.0)
    assert np.allclose(plant.r, (0, 0, 0.1), atol=1e-12)
    assert np.allclose(plant.v, 0, atol=1e-12) and np.allclose(plant.w, 0, atol=1e-12)


@pytest.mark.parametrize("drag,seconds,tolerance", [(False, 0.05, 1e-9), (True, 0.002, 2e-2)])
def test_torque_step_spins_up_linearly_before_drag_matters(drag, seconds, tolerance):
    # With drag, roll is damped by b_w z_w^2 (time constant J1 / (b_w z_w^2), about 90 ms):
    # after 2 ms the linear law is still within 2 %.
    plant = in_air(make(drag=drag))
    tau = 1e-7  # N m about b1, through the roll channel
    a = hover_command(plant)
    a[1] = tau / plant.M_true[1][1]
    run(plant, a, seconds)
    assert plant.w[0] == pytest.approx(tau / plant.J[0] * seconds, rel=tolerance)


def test_torque_free_rotation_conserves_momentum_and_energy():
    plant = in_air(make(drag=False), 100.0)  # falls, but stays clear of the table
    plant.w = (3.0, -1.0, 2.0)  # rad/s, about all three (unequal) axes
    J = np.array(plant.J)

    def momentum():
        return np.array(quat.to_matrix(plant.q)) @ (J * plant.w)

    L0, E0 = momentum(), 0.5 * np.dot(J * plant.w, plant.w)
    run(plant, [0, 0, 0, 0], 2.0)
    assert np.linalg.norm(momentum() - L0) / np.linalg.norm(L0) < 1e-9
    assert abs(0.5 * np.dot(J * plant.w, plant.w) - E0) / E0 < 1e-9
    assert abs(np.linalg.norm(plant.q) - 1.0) < 1e-14


def test_table_holds_a_robot_whose_thrust_is_below_its_weight():
    plant = make()
    a = [0.95 * x for x in hover_command(plant)]
    run(plant, a, 1.0)
    assert plant.on_table and plant.r == (0.0, 0.0, 0.0) and plant.v == (0.0, 0.0, 0.0)


def test_thrust_above_weight_lifts_off():
    plant = make()
    run(plant, [1.05 * x for x in hover_command(plant)], 0.5)
    assert not plant.on_table
    assert plant.r[2] == pytest.approx(0.5 * 0.05 * G * 0.5**2, rel=0.02)  # drag is negligible


def test_touchdown_ends_in_rest_without_penetration():
    plant = in_air(make(), 0.01)
    plant.v = (0.02, 0.0, -0.1)
    run(plant, [0, 0, 0, 0], 0.2)
    assert plant.on_table and plant.r[2] == 0.0 and plant.v == (0.0, 0.0, 0.0)


def test_a_robot_that_lands_tilted_stands_upright_on_its_legs_with_its_heading():
    plant = in_air(make(drag=False, tau_offset1=0.0, tau_offset2=0.0, tau_offset3=0.0), 0.005)  # nothing turns it
    tilted = quat.multiply(quat.from_axis_angle((0.0, 0.0, 1.0), 0.7), quat.from_axis_angle((0.6, 0.8, 0.0), 0.6))
    plant.q = tilted  # 34 deg of tilt, heading 0.7 rad
    run(plant, [0, 0, 0, 0], 0.1)
    assert plant.on_table
    q0, q1, q2, q3 = plant.q
    assert q1 == q2 == 0.0 and quat.tilt_cosine(plant.q) == pytest.approx(1.0, abs=1e-15)
    assert quat.yaw_of(plant.q) == pytest.approx(quat.yaw_of(tilted), abs=1e-12)


def test_the_lift_lag_delivers_a_commanded_step_as_a_first_order_lag():
    plant = in_air(make(lift_lag=0.004))
    a = hover_command(plant)
    thrust = plant.averaged_wrench(a)[2]
    for step in range(1, 41):
        plant.step(a, [0.0] * 4, 0.0005)
        assert plant.wrench[2] == pytest.approx(thrust * (1 - math.exp(-step * 0.0005 / 0.004)), rel=1e-12)


def test_a_lagged_thrust_step_moves_the_body_as_its_integral_says():
    tau, t = 0.004, 0.05
    plant = in_air(make(drag=False, lift_lag=tau))
    a = [1.5 * x for x in hover_command(plant)]
    thrust = plant.averaged_wrench(a)[2]
    run(plant, a, t)
    lagged = t - tau * (1 - math.exp(-t / tau))  # the integral of 1 - exp(-t / tau)
    # RK4 of a quadrature is Simpson's rule: its error is h^4 / 2880 times the integral of the 4th derivative
    simpson = thrust / plant.m * 0.0005**4 / 2880 * (1 - math.exp(-t / tau)) / tau**3
    assert abs(plant.v[2] - (thrust / plant.m * lagged - G * t)) <= 1.5 * simpson
    assert plant.v[2] < thrust / plant.m * t - G * t  # behind the climb without the lag


def test_the_lift_lag_is_refused_with_the_flapping_wings():
    p = with_flapping_wings(robobee())["plant"]
    p["lift_lag"] = 0.004
    with pytest.raises(ValueError, match="lift_lag = 0.004 s: the lag is the stroke-averaged wings'"):
        Plant(p)


def test_drag_opposes_lateral_motion_and_pitches_the_body():
    plant = in_air(make())
    plant.v = (0.1, 0.0, 0.0)
    a = hover_command(plant)
    run(plant, a, 0.002)
    assert plant.v[0] < 0.1  # decelerated
    b_w, z = 2.0e-4, 9e-3
    # drag at the centre of pressure above the centre of mass: tau2 = z_w F_d1 < 0
    assert plant.w[1] < 0
    assert plant.w[1] == pytest.approx(-z * b_w * 0.1 / plant.J[1] * 0.002, rel=0.03)


def test_torque_offset_acts_without_command():
    plant = in_air(make(drag=False, tau_offset2=1e-8))
    run(plant, hover_command(plant), 0.01)
    assert plant.w[1] == pytest.approx(1e-8 / plant.J[1] * 0.01, rel=1e-6)


@pytest.mark.parametrize("name,value", [("m", 0.0), ("J2", -1e-9), ("b_w", math.nan), ("wing_model", 7)])
def test_bad_parameters_are_refused_by_name(name, value):
    p = robobee()["plant"]
    p[name] = value
    with pytest.raises(ValueError, match=f"parameter {name} "):
        Plant(p)


def test_non_finite_command_is_refused():
    with pytest.raises(ValueError, match="non-finite"):
        make().step([math.nan, 0, 0, 0], [0.0] * 4, 0.0005)

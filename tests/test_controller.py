"""The controller (EQ08-EQ14), its reference and the safety supervisor."""

import math

import numpy as np
import pytest

from fwmav.components import quaternion as quat
from fwmav.components.controller import CUTOFF_BOX, CUTOFF_TILT, Controller, desired_attitude, smooth_step
from fwmav.components.plant import G
from fwmav.components.robots import bee_plus, robobee

HOVER_T = 10.0  # s, inside the default flight's hover phase
HOVER = (0.0, 0.0, 0.10)
ZERO = (0.0, 0.0, 0.0)


def make(robot=robobee, **changes):
    p = robot()["controller"]
    p.update(changes)
    return Controller(p)


def test_at_the_hover_point_it_asks_for_the_weight_and_no_torque():
    c = make()
    f, *tau = c.update(HOVER_T, HOVER, ZERO, quat.IDENTITY, ZERO)
    assert f == pytest.approx(75e-6 * G, rel=1e-12)
    assert tau == pytest.approx([0, 0, 0], abs=1e-20)


@pytest.mark.parametrize("axis,index", [((1, 0, 0), 1), ((0, 1, 0), 2), ((0, 0, 1), 3)])
def test_attitude_error_of_a_known_rotation_and_its_sign_twin(axis, index):
    c = make(yaw_mode=1, psi_ref=0.0)
    angle = 0.2
    q = quat.from_axis_angle(axis, angle)
    _, *tau = c.update(HOVER_T, HOVER, ZERO, q, ZERO)
    _, *tau_twin = make(yaw_mode=1, psi_ref=0.0).update(HOVER_T, HOVER, ZERO, tuple(-x for x in q), ZERO)
    K1 = c.K1[index - 1]
    # EQ09 with q_d = identity: tau = -K1 sin(angle / 2) about the axis; the thrust axis tilts too
    # for roll and pitch, so q_d moves with f_a; at zero position error f_a is vertical.
    assert tau[index - 1] == pytest.approx(-K1 * math.sin(angle / 2), rel=1e-9)
    assert tau == pytest.approx(tau_twin, rel=1e-12)


def test_rate_damping():
    c = make()
    _, *tau = c.update(HOVER_T, HOVER, ZERO, quat.IDENTITY, (1.0, -2.0, 0.5))
    assert tau == pytest.approx([-c.K2[0] * 1.0, c.K2[1] * 2.0, -c.K2[2] * 0.5], rel=1e-9)


def test_yaw_open_loop_asks_for_no_yaw_correction():
    c = make()  # psi_d = measured yaw
    _, *tau = c.update(HOVER_T, HOVER, ZERO, quat.from_axis_angle((0, 0, 1), 1.0), ZERO)
    assert tau == pytest.approx([0, 0, 0], abs=1e-18)


def test_desired_attitude_aligns_b3_with_the_force_and_keeps_the_yaw():
    fa, psi = (1e-4, -2e-4, 7e-4), 0.7
    R = np.array(quat.to_matrix(desired_attitude(fa, psi)))
    assert np.allclose(R[:, 2], np.array(fa) / np.linalg.norm(fa), atol=1e-12)
    b1 = R[:, 0]
    assert math.atan2(b1[1], b1[0]) == pytest.approx(psi, abs=0.05)  # heading of b1 near psi
    assert np.dot(b1, [-math.sin(psi), math.cos(psi), 0]) == pytest.approx(0.0, abs=1e-12)  # EQ13
    assert np.allclose(R @ R.T, np.eye(3), atol=1e-12)


def test_lateral_error_tilts_the_thrust_towards_the_reference():
    c = make()
    c.update(HOVER_T, (0.02, 0.0, 0.10), ZERO, quat.IDENTITY, ZERO)  # 2 cm too far along n1
    # to move back along -n1 the body pitches negatively about b2: tau2 < 0
    assert c.wrench[2] < 0


def test_altitude_only_mode_ignores_lateral_error():
    c = make(bee_plus, lateral_control=0)
    f, *tau = c.update(HOVER_T, (0.02, -0.01, 0.10), (0.1, 0.1, 0.0), quat.IDENTITY, ZERO)
    assert f == pytest.approx(95e-6 * G, rel=1e-12)
    assert tau == pytest.approx([0, 0, 0], abs=1e-20)


def test_integral_does_not_wind_up_on_the_table_and_is_clamped_in_the_air():
    c = make()
    for k in range(4000):  # 2 s on the table, below the reference
        c.update(2.0 + k * c.T, ZERO, ZERO, quat.IDENTITY, ZERO)
    assert c.integral == [0.0, 0.0, 0.0]
    for _ in range(40000):  # 20 s stuck 5 cm low in the air
        c.update(HOVER_T, (0, 0, 0.05), ZERO, quat.IDENTITY, ZERO)
    assert abs(c.Ki[2] * c.integral[2]) == pytest.approx(c.integral_limit, rel=1e-12)


def test_reference_is_smooth_and_its_derivatives_are_consistent():
    c = make()
    h = 1e-5
    for t in np.linspace(0.5, 19.0, 200):
        r, v, a = c.reference(t)
        r_plus, v_plus, _ = c.reference(t + h)
        r_minus, v_minus, _ = c.reference(t - h)
        assert np.allclose((np.array(r_plus) - r_minus) / (2 * h), v, atol=1e-6)
        assert np.allclose((np.array(v_plus) - v_minus) / (2 * h), a, atol=1e-4)
    assert c.reference(0.0)[0] == (0.0, 0.0, 0.0)
    assert c.reference(HOVER_T)[0] == pytest.approx(HOVER)
    assert smooth_step(0.5)[0] == pytest.approx(0.5)


def test_power_is_off_before_take_off_and_after_landing():
    c = make()
    assert c.update(0.5, ZERO, ZERO, quat.IDENTITY, ZERO) == (0.0, 0.0, 0.0, 0.0)
    assert c.update(19.6, ZERO, ZERO, quat.IDENTITY, ZERO) == (0.0, 0.0, 0.0, 0.0)


def test_leaving_the_box_cuts_the_power_for_good():
    c = make()
    c.update(HOVER_T, (0.31, 0.0, 0.1), ZERO, quat.IDENTITY, ZERO)
    assert c.cutoff == CUTOFF_BOX and c.wrench == (0.0, 0.0, 0.0, 0.0)
    c.update(HOVER_T + 0.001, HOVER, ZERO, quat.IDENTITY, ZERO)
    assert c.cutoff == CUTOFF_BOX and c.wrench == (0.0, 0.0, 0.0, 0.0)


def test_tilting_past_the_limit_cuts_the_power():
    c = make()
    c.update(HOVER_T, HOVER, ZERO, quat.from_axis_angle((1, 0, 0), math.radians(71)), ZERO)
    assert c.cutoff == CUTOFF_TILT and c.wrench == (0.0, 0.0, 0.0, 0.0)
    c = make()
    c.update(HOVER_T, HOVER, ZERO, quat.from_axis_angle((1, 0, 0), math.radians(69)), ZERO)
    assert c.cutoff == 0


@pytest.mark.parametrize("name,value", [("Kp1", -1.0), ("m", math.nan), ("t_land", 2.0), ("tilt_limit", 0.0)])
def test_bad_parameters_are_refused_by_name(name, value):
    with pytest.raises(ValueError, match=f"parameter {name} "):
        make(**{name: value})


def test_non_finite_measurement_is_refused():
    with pytest.raises(ValueError, match="non-finite"):
        make().update(HOVER_T, (math.nan, 0, 0.1), ZERO, quat.IDENTITY, ZERO)

"""Quaternion helpers against closed-form rotations."""

import math

import numpy as np
import pytest

from fwmav.components import quaternion as quat


def random_unit_quaternions(n, seed=0):
    rng = np.random.default_rng(seed)
    q = rng.standard_normal((n, 4))
    return [tuple(row / np.linalg.norm(row)) for row in q]


def test_rotation_about_z_maps_n1_to_n2():
    R = np.array(quat.to_matrix(quat.from_axis_angle((0, 0, 1), math.pi / 2)))
    assert np.allclose(R @ [1, 0, 0], [0, 1, 0], atol=1e-15)


def test_product_composes_rotations():
    for a, b in zip(random_unit_quaternions(20, 1), random_unit_quaternions(20, 2)):
        Rab = np.array(quat.to_matrix(quat.multiply(a, b)))
        assert np.allclose(Rab, np.array(quat.to_matrix(a)) @ np.array(quat.to_matrix(b)), atol=1e-14)


def test_matrix_round_trip_for_every_attitude_including_half_turns():
    samples = random_unit_quaternions(200) + [
        quat.from_axis_angle(axis, math.pi) for axis in ((1, 0, 0), (0, 1, 0), (0, 0, 1), (0, 0.6, 0.8))
    ]
    for q in samples:
        back = quat.from_matrix(quat.to_matrix(q))
        assert abs(abs(np.dot(back, q)) - 1.0) < 1e-12  # q and -q are one attitude
        assert back[0] >= 0.0


@pytest.mark.parametrize("yaw,pitch,roll", [(0.3, -0.2, 0.1), (-2.5, 1.2, 3.0), (1.0, 0.0, -0.5)])
def test_euler_zyx_round_trip(yaw, pitch, roll):
    assert np.allclose(quat.to_euler_zyx(quat.from_euler_zyx(yaw, pitch, roll)), (yaw, pitch, roll), atol=1e-12)
    assert math.isclose(quat.yaw_of(quat.from_euler_zyx(yaw, pitch, roll)), yaw, abs_tol=1e-12)


def test_rotation_vector_is_the_exponential_map():
    q = quat.from_rotation_vector((0.0, 0.0, 0.5))
    assert np.allclose(q, (math.cos(0.25), 0, 0, math.sin(0.25)), atol=1e-15)


def test_the_result_attitude_is_to_euler_zyx_for_every_row():
    from fwmav.tools.analysis.wingbeat import attitude_deg
    from fwmav.tools.cosim.master import Result

    q = np.array(random_unit_quaternions(200, seed=3))
    result = Result(
        "completed",
        1.0,
        "",
        ["time", "plant.q0", "plant.q1", "plant.q2", "plant.q3"],
        np.column_stack([np.arange(200), q]),
        0.0,
    )
    roll, pitch = attitude_deg(result)
    expected = np.degrees([quat.to_euler_zyx(row) for row in q])
    assert np.allclose(roll, expected[:, 2], atol=1e-12) and np.allclose(pitch, expected[:, 1], atol=1e-12)

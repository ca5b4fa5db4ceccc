"""JSBSim's NED/FRD to ROS's ENU/FLU: analytic orientations, vectors and the inverse."""

import math

from eha_ros.flight.frames import (aerospace_angles, frd_to_flu, ned_to_enu,
                                   orientation_enu_flu)
import numpy as np
import pytest


def _rotate(quaternion, vector):
    """Return ``vector`` rotated by the unit quaternion (x, y, z, w) (independent formula)."""
    x, y, z, w = quaternion
    u = np.array([x, y, z])
    v = np.asarray(vector, dtype=float)
    return 2.0 * u.dot(v) * u + (w * w - u.dot(u)) * v + 2.0 * w * np.cross(u, v)


def test_body_vectors_flip_y_and_z():
    # A positive JSBSim roll rate (right wing down) stays positive about FLU x; pitch and
    # yaw rates change sign.
    assert frd_to_flu((0.1, 0.2, 0.3)) == (0.1, -0.2, -0.3)


def test_world_vectors_swap_north_east_and_flip_down():
    assert ned_to_enu((1.0, 2.0, 3.0)) == (2.0, 1.0, -3.0)


def test_level_heading_north_points_the_nose_north_in_enu():
    q = orientation_enu_flu(0.0, 0.0, 0.0)
    assert q == pytest.approx((0.0, 0.0, math.sin(math.pi / 4), math.cos(math.pi / 4)))
    assert _rotate(q, (1, 0, 0)) == pytest.approx((0, 1, 0), abs=1e-12)  # nose: north
    assert _rotate(q, (0, 0, 1)) == pytest.approx((0, 0, 1), abs=1e-12)  # FLU up: up


def test_heading_east_pitch_up_and_right_bank():
    # Heading east, 10 deg nose up: the nose points east and up.
    theta = math.radians(10.0)
    q = orientation_enu_flu(0.0, theta, math.pi / 2)
    assert _rotate(q, (1, 0, 0)) == pytest.approx((math.cos(theta), 0, math.sin(theta)),
                                                  abs=1e-12)
    # Heading north, 30 deg right wing down: the left wing (FLU y) points up and west.
    phi = math.radians(30.0)
    q = orientation_enu_flu(phi, 0.0, 0.0)
    assert _rotate(q, (0, 1, 0)) == pytest.approx((-math.cos(phi), 0, math.sin(phi)),
                                                  abs=1e-12)


def test_aerospace_angles_invert_the_orientation():
    rng = np.random.default_rng(7)
    for _ in range(200):
        phi, psi = rng.uniform(-3.1, 3.1, 2)
        theta = rng.uniform(-1.5, 1.5)
        q = orientation_enu_flu(phi, theta, psi)
        assert math.isclose(sum(v * v for v in q), 1.0, rel_tol=1e-12)
        assert aerospace_angles(q) == pytest.approx((phi, theta, psi), abs=1e-9)

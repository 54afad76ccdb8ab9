"""The sign and axis conversions between the model and REP 103, against scipy's Rotation."""

import math

from bike_lean_ros.core import conventions
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

RNG = np.random.default_rng(3)
# (yaw, lean, pitch) [rad]: upright, and random ones within the fall limits.
ANGLES = [(0.0, 0.0, 0.0)] + [tuple(v) for v in RNG.uniform([-3, -1, -0.5], [3, 1, 0.5],
                                                            (20, 3))]


@pytest.mark.parametrize('angles', ANGLES)
def test_orientation_is_rz_rx_ry_of_the_rep_103_angles(angles):
    yaw, lean, pitch = angles
    # REP 103: y and z flip, so yaw and pitch change sign; intrinsic z, then x, then y.
    expected = Rotation.from_euler('ZXY', [-yaw, lean, -pitch]).as_matrix()
    q = conventions.quaternion_from_model(yaw, lean, pitch)
    np.testing.assert_allclose(conventions.rotation_from_quaternion(q), expected, atol=1e-15)
    np.testing.assert_allclose(conventions.model_angles_from_quaternion(q), angles,
                               atol=1e-12)


@pytest.mark.parametrize('angles', ANGLES)
def test_angular_velocity_round_trips_and_matches_the_rotation_rates(angles):
    _, lean, pitch = angles
    rates = RNG.normal(size=3)        # yaw, lean, pitch rates [rad/s], model signs
    omega = conventions.body_angular_velocity(lean, pitch, *rates)
    np.testing.assert_allclose(
        conventions.model_rates_from_body_angular_velocity(lean, pitch, omega), rates,
        atol=1e-12)
    # Against a finite difference of the orientation: w = R^T dR/dt (body axes).
    yaw, dt = angles[0], 1e-7
    before = Rotation.from_euler('ZXY', [-yaw, lean, -pitch])
    after = Rotation.from_euler('ZXY', [-(yaw + rates[0] * dt), lean + rates[1] * dt,
                                        -(pitch + rates[2] * dt)])
    np.testing.assert_allclose((before.inv() * after).as_rotvec() / dt, omega, atol=1e-6)


def test_a_left_turn_has_positive_rep_103_yaw_rate_and_forward_velocity_is_positive_x():
    # Model: a positive yaw rate turns right; REP 103: left is positive.
    omega = conventions.body_angular_velocity(0.0, 0.0, -0.2, 0.0, 0.0)
    assert omega[2] == pytest.approx(0.2)
    velocity = conventions.body_linear_velocity(0.3, 0.1, 0.0, 5 * math.cos(0.3),
                                                5 * math.sin(0.3))
    np.testing.assert_allclose(velocity, (5.0, 0.0, 0.0), atol=1e-12)

"""The challenge baseline's joint-space execution of a planned piece (`joint_path.py`)."""

from __future__ import annotations

import numpy as np
import pytest
from airhockey_description.kinematics import ArmKinematics
from airhockey_description.limits import IIWA14
from airhockey_policy.challenge_baseline.joint_path import (
    ANCHOR,
    JointPath,
    JointPathConfig,
    _spline_slopes,
)

DT = JointPathConfig().dt
KIN = ArmKinematics()


def test_when_the_joints_move_at_constant_speed_expect_the_spline_slopes_to_be_that_speed():
    speed = np.linspace(-0.5, 0.5, 7)
    q0 = np.array(ANCHOR)
    qs = q0 + np.outer(np.arange(1, 6), speed) * DT
    assert _spline_slopes(q0, qs, speed, DT) == pytest.approx(np.tile(speed, (5, 1)))


def test_when_the_knots_bend_expect_the_slopes_of_a_clamped_start_and_a_natural_end():
    """Reference: scipy's CubicSpline(bc_type=((1, 0.2), (2, 0))) through 0, .01, .03, .04
    at 20 ms spacing, the call the challenge's agent makes (evaluated once)."""
    slopes = _spline_slopes(np.zeros(1), np.array([[0.01], [0.03], [0.04]]), np.array([0.2]), DT)
    assert slopes.ravel() == pytest.approx([0.86923077, 0.82307692, 0.33846154], abs=1e-8)


def test_when_a_point_is_within_reach_expect_a_step_onto_it_inside_the_bounds():
    rng = np.random.default_rng(3)
    path = JointPath(KIN)
    for _ in range(20):
        q = np.array(ANCHOR) + rng.normal(size=7) * 0.03  # inside 92 % of the ranges
        ee = KIN.fk(q)
        goal = ee + np.array([*rng.normal(size=2) * 0.004, 0.0])  # ~0.2 m/s
        dq = path._step(goal, q, *KIN.ee_jacobian(q))
        assert dq is not None
        assert KIN.ee_jacobian(q)[1] @ dq == pytest.approx((goal - ee) / DT, abs=1e-6)
        assert np.all(np.abs(dq) <= 0.9 * IIWA14.velocity + 1e-6)


def test_when_a_point_is_too_far_for_one_step_expect_the_piece_refused():
    q = np.array(ANCHOR)
    ee = KIN.fk(q)
    path = JointPath(KIN)
    assert path._step(ee + np.array([0.0, 0.1, 0.0]), q, *KIN.ee_jacobian(q)) is None  # 5 m/s
    points = ee[:2] + np.array([[0.0, 0.005], [0.0, 0.01], [0.0, 0.11]])
    assert path.run(points, q, np.zeros(7)) is None


def test_when_a_piece_starts_from_rest_expect_the_trapezoidal_rule_to_lag_the_first_step():
    """The joints advance by the mean of the previous and the new velocity: from rest the
    mallet covers half of the first planned step, then catches up."""
    q = np.array(ANCHOR)
    ee = KIN.fk(q)
    points = ee[:2] + np.outer(np.arange(1, 6), [0.004, 0.0])  # 0.2 m/s along x
    piece = JointPath(KIN).run(points, q, np.zeros(7))
    assert piece is not None
    travelled = piece.positions[:, 0] - ee[0]
    assert travelled[0] == pytest.approx(0.002, rel=0.05)
    assert np.abs(travelled[-1] - 0.02) < 0.002
    assert np.all(np.abs(piece.joint_velocities) <= IIWA14.velocity)

"""The baseline's strike against a puck that drifts while the mallet lines up: the contact point
is moved to where the puck will be when the strike reaches it, the aim is kept."""

from __future__ import annotations

import numpy as np
from airhockey_policy.baseline.agent import BaselinePolicy
from airhockey_policy.baseline.planner import CONTACT_DISTANCE, GOAL_X
from airhockey_policy.baseline.predictor import PuckState

POLICY = BaselinePolicy()


def _shot_and_mallet(puck_xy):
    puck = np.asarray(puck_xy, dtype=float)
    shot = POLICY.planner.shot(puck, np.array([GOAL_X, 0.05]), POLICY.config.planner.hit_speed)
    assert shot is not None
    return shot, shot.run_up.copy()


def test_when_puck_drifts_expect_contact_where_it_will_be_at_arrival():
    shot, mallet = _shot_and_mallet((1.05, -0.1))
    drifting = PuckState(shot.contact + shot.direction * CONTACT_DISTANCE, np.array([0.0, 0.3]))
    moved = POLICY._reaim(shot, mallet, drifting)
    c = POLICY.config.planner
    arrival = np.hypot(*(moved.contact - mallet)) / moved.speed + c.tracking_lag
    at = POLICY.predictor.propagate(drifting, arrival).position
    # Two fixed-point steps: within 2 mm of touching the puck where it will be.
    assert abs(np.hypot(*(moved.contact - at)) - CONTACT_DISTANCE) < 2e-3
    assert moved.contact[1] > shot.contact[1] + 0.02  # followed the puck sideways
    np.testing.assert_allclose(moved.aim, shot.aim)


def test_when_puck_rests_expect_the_planned_strike_unchanged():
    shot, mallet = _shot_and_mallet((1.1, 0.2))
    resting = PuckState(shot.contact + shot.direction * CONTACT_DISTANCE, np.zeros(2))
    moved = POLICY._reaim(shot, mallet, resting)
    np.testing.assert_allclose(moved.contact, shot.contact, atol=1e-12)
    np.testing.assert_allclose(moved.run_up, shot.run_up, atol=1e-12)


def test_when_drifted_contact_is_out_of_reach_expect_the_original_plan():
    shot, mallet = _shot_and_mallet((1.25, 0.0))
    leaving = PuckState(shot.contact + shot.direction * CONTACT_DISTANCE, np.array([1.5, 0.0]))
    assert POLICY._reaim(shot, mallet, leaving) is shot

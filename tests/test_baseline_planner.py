"""Cartesian paths of the scripted baseline: strikes, aims, detours and blocks."""

from __future__ import annotations

import numpy as np
import pytest
from airhockey_policy.baseline.planner import CONTACT_DISTANCE, GOAL_X, Planner
from airhockey_policy.baseline.predictor import PuckState

PLANNER = Planner()
HOLD_MALLET = np.array([2.37, 0.0])  # an opponent holding in front of its goal, our frame


def _samples(path, n=400):
    return np.array([path.sample(t) for t in np.linspace(0.0, path.duration, n)])


def _inside(points) -> bool:
    c = PLANNER.config
    return bool(
        np.all(points[:, 0] >= c.x_min - 1e-9)
        and np.all(points[:, 0] <= c.x_max + 1e-9)
        and np.all(np.abs(points[:, 1]) <= c.y_abs_max + 1e-9)
    )


def test_when_striking_from_off_line_expect_path_through_contact_point():
    puck = np.array([1.1, -0.2])
    plan = PLANNER.best_shot(puck, HOLD_MALLET)
    assert plan is not None
    mallet = plan.run_up + np.array([0.004, -0.003])  # lined up only roughly
    strike = PLANNER.strike(plan, mallet)
    np.testing.assert_allclose(strike.points[1], plan.contact)
    np.testing.assert_allclose(np.hypot(*(plan.contact - puck)), CONTACT_DISTANCE)
    assert _inside(_samples(strike))


def test_when_opponent_guards_goal_centre_expect_aim_past_it():
    for puck in (np.array([1.0, -0.3]), np.array([1.2, 0.25])):
        plan = PLANNER.best_shot(puck, HOLD_MALLET)
        assert plan is not None and plan.aim[0] == pytest.approx(GOAL_X)
        assert abs(plan.aim[1]) > 0.06 and np.sign(plan.aim[1]) == np.sign(puck[1])
        assert PLANNER._margin(puck, plan.aim, HOLD_MALLET) > 0.0


def test_when_contact_point_is_out_of_reach_expect_no_shot():
    assert PLANNER.shot(np.array([1.6, 0.0]), np.array([GOAL_X, 0.0]), 1.2) is None


def test_when_route_crosses_the_puck_expect_detour_that_never_touches_it():
    puck = np.array([1.0, 0.05])
    path = PLANNER.ready(np.array([1.25, 0.0]), PuckState(puck, np.zeros(2)))
    gaps = np.hypot(*(_samples(path) - puck).T)
    assert gaps.min() > CONTACT_DISTANCE
    np.testing.assert_allclose(path.points[-1], PLANNER.config.ready_position)


def test_when_defending_expect_wait_on_the_puck_path_then_swing_through_it():
    intercept, incoming = np.array([0.9, 0.2]), np.array([-1.0, -0.3])
    aim = np.array([GOAL_X, -0.09])
    path = PLANNER.defend(np.array([0.65, 0.0]), intercept, incoming, arrival=0.6, aim=aim)
    wait_at, block = path.points[-3], path.points[-2]
    direction = incoming / np.hypot(*incoming)
    for point in (wait_at, block):
        offset = point - intercept
        off_path = abs(offset[0] * direction[1] - offset[1] * direction[0])
        assert off_path < 0.5 * CONTACT_DISTANCE + 1e-9  # a mistimed swing still blocks
    np.testing.assert_allclose(np.hypot(*(block - intercept)), CONTACT_DISTANCE)
    assert path.times[-2] <= 0.6  # reaches the contact point no later than the puck
    assert _inside(_samples(path))


@pytest.mark.parametrize("incoming", [(-0.7, 0.0), (-0.8, 0.3), (-1.0, -0.4)])
def test_when_returning_a_puck_expect_it_sent_towards_the_aim(incoming):
    """Head-on would send it straight back; the turned normal sends it at the aim instead."""
    v, puck = np.array(incoming), np.array([0.9, 0.05])
    aim = PLANNER.return_aim(puck, HOLD_MALLET)
    c = PLANNER.config
    n = PLANNER.return_normal(v, aim - puck)
    out = v + (1.0 + c.mallet_restitution) * (c.defend_speed - n @ v) * n
    wanted, head_on = aim - puck, -v
    error = abs(np.arctan2(out[1], out[0]) - np.arctan2(wanted[1], wanted[0]))
    straight_back = v + (1.0 + c.mallet_restitution) * (c.defend_speed + np.hypot(*v)) * (
        head_on / np.hypot(*head_on)
    )
    error_back = abs(np.arctan2(straight_back[1], straight_back[0]) - np.arctan2(*wanted[::-1]))
    assert error < np.radians(1.0) and error < error_back
    assert PLANNER._margin(puck, aim, HOLD_MALLET) > 0.0


def test_when_puck_is_against_side_rim_expect_a_reachable_push():
    puck = np.array([1.0, 0.48735])
    plan = PLANNER.prepare(puck)
    assert plan is not None
    assert _inside(_samples(PLANNER.strike(plan, plan.run_up)))

"""Game rules (docs/rules_and_penalties.md): goals, fouls, stuck and out-of-bounds resets,
placement, the win rule."""

from __future__ import annotations

import numpy as np
import pytest
from airhockey_description.frames import Side
from airhockey_sim_bridge.sim.match import MatchConfig, MatchEnv
from airhockey_sim_bridge.sim.rules import ResetReason, Rules

DT = 0.02
HOLD = dict.fromkeys(Side)


def _sit(rules: Rules, x: float, steps: int, y: float = 0.0) -> list:
    return [rules.update(np.array([x, y]), np.zeros(2), DT) for _ in range(steps)]


def test_when_puck_passes_the_goal_line_inside_the_mouth_expect_a_goal():
    rules = Rules()
    event = rules.update(np.array([0.98, 0.12]), np.array([1.0, 0.0]), DT)
    assert event.goal_by is Side.LEFT
    assert event.reset_reason is ResetReason.GOAL_LEFT
    assert event.next_start is Side.RIGHT  # the conceding side gets the puck
    assert rules.score == {Side.LEFT: 1, Side.RIGHT: 0}


def test_when_puck_passes_the_goal_line_outside_the_mouth_expect_out_of_bounds_not_goal():
    rules = Rules()
    event = rules.update(np.array([-0.98, 0.2]), np.array([-1.0, 0.0]), DT)
    assert event.goal_by is None
    assert event.reset_reason is ResetReason.OUT_OF_BOUNDS
    assert rules.score == {Side.LEFT: 0, Side.RIGHT: 0}


def test_when_puck_stays_15_s_on_one_half_expect_a_foul_and_every_third_scores():
    rules = Rules()
    rules.puck_placed(-0.5)
    events = _sit(rules, -0.5, 751)
    assert all(e.reset_reason is None for e in events[:750])  # exactly 15 s is not yet a foul
    assert events[750].foul_by is Side.LEFT
    assert events[750].next_start is Side.RIGHT
    for _ in range(2):
        rules.puck_placed(-0.5)
        assert _sit(rules, -0.5, 751)[-1].foul_by is Side.LEFT
    assert rules.faults[Side.LEFT] == 3
    assert rules.score == {Side.LEFT: 0, Side.RIGHT: 1}


def test_when_puck_crosses_the_centre_line_expect_the_foul_timer_to_restart():
    rules = Rules()
    rules.puck_placed(0.5)
    _sit(rules, 0.5, 700)
    _sit(rules, -0.5, 1)
    assert rules.fault_side is Side.LEFT and rules.fault_timer == 0.0
    events = _sit(rules, -0.5, 700)
    assert all(e.reset_reason is None for e in events)


def test_when_puck_lingers_in_the_centre_zone_expect_no_foul_until_it_leaves():
    rules = Rules()
    rules.puck_placed(0.2)
    _sit(rules, 0.2, 10)
    # in the centre zone (|x| < 0.15) but moving: no stuck reset, and no foul while inside
    events = [rules.update(np.array([0.1, 0.0]), np.array([0.5, 0.0]), DT) for _ in range(800)]
    assert all(e.reset_reason is None for e in events)
    assert _sit(rules, 0.2, 1)[0].foul_by is Side.RIGHT


def test_when_puck_is_slow_near_the_centre_line_expect_a_stuck_reset():
    rules = Rules()
    event = rules.update(np.array([0.1, 0.2]), np.array([0.02, 0.3]), DT)
    assert event.reset_reason is ResetReason.STUCK
    assert event.goal_by is None and event.foul_by is None


@pytest.mark.parametrize(
    ("position", "velocity"),
    [
        ([0.3, 0.6], [0.0, 0.0]),  # beyond the side rim
        ([0.3, 0.0], [120.0, 0.0]),  # absurd speed
        ([np.nan, 0.0], [0.0, 0.0]),
    ],
)
def test_when_puck_is_out_of_bounds_or_too_fast_expect_a_reset(position, velocity):
    event = Rules().update(np.array(position), np.array(velocity), DT)
    assert event.reset_reason is ResetReason.OUT_OF_BOUNDS


def test_when_placing_a_puck_expect_rest_on_the_start_side_within_the_spec_range():
    rules = Rules()
    rng = np.random.default_rng(3)
    for side in Side:
        xy = np.array([rules.start_position(side, rng) for _ in range(500)])
        assert np.all(np.sign(xy[:, 0]) == side.sign)
        assert np.all((np.abs(xy[:, 0]) >= 0.2) & (np.abs(xy[:, 0]) <= 0.7))
        assert np.all(np.abs(xy[:, 1]) <= 0.39105)


def test_when_the_leader_has_too_many_penalty_points_expect_a_draw():
    rules = Rules()
    rules.score = {Side.LEFT: 3, Side.RIGHT: 1}
    # the challenge's 15-min game: 45,000 steps allow 135 points
    assert rules.winner({Side.LEFT: 135.0, Side.RIGHT: 0.0}, 45_000) is Side.LEFT
    assert rules.winner({Side.LEFT: 135.5, Side.RIGHT: 0.0}, 45_000) is None
    rules.score = {Side.LEFT: 2, Side.RIGHT: 2}
    assert rules.winner({Side.LEFT: 0.0, Side.RIGHT: 0.0}, 45_000) is None


def test_when_the_match_is_shorter_expect_the_penalty_allowance_scaled_per_episode():
    rules = Rules()
    rules.score = {Side.LEFT: 0, Side.RIGHT: 1}
    assert rules.penalty_limit(3000) == 9.0
    assert rules.winner({Side.LEFT: 0.0, Side.RIGHT: 9.0}, 3000) is Side.RIGHT
    assert rules.winner({Side.LEFT: 0.0, Side.RIGHT: 10.0}, 3000) is None
    # a started episode counts whole; a match of any length allows at least one episode
    assert rules.penalty_limit(3001) == rules.penalty_limit(3500) == 10.5
    assert rules.penalty_limit(20) == 1.5


def test_when_a_shot_enters_the_goal_in_the_sim_expect_goal_event_and_new_puck():
    env = MatchEnv(seed=1)
    env.reset(puck_position=[0.4, 0.1], puck_velocity=[2.0, 0.0])
    for _ in range(40):
        result = env.step(HOLD)
        if result.events.reset_reason is not None:
            break
    assert result.events.goal_by is Side.LEFT
    assert result.events.puck_at_event.position[0] > 0.974
    assert result.game.score[Side.LEFT] == 1
    # the next puck is at rest on the conceding (right) side
    assert 0.2 <= result.puck_world.position[0] <= 0.7
    assert np.all(result.puck_world.velocity == 0)


def test_when_a_shot_hits_the_end_rim_beside_the_goal_expect_a_bounce_not_a_goal():
    env = MatchEnv(seed=1)
    env.reset(puck_position=[0.4, 0.3], puck_velocity=[2.0, 0.0])
    xs = [env.step(HOLD).puck_world.position[0] for _ in range(30)]
    assert env.status().score == {Side.LEFT: 0, Side.RIGHT: 0}
    assert max(xs) < 0.974 and xs[-1] < max(xs) - 0.1


def test_when_the_sim_leaves_a_puck_on_one_half_expect_a_foul_after_15_s():
    env = MatchEnv(seed=2)
    env.reset(puck_position=[-0.5, 0.3])
    steps = 0
    while True:
        steps += 1
        result = env.step(HOLD)
        if result.events.reset_reason is not None:
            break
    assert steps == 751
    assert result.events.foul_by is Side.LEFT
    assert result.puck_world.position[0] > 0  # next puck on the other side
    assert result.game.faults[Side.LEFT] == 1


def test_when_a_slow_puck_stops_near_the_centre_in_the_sim_expect_stuck_reset():
    env = MatchEnv(seed=2)
    env.reset(puck_position=[0.1, 0.0], puck_velocity=[0.01, 0.0])
    result = env.step(HOLD)
    assert result.events.reset_reason is ResetReason.STUCK
    assert result.game.score == {Side.LEFT: 0, Side.RIGHT: 0}


def test_when_the_match_reaches_its_length_expect_match_over_and_no_more_steps():
    env = MatchEnv(MatchConfig(steps=5), seed=0)
    flags = [env.step(HOLD).events.match_over for _ in range(5)]
    assert flags == [False, False, False, False, True]
    with pytest.raises(RuntimeError, match="over"):
        env.step(HOLD)

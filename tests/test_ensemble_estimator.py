"""The ensemble's score and expected-penalty estimate (docs/agent.md#score-estimate)."""

import pytest
from airhockey_description.geometry import TABLE
from airhockey_description.types import Strategy
from airhockey_policy.ensemble.estimator import (
    STEPS_PER_PENALTY_EPISODE,
    ResetCause,
    ScoreEstimate,
    ScoreEstimator,
    classify_reset,
)
from ensemble_fakes import DT, make_obs

MOUTH = TABLE.half_length  # goal mouth distance from the centre line


def _play(estimator: ScoreEstimator, x_from_centre: float, steps: int, start: int) -> int:
    """Hold the puck at one place for `steps` steps; returns the next step index."""
    for step in range(start, start + steps):
        estimator.observe(make_obs(x_from_centre, step=step), Strategy.BALANCED)
    return start + steps


def test_when_last_reading_is_at_opponent_goal_mouth_moving_in_expect_goal_for():
    last = make_obs(MOUTH - 0.05, y=0.1, vx=2.0, step=10)
    assert classify_reset(last, side_time=0.5) is ResetCause.GOAL_FOR


def test_when_last_reading_is_at_own_goal_mouth_moving_in_expect_goal_against():
    last = make_obs(-MOUTH + 0.04, y=-0.12, vx=-1.5, step=10)
    assert classify_reset(last, side_time=0.5) is ResetCause.GOAL_AGAINST


def test_when_puck_at_goal_mouth_but_moving_out_expect_no_goal():
    last = make_obs(MOUTH - 0.05, vx=-1.0, step=10)
    assert classify_reset(last, side_time=0.5) is ResetCause.OTHER


def test_when_puck_beside_the_goal_mouth_expect_no_goal():
    # y = 0.125 + 0.08: further than 0.075 m from the mouth segment.
    last = make_obs(MOUTH - 0.01, y=TABLE.goal_half_width + 0.08, vx=1.0, step=10)
    assert classify_reset(last, side_time=0.5) is ResetCause.OTHER


def test_when_timer_over_14_25_s_on_own_half_expect_own_foul():
    assert classify_reset(make_obs(-0.4, step=800), side_time=14.3) is ResetCause.OWN_FOUL
    assert classify_reset(make_obs(-0.4, step=800), side_time=14.2) is ResetCause.OTHER


def test_when_timer_over_14_25_s_on_opponent_half_expect_opponent_foul():
    assert classify_reset(make_obs(0.3, step=800), side_time=14.5) is ResetCause.OPPONENT_FOUL


def test_when_timer_high_but_puck_within_0_125_of_centre_expect_no_foul():
    assert classify_reset(make_obs(0.1, step=800), side_time=15.0) is ResetCause.OTHER


def test_when_puck_crosses_the_centre_line_expect_half_timer_restarts():
    est = ScoreEstimator()
    est.start(make_obs(-0.3, step=0))
    step = _play(est, -0.3, 300, 1)
    assert est.side_time == pytest.approx(300 * DT)
    step = _play(est, 0.3, 1, step)
    assert est.side_time == pytest.approx(0.0)
    _play(est, 0.3, 10, step)
    assert est.side_time == pytest.approx(10 * DT)


def test_when_puck_held_on_own_half_until_reset_expect_own_foul_booked():
    est = ScoreEstimator()
    est.start(make_obs(-0.3, step=0))
    step = _play(est, -0.3, 720, 1)  # 14.4 s on the own half
    last, new = make_obs(-0.3, step=step - 1), make_obs(0.5, step=step)
    cause = est.puck_reset(last, new, Strategy.BALANCED)
    assert cause is ResetCause.OWN_FOUL
    assert est.estimate.own_fouls == 1
    assert not est.puck_started_own_half
    assert est.side_time == pytest.approx(0.0)


def test_when_opponent_fouls_three_times_expect_one_point():
    estimate = ScoreEstimate(goals_for=1, opponent_fouls=2)
    assert estimate.score == (1, 0)
    estimate.opponent_fouls = 3
    assert estimate.score == (2, 0)
    estimate.own_fouls = 4
    estimate.goals_against = 1
    assert estimate.score == (2, 2)
    assert estimate.lead == 0


def test_when_goal_scored_expect_score_and_next_puck_side_updated():
    est = ScoreEstimator()
    est.start(make_obs(0.4, step=0))
    cause = est.puck_reset(
        make_obs(MOUTH - 0.02, vx=3.0, step=50), make_obs(-0.5, step=51), Strategy.AGGRESSIVE
    )
    assert cause is ResetCause.GOAL_FOR
    assert est.estimate.score == (1, 0)
    assert est.puck_started_own_half


@pytest.mark.parametrize(
    ("strategy", "per_episode"),
    [(Strategy.BALANCED, 0.3), (Strategy.AGGRESSIVE, 5.0), (Strategy.DEFENSIVE, 0.25)],
)
def test_when_playing_500_steps_expect_penalty_of_that_strategy(strategy, per_episode):
    est = ScoreEstimator()
    est.start(make_obs(0.4, step=0))
    for step in range(1, STEPS_PER_PENALTY_EPISODE + 1):
        est.observe(make_obs(0.4, step=step), strategy)
    assert est.estimate.penalty == pytest.approx(per_episode)


def test_when_reading_is_not_finite_expect_estimate_unchanged():
    est = ScoreEstimator()
    est.start(make_obs(-0.3, step=0))
    _play(est, -0.3, 10, 1)
    bad = make_obs(float("nan"), step=11)
    est.observe(bad, Strategy.BALANCED)
    assert est.side_time == pytest.approx(10 * DT)
    assert classify_reset(bad, side_time=20.0) is ResetCause.OTHER

"""Strategy selection and safe-switch rules of the ensemble (docs/agent.md), one test per rule."""

import numpy as np
from airhockey_description.frames import BASE_OFFSET_X
from airhockey_description.types import Strategy
from airhockey_policy.ensemble.rules import (
    RuleConfig,
    apply_reach,
    is_safe_to_switch,
    select_strategy,
)


def test_when_lead_is_two_and_puck_starts_on_own_half_expect_defensive():
    assert select_strategy(2, True, 0.5, 0.0) is Strategy.DEFENSIVE
    assert select_strategy(4, True, 0.1, 0.0) is Strategy.DEFENSIVE


def test_when_lead_is_two_and_puck_starts_on_opponent_half_expect_balanced():
    assert select_strategy(2, False, 0.5, 0.0) is Strategy.BALANCED


def test_when_lead_is_one_expect_balanced():
    assert select_strategy(1, True, 0.95, 0.0) is Strategy.BALANCED


def test_when_tie_before_the_last_fifth_expect_balanced():
    assert select_strategy(0, True, 0.0, 0.0) is Strategy.BALANCED
    assert select_strategy(0, False, 0.79, 0.0) is Strategy.BALANCED


def test_when_tie_in_the_last_fifth_expect_aggressive():
    assert select_strategy(0, True, 0.8, 0.0) is Strategy.AGGRESSIVE
    assert select_strategy(0, False, 0.99, 0.0) is Strategy.AGGRESSIVE


def test_when_behind_expect_aggressive():
    assert select_strategy(-1, True, 0.1, 0.0) is Strategy.AGGRESSIVE
    assert select_strategy(-3, False, 0.9, 10.0) is Strategy.AGGRESSIVE


def test_when_expected_penalty_exceeds_75_expect_aggressive_replaced_by_balanced():
    assert select_strategy(-1, True, 0.1, 75.0) is Strategy.AGGRESSIVE
    assert select_strategy(-1, True, 0.1, 75.01) is Strategy.BALANCED
    assert select_strategy(0, True, 0.9, 80.0) is Strategy.BALANCED
    # The limit only touches aggressive.
    assert select_strategy(2, True, 0.5, 100.0) is Strategy.DEFENSIVE


def test_when_defensive_and_puck_beyond_world_x_minus_0_1_expect_balanced():
    reach_x = BASE_OFFSET_X - 0.1  # robot-frame 1.41 for either arm
    assert apply_reach(Strategy.DEFENSIVE, np.array([reach_x - 0.01, 0.0])) is Strategy.DEFENSIVE
    assert apply_reach(Strategy.DEFENSIVE, np.array([reach_x, 0.0])) is Strategy.BALANCED
    assert apply_reach(Strategy.DEFENSIVE, np.array([2.2, 0.3])) is Strategy.BALANCED
    assert apply_reach(Strategy.AGGRESSIVE, np.array([2.2, 0.3])) is Strategy.AGGRESSIVE


def test_when_defensive_and_puck_reading_is_nan_expect_balanced():
    assert apply_reach(Strategy.DEFENSIVE, np.array([np.nan, 0.0])) is Strategy.BALANCED


def test_when_puck_near_centre_moving_away_expect_safe_to_switch():
    assert is_safe_to_switch(np.array([BASE_OFFSET_X - 0.1, 0.2]), np.array([1.5, -0.4]))
    assert is_safe_to_switch(np.array([BASE_OFFSET_X + 0.1, 0.0]), np.array([0.1, 0.0]))


def test_when_puck_near_centre_moving_towards_own_goal_expect_unsafe():
    assert not is_safe_to_switch(np.array([BASE_OFFSET_X + 0.1, 0.0]), np.array([-0.5, 0.0]))


def test_when_puck_far_on_opponent_half_and_slow_expect_safe_to_switch():
    assert is_safe_to_switch(np.array([BASE_OFFSET_X + 0.6, 0.3]), np.array([-0.3, 0.2]))


def test_when_puck_far_but_fast_expect_unsafe():
    assert not is_safe_to_switch(np.array([BASE_OFFSET_X + 0.6, 0.3]), np.array([-2.0, 0.0]))


def test_when_puck_slow_on_own_half_expect_unsafe():
    assert not is_safe_to_switch(np.array([BASE_OFFSET_X - 0.5, 0.0]), np.array([0.0, 0.0]))


def test_when_puck_reading_is_not_finite_expect_unsafe():
    assert not is_safe_to_switch(np.array([np.nan, 0.0]), np.array([1.0, 0.0]))
    assert not is_safe_to_switch(np.array([BASE_OFFSET_X, 0.0]), np.array([np.inf, 0.0]))


def test_when_thresholds_are_configured_expect_them_used():
    config = RuleConfig(late_game_fraction=0.5, aggressive_penalty_limit=1.0)
    assert select_strategy(0, True, 0.5, 0.0, config) is Strategy.AGGRESSIVE
    assert select_strategy(-1, True, 0.1, 1.5, config) is Strategy.BALANCED

"""Sparse rewards per strategy and event (docs/agent.md#rewards)."""

from __future__ import annotations

import pytest
from airhockey_description.frames import Side
from airhockey_description.types import Strategy
from airhockey_policy.agent.rewards import reward

L, R = Side.LEFT, Side.RIGHT


@pytest.mark.parametrize(
    ("strategy", "goal", "conceded", "foul"),
    [
        (Strategy.BALANCED, 2 / 3, -1.0, -1 / 3),
        (Strategy.AGGRESSIVE, 1.0, -1.0, -1 / 3),
        (Strategy.DEFENSIVE, 0.0, -1.0, -1 / 3),
    ],
)
@pytest.mark.parametrize("side", [L, R])
def test_when_event_happens_expect_strategy_reward(strategy, goal, conceded, foul, side):
    assert reward(strategy, side, goal_by=side, foul_by=None) == pytest.approx(goal)
    assert reward(strategy, side, goal_by=side.other, foul_by=None) == pytest.approx(conceded)
    assert reward(strategy, side, goal_by=None, foul_by=side) == pytest.approx(foul)


@pytest.mark.parametrize("strategy", [Strategy.BALANCED, Strategy.AGGRESSIVE, Strategy.DEFENSIVE])
def test_when_opponent_fouls_or_puck_is_stuck_expect_zero(strategy):
    assert reward(strategy, L, goal_by=None, foul_by=R) == 0.0
    assert reward(strategy, L, goal_by=None, foul_by=None) == 0.0


def test_when_strategy_has_no_reward_expect_clear_error():
    with pytest.raises(ValueError, match="no reward"):
        reward(Strategy.BASELINE, L, goal_by=L, foul_by=None)

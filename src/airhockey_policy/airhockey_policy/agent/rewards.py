"""Sparse rewards per strategy (docs/agent.md#rewards): only score-affecting terminal events.

The opponent's fouls give nothing (they depend on the opponent, an ambiguous credit), and a
stuck-puck reset gives 0.
"""

from __future__ import annotations

from dataclasses import dataclass

from airhockey_description.frames import Side
from airhockey_description.types import Strategy


@dataclass(frozen=True)
class RewardWeights:
    goal: float  # the learner scores
    conceded: float  # the opponent scores
    own_foul: float  # the learner's foul


REWARDS: dict[Strategy, RewardWeights] = {
    Strategy.BALANCED: RewardWeights(goal=2.0 / 3.0, conceded=-1.0, own_foul=-1.0 / 3.0),
    Strategy.AGGRESSIVE: RewardWeights(goal=1.0, conceded=-1.0, own_foul=-1.0 / 3.0),
    Strategy.DEFENSIVE: RewardWeights(goal=0.0, conceded=-1.0, own_foul=-1.0 / 3.0),
}


def reward(strategy: Strategy, side: Side, goal_by: Side | None, foul_by: Side | None) -> float:
    """Reward of the learner playing `side` for one step's events."""
    try:
        w = REWARDS[Strategy(strategy)]
    except (KeyError, ValueError):
        names = [s.name.lower() for s in REWARDS]
        raise ValueError(f"no reward for strategy {strategy!r}; use one of {names}") from None
    r = 0.0
    if goal_by is side:
        r += w.goal
    elif goal_by is side.other:
        r += w.conceded
    if foul_by is side:
        r += w.own_foul
    return r

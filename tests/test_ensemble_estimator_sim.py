"""The ensemble's observation-only score estimate against the simulator's own count.

Both arms hold (no commands), so the events are scripted: a shot into one goal, then pucks left
to rest until the foul rule fires. Each arm's estimator sees only that arm's observations.
"""

import numpy as np
import pytest
from airhockey_description.frames import Side
from airhockey_description.types import Strategy
from airhockey_policy.agent.observation import detect_puck_reset
from airhockey_policy.ensemble.estimator import ResetCause, ScoreEstimator
from airhockey_sim_bridge.sim.match import MatchConfig, MatchEnv

FOUL_STEPS = 800  # 15 s of fault timer (750 steps) and a margin


@pytest.mark.parametrize("direction", [1.0, -1.0])
def test_when_a_goal_then_two_fouls_happen_in_sim_expect_estimates_match_the_sim(direction):
    env = MatchEnv(MatchConfig(steps=1 + 60 + 2 * FOUL_STEPS), seed=3)
    # Shot along y = 0.11: inside the goal mouth, clear of the holding mallets at y = 0.
    obs = env.reset(
        puck_position=np.array([0.3 * direction, 0.11]),
        puck_velocity=np.array([2.0 * direction, 0.0]),
    )
    estimators = {side: ScoreEstimator() for side in Side}
    causes: dict[Side, list[ResetCause]] = {side: [] for side in Side}
    for side in Side:
        estimators[side].start(obs[side])
    sim_resets = 0
    while True:
        result = env.step({Side.LEFT: None, Side.RIGHT: None})
        sim_resets += result.events.reset_reason is not None
        for side in Side:
            new = result.observations[side]
            if detect_puck_reset(obs[side], new):
                causes[side].append(estimators[side].puck_reset(obs[side], new, Strategy.BALANCED))
            else:
                estimators[side].observe(new, Strategy.BALANCED)
        obs = result.observations
        if result.events.match_over:
            break
    game = result.game
    assert sim_resets >= 3  # the goal and both fouls happened
    for side in Side:
        est = estimators[side].estimate
        assert len(causes[side]) == sim_resets
        assert (est.goals_for, est.goals_against) == (game.goals[side], game.goals[side.other])
        assert (est.own_fouls, est.opponent_fouls) == (game.faults[side], game.faults[side.other])
        assert est.score == (game.score[side], game.score[side.other])
    scorer = Side.LEFT if direction > 0 else Side.RIGHT
    assert causes[scorer][0] is ResetCause.GOAL_FOR
    assert causes[scorer.other][0] is ResetCause.GOAL_AGAINST

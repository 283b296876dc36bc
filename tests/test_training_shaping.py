"""Potential-based reward shaping (cpu preset): what it pays, and that an episode's shaping
telescopes to -phi(s0), so the optimal policy is the sparse rewards' one."""

from __future__ import annotations

import numpy as np
import pytest
from airhockey_description.types import Strategy
from airhockey_policy.hold import HoldPolicy
from airhockey_training.env import EnvConfig, TrainingEnv
from airhockey_training.shaping import FAULT_TIMER, PUCK_X, Shaping


def obs_with(puck_x: float, timer: float) -> np.ndarray:
    obs = np.zeros(40)
    obs[PUCK_X], obs[FAULT_TIMER] = puck_x, timer
    return obs


def test_when_puck_moves_towards_the_opponent_expect_positive_shaping():
    shaping = Shaping(scale=0.5, discount=1.0)
    assert shaping.reward(obs_with(-0.5, -0.2), obs_with(0.1, 0.0), False) > 0.0
    assert shaping.reward(obs_with(0.1, 0.0), obs_with(-0.5, -0.2), False) < 0.0


def test_when_puck_lingers_on_own_half_expect_negative_shaping_as_the_foul_timer_runs():
    shaping = Shaping(scale=0.5, discount=1.0)
    assert shaping.reward(obs_with(-0.5, -0.40), obs_with(-0.5, -0.41), False) < 0.0


def test_when_step_is_terminal_expect_potential_dropped_to_zero():
    shaping = Shaping(scale=0.5, discount=0.99)
    before = obs_with(0.9, 0.1)
    assert shaping.reward(before, obs_with(1.0, 0.2), True) == pytest.approx(
        -shaping.potential(before)
    )


def test_when_shaping_is_off_expect_zero_and_bad_scale_refused():
    assert Shaping().reward(obs_with(-1, -1), obs_with(1, 1), False) == 0.0
    with pytest.raises(ValueError, match="shaping scale"):
        Shaping(scale=float("nan"))


@pytest.mark.slow
def test_when_episode_ends_at_a_foul_expect_shaped_rewards_to_sum_to_sparse_minus_phi0():
    shaping = Shaping(scale=0.5, discount=1.0)  # discount 1: the sum telescopes exactly
    env = TrainingEnv(
        EnvConfig(strategy=Strategy.BALANCED, match_steps=2000, shaping=shaping),
        lambda: ("hold", HoldPolicy()),
        seed=4,
    )
    obs0 = env.reset()
    total, out = 0.0, None
    for _ in range(1000):  # nobody touches the puck: a foul ends the episode
        out = env.step(np.zeros(2))
        total += out.reward
        if out.is_last:
            break
    assert out is not None and out.is_terminal
    assert out.episode_reward in (0.0, pytest.approx(-1 / 3))  # logs keep the sparse reward
    assert total == pytest.approx(out.episode_reward - shaping.potential(obs0), abs=1e-9)

"""The training env: episodes end at puck resets, strategy rewards, learner-only noise."""

from __future__ import annotations

import numpy as np
import pytest
from airhockey_description.types import Strategy
from airhockey_policy.hold import HoldPolicy
from airhockey_training.env import EnvConfig, TrainingEnv


def test_when_reset_is_given_a_puck_spot_expect_the_puck_there_at_rest_on_either_side():
    spot = np.array([1.1, -0.2])  # the learner's robot frame: its own half
    sides = set()
    for seed in range(6):
        env = TrainingEnv(EnvConfig(), lambda: ("hold", HoldPolicy()), seed=seed)
        env.reset(puck_spot=spot)
        view = env.learner_view
        np.testing.assert_allclose(view.puck_position, spot, atol=0.01)  # observation noise
        np.testing.assert_allclose(view.puck_velocity[:2], 0.0, atol=1e-9)
        sides.add(env.side)
    assert len(sides) == 2


@pytest.mark.slow
def test_when_puck_rests_until_a_foul_expect_terminal_episode_with_the_fouls_reward():
    env = TrainingEnv(
        EnvConfig(strategy=Strategy.BALANCED, match_steps=2000),
        lambda: ("hold", HoldPolicy()),
        seed=4,
    )
    obs = env.reset()
    assert obs.shape == (40,) and np.all(np.abs(obs) <= 1.0)
    side = env.side
    # Only the learner's arm observes with noise / loss of tracking.
    assert env._match.config.noise[side].enabled
    assert not env._match.config.noise[side.other].enabled
    out = None
    for _ in range(1000):  # nobody touches the puck: a foul after 15 s (750 steps)
        out = env.step(np.zeros(2))
        if out.is_last:
            break
    assert out is not None and out.is_last and out.is_terminal
    assert 740 <= out.episode_length <= 770
    faults = env._match.status().faults
    learner_fouled = faults[side] == 1
    assert faults[side] + faults[side.other] == 1
    assert out.reward == pytest.approx(-1 / 3 if learner_fouled else 0.0)
    assert out.episode_reward == pytest.approx(out.reward)
    assert out.opponent == "hold"
    # The terminal view still shows the fouled puck (on its half); the next episode the new one.
    fouled_half = -1.0 if learner_fouled else 1.0
    assert np.sign(out.obs[26]) == fouled_half
    first = env.reset()
    assert first[0] == pytest.approx(0.0)  # fault timer restarts with the new puck
    np.testing.assert_allclose(first[8:28].reshape(10, 2), np.tile(first[26:28], (10, 1)))


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["inverse", "target"])
def test_when_demonstrator_plays_the_learner_arm_expect_puck_returned_and_no_own_foul(mode):
    from airhockey_training.demonstrator import BaselineDemonstrator

    env = TrainingEnv(
        EnvConfig(strategy=Strategy.BALANCED, match_steps=2000),
        lambda: ("hold", HoldPolicy()),
        seed=0,
    )
    demo = BaselineDemonstrator(env, mode)
    obs, first, rewards = env.reset(), True, []
    for _ in range(1700):
        action = demo.act(obs[None], np.array([first]))
        assert action.shape == (1, 2) and np.all(np.abs(action) <= 1.0)
        out = env.step(action[0])
        first = out.is_last
        if out.is_last:
            rewards.append(out.episode_reward)
        obs = env.reset() if out.is_last else out.obs
    faults = env._match.status().faults
    # The baseline, acting through the learner's EMA filter, keeps sending the puck over:
    # the hold opponent fouls, the learner's side never does.
    assert faults[env.side] == 0 and faults[env.side.other] >= 1
    assert len(rewards) >= 1 and all(r == 0.0 for r in rewards)

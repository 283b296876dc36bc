"""Curriculum starts: rest spots all over the learner's half replace some rules placements."""

from __future__ import annotations

import numpy as np
import pytest
from airhockey_description.frames import BASE_FRAMES, Side
from airhockey_description.geometry import TABLE
from airhockey_policy.hold import HoldPolicy
from airhockey_training.config import TrainConfig
from airhockey_training.env import EnvConfig, TrainingEnv
from airhockey_training.starts import CurriculumStarts


def _env(share: float, seed: int = 1) -> TrainingEnv:
    config = EnvConfig(match_steps=4000, starts=CurriculumStarts(share))
    return TrainingEnv(config, lambda: ("hold", HoldPolicy()), seed=seed)


def _true_puck(env: TrainingEnv) -> np.ndarray:
    return env._match.puck_state().position[:2].copy()


def test_when_spots_are_drawn_expect_them_on_that_half_inside_the_rims_and_beyond_the_start_area():
    starts = CurriculumStarts(1.0)
    rng = np.random.default_rng(0)
    for side in Side:
        spots = np.array([starts.spot(side, rng) for _ in range(2000)])
        distance = side.sign * spots[:, 0]
        assert np.all(distance >= 0.2)
        assert np.all(distance <= TABLE.half_length - TABLE.puck_radius)
        assert np.all(np.abs(spots[:, 1]) <= TABLE.half_width - TABLE.puck_radius)
        # the corners beside the own goal, which the rules never use (0.2-0.7 m, |y| <= 0.39)
        beyond = (distance > 0.7) | (np.abs(spots[:, 1]) > 0.39)
        assert beyond.mean() > 0.4


def test_when_share_is_one_expect_every_episode_to_start_at_rest_on_the_learners_half():
    env = _env(1.0)
    for _ in range(3):
        env.reset()
        puck = _true_puck(env)
        assert np.sign(puck[0]) == env.side.sign
        np.testing.assert_allclose(env._match.puck_state().velocity, 0.0)
        seen = env.learner_view.puck_position  # the learner's (noisy) view, robot frame
        expected = BASE_FRAMES[env.side].to_robot(np.array([*puck, 0.0]))[:2]
        np.testing.assert_allclose(seen, expected, atol=0.02)
        for _ in range(800):  # hold never touches it: the learner's own foul ends the episode
            out = env.step(np.zeros(2))
            if out.is_last:
                break
        assert out.is_terminal and out.reward == pytest.approx(-1 / 3)


def test_when_share_is_zero_expect_the_rules_placements_unchanged():
    plain = TrainingEnv(EnvConfig(match_steps=4000), lambda: ("hold", HoldPolicy()), seed=1)
    off = _env(0.0)
    np.testing.assert_array_equal(plain.reset(), off.reset())
    np.testing.assert_array_equal(_true_puck(plain), _true_puck(off))


def test_when_an_episode_is_truncated_expect_the_puck_left_where_it_is():
    config = EnvConfig(match_steps=4000, max_episode_steps=20, starts=CurriculumStarts(1.0))
    env = TrainingEnv(config, lambda: ("hold", HoldPolicy()), seed=2)
    env.reset()
    for _ in range(20):
        out = env.step(np.zeros(2))
    assert out.is_last and not out.is_terminal
    before = _true_puck(env)
    env.reset()
    np.testing.assert_array_equal(_true_puck(env), before)


@pytest.mark.parametrize("share", [-0.1, 1.5, float("nan")])
def test_when_share_is_outside_zero_to_one_expect_a_clear_error(share):
    with pytest.raises(ValueError, match="curriculum start share"):
        CurriculumStarts(share)
    config = TrainConfig(curriculum_starts=share)
    with pytest.raises(ValueError, match="curriculum start share"):
        config.validate()

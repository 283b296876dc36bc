"""The memoryless push rule: a target from the mallet and puck positions alone."""

from __future__ import annotations

import numpy as np
import pytest
from airhockey_description.types import Strategy
from airhockey_policy.baseline.planner import CONTACT_DISTANCE, GOAL_X
from airhockey_policy.hold import HoldPolicy
from airhockey_training.config import TrainConfig
from airhockey_training.env import EnvConfig, TrainingEnv
from airhockey_training.pusher import RIM_Y, PushConfig, push_config, push_target
from airhockey_training.starts import CurriculumStarts

PUCK = np.array([1.0, 0.0])  # on the learner's half, straight in front of the opponent goal


def test_when_mallet_is_behind_on_the_line_expect_the_target_driven_past_the_puck():
    mallet = PUCK - np.array([CONTACT_DISTANCE + 0.05, 0.01])
    target = push_target(mallet, PUCK, PushConfig(through=0.15))
    np.testing.assert_allclose(target, PUCK + np.array([0.15, 0.0]), atol=1e-12)


def test_when_puck_is_off_centre_expect_the_push_aimed_at_the_goal_centre():
    puck = np.array([1.0, 0.3])
    u = np.array([GOAL_X, 0.0]) - puck
    u /= np.hypot(*u)
    target = push_target(puck - u * 0.12, puck)
    direction = (target - puck) / np.hypot(*(target - puck))
    np.testing.assert_allclose(direction, u, atol=1e-12)


def test_when_mallet_is_behind_but_off_the_line_expect_the_line_up_point_behind_the_puck():
    mallet = PUCK + np.array([-0.2, 0.1])
    target = push_target(mallet, PUCK, PushConfig(behind=0.03))
    np.testing.assert_allclose(target, PUCK - np.array([CONTACT_DISTANCE + 0.03, 0.0]))


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_when_mallet_is_ahead_of_the_puck_expect_it_sent_round_on_its_own_side(side):
    config = PushConfig(around=0.03)
    ahead = PUCK + np.array([0.15, side * 0.01])
    out = push_target(ahead, PUCK, config)  # first level with the puck, beside it
    assert out[0] == pytest.approx(PUCK[0])
    assert side * (out[1] - PUCK[1]) == pytest.approx(CONTACT_DISTANCE + 0.03)
    beside = PUCK + np.array([0.02, side * (CONTACT_DISTANCE + 0.03)])
    back = push_target(beside, PUCK, config)  # then back past it on that side
    assert back[0] < PUCK[0] - CONTACT_DISTANCE
    assert side * (back[1] - PUCK[1]) > CONTACT_DISTANCE


def test_when_the_rule_is_followed_from_anywhere_expect_the_mallet_to_reach_the_push():
    # Step a point mallet 1 cm at a time towards each target: from every start around the puck
    # it ends up driving through it without ever overlapping it.
    rng = np.random.default_rng(0)
    for _ in range(50):
        mallet = PUCK + rng.uniform(-0.3, 0.3, 2)
        if np.hypot(*(mallet - PUCK)) < CONTACT_DISTANCE + 0.01:
            continue
        for _ in range(200):
            target = push_target(mallet, PUCK)
            if target[0] > PUCK[0]:  # the drive-through target
                break
            step = target - mallet
            mallet = mallet + step * min(1.0, 0.01 / max(np.hypot(*step), 1e-9))
            assert np.hypot(*(mallet - PUCK)) > CONTACT_DISTANCE
        assert target[0] > PUCK[0], f"never lined up, stuck at {mallet}"


@pytest.mark.parametrize("puck_y", [0.2, -0.2])
def test_when_bank_image_is_set_expect_the_push_aimed_at_the_goal_seen_in_the_far_rims(puck_y):
    puck = np.array([1.0, puck_y])
    aim = np.array([GOAL_X, -np.sign(puck_y) * 5.0 * RIM_Y])  # away from the puck's side
    u = (aim - puck) / np.hypot(*(aim - puck))
    target = push_target(puck - u * 0.12, puck, PushConfig(bank_image=5.0, through=0.3))
    np.testing.assert_allclose(target, puck + 0.3 * u, atol=1e-12)


def test_when_bank_image_is_four_expect_the_geometric_double_bank_of_the_goal_centre():
    # Unfolding the two bounces: the goal centre mirrored in one rim, then in the other.
    mirrored_once = 2.0 * RIM_Y - 0.0
    mirrored_twice = 2.0 * (-RIM_Y) - mirrored_once
    aim = PushConfig(bank_image=4.0).aim(np.array([1.0, 0.1]))
    assert aim[1] == pytest.approx(mirrored_twice)


def test_when_push_rule_names_an_unknown_field_expect_validation_error():
    with pytest.raises(ValueError, match="no_such_field"):
        TrainConfig(demo_push=0.1, demo_push_rule={"no_such_field": 1.0}).validate()
    with pytest.raises(ValueError, match="through"):  # demo_push itself sets it
        push_config(0.1, {"through": 0.2})


def test_when_push_rule_is_set_without_demo_push_expect_validation_error():
    with pytest.raises(ValueError, match="no effect unless demo_push > 0"):
        TrainConfig(demo_push_rule={"bank_image": 5.0}).validate()


@pytest.mark.parametrize("bad", [-0.2, float("inf")])
def test_when_push_rule_value_is_negative_or_not_finite_expect_validation_error(bad):
    with pytest.raises(ValueError, match="finite and >= 0"):
        TrainConfig(demo_push=0.1, demo_push_rule={"behind": bad}).validate()


@pytest.mark.parametrize("bad", [-0.1, float("nan"), 0.6])
def test_when_demo_push_is_out_of_range_expect_validation_error(bad):
    with pytest.raises(ValueError, match="demo_push"):
        TrainConfig(demo_push=bad).validate()


@pytest.mark.slow
def test_when_demonstrator_pushes_resting_pucks_expect_them_cleared_without_own_fouls():
    from airhockey_training.demonstrator import BaselineDemonstrator

    config = EnvConfig(strategy=Strategy.BALANCED, match_steps=20_000, starts=CurriculumStarts(1.0))
    env = TrainingEnv(config, lambda: ("hold", HoldPolicy()), seed=3)
    demo = BaselineDemonstrator(env, "target", {"line_up_tolerance": 0.15}, push=0.15)
    cleared = 0
    for _ in range(6):  # six rest spots anywhere on the learner's half, corners included
        obs, first = env.reset(), True
        for _ in range(700):  # under the 750-step foul
            out = env.step(demo.act(obs[None], np.array([first]))[0])
            obs, first = out.obs, False
            if env.side.sign * env._match.puck_state().position[0] < 0.0:  # on the far half
                cleared += 1
                break
        while not out.is_last:  # let hold foul; the next puck is placed on the learner's half
            out = env.step(demo.act(obs[None], np.array([False]))[0])
            obs = out.obs
    assert cleared == 6
    assert env._match.status().faults[env.side] == 0


def test_when_baseline_would_smash_expect_the_demonstrators_label_to_be_the_push_target():
    from airhockey_policy.agent.action import normalise
    from airhockey_policy.baseline.tactics import Tactic
    from airhockey_training.demonstrator import BaselineDemonstrator

    config = EnvConfig(strategy=Strategy.BALANCED, match_steps=5000, starts=CurriculumStarts(1.0))
    env = TrainingEnv(config, lambda: ("hold", HoldPolicy()), seed=5)
    demo = BaselineDemonstrator(env, "target", push=0.15)
    obs, first, pushed = env.reset(), True, 0
    for _ in range(60):
        action = demo.act(obs[None], np.array([first]))[0]
        if demo.policy.tactic in (Tactic.SMASH, Tactic.PREPARE):
            view = env.learner_view
            mallet = env.kin.fk(np.asarray(view.joint_positions))[:2]
            rule = push_target(mallet, np.asarray(view.puck_position)[:2], PushConfig(through=0.15))
            np.testing.assert_allclose(action, normalise(rule, Strategy.BALANCED), atol=1e-6)
            pushed += 1
        out = env.step(action)
        obs, first = out.obs, False
    assert pushed > 20


def test_when_a_run_used_a_bank_push_rule_expect_its_model_card_to_name_it():
    from airhockey_training.shipping import _cloning

    config = {
        "dreamer": {"bc_scale": 1.0},
        "expert_labels": True,
        "demo_action": "target",
        "demo_push": 0.3,
        "demo_push_rule": {"bank_image": 5, "behind": 0.2},
    }
    text = _cloning(config)
    assert "demo_push=0.3" in text and "demo_push_rule bank_image=5, behind=0.2" in text
    assert "demo_push_rule" not in _cloning({**config, "demo_push_rule": {}})

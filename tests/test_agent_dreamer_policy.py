"""DreamerPolicy: checkpoint directory -> observation -> network -> EMA -> workspace target."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from airhockey_description.limits import Q0
from airhockey_description.types import ArmObservation, Strategy
from airhockey_description.workspaces import WORKSPACES
from airhockey_policy.agent.dreamer_policy import DreamerPolicy
from airhockey_policy.agent.policy_files import write_policy_dir
from airhockey_policy.dreamer.agent import DreamerAgent
from airhockey_policy.dreamer.checkpoint import save_checkpoint
from airhockey_policy.dreamer.config import preset

TINY = {"deter": 32, "hidden": 8, "classes": 4, "stoch": 4, "units": 16, "blocks": 4, "bins": 15}


@pytest.fixture(scope="module")
def policy_dir(tmp_path_factory):
    agent = DreamerAgent(preset("size1m", **TINY), 40, 2, device="cpu", seed=0)
    root = tmp_path_factory.mktemp("ckpt")
    return write_policy_dir(root / "p", "defensive", lambda p: save_checkpoint(p, agent))


def obs(puck=(1.0, 0.1), t=0.0, step=0, v=(0.5, 0.0)):
    return ArmObservation(
        puck_position=np.array(puck),
        puck_yaw=0.2,
        puck_velocity=np.array([v[0], v[1], 0.0]),
        puck_tracked=True,
        joint_positions=Q0.copy(),
        joint_velocities=np.zeros(7),
        opponent_mallet=np.array([2.3, 0.0, 0.1645]),
        time=t,
        step=step,
    )


def play(policy, seq):
    policy.reset(seq[0])
    return np.array([policy.act(o).position for o in seq])


def test_when_policy_acts_expect_targets_in_its_strategy_workspace(policy_dir):
    policy = DreamerPolicy(policy_dir)
    assert policy.strategy is Strategy.DEFENSIVE
    seq = [obs(puck=(1.0 + 0.01 * k, 0.1), t=0.02 * k, step=k) for k in range(20)]
    targets = play(policy, seq)
    ws = WORKSPACES[Strategy.DEFENSIVE]
    assert np.all((targets[:, 0] >= ws.x_min) & (targets[:, 0] <= ws.x_max))
    assert np.all(np.abs(targets[:, 1]) <= ws.y_max)
    # EMA seeded at the mallet (ee at x = 0.65): the first target is close to it.
    assert abs(targets[0, 0] - 0.65) < 0.25 * (ws.x_max - ws.x_min)


def test_when_reset_between_episodes_expect_identical_replay_of_the_same_inputs(policy_dir):
    policy = DreamerPolicy(policy_dir, deterministic=True)
    seq = [obs(puck=(1.0, 0.1 + 0.01 * k), t=0.02 * k, step=k) for k in range(10)]
    first = play(policy, seq)
    second = play(policy, seq)
    np.testing.assert_allclose(first, second)


def test_when_observation_is_nan_expect_finite_target(policy_dir):
    policy = DreamerPolicy(policy_dir)
    policy.reset(obs())
    bad = dataclasses.replace(obs(t=0.02, step=1), puck_position=np.array([np.nan, np.inf]))
    assert np.all(np.isfinite(policy.act(bad).position))


def test_when_policy_dir_is_missing_expect_clear_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        DreamerPolicy(tmp_path / "nothing")

"""Behaviour cloning of demonstrated replay steps (the `bc_scale` option, off in the recipe)."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from airhockey_policy.dreamer.agent import DreamerAgent, bc_weights
from airhockey_policy.dreamer.distributions import BoundedNormal
from airhockey_policy.dreamer.replay import Replay
from dreamer_fixtures import (
    ACT,
    OBS,
    one_torch_thread,  # noqa: F401 (autouse fixture)
    tiny_config,
)

DEMO_ACTION = np.array([0.6, -0.4], np.float32)


def _replay(cfg, demo: bool, steps: int = 160) -> Replay:
    """Two envs of sine observations; every action is DEMO_ACTION, flagged as demonstrated
    or not."""
    replay = Replay(cfg, OBS, ACT, n_envs=2, seed=0)
    for e in range(2):
        for t in range(steps):
            k = t % 40
            obs = np.sin(0.3 * k + np.arange(OBS) + e).astype(np.float32)
            label = DEMO_ACTION if demo else None
            replay.add(e, obs, DEMO_ACTION, 0.0, k == 0, k == 39, False, demo_action=label)
    return replay


def _actor_mean(agent: DreamerAgent, replay: Replay) -> np.ndarray:
    """The actor's mean action over the posterior features of a replayed batch."""
    with torch.no_grad():
        _, _, post = agent.loss(replay.sample(8))
        cfg = agent.config
        dist = BoundedNormal(agent.actor.net(post.feat), cfg.minstd, cfg.maxstd)
    return dist.mean.reshape(-1, ACT).mean(0).numpy()


@pytest.mark.parametrize(("demo", "expect_cloned"), [(True, True), (False, False)])
def test_when_bc_is_on_expect_actor_to_clone_only_demonstrated_actions(demo, expect_cloned):
    cfg = tiny_config(bc_scale=1.0)
    agent = DreamerAgent(cfg, OBS, ACT, seed=0)
    replay = _replay(cfg, demo)
    before = _actor_mean(agent, replay)
    metrics = [agent.update(replay) for _ in range(60)]
    after = _actor_mean(agent, replay)
    err_before = np.abs(before - DEMO_ACTION).max()
    err_after = np.abs(after - DEMO_ACTION).max()
    if expect_cloned:
        assert err_before > 0.35 and err_after < 0.1, (before, after)
        assert metrics[-1]["loss_bc"] < metrics[0]["loss_bc"]
        assert metrics[-1]["demo_fraction"] > 0.9
    else:
        assert err_after > 0.35, after  # nothing demonstrated: nothing cloned
        assert all(m["loss_bc"] == 0.0 for m in metrics)


def test_when_bc_is_off_expect_no_bc_loss_term():
    cfg = tiny_config()
    agent = DreamerAgent(cfg, OBS, ACT, seed=0)
    metrics = agent.update(_replay(cfg, demo=True))
    assert "loss_bc" not in metrics


@pytest.mark.parametrize("value", [-0.1, float("nan"), float("inf")])
def test_when_bc_scale_is_invalid_expect_clear_error(value):
    with pytest.raises(ValueError, match="bc_scale"):
        tiny_config(bc_scale=value)


@pytest.mark.parametrize("value", [-1.0, float("nan"), float("inf")])
def test_when_bc_keyframe_is_invalid_expect_clear_error(value):
    with pytest.raises(ValueError, match="bc_keyframe"):
        tiny_config(bc_keyframe=value)


def test_when_label_departs_from_previous_action_expect_keyframe_weight():
    # One sequence of 4 steps: a first step, a copy of the previous action, a 0.5 change, and
    # an unlabelled step with a large change.
    demo = torch.tensor([[True, True, True, False]])
    label = torch.tensor([[[0.9, 0.0], [0.2, 0.1], [0.5, -0.3], [1.0, 1.0]]])
    prev = torch.tensor([[[-0.9, 0.0], [0.2, 0.1], [0.2, 0.1], [-1.0, -1.0]]])
    first = torch.tensor([[True, False, False, False]])
    weight = bc_weights(demo, label, prev, first, keyframe=2.0)
    assert torch.allclose(weight, torch.tensor([[1.0, 1.0, 2.0, 0.0]]))
    uniform = bc_weights(demo, label, prev, first, keyframe=0.0)
    assert torch.equal(uniform, demo.float())


def test_when_keyframe_weighting_is_on_expect_actor_still_clones():
    cfg = tiny_config(bc_scale=1.0, bc_keyframe=4.0)
    agent = DreamerAgent(cfg, OBS, ACT, seed=0)
    replay = _replay(cfg, demo=True)
    for _ in range(60):
        metrics = agent.update(replay)
    assert np.abs(_actor_mean(agent, replay) - DEMO_ACTION).max() < 0.1
    assert np.isfinite(metrics["loss_bc"])


def test_when_demonstrated_action_is_malformed_expect_rejected():
    replay = Replay(tiny_config(), OBS, ACT, n_envs=1)
    obs = np.zeros(OBS, np.float32)
    for label in (np.array([np.nan, 0.0]), np.zeros(3)):
        with pytest.raises(ValueError, match="demonstrated action"):
            replay.add(0, obs, np.zeros(ACT), 0.0, True, False, False, demo_action=label)
    assert len(replay) == 0


def test_when_replay_is_saved_and_loaded_expect_demo_labels_kept(tmp_path):
    cfg = tiny_config()
    replay = _replay(cfg, demo=True, steps=50)
    replay.save(tmp_path / "replay.npz")
    fresh = Replay(cfg, OBS, ACT, n_envs=2, seed=0)
    fresh.load(tmp_path / "replay.npz")
    assert fresh.data["demo"][:, :50].all() and not fresh.data["demo"][:, 50:].any()
    assert np.array_equal(fresh.data["demo_action"][:, :50], replay.data["demo_action"][:, :50])

"""The learner: preset sizes, train-ratio accounting, and learning on fixed data."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from airhockey_policy.dreamer.agent import DreamerAgent, TrainRatio
from airhockey_policy.dreamer.config import DreamerConfig, preset
from dreamer_fixtures import (
    ACT,
    OBS,
    filled_replay,
    one_torch_thread,  # noqa: F401 (autouse fixture)
    tiny_config,
)


@pytest.mark.parametrize(("name", "expected"), [("size1m", 0.64e6), ("size12m", 9.74e6)])
def test_when_preset_is_built_for_airhockey_dims_expect_reference_parameter_count(name, expected):
    count = DreamerAgent(preset(name), obs_dim=40, act_dim=2).param_count()
    assert abs(count - expected) / expected < 0.01, count


def test_when_preset_or_field_is_unknown_expect_clear_error():
    with pytest.raises(ValueError, match="unknown preset"):
        preset("size3m")
    with pytest.raises(ValueError, match="unknown DreamerConfig fields"):
        preset("size1m", horizon=50)
    with pytest.raises(ValueError, match="divisible"):
        preset("size1m", deter=100)


def test_when_config_round_trips_through_dict_expect_equal():
    cfg = preset("size12m", imag_horizon=50)
    assert DreamerConfig.from_dict(cfg.to_dict()) == cfg
    assert cfg.imag_horizon == 50 and cfg.deter == 2048


def test_when_train_ratio_is_512_with_16x64_batches_expect_one_update_per_two_steps():
    ratio = TrainRatio(512.0, 16 * 64)
    due = [ratio(1) for _ in range(10)]
    assert due == [0, 1] * 5
    assert ratio(1000) == 500
    assert math.isclose(preset("size1m").updates_per_env_step, 0.5)


def test_when_updating_on_fixed_data_expect_world_model_loss_to_fall():
    cfg = tiny_config()
    agent = DreamerAgent(cfg, OBS, ACT, seed=0)
    replay = filled_replay(cfg, steps=160)
    losses = [agent.update(replay)["loss_wm"] for _ in range(40)]
    assert all(np.isfinite(losses))
    first, last = np.mean(losses[:5]), np.mean(losses[-5:])
    assert last < 0.7 * first, (first, last)


def test_when_updating_expect_all_parameter_groups_to_change_and_latents_written():
    cfg = tiny_config()
    agent = DreamerAgent(cfg, OBS, ACT, seed=0)
    replay = filled_replay(cfg)
    before = {k: [p.clone() for p in m.parameters()] for k, m in agent.modules().items()}
    for _ in range(3):
        metrics = agent.update(replay)
    for name in ("wm", "actor", "critic", "slow_critic"):
        after = list(agent.modules()[name].parameters())
        assert any(not torch.equal(a, b) for a, b in zip(after, before[name], strict=True)), name
    assert replay.data["has_latent"].any()
    assert agent.updates == 3 and np.isfinite(metrics["loss_total"])


def test_when_seeded_twice_expect_identical_updates():
    cfg = tiny_config()
    runs = []
    for _ in range(2):
        agent = DreamerAgent(cfg, OBS, ACT, seed=11)
        replay = filled_replay(cfg, seed=2)
        runs.append([agent.update(replay)["loss_total"] for _ in range(3)])
    assert runs[0] == runs[1]


def test_when_horizon_and_imag_last_change_expect_update_still_finite():
    cfg = tiny_config(imag_horizon=6, imag_last=3, replay_context=0)
    agent = DreamerAgent(cfg, OBS, ACT, seed=0)
    metrics = agent.update(filled_replay(cfg))
    assert all(np.isfinite(v) for v in metrics.values())

"""Inference: seeded determinism, per-env state and reset, bad input, TorchScript export."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from airhockey_policy.dreamer.agent import DreamerAgent
from airhockey_policy.dreamer.checkpoint import save_checkpoint
from airhockey_policy.dreamer.inference import Policy
from dreamer_fixtures import (
    ACT,
    OBS,
    one_torch_thread,  # noqa: F401 (autouse fixture)
    tiny_config,
)


@pytest.fixture(scope="module")
def agent() -> DreamerAgent:
    agent = DreamerAgent(tiny_config(), OBS, ACT, seed=3)
    with torch.no_grad():  # a non-trivial actor output so actions differ between states
        agent.actor.net.out.weight.normal_(0.0, 1.0)
    return agent


def _rollout(policy: Policy, steps: int = 12, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    out = []
    for t in range(steps):
        obs = rng.uniform(-1, 1, (policy.n_envs, OBS)).astype(np.float32)
        out.append(policy.act(obs, np.full(policy.n_envs, t == 0)))
    return np.stack(out)


def test_when_seeded_twice_expect_identical_stochastic_actions(agent):
    a = _rollout(Policy(agent, n_envs=3, seed=7))
    b = _rollout(Policy(agent, n_envs=3, seed=7))
    c = _rollout(Policy(agent, n_envs=3, seed=8))
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


def test_when_acting_expect_shape_and_actions_within_unit_box(agent):
    actions = _rollout(Policy(agent, n_envs=4, seed=0), steps=30)
    assert actions.shape == (30, 4, ACT) and actions.dtype == np.float32
    assert np.abs(actions).max() <= 1.0


def test_when_one_env_is_reset_expect_only_its_state_cleared(agent):
    policy = Policy(agent, n_envs=2, seed=0, deterministic=True)
    _rollout(policy, steps=5)
    kept = policy.deter[1].clone()
    policy.reset([0])
    obs = np.zeros((2, OBS), np.float32)
    policy.act(obs)
    fresh = Policy(agent, n_envs=2, seed=0, deterministic=True)
    fresh.act(obs)
    assert torch.equal(policy.deter[0], fresh.deter[0])
    assert not torch.equal(policy.deter[1], fresh.deter[1])
    assert not torch.equal(policy.deter[1], kept)  # env 1 kept evolving from its own state


def test_when_batched_expect_each_env_to_match_its_own_single_env_policy(agent):
    rng = np.random.default_rng(1)
    obs = rng.uniform(-1, 1, (6, 2, OBS)).astype(np.float32)
    both = Policy(agent, n_envs=2, deterministic=True)
    single = Policy(agent, n_envs=1, deterministic=True)
    for t in range(6):
        a2 = both.act(obs[t])
        a1 = single.act(obs[t, 1:])
        assert np.allclose(a2[1], a1[0], atol=1e-5)


def test_when_obs_is_nonfinite_expect_finite_actions_and_a_count(agent):
    policy = Policy(agent, n_envs=1, deterministic=True)
    bad = np.full((1, OBS), np.nan, np.float32)
    bad[0, 0] = np.inf
    action = policy.act(bad)
    assert np.isfinite(action).all() and policy.bad_inputs == 1
    assert torch.isfinite(policy.deter).all()
    zeros = Policy(agent, n_envs=1, deterministic=True).act(np.zeros((1, OBS), np.float32))
    assert np.array_equal(action, zeros)  # non-finite values are read as 0


def test_when_obs_is_out_of_range_expect_same_action_as_clipped_obs(agent):
    huge = Policy(agent, n_envs=1, deterministic=True).act(np.full((1, OBS), 1e9, np.float32))
    edge = Policy(agent, n_envs=1, deterministic=True).act(np.full((1, OBS), 1.0, np.float32))
    assert np.array_equal(huge, edge)


def test_when_obs_has_wrong_shape_expect_clear_error(agent):
    policy = Policy(agent, n_envs=2)
    with pytest.raises(ValueError, match="obs must have shape"):
        policy.act(np.zeros((2, OBS + 1), np.float32))
    with pytest.raises(ValueError, match="is_first must have shape"):
        policy.act(np.zeros((2, OBS), np.float32), np.zeros(3, bool))


def test_when_loaded_from_checkpoint_expect_same_actions_as_from_agent(agent, tmp_path):
    save_checkpoint(tmp_path / "a.pt", agent)
    a = _rollout(Policy(agent, n_envs=2, seed=4))
    b = _rollout(Policy(tmp_path / "a.pt", n_envs=2, seed=4))
    assert np.allclose(a, b, atol=1e-6)


def test_when_exported_to_torchscript_expect_same_step_outputs(agent, tmp_path):
    policy = Policy(agent, n_envs=2, deterministic=True)
    path = tmp_path / "policy.ts"
    policy.export_torchscript(path)
    traced = torch.jit.load(str(path))
    g = torch.Generator().manual_seed(0)
    cfg = agent.config
    args = (
        torch.rand(2, OBS, generator=g) * 2 - 1,
        torch.randn(2, cfg.deter, generator=g),
        torch.zeros(2, cfg.stoch_flat),
        torch.zeros(2, ACT),
        torch.ones(2, 1),
        torch.rand(2, cfg.stoch, cfg.classes, generator=g),
        torch.zeros(2, ACT),
    )
    with torch.no_grad():
        for got, want in zip(traced(*args), policy.step_module(*args), strict=True):
            assert torch.allclose(got, want, atol=1e-6)

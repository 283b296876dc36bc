"""Tiny DreamerV3 configs and synthetic replays shared by the tests/test_dreamer_*.py files."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest
import torch
from airhockey_policy.dreamer.config import DreamerConfig, preset
from airhockey_policy.dreamer.replay import Replay

OBS, ACT = 6, 2


@pytest.fixture(autouse=True)
def one_torch_thread() -> Iterator[None]:
    """Tiny models run fastest on one thread; on a loaded 2-core host two threads spin."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def tiny_config(**overrides: object) -> DreamerConfig:
    """A few-thousand-parameter model with the reference structure (fast on CPU)."""
    values = {
        "deter": 32,
        "hidden": 16,
        "classes": 4,
        "stoch": 4,
        "units": 16,
        "blocks": 4,
        "bins": 31,
        "batch_size": 4,
        "batch_length": 8,
        "imag_horizon": 3,
        "replay_capacity": 4_000,
        "warmup": 0,
        "lr": 1e-3,
    }
    values.update(overrides)
    return preset("size1m", **values)


def filled_replay(cfg: DreamerConfig, steps: int = 120, n_envs: int = 2, seed: int = 0) -> Replay:
    """Sine-wave observations driven by the actions, episodes of 40 steps, reward = obs[0]."""
    rng = np.random.default_rng(seed)
    replay = Replay(cfg, OBS, ACT, n_envs=n_envs, seed=seed)
    for e in range(n_envs):
        phase = rng.uniform(0, 2 * np.pi)
        for t in range(steps):
            k = t % 40
            obs = np.sin(phase + 0.3 * k + np.arange(OBS)).astype(np.float32)
            action = rng.uniform(-1, 1, ACT).astype(np.float32)
            replay.add(e, obs, action, float(obs[0]) if k else 0.0, k == 0, k == 39, False)
    return replay

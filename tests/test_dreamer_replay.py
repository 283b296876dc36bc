"""Replay: chunk sampling, latent write-back, step and memory caps, save/load."""

from __future__ import annotations

import numpy as np
import pytest
from airhockey_policy.dreamer.replay import Replay
from dreamer_fixtures import (
    ACT,
    OBS,
    filled_replay,
    one_torch_thread,  # noqa: F401 (autouse fixture)
    tiny_config,
)


def _add(replay: Replay, env: int, t: int) -> None:
    obs = np.full(OBS, t, np.float32)  # obs encodes the step index, to check contiguity
    replay.add(env, obs, np.zeros(ACT, np.float32), float(t), t == 0, False, False)


def test_when_sampling_expect_contiguous_chunks_of_length_plus_context_from_one_env():
    cfg = tiny_config()
    replay = Replay(cfg, OBS, ACT, n_envs=3, seed=0)
    for t in range(50):
        for e in range(3):
            _add(replay, e, t + 1000 * e)
    batch = replay.sample(64)
    assert batch["obs"].shape == (64, cfg.batch_length + 1, OBS)
    steps = batch["obs"][:, :, 0]
    assert np.all(np.diff(steps, axis=1) == 1)
    assert set(np.unique(steps[:, 0] // 1000)) == {0, 1, 2}


def test_when_capacity_is_exceeded_expect_oldest_steps_dropped_and_chunks_still_contiguous():
    cfg = tiny_config()
    replay = Replay(cfg, OBS, ACT, n_envs=1, capacity=20)
    for t in range(57):
        _add(replay, 0, t)
    assert len(replay) == 20
    steps = replay.sample(200)["obs"][:, :, 0]
    assert steps.min() >= 37 and steps.max() == 56
    assert np.all(np.diff(steps, axis=1) == 1)


def test_when_memory_cap_is_smaller_than_step_cap_expect_capacity_from_bytes():
    cfg = tiny_config()
    replay = Replay(cfg, OBS, ACT, n_envs=2, capacity=10**6, mem_cap_bytes=100 * 1024)
    assert replay.capacity_per_env == 100 * 1024 // (replay.bytes_per_step * 2)
    flags = 5  # is_first, is_last, is_terminal, has_latent, demo: one byte each
    floats = OBS + 2 * ACT + 1  # obs, action, demonstrated action, reward
    assert replay.bytes_per_step == 4 * floats + flags + 2 * cfg.deter + cfg.stoch


def test_when_caps_leave_less_than_one_chunk_expect_clear_error():
    with pytest.raises(ValueError, match="shorter than one training chunk"):
        Replay(tiny_config(), OBS, ACT, capacity=5)


def test_when_latents_are_written_back_expect_them_in_the_next_samples():
    cfg = tiny_config()
    replay = filled_replay(cfg, steps=30, n_envs=1)
    batch = replay.sample(4)
    t = cfg.batch_length + 1
    deter = np.full((4, t, cfg.deter), 0.25, np.float32)
    stoch = np.full((4, t, cfg.stoch), 3, np.uint8)
    replay.write_latents(batch["env"], batch["pos"], deter, stoch)
    pos = batch["pos"][0, 2]
    assert replay.data["has_latent"][0, pos]
    assert replay.data["deter"][0, pos, 0] == np.float16(0.25)
    assert replay.data["stoch"][0, pos, 0] == 3
    assert replay.data["has_latent"].sum() <= 30


def test_when_step_is_overwritten_expect_its_stored_latent_invalidated():
    cfg = tiny_config()
    replay = Replay(cfg, OBS, ACT, capacity=20)
    for t in range(20):
        _add(replay, 0, t)
    replay.data["has_latent"][0, :] = True
    _add(replay, 0, 20)
    assert not replay.data["has_latent"][0, 0] and replay.data["has_latent"][0, 1]


def test_when_saved_and_loaded_expect_identical_samples_and_counts(tmp_path):
    cfg = tiny_config()
    replay = Replay(cfg, OBS, ACT, n_envs=2, capacity=80)
    for t in range(35):
        _add(replay, 0, t)
        _add(replay, 1, 100 + t)
    for t in range(35, 60):  # wrap env 0's ring
        _add(replay, 0, t)
    replay.data["has_latent"][1, 3] = True
    path = tmp_path / "replay.npz"
    replay.save(path)
    other = Replay(cfg, OBS, ACT, n_envs=2, capacity=80)
    other.load(path)
    assert list(other.count) == [40, 35] and other.total_added == replay.total_added
    a, b = replay.sample(16), other.sample(16)  # same seed, same contents in time order
    assert np.array_equal(a["obs"], b["obs"])
    assert other.data["has_latent"][1, 3]
    assert not list(tmp_path.glob("*.tmp"))


def test_when_loaded_into_a_smaller_replay_expect_only_the_newest_steps_kept(tmp_path):
    cfg = tiny_config()
    replay = Replay(cfg, OBS, ACT, n_envs=1, capacity=60)
    for t in range(50):
        _add(replay, 0, t)
    replay.save(tmp_path / "replay.npz")
    smaller = Replay(cfg, OBS, ACT, n_envs=1, capacity=20)  # a resume that shrinks the replay
    smaller.load(tmp_path / "replay.npz")
    assert len(smaller) == 20
    steps = smaller.sample(200)["obs"][:, :, 0]
    assert steps.min() >= 30 and steps.max() == 49
    _add(smaller, 0, 50)  # and it goes on as a ring from there
    assert smaller.sample(200)["obs"][:, :, 0].max() == 50


def test_when_loading_replay_of_other_shape_expect_clear_error(tmp_path):
    cfg = tiny_config()
    replay = filled_replay(cfg, steps=20, n_envs=1)
    replay.save(tmp_path / "r.npz")
    other = Replay(cfg, OBS + 1, ACT, n_envs=1)
    with pytest.raises(ValueError, match="expects"):
        other.load(tmp_path / "r.npz")


@pytest.mark.parametrize(
    ("obs", "action", "reward", "match"),
    [
        (np.full(OBS, np.nan), np.zeros(ACT), 0.0, "non-finite"),
        (np.zeros(OBS), np.zeros(ACT), float("inf"), "non-finite"),
        (np.zeros(OBS + 1), np.zeros(ACT), 0.0, "needs obs"),
    ],
)
def test_when_step_is_malformed_expect_rejected_and_replay_unchanged(obs, action, reward, match):
    replay = Replay(tiny_config(), OBS, ACT)
    with pytest.raises(ValueError, match=match):
        replay.add(0, obs, action, reward, True, False, False)
    assert len(replay) == 0


def test_when_replay_is_too_short_expect_sampling_error_not_garbage():
    replay = Replay(tiny_config(), OBS, ACT)
    _add(replay, 0, 0)
    assert not replay.can_sample()
    with pytest.raises(ValueError, match="no chunk"):
        replay.sample()

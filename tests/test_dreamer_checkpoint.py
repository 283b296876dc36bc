"""Checkpoints: full round trip, atomic writes under a simulated kill, clear errors on mismatch."""

from __future__ import annotations

import re

import pytest
import torch
from airhockey_policy.dreamer import checkpoint as ckpt
from airhockey_policy.dreamer.agent import DreamerAgent
from airhockey_policy.dreamer.checkpoint import (
    RESUME_MAY_CHANGE,
    CheckpointError,
    load_checkpoint,
    save_checkpoint,
)
from airhockey_policy.dreamer.distributions import BoundedNormal
from dreamer_fixtures import (
    ACT,
    OBS,
    filled_replay,
    one_torch_thread,  # noqa: F401 (autouse fixture)
    tiny_config,
)


def _trained_agent(seed: int = 0) -> DreamerAgent:
    cfg = tiny_config()
    agent = DreamerAgent(cfg, OBS, ACT, seed=seed)
    replay = filled_replay(cfg)
    for _ in range(2):
        agent.update(replay)
    agent.extra["env_steps"] = 1234
    return agent


def _same_weights(a: DreamerAgent, b: DreamerAgent) -> bool:
    return all(
        torch.equal(x, y)
        for name in a.modules()
        for x, y in zip(
            a.modules()[name].state_dict().values(),
            b.modules()[name].state_dict().values(),
            strict=True,
        )
    )


def test_when_saved_and_loaded_expect_same_weights_counters_and_next_update(tmp_path):
    agent = _trained_agent()
    path = tmp_path / "agent.pt"
    save_checkpoint(path, agent)
    loaded = load_checkpoint(path, expect_config=agent.config, expect_dims=(OBS, ACT))
    assert _same_weights(agent, loaded)
    assert loaded.updates == 2 and loaded.extra == {"env_steps": 1234}
    assert torch.equal(loaded.retnorm.hi, agent.retnorm.hi)
    # Optimiser moments and RNG state came along: the next update is bit-identical.
    m1 = agent.update(filled_replay(agent.config, seed=5))
    m2 = loaded.update(filled_replay(agent.config, seed=5))
    assert m1 == m2


def test_when_saved_without_optimizer_expect_smaller_file_with_same_weights(tmp_path):
    agent = _trained_agent()
    full, slim = tmp_path / "full.pt", tmp_path / "slim.pt"
    save_checkpoint(full, agent)
    save_checkpoint(slim, agent, optimizer=False)
    assert slim.stat().st_size < 0.6 * full.stat().st_size
    loaded = load_checkpoint(slim, expect_config=agent.config, expect_dims=(OBS, ACT))
    assert _same_weights(agent, loaded) and loaded.updates == agent.updates


def test_when_killed_during_write_expect_previous_checkpoint_still_loadable(tmp_path, monkeypatch):
    path = tmp_path / "agent.pt"
    first = _trained_agent()
    save_checkpoint(path, first)
    real_save = torch.save

    def dying_save(obj, f):
        real_save({"partial": torch.zeros(10)}, f)  # some bytes reach the temp file, then...
        raise KeyboardInterrupt("killed mid-write")

    monkeypatch.setattr(ckpt.torch, "save", dying_save)
    second = _trained_agent(seed=1)
    with pytest.raises(KeyboardInterrupt):
        save_checkpoint(path, second)
    monkeypatch.setattr(ckpt.torch, "save", real_save)
    assert _same_weights(load_checkpoint(path), first)
    assert [p.name for p in tmp_path.iterdir()] == ["agent.pt"]  # no temp file left behind


def test_when_config_differs_expect_error_naming_the_field(tmp_path):
    agent = _trained_agent()
    save_checkpoint(tmp_path / "a.pt", agent)
    with pytest.raises(CheckpointError, match="imag_horizon"):
        load_checkpoint(tmp_path / "a.pt", expect_config=tiny_config(imag_horizon=7))


def test_when_resumed_with_new_loss_weight_expect_it_taken_and_weights_kept(tmp_path):
    agent = _trained_agent()
    save_checkpoint(tmp_path / "a.pt", agent)
    faded = tiny_config(bc_scale=0.1, imag_horizon=7, replay_capacity=5000)
    changed = ("bc_scale", "imag_horizon", "replay_capacity")
    loaded = load_checkpoint(tmp_path / "a.pt", expect_config=faded, may_change=changed)
    assert loaded.config == faded and _same_weights(agent, loaded)
    with pytest.raises(CheckpointError, match="bc_scale"):  # not allowed to change: refused
        load_checkpoint(
            tmp_path / "a.pt", expect_config=faded, may_change=("imag_horizon", "replay_capacity")
        )
    with pytest.raises(ValueError, match="cannot change at resume"):
        load_checkpoint(
            tmp_path / "a.pt", expect_config=tiny_config(deter=64), may_change=("deter",)
        )


def test_when_resumed_with_a_smaller_step_size_expect_it_used_and_the_moments_kept(tmp_path):
    agent = _trained_agent()
    save_checkpoint(tmp_path / "a.pt", agent)
    slower = tiny_config(lr=agent.config.lr / 4)
    loaded = load_checkpoint(tmp_path / "a.pt", expect_config=slower, may_change=("lr",))
    assert [g["lr"] for g in loaded.opt.param_groups] == [slower.lr] * len(loaded.opt.param_groups)
    saved, kept = agent.opt.state_dict()["state"], loaded.opt.state_dict()["state"]
    assert saved.keys() == kept.keys() and len(saved) > 0
    for key in saved:
        for name, value in saved[key].items():
            assert torch.equal(torch.as_tensor(value), torch.as_tensor(kept[key][name]))
    assert _same_weights(agent, loaded)


def test_when_resumed_with_a_lower_std_floor_expect_the_actor_allowed_below_the_old_one(tmp_path):
    agent = _trained_agent()
    save_checkpoint(tmp_path / "a.pt", agent)
    finer = tiny_config(minstd=0.01)
    loaded = load_checkpoint(tmp_path / "a.pt", expect_config=finer, may_change=("minstd",))
    assert loaded.actor.cfg.minstd == 0.01 and _same_weights(agent, loaded)
    very_low = torch.full((1, 2 * agent.act_dim), -30.0)  # raw outputs far below the floor
    floor = BoundedNormal(very_low, loaded.actor.cfg.minstd, loaded.actor.cfg.maxstd).std
    assert float(floor.max()) < agent.config.minstd


def test_when_resumed_eager_from_a_compiled_run_expect_the_learner_loaded(tmp_path):
    # how an update runs (compiled, bf16) is not part of what was learned: a compiled run's
    # checkpoint continues on a machine without a compiler, and back
    agent = _trained_agent()
    save_checkpoint(tmp_path / "a.pt", agent)
    compiled = tiny_config(compile=True)
    loaded = load_checkpoint(
        tmp_path / "a.pt", expect_config=compiled, may_change=RESUME_MAY_CHANGE
    )
    assert loaded.config.compile and _same_weights(agent, loaded)


def test_when_dims_differ_expect_clear_error(tmp_path):
    save_checkpoint(tmp_path / "a.pt", _trained_agent())
    with pytest.raises(CheckpointError, match=r"\(obs_dim, act_dim\)"):
        load_checkpoint(tmp_path / "a.pt", expect_dims=(40, 2))


def test_when_tensor_shape_was_tampered_expect_error_naming_the_tensor(tmp_path):
    path = tmp_path / "a.pt"
    save_checkpoint(path, _trained_agent())
    payload = torch.load(path, weights_only=True)
    key = next(iter(payload["modules"]["actor"]))
    payload["modules"]["actor"][key] = torch.zeros(3, 3)
    torch.save(payload, path)
    with pytest.raises(CheckpointError, match=f"actor.{key}.*shape"):
        load_checkpoint(path)


@pytest.mark.parametrize("content", [b"", b"not a checkpoint at all", b"PK\x03\x04garbage"])
def test_when_file_is_torn_or_foreign_expect_checkpoint_error(tmp_path, content):
    path = tmp_path / "bad.pt"
    path.write_bytes(content)
    with pytest.raises(CheckpointError):
        load_checkpoint(path)


@pytest.mark.parametrize(
    ("damage", "expected"),
    [
        ("empty", r"is empty \(0 bytes\)$"),
        ("random", r"is damaged or no checkpoint: 4096 bytes but not the zip archive"),
        ("cut_short", r"is damaged or no checkpoint: \d+ bytes but not the zip archive"),
    ],
)
def test_when_file_is_empty_random_or_cut_short_expect_one_line_naming_the_damage(
    tmp_path, damage, expected
):
    import numpy as np

    path = tmp_path / "agent.pt"
    if damage == "cut_short":
        save_checkpoint(path, _trained_agent())
        path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    else:
        size = 0 if damage == "empty" else 4096
        path.write_bytes(np.random.default_rng(0).bytes(size))
    with pytest.raises(CheckpointError) as error:
        load_checkpoint(path)
    message = str(error.value)
    assert "\n" not in message and message.startswith(f"checkpoint {path} ")
    assert re.search(expected, message), message


def test_when_file_is_missing_expect_checkpoint_error(tmp_path):
    with pytest.raises(CheckpointError, match="no checkpoint"):
        load_checkpoint(tmp_path / "missing.pt")

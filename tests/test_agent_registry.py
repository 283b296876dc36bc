"""Policy registry and the policy directory layout: names, paths and clear errors."""

from __future__ import annotations

import json

import pytest
from airhockey_policy.agent.policy_files import read_policy_dir, write_policy_dir
from airhockey_policy.agent.registry import make_policy, shipped_checkpoint


def test_when_spec_is_baseline_or_hold_expect_those_policies():
    from airhockey_policy.baseline.agent import BaselinePolicy
    from airhockey_policy.hold import HoldPolicy

    assert isinstance(make_policy("baseline"), BaselinePolicy)
    assert isinstance(make_policy("hold"), HoldPolicy)


def test_when_spec_is_challenge_baseline_expect_the_challenges_own_agent():
    from airhockey_policy.challenge_baseline.agent import ChallengeBaselinePolicy

    policy = make_policy("challenge_baseline")
    assert isinstance(policy, ChallengeBaselinePolicy)
    assert policy.config.tracker.damping == (0.2125, 0.2562)  # the challenge's, not the sim's
    with pytest.raises(ValueError, match="unknown policy 'baseline_challenge'"):
        make_policy("baseline_challenge")  # the former stopgap name is gone


def test_when_spec_is_unknown_expect_clear_error():
    with pytest.raises(ValueError, match="unknown policy 'nope'"):
        make_policy("nope")


def test_when_shipped_checkpoint_is_missing_expect_message_naming_the_layout(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"no shipped 'aggressive' checkpoint.*agent\.json"):
        shipped_checkpoint("aggressive", tmp_path)
    with pytest.raises(FileNotFoundError, match="no shipped 'balanced'"):
        make_policy("ensemble", checkpoints=tmp_path)


def test_when_policy_dir_is_written_expect_it_reads_back(tmp_path):
    d = write_policy_dir(tmp_path / "p", "defensive", lambda p: p.write_bytes(b"w"), {"k": 1})
    files = read_policy_dir(d / "agent.pt")
    assert files.directory == d and files.strategy.name == "DEFENSIVE"
    assert files.meta["k"] == 1 and files.weights.read_bytes() == b"w"
    write_policy_dir(d, "balanced", lambda p: p.write_bytes(b"v"))  # atomic replace
    assert read_policy_dir(d).strategy.name == "BALANCED"
    assert [p.name for p in tmp_path.iterdir()] == ["p"]  # no temporary left behind


def test_when_policy_dir_is_broken_expect_clear_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        read_policy_dir(tmp_path / "missing")
    d = tmp_path / "d"
    d.mkdir()
    (d / "agent.pt").write_bytes(b"w")
    with pytest.raises(FileNotFoundError, match=r"lacks agent\.json"):
        read_policy_dir(d)
    (d / "agent.json").write_text("{not json")
    with pytest.raises(ValueError, match="not valid JSON"):
        read_policy_dir(d)
    (d / "agent.json").write_text(json.dumps({"format": "airhockey-policy/1", "strategy": "x"}))
    with pytest.raises(ValueError, match="strategy 'x'"):
        read_policy_dir(d)
    with pytest.raises(ValueError, match="strategy"):
        write_policy_dir(tmp_path / "q", "baseline", lambda p: None)


def test_when_backend_is_onnx_expect_the_same_targets_as_torch(tmp_path):
    import numpy as np
    from airhockey_policy.dreamer.agent import DreamerAgent
    from airhockey_policy.dreamer.checkpoint import save_checkpoint
    from airhockey_policy.dreamer.config import preset
    from arm_observations import still_puck_obs

    tiny = {"deter": 32, "hidden": 8, "classes": 4, "stoch": 4, "units": 16, "blocks": 4}
    agent = DreamerAgent(preset("size1m", bins=15, **tiny), 40, 2, device="cpu", seed=3)
    write_policy_dir(tmp_path / "p", "balanced", lambda p: save_checkpoint(p, agent))
    torch_policy = make_policy(str(tmp_path / "p"), seed=1)
    onnx_policy = make_policy(str(tmp_path / "p"), seed=1, backend="onnx")
    obs = still_puck_obs()
    torch_policy.reset(obs)
    onnx_policy.reset(obs)
    for _ in range(5):
        a, b = torch_policy.act(obs).position, onnx_policy.act(obs).position
        np.testing.assert_allclose(a, b, atol=1e-4)

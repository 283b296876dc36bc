"""The evaluation command on 2 short matches (issue 7 item 7)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.slow
def test_when_two_short_matches_are_evaluated_expect_results_file_plot_and_json_line(tmp_path):
    out = tmp_path / "eval.json"
    cmd = [
        sys.executable,
        str(ROOT / "training" / "evaluate.py"),
        "--left", "baseline", "--right", "hold",
        "--matches", "2", "--steps", "250", "--seed", "3", "--workers", "2",
        "--output", str(out),
    ]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300, env=os.environ)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout.strip().splitlines()[-1])
    assert summary["matches"] == 2
    assert 0 <= summary["draws"] <= 2
    for side in ("left", "right"):
        s = summary[side]
        for key in (
            "wins", "score_per_match", "goals_per_match", "faults_per_match",
            "penalty_points_max", "inference_ms_p99",
        ):  # fmt: skip
            assert key in s
        assert s["inference_ms_p99"] > 0
    assert summary["left"]["wins"] + summary["right"]["wins"] + summary["draws"] == 2
    results = json.loads(out.read_text())
    assert [m["seed"] for m in results["matches"]] == [3, 4]
    assert all(m["steps"] == 250 for m in results["matches"])
    assert out.with_suffix(".png").stat().st_size > 1000


def test_when_agent_is_unknown_expect_exit_2_with_message(tmp_path):
    cmd = [
        sys.executable, str(ROOT / "training" / "evaluate.py"),
        "--left", "nonsense", "--right", "hold", "--matches", "1", "--steps", "10",
    ]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120, env=os.environ)
    assert proc.returncode == 2
    assert "unknown policy" in proc.stderr


@pytest.mark.parametrize("sample", [False, True])
def test_when_sample_is_asked_expect_policies_built_sampling_and_summary_saying_so(
    monkeypatch, sample
):
    import airhockey_policy.agent.registry as registry
    from airhockey_training.evaluation import evaluate

    built = []
    make_policy = registry.make_policy

    def recording(spec, **kwargs):
        built.append((spec, kwargs.get("deterministic", True)))
        return make_policy(spec, **kwargs)

    monkeypatch.setattr(registry, "make_policy", recording)
    summary, reports = evaluate("baseline", "hold", 1, 5, seed=2, workers=1, sample=sample)
    assert built == [("baseline", not sample), ("hold", not sample)]
    assert summary["sampled"] is sample and reports[0]["seed"] == 2


def _policy_dir(root: Path, name: str, ik_mode: str | None) -> Path:
    """A policy directory's files as the trainer writes them (weights not read here)."""
    from airhockey_policy.agent.policy_files import FORMAT

    d = root / name
    d.mkdir()
    meta = {"format": FORMAT, "strategy": "aggressive"}
    if ik_mode is not None:
        meta["ik_mode"] = ik_mode
    (d / "agent.json").write_text(json.dumps(meta))
    (d / "agent.pt").write_bytes(b"")
    return d


def test_when_policies_record_their_ik_mode_expect_evaluation_to_use_it(tmp_path):
    from airhockey_policy.agent.policy_files import recorded_ik_mode

    posture = str(_policy_dir(tmp_path, "p", "posture"))
    older = str(_policy_dir(tmp_path, "old", None))  # written before agent.json named it
    assert recorded_ik_mode((posture, "baseline")) == "posture"
    assert recorded_ik_mode(("baseline", "hold")) == "paper"
    assert recorded_ik_mode((older, "hold")) == "paper"
    with pytest.raises(ValueError, match="different IK modes"):
        recorded_ik_mode((posture, older))


def test_when_only_scripted_players_play_expect_challenge_baseline_behind_the_posture_step(
    tmp_path,
):
    from airhockey_policy.agent.registry import match_ik_mode, preferred_ik_mode

    paper = str(_policy_dir(tmp_path, "p", "paper"))
    assert match_ik_mode(("challenge_baseline", "hold")) == "posture"
    assert match_ik_mode(("baseline", "hold")) == "paper"
    assert match_ik_mode((paper, "challenge_baseline")) == "paper"  # a learned policy's wins
    assert preferred_ik_mode(("ensemble", "challenge_baseline")) == "paper"

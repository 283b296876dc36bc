"""Shipping a two-step run: which agents ship, their model cards and the results table."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
import yaml
from airhockey_policy.agent.policy_files import META_FILE, write_policy_dir
from airhockey_policy.dreamer.agent import DreamerAgent
from airhockey_policy.dreamer.checkpoint import save_checkpoint
from airhockey_policy.dreamer.config import preset
from airhockey_training.shipping import CARD_FILE, EVAL_FILE, plan
from ship import main as ship_main

TINY = {"deter": 32, "hidden": 8, "classes": 4, "stoch": 4, "units": 16, "blocks": 4, "bins": 15}


def fake_run(run_dir: Path, strategy: str, seed: int, prefill: int = 0) -> None:
    """A run directory as the trainer leaves it, with a tiny untrained policy."""
    agent = DreamerAgent(preset("size1m", **TINY), 40, 2, device="cpu", seed=seed)
    meta = {"dreamer_size": "size1m", "dreamer": agent.config.to_dict(), "env_steps": 640}
    meta |= {"updates": 10, "episodes": 3}
    write_policy_dir(
        run_dir / "policy", strategy, lambda p: save_checkpoint(p, agent, optimizer=False), meta
    )
    progress = {"env_steps": 640, "updates": 10, "episodes": 3, "wall_s": 7200.0}
    (run_dir / "progress.json").write_text(json.dumps(progress))
    config = {"preset": "cpu", "workers": 1, "demo_steps": 100, "selfplay": {"prefill": []}}
    config |= {"dreamer": {"bc_scale": 1.0}, "expert_labels": True, "demo_action": "target"}
    config["selfplay"]["prefill"] = [f"ckpt{i}" for i in range(prefill)]
    (run_dir / "config.yaml").write_text(yaml.safe_dump(config))
    rows = ["env_step,episode,reward,length,opponent,wall_s"]
    rows += ["100,1,0.0,100,baseline[demo],1.0", "300,2,-1.0,200,baseline,2.0"]
    rows += ["640,3,0.6666666666666666,340,baseline,3.0"]
    (run_dir / "episodes.csv").write_text("\n".join(rows) + "\n")


def test_when_only_step1_balanced_exists_expect_it_shipped_as_balanced_and_step1(tmp_path):
    fake_run(tmp_path / "step1" / "balanced", "balanced", 0)
    members = plan(tmp_path)
    assert [(m.name, m.step) for m in members] == [("balanced", 1), ("balanced_step1", 1)]


def test_when_step2_has_not_checkpointed_yet_expect_step1_balanced_shipped(tmp_path):
    fake_run(tmp_path / "step1" / "balanced", "balanced", 0)
    fake_run(tmp_path / "step2" / "balanced", "balanced", 3)
    (tmp_path / "step2" / "balanced" / "progress.json").unlink()  # only the first export so far
    members = [(m.name, m.step) for m in plan(tmp_path)]
    assert members == [("balanced", 1), ("balanced_step1", 1)]


def test_when_step2_exists_expect_it_to_be_the_shipped_balanced(tmp_path):
    for i, strategy in enumerate(("balanced", "aggressive", "defensive")):
        fake_run(tmp_path / "step1" / strategy, strategy, i)
    fake_run(tmp_path / "step2" / "balanced", "balanced", 3, prefill=24)
    by_name = {m.name: m for m in plan(tmp_path)}
    assert set(by_name) == {"balanced", "aggressive", "defensive", "balanced_step1"}
    assert by_name["balanced"].step == 2 and by_name["balanced_step1"].step == 1


@pytest.mark.slow
def test_when_run_is_shipped_expect_cards_evaluations_results_table_and_json_line(tmp_path, capsys):
    for i, strategy in enumerate(("balanced", "aggressive", "defensive")):
        fake_run(tmp_path / "root" / "step1" / strategy, strategy, i)
    dest = tmp_path / "checkpoints"
    argv = ["--root", str(tmp_path / "root"), "--dest", str(dest), "--matches", "1"]
    assert ship_main([*argv, "--steps", "40", "--workers", "1"]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert set(summary) == {"ensemble", "balanced", "aggressive", "defensive", "balanced_step1"}
    assert all(s["matches"] == 1 and s["right"]["agent"] == "baseline" for s in summary.values())
    # without step 2 both balanced names are the step-1 agent: evaluated once, row repeated
    assert summary["balanced_step1"] == summary["balanced"]
    card = (dest / "aggressive" / CARD_FILE).read_text()
    assert "strategy: aggressive (two-step procedure, step 1)" in card
    assert "640 env steps" in card and "2.00 h of training wall time" in card
    assert "behaviour cloning: weight 1.0, DAgger labels on every step, demo_action=target" in card
    # the card's learning line leaves out the demonstrator's episodes
    assert "-0.167 over its first 2 episodes" in card and "2 episodes of its own" in card
    assert json.loads((dest / "defensive" / EVAL_FILE).read_text())["matches"] == 1
    results = (dest / "RESULTS.md").read_text()
    assert "| ensemble | baseline | 1 |" in results
    assert f"--left ensemble:{dest}" in results or "--left ensemble:" in results


def snapshot_of(run_dir: Path, episodes: int) -> Path:
    """A history/ snapshot of the run's policy, as the trainer saves one every few episodes."""
    snapshot = run_dir / "history" / f"ep{episodes:08d}"
    shutil.copytree(run_dir / "policy", snapshot)
    meta = json.loads((snapshot / META_FILE).read_text()) | {"episodes": episodes}
    (snapshot / META_FILE).write_text(json.dumps(meta))
    return snapshot


def test_when_snapshot_is_chosen_expect_it_shipped_with_its_run_and_named_on_the_card(tmp_path):
    run = tmp_path / "root" / "step1" / "balanced"
    fake_run(run, "balanced", 0)
    snapshot = snapshot_of(run, 2)
    argv = ["--root", str(tmp_path / "root"), "--dest", str(tmp_path / "d"), "--no-eval"]
    assert ship_main([*argv, "--snapshot", f"balanced={snapshot}"]) == 0
    for name in ("balanced", "balanced_step1"):  # one run, one snapshot
        shipped = json.loads((tmp_path / "d" / name / META_FILE).read_text())
        assert shipped["episodes"] == 2
        card = (tmp_path / "d" / name / CARD_FILE).read_text()
        assert f"snapshot `{snapshot}`" in card
        assert "1 episodes of its own" in card  # the episode log up to the snapshot only


def test_when_snapshot_is_of_another_strategy_or_member_expect_exit_2(tmp_path, capsys):
    for i, strategy in enumerate(("balanced", "aggressive")):
        fake_run(tmp_path / "step1" / strategy, strategy, i)
    other = snapshot_of(tmp_path / "step1" / "aggressive", 2)
    argv = ["--root", str(tmp_path), "--dest", str(tmp_path / "d"), "--no-eval"]
    assert ship_main([*argv, "--snapshot", f"balanced={other}"]) == 2
    assert "is of strategy aggressive, balanced needs balanced" in capsys.readouterr().err
    assert ship_main([*argv, "--snapshot", f"defensive={other}"]) == 2
    assert "no member named ['defensive']" in capsys.readouterr().err
    assert ship_main([*argv, "--snapshot", "balanced"]) == 2
    assert "NAME=DIR" in capsys.readouterr().err
    assert not (tmp_path / "d").exists()  # nothing shipped on a bad request


def test_when_root_has_no_policy_expect_exit_2(tmp_path, capsys):
    assert ship_main(["--root", str(tmp_path), "--dest", str(tmp_path / "d")]) == 2
    assert "no trained policy" in capsys.readouterr().err

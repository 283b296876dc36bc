"""The IK mode (paper | posture) reaches both arms in training and in evaluation."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from airhockey_description.frames import Side
from airhockey_policy.hold import HoldPolicy
from airhockey_training.config import TrainConfig, apply_overrides
from airhockey_training.env import EnvConfig, TrainingEnv
from airhockey_training.presets import make_preset

ROOT = Path(__file__).resolve().parent.parent
ELBOW = 3  # joint 4's index


def _elbows_after(env: TrainingEnv, steps: int) -> dict[Side, float]:
    env.reset()
    for _ in range(steps):
        env.step(np.zeros(2, dtype=np.float32))
    return {side: float(env._obs[side].joint_positions[ELBOW]) for side in Side}


def test_when_env_is_configured_for_posture_expect_both_arms_straighten_their_elbows() -> None:
    elbows = {}
    for mode in ("paper", "posture"):
        env = TrainingEnv(
            EnvConfig(match_steps=400, ik_mode=mode), lambda: ("hold", HoldPolicy()), seed=5
        )
        assert env._arm.guard.config.ik_mode == env._opp_arm.guard.config.ik_mode == mode
        elbows[mode] = _elbows_after(env, 150)
    for side in Side:  # the learner moved to the workspace centre, the opponent held
        assert elbows["posture"][side] > elbows["paper"][side] + 0.5
        assert elbows["posture"][side] > -1.1  # the table: -1.0 at home, -0.65 at the centre


def test_when_train_config_sets_ik_mode_expect_it_validated_and_in_the_worker_env(
    tmp_path,
) -> None:
    from airhockey_training.env_worker import EnvWorker

    with pytest.raises(ValueError, match="ik_mode must be one of paper, posture"):
        apply_overrides(TrainConfig(), ["ik_mode=fast"]).validate()
    assert TrainConfig().ik_mode == "paper"
    config = apply_overrides(make_preset("smoke"), ["ik_mode=posture", "fixed_opponent=hold"])
    config.validate()
    worker = EnvWorker(config, tmp_path, 0)
    assert worker.env.config.ik_mode == "posture"
    assert worker.env._arm.guard.config.ik_mode == "posture"


def test_when_evaluation_runs_in_posture_mode_expect_both_guards_and_the_summary_to_say_so(
    monkeypatch,
) -> None:
    import airhockey_training.evaluation as evaluation

    modes = []
    real = evaluation.guarded_arms

    def spy(obs, left, right, ik_mode="paper", **options):
        arms = real(obs, left, right, ik_mode, **options)
        modes.extend(player.arm.guard.config.ik_mode for player in arms.values())
        return arms

    monkeypatch.setattr(evaluation, "guarded_arms", spy)
    summary, reports = evaluation.evaluate("hold", "hold", 1, 30, seed=2, ik_mode="posture")
    assert modes == ["posture", "posture"]
    assert summary["ik_mode"] == reports[0]["ik_mode"] == "posture"


def test_when_evaluate_cli_gets_a_bad_ik_mode_expect_exit_2_naming_the_modes() -> None:
    cmd = [
        sys.executable, str(ROOT / "training" / "evaluate.py"),
        "--left", "hold", "--right", "hold", "--ik-mode", "fast",
    ]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120, env=os.environ)
    assert proc.returncode == 2
    assert "--ik-mode" in proc.stderr and "'paper', 'posture'" in proc.stderr

"""`make run`'s script: for now a launcher smoke run that says honestly what it did."""

import subprocess
import sys

import pytest
from ros_harness import REPO

pytestmark = pytest.mark.ros


def test_when_match_script_runs_expect_smoke_run_stopped_cleanly_and_honest_note(tmp_path, ros_env):
    args = ["--steps", "25", "--seed", "3", "--log-dir", str(tmp_path / "runs")]
    args += ["--record", str(tmp_path / "smoke.mcap")]
    result = subprocess.run(
        [sys.executable, str(REPO / "scripts" / "airhockey_match.py"), *args],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    assert "[match] smoke run: profile sim-only" in result.stdout  # the real sim bridge
    assert f"[match] recording: {tmp_path / 'smoke.mcap'}" in result.stdout
    assert "ended by SIGINT" in result.stdout
    assert "no match was played" in result.stdout
    assert len(list((tmp_path / "runs").glob("*/run.json"))) == 1


def test_when_steps_not_positive_expect_usage_error():
    result = subprocess.run(
        [sys.executable, str(REPO / "scripts" / "airhockey_match.py"), "--steps", "0"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 2
    assert "--steps must be positive" in result.stderr

"""The two-step procedure's orchestration (training itself replaced by a recorder)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from airhockey_training.presets import make_preset
from airhockey_training.two_step import Interrupted, pick_checkpoints, run_two_step


def fake_policy(d: Path, strategy: str) -> None:
    d.mkdir(parents=True, exist_ok=True)
    meta = {"format": "airhockey-policy/1", "strategy": strategy}
    (d / "agent.json").write_text(json.dumps(meta))
    (d / "agent.pt").write_bytes(b"w")


class Recorder:
    def __init__(self, snapshots: int = 12, stop_after: int | None = None) -> None:
        self.calls: list[tuple[str, int, list[str], list[str]]] = []
        self.snapshots = snapshots
        self.stop_after = stop_after  # env steps at which a SIGTERM'd sub-run returns early

    def __call__(self, config, run_dir: Path) -> None:
        sp = config.selfplay
        self.calls.append((config.strategy, config.total_steps, sp.prefill, sp.prefill_strategies))
        for k in range(1, self.snapshots + 1):
            fake_policy(run_dir / "history" / f"ep{50 * k:08d}", config.strategy)
        fake_policy(run_dir / "policy", config.strategy)
        steps = config.total_steps if self.stop_after is None else self.stop_after
        progress = {"env_steps": steps}
        (run_dir / "progress.json").write_text(json.dumps(progress))


def test_when_two_step_runs_expect_three_strategies_then_balanced_with_prefilled_pool(tmp_path):
    rec = Recorder()
    status = run_two_step(make_preset("smoke"), tmp_path, 100, 200, train=rec)
    assert [c[0] for c in rec.calls] == ["balanced", "aggressive", "defensive", "balanced"]
    assert [c[1] for c in rec.calls] == [100, 100, 100, 200]
    assert all(c[2] == [] for c in rec.calls[:3])
    prefill, kinds = rec.calls[3][2], rec.calls[3][3]
    assert kinds == ["balanced"] * 8 + ["aggressive"] * 8 + ["defensive"] * 8
    assert all("step1" in p for p in prefill)
    assert prefill[7].endswith("ep00000600")  # the latest snapshot is always included
    for strategy in ("balanced", "aggressive", "defensive"):
        meta = json.loads((tmp_path / "ensemble" / strategy / "agent.json").read_text())
        assert meta["strategy"] == strategy
    assert status["step2"]["pool_prefill"] == 24


def test_when_two_step_is_rerun_expect_finished_sub_runs_skipped(tmp_path):
    rec = Recorder()
    run_two_step(make_preset("smoke"), tmp_path, 100, 200, train=rec)
    again = Recorder()
    run_two_step(make_preset("smoke"), tmp_path, 100, 200, train=again)
    assert again.calls == []
    longer = Recorder()
    run_two_step(make_preset("smoke"), tmp_path, 100, 300, train=longer)
    assert [c[0] for c in longer.calls] == ["balanced"]  # only step 2 continues


def test_when_history_is_short_expect_all_snapshots_picked(tmp_path):
    for k in range(3):
        fake_policy(tmp_path / f"ep{k:08d}", "aggressive")
    assert [p.name for p in pick_checkpoints(tmp_path)] == [f"ep{k:08d}" for k in range(3)]


def test_when_a_sub_run_is_stopped_early_expect_two_step_stops_instead_of_moving_on(tmp_path):
    stopped = Recorder(stop_after=40)
    with pytest.raises(Interrupted, match="run again to resume"):
        run_two_step(make_preset("smoke"), tmp_path, 100, 200, train=stopped)
    assert [c[0] for c in stopped.calls] == ["balanced"]  # aggressive never started
    resumed = Recorder()
    run_two_step(make_preset("smoke"), tmp_path, 100, 200, train=resumed)
    assert [c[0] for c in resumed.calls] == ["balanced", "aggressive", "defensive", "balanced"]


def file_recorder(config, run_dir: Path) -> None:
    """A picklable stand-in trainer for the side-by-side processes: it leaves what a finished
    sub-run leaves, plus its process id."""
    import os

    fake_policy(run_dir / "policy", config.strategy)
    fake_policy(run_dir / "history" / "ep00000050", config.strategy)
    (run_dir / "pid").write_text(str(os.getpid()))
    (run_dir / "progress.json").write_text(json.dumps({"env_steps": config.total_steps}))


def test_when_step1_runs_side_by_side_expect_three_processes_then_step2(tmp_path):
    import os

    calls = []

    def step2(config, run_dir: Path) -> None:
        calls.append(config.strategy)
        file_recorder(config, run_dir)

    status = run_two_step(
        make_preset("smoke"), tmp_path, 100, 200, train=file_recorder, parallel_step1=True
    )
    pids = {(tmp_path / "step1" / s / "pid").read_text() for s in status["step1"]}
    assert len(pids) == 3 and str(os.getpid()) not in pids
    assert status["step2"]["pool_prefill"] == 3
    run_two_step(make_preset("smoke"), tmp_path, 100, 300, train=step2, parallel_step1=True)
    assert calls == ["balanced"]  # step 1 finished: only step 2 (longer now) runs again

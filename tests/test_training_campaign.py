"""The campaign's bookkeeping: slim checkpoints of a run, restored on a fresh machine, in git."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from airhockey_training.campaign import (
    SnapshotConfig,
    SnapshotError,
    WatchConfig,
    checkpoint_updates,
    code_version,
    restore,
    snapshot,
    watch,
)
from airhockey_training.checkpoints import current
from airhockey_training.config import load_config
from airhockey_training.curves import read_csv
from airhockey_training.trainer import Trainer

CAMPAIGN = Path(__file__).resolve().parents[1] / "training" / "campaign.py"
SLIM = {"learner.pt", "progress.json", "config.yaml", "episodes.csv", "curve.png", "policy"}
SLIM |= {"learner_metrics.csv"}


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A finished smoke run on the hit task (seed 0), 160 env steps."""
    from train import main

    run = tmp_path_factory.mktemp("campaign") / "hit_smoke"
    args = ["--preset", "smoke", "--task", "hit", "--run-dir", str(run), "--steps", "160"]
    args += ["--no-progress", "--backend", "inline", "--workers", "0"]
    assert main([*args, "--set", "task_rules.max_steps=40"]) == 0
    return run


def copy_run(run_dir: Path, dest: Path) -> Path:
    shutil.copytree(run_dir, dest, ignore=shutil.ignore_patterns("replay.npz", "tb", "history"))
    return dest


def git(repo: Path, *args: str) -> str:
    return subprocess.run(
        ["git", "-C", str(repo), *args], check=True, capture_output=True, text=True
    ).stdout


def new_repo(repo: Path) -> Path:
    """An empty git repository with a committer set."""
    repo.mkdir()
    git(repo, "init", "-q")
    git(repo, "config", "user.email", "test@example.com")
    git(repo, "config", "user.name", "test")
    return repo


@pytest.mark.slow
def test_snapshot_restored_by_continue_into_a_fresh_dir_resumes_from_its_counters(
    run_dir: Path, tmp_path: Path
) -> None:
    records = tmp_path / "records"
    record = snapshot(SnapshotConfig(run_dir, records, "hit_smoke"))
    progress = json.loads((run_dir / "progress.json").read_text())
    stage = records / "hit_smoke"
    assert {p.name for p in stage.iterdir()} == SLIM | {"snapshot.json"}  # no replay, history
    assert (record.env_steps, record.updates, record.episodes) == (
        progress["env_steps"],
        progress["updates"],
        progress["episodes"],
    )
    assert record.updates > 0 and checkpoint_updates(stage / "learner.pt") == record.updates
    assert (record.task, record.processes) == ("hit", 1)  # inline: the learner process only
    campaign = json.loads((records / "campaign.json").read_text())
    assert campaign["stages"]["hit_smoke"]["updates"] == record.updates

    fresh = tmp_path / "fresh"
    command = [sys.executable, str(CAMPAIGN), "continue", "--records", str(records)]
    command += ["--stage", "hit_smoke", "--run-dir", str(fresh), "--steps", "400", "--no-progress"]
    command += ["--every-min", "60", "--into", "hit_smoke_next"]  # and a watch beside it
    # The watch holds the output pipe until its last snapshot, a poll (10 s) after the trainer.
    done = subprocess.run(command, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert f"resumed at {record.env_steps} env steps, {record.updates} updates" in done.stdout
    resumed = json.loads((fresh / "progress.json").read_text())
    assert resumed["env_steps"] == 400 and resumed["updates"] > record.updates
    assert resumed["wall_s"] > record.train_s and resumed["task"] == "hit"
    episodes = read_csv(fresh / "episodes.csv")
    assert episodes[: record.episodes] == read_csv(run_dir / "episodes.csv")
    # The replay started empty: the first updates after the resume wait for the prefill.
    later = [r for r in episodes[record.episodes :] if r.updates > record.updates]
    assert later and min(r.env_step for r in later) > record.env_steps + 100
    assert "campaign watch: hit_smoke_next: snapshot at 400 env steps" in done.stdout
    last = json.loads((records / "hit_smoke_next" / "snapshot.json").read_text())
    assert (last["env_steps"], last["updates"]) == (400, resumed["updates"])


def test_snapshot_retries_until_learner_and_progress_agree_and_refuses_if_they_never_do(
    run_dir: Path, tmp_path: Path
) -> None:
    run = copy_run(run_dir, tmp_path / "run")
    progress = current(run).progress
    good = progress.read_text()
    torn = json.loads(good)
    torn["updates"] += 1  # as if progress.json were of a checkpoint whose learner.pt is older
    progress.write_text(json.dumps(torn))
    cfg = SnapshotConfig(run, tmp_path / "records", "s", attempts=3, retry_s=0.0)
    waits: list[float] = []
    with pytest.raises(SnapshotError, match=r"learner\.pt has"):
        snapshot(cfg, sleep=waits.append)
    assert len(waits) == 2 and not cfg.stage_dir.exists()

    def trainer_catches_up(seconds: float) -> None:
        progress.write_text(good)

    record = snapshot(cfg, sleep=trainer_catches_up)
    assert record.updates == json.loads(good)["updates"]
    assert json.loads((cfg.stage_dir / "progress.json").read_text()) == json.loads(good)


def test_snapshot_of_a_flat_layout_run_restores_as_a_checkpoint_the_trainer_resumes(
    run_dir: Path, tmp_path: Path
) -> None:
    run = copy_run(run_dir, tmp_path / "run")
    checkpoint = current(run)
    for name in ("learner.pt", "episodes.csv", "progress.json"):  # as trainers wrote it before
        shutil.move(checkpoint.directory / name, run / name)
    shutil.rmtree(run / "ckpt")
    assert current(run).flat
    records = tmp_path / "records"
    record = snapshot(SnapshotConfig(run, records, "flat"))
    assert {p.name for p in (records / "flat").iterdir()} == SLIM | {"snapshot.json"}

    fresh = tmp_path / "fresh"
    restored = restore(records / "flat", fresh)
    assert (restored.env_steps, restored.updates) == (record.env_steps, record.updates)
    assert not current(fresh).flat and not (fresh / "policy").exists()
    resumed = Trainer(load_config(fresh / "config.yaml"), fresh, progress_bar=False)
    assert resumed.resumed and resumed.agent.updates == record.updates
    assert len(resumed.records) == record.episodes and len(resumed.replay) == 0


def test_commit_records_only_the_campaign_paths_and_leaves_others_staged_work(
    run_dir: Path, tmp_path: Path
) -> None:
    from campaign import main

    repo = new_repo(tmp_path / "repo")
    (repo / "notes.txt").write_text("a\n")
    git(repo, "add", "notes.txt")
    git(repo, "commit", "-q", "-m", "start")
    (repo / "other.txt").write_text("someone else's staged work\n")
    git(repo, "add", "other.txt")
    (repo / "notes.txt").write_text("a\nb\n")  # and their unstaged edit
    records = repo / "experiments" / "records" / "campaign"
    args = ["snapshot", "--run-dir", str(run_dir), "--stage", "hit_smoke"]
    assert main([*args, "--records", str(records), "--commit"]) == 0

    subject, *files = git(repo, "show", "--name-only", "--format=%s", "HEAD").split("\n")
    updates = json.loads((run_dir / "progress.json").read_text())["updates"]
    assert subject == f"campaign: hit_smoke at 160 env steps, {updates} updates"
    files = [f for f in files if f]
    assert "experiments/records/campaign/hit_smoke/learner.pt" in files
    assert "experiments/records/campaign/campaign.json" in files
    assert all(f.startswith("experiments/records/campaign/") for f in files)
    assert git(repo, "diff", "--cached", "--name-only").split() == ["other.txt"]
    assert git(repo, "diff", "--name-only").split() == ["notes.txt"]


def test_watch_snapshots_while_the_trainer_runs_and_once_more_after_it_has_ended(
    run_dir: Path, tmp_path: Path
) -> None:
    trainer = subprocess.Popen(["sleep", "1"])  # stands in for the training process
    cfg = WatchConfig(
        SnapshotConfig(run_dir, tmp_path / "records", "s"),
        pid=trainer.pid,
        every_s=0.3,
        poll_s=0.05,
    )
    lines: list[str] = []
    try:
        assert watch(cfg, lines.append)
    finally:
        trainer.wait()
    assert sum("snapshot at" in line for line in lines) == 1  # later rounds: no new checkpoint
    assert "no checkpoint since the last snapshot" in lines[-2]
    assert lines[-1] == f"process {trainer.pid} has ended"
    assert (cfg.snapshot.stage_dir / "learner.pt").is_file()
    assert "s" in json.loads((cfg.snapshot.records / "campaign.json").read_text())["stages"]


def test_when_head_is_a_snapshot_commit_expect_the_code_commit_before_it_named(
    tmp_path: Path,
) -> None:
    repo = new_repo(tmp_path / "repo")
    (repo / "train.py").write_text("code\n")
    git(repo, "add", "train.py")
    git(repo, "commit", "-q", "-m", "code")
    code = git(repo, "rev-parse", "HEAD").strip()
    records = repo / "experiments" / "records" / "campaign"
    (records / "hit").mkdir(parents=True)
    (records / "hit" / "snapshot.json").write_text("{}\n")
    git(repo, "add", "experiments")
    git(repo, "commit", "-q", "-m", "campaign: hit at 1 env steps")
    run = repo / "runs" / "hit"  # ignored or not, the run directory lives in the checkout
    run.mkdir(parents=True)
    assert code_version(run, records) == (code, False)
    assert code_version(run)[0] == git(repo, "rev-parse", "HEAD").strip()  # no records given
    (repo / "train.py").write_text("edited\n")
    assert code_version(run, records) == (code, True)
    assert code_version(tmp_path / "elsewhere", records) == (None, False)

"""A training campaign that outlives its machines: slim checkpoints of a run, kept in git.

A training process lives at most as long as its job (a time limit, a shut-down host), and the
next job may start on a fresh machine with nothing but the repository. So a campaign keeps, per
stage, a slim copy of its run directory under `experiments/records/campaign/<stage>/`:
everything a resume needs except the replay (hundreds of MB; the trainer rebuilds it by prefill
on resume) and the policy history, pool and TensorBoard logs. Each stage folder holds
`snapshot.json`, its record; `campaign.json` beside the folders gathers all the records.

A snapshot copies one checkpoint (checkpoints.py): the folder `ckpt/LATEST` names, whose files
never change once it is named, or the top-level files of a run in the flat layout (written one
by one, progress.json last, by trainers from before ckpt/). It reads progress.json first,
copies the other files in the reverse of the flat layout's write order, and keeps the copy only
if the copied learner's update count and the copied episode log's length are progress.json's:
a flat checkpoint written meanwhile shows up as a mismatch, a checkpoint folder deleted
meanwhile (superseded) as a missing file, and the copy is retried. The stage folder itself has
the flat layout; `restore` turns it into a checkpoint of the run directory. Beside it, each
snapshot writes the learner's metrics binned from the run's TensorBoard logs
(`learner_metrics.py`), keeping the previous record's rows the logs no longer reach.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from datetime import UTC, datetime
from pathlib import Path

from airhockey_description.files import atomic_dir, atomic_path, atomic_write_text

from airhockey_training import learner_metrics
from airhockey_training.checkpoints import (
    EPISODES,
    LEARNER,
    PROGRESS,
    Checkpoint,
    RunCheckpointError,
    current,
    publish,
)
from airhockey_training.checkpoints import commit as commit_checkpoint
from airhockey_training.config import TrainConfig, load_config
from airhockey_training.curves import read_csv
from airhockey_training.trainer import Progress, RunPaths, load_progress

RECORD = "snapshot.json"
CAMPAIGN = "campaign.json"
POLICY_META, POLICY_WEIGHTS = "agent.json", "agent.pt"


class SnapshotError(RuntimeError):
    """A run directory that gave no consistent slim checkpoint."""


@dataclass(frozen=True)
class SnapshotConfig:
    run_dir: Path  # the live run directory (only read)
    records: Path  # experiments/records/campaign
    stage: str
    attempts: int = 5  # copies tried before giving up
    retry_s: float = 5.0  # wait between attempts: a checkpoint write takes about a second

    @property
    def stage_dir(self) -> Path:
        return self.records / self.stage


@dataclass(frozen=True)
class StageRecord:
    """One stage's state at its last snapshot. Counters are the run directory's totals, so a
    stage that goes on from another stage's checkpoint includes that stage's share."""

    stage: str
    task: str
    strategy: str
    preset: str
    run_dir: str  # the run directory's name
    env_steps: int
    updates: int
    episodes: int
    train_s: float  # the trainer's training seconds (progress.json wall_s)
    processes: int  # learner + env worker processes of the run's config
    cpu_h: float  # train_s x processes / 3600: cores held, not measured CPU time
    snapshot_utc: str
    code_commit: str | None  # HEAD of the git checkout holding the run directory
    code_dirty: bool  # that checkout had uncommitted changes to tracked files


def checkpoint_updates(path: Path) -> int:
    """The update count stored in a learner or policy checkpoint (dreamer.checkpoint)."""
    import torch

    return int(torch.load(path, map_location="cpu", weights_only=True, mmap=True)["updates"])


def processes(config: TrainConfig) -> int:
    """The run's processes: the learner, plus its env workers unless they run inline."""
    return 1 + (config.workers if config.backend != "inline" else 0)


def _git(where: Path, *args: str) -> str:
    done = subprocess.run(["git", "-C", str(where), *args], capture_output=True, text=True)
    if done.returncode != 0:
        raise LookupError(done.stderr.strip())
    return done.stdout.strip()


def code_version(path: Path, records: Path | None = None) -> tuple[str | None, bool]:
    """(commit, dirty) of the git checkout holding `path`; (None, False) outside git. The
    commit is the newest one that changed anything outside `records` (the campaign folder, at
    the same place in its own checkout): a watch's snapshot commits change only the records,
    so the commit named is the code the run trains with, not the last snapshot."""
    spec = [":(top)"]
    if records is not None:
        folder = Path(records).resolve()
        anchor = next(p for p in (folder, *folder.parents) if p.is_dir())
        try:
            top = Path(_git(anchor, "rev-parse", "--show-toplevel")).resolve()
            spec.append(f":(top,exclude){folder.relative_to(top).as_posix()}")
        except (LookupError, ValueError):
            pass  # records outside any checkout: nothing to tell apart
    try:
        commit = _git(path, "log", "-1", "--format=%H", "HEAD", "--", *spec)
        return commit, bool(_git(path, "status", "--porcelain", "--untracked-files=no"))
    except LookupError:
        return None, False


def snapshot(cfg: SnapshotConfig, sleep: Callable[[float], None] = time.sleep) -> StageRecord:
    """Copy a consistent slim checkpoint of the run into the stage folder (replaced atomically)
    and rewrite campaign.json. Raises SnapshotError after `attempts` inconsistent copies; the
    stage's previous snapshot then stays as it was."""
    if current(cfg.run_dir) is None:
        raise SnapshotError(f"{cfg.run_dir} has no checkpoint yet")
    reason = ""
    for attempt in range(cfg.attempts):
        if attempt:
            sleep(cfg.retry_s)
        try:
            record = _copy(cfg)
        except (SnapshotError, RunCheckpointError, FileNotFoundError) as exc:
            reason = str(exc)
            continue
        write_campaign(cfg.records)
        return record
    raise SnapshotError(f"no consistent copy of {cfg.run_dir} in {cfg.attempts} tries: {reason}")


def _copy(cfg: SnapshotConfig) -> StageRecord:
    run, src = RunPaths(cfg.run_dir), current(cfg.run_dir)
    if src is None:
        raise SnapshotError(f"{cfg.run_dir} has no checkpoint")
    progress_text = src.progress.read_text()
    progress = json.loads(progress_text)
    previous = learner_metrics.read_rows(cfg.stage_dir / learner_metrics.FILE)
    tb = Path(cfg.run_dir) / "tb"
    logged = learner_metrics.binned(learner_metrics.read_scalars(tb)) if tb.is_dir() else []
    metrics = learner_metrics.render(learner_metrics.merged(previous, logged))
    with atomic_dir(cfg.stage_dir) as tmp:
        dest = RunPaths(tmp)
        # The flat layout's write order reversed (learner, episode log, curve, progress).
        for source, target in (
            (run.curve, dest.curve),
            (src.episodes, dest.episodes),
            (run.config, dest.config),
            (src.learner, tmp / LEARNER),
        ):
            shutil.copy2(source, target)
        shutil.copytree(run.policy, dest.policy)  # a policy export may rename it meanwhile
        dest.progress.write_text(progress_text)
        (tmp / learner_metrics.FILE).write_text(metrics)
        _check(tmp, progress["updates"], progress["episodes"])
        config = load_config(dest.config)
        commit, dirty = code_version(cfg.run_dir, cfg.records)
        record = StageRecord(
            stage=cfg.stage,
            task=progress["task"],
            strategy=config.strategy,
            preset=config.preset,
            run_dir=Path(cfg.run_dir).resolve().name,
            env_steps=progress["env_steps"],
            updates=progress["updates"],
            episodes=progress["episodes"],
            train_s=round(progress["wall_s"], 1),
            processes=processes(config),
            cpu_h=round(progress["wall_s"] * processes(config) / 3600.0, 3),
            snapshot_utc=datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
            code_commit=commit,
            code_dirty=dirty,
        )
        (tmp / RECORD).write_text(json.dumps(asdict(record), indent=1) + "\n")
    return record


def _check(copy: Path, updates: int, episodes: int) -> None:
    """Raise SnapshotError unless the copied files describe the moment of progress.json."""
    learner = checkpoint_updates(copy / LEARNER)
    if learner != updates:
        raise SnapshotError(f"learner.pt has {learner} updates, progress.json {updates}")
    logged = len(read_csv(copy / EPISODES))
    if logged != episodes:
        raise SnapshotError(f"episodes.csv has {logged} episodes, progress.json {episodes}")
    policy = RunPaths(copy).policy
    meta = json.loads((policy / POLICY_META).read_text())
    weights = checkpoint_updates(policy / POLICY_WEIGHTS)
    if meta.get("updates") != weights:
        raise SnapshotError(f"policy/ mixes two exports ({meta.get('updates')} vs {weights})")


def read_record(stage_dir: Path) -> StageRecord | None:
    path = stage_dir / RECORD
    return StageRecord(**json.loads(path.read_text())) if path.is_file() else None


def write_campaign(records: Path) -> None:
    """campaign.json: every stage folder's record, rebuilt from the folders, so two watchers
    of different stages never lose each other's entries."""
    stages = {}
    for folder in sorted(p for p in records.iterdir() if p.is_dir()):
        if folder.name.startswith("."):  # a snapshot being written (atomic_dir)
            continue
        record = read_record(folder)
        if record is not None:
            stages[record.stage] = asdict(record)
    atomic_write_text(records / CAMPAIGN, json.dumps({"stages": stages}, indent=1) + "\n")


def commit(records: Path, record: StageRecord, attempts: int = 10) -> str:
    """Commit the stage folder and campaign.json, and nothing else anyone has staged (`git
    commit --only`); retries while another git command holds the index lock. Returns the
    commit's hash."""
    paths = [str(records / record.stage), str(records / CAMPAIGN)]
    message = f"campaign: {record.stage} at {record.env_steps} env steps, {record.updates} updates"
    git = ["git", "-C", str(records)]
    for step in (["add", "--", *paths], ["commit", "--only", "-m", message, "--", *paths]):
        for attempt in range(attempts):
            done = subprocess.run([*git, *step], capture_output=True, text=True)
            if done.returncode == 0:
                break
            if "index.lock" not in done.stderr or attempt == attempts - 1:
                raise subprocess.CalledProcessError(done.returncode, step, done.stdout, done.stderr)
            time.sleep(2.0)
    head = subprocess.run([*git, "rev-parse", "HEAD"], capture_output=True, text=True)
    return head.stdout.strip()


def restore(stage_dir: Path, run_dir: Path) -> Progress:
    """Make a stage's slim checkpoint the checkpoint of `run_dir` (checkpoints.commit: a restore
    cut short leaves no pointer and is simply done again), config.yaml and curve.png beside it.
    A policy left in `run_dir` is removed, as is the snapshot's policy/ left out (it can be some
    updates newer than learner.pt): the trainer then starts by exporting the restored learner's
    policy, so the prefill plays the learner's own. Returns the restored progress."""
    src, dest = Checkpoint(Path(stage_dir), flat=True), RunPaths(run_dir)
    if not src.progress.is_file():
        raise FileNotFoundError(f"no snapshot in {stage_dir}")
    shutil.rmtree(dest.policy, ignore_errors=True)
    _copy_file(RunPaths(stage_dir).config, dest.config)
    _copy_file(RunPaths(stage_dir).curve, dest.curve)

    def write(folder: Path) -> None:
        for name in (LEARNER, EPISODES, PROGRESS):
            _copy_file(src.directory / name, folder / name)

    checkpoint = commit_checkpoint(dest.root, write)
    publish(dest.root, checkpoint)
    return load_progress(checkpoint.progress)


def _copy_file(src: Path, dest: Path) -> None:
    with atomic_path(dest) as tmp:
        shutil.copyfile(src, tmp)


@dataclass(frozen=True)
class WatchConfig:
    snapshot: SnapshotConfig
    pid: int  # the training process writing the run directory
    every_s: float = 3600.0
    commit: bool = False
    poll_s: float = 10.0  # how soon the end of the training process is noticed


def alive(pid: int) -> bool:
    """Whether process `pid` runs (a zombie, exited but not yet reaped, does not)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except FileNotFoundError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


def watch(cfg: WatchConfig, log: Callable[[str], None] = print) -> bool:
    """Snapshot (and commit) every `every_s` while the training process runs, and once more
    when it has ended (its last checkpoint is written before it exits). The first round waits
    too: a run just restored by `continue` has no checkpoint of its own yet. Returns whether
    the last round succeeded."""
    due = time.monotonic() + cfg.every_s
    done: tuple[int, int] | None = None
    while True:
        ended = not alive(cfg.pid)
        if ended or time.monotonic() >= due:
            done = _watch_once(cfg, done, log)
            due = time.monotonic() + cfg.every_s
            if ended:
                log(f"process {cfg.pid} has ended")
                return done is not None
        time.sleep(cfg.poll_s)


def _watch_once(
    cfg: WatchConfig, done: tuple[int, int] | None, log: Callable[[str], None]
) -> tuple[int, int] | None:
    """One round: a snapshot (and commit) unless the run's checkpoint is still `done`, the
    (env steps, updates) of this watcher's last kept one. Returns the round's, None if it
    failed (the next round then tries again whatever the checkpoint)."""
    snap = cfg.snapshot
    try:
        checkpoint = current(snap.run_dir)
        if checkpoint is None:
            raise FileNotFoundError(f"{snap.run_dir} has no checkpoint yet")
        progress = load_progress(checkpoint.progress)
        if (progress.env_steps, progress.updates) == done:
            log(f"{snap.stage}: no checkpoint since the last snapshot")
            return done
        record = snapshot(snap)
        line = f"{snap.stage}: snapshot at {record.env_steps} env steps, {record.updates} updates"
        if cfg.commit:
            line += f", commit {commit(snap.records, record)[:10]}"
        log(line)
        return record.env_steps, record.updates
    except (
        SnapshotError,
        RunCheckpointError,
        FileNotFoundError,
        subprocess.CalledProcessError,
    ) as exc:
        log(f"{snap.stage}: snapshot failed: {getattr(exc, 'stderr', None) or exc}")
        return None

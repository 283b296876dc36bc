"""A run's checkpoint is one unit: a kill anywhere in a save resumes from a whole checkpoint,
leftovers of killed writes go at the next start, owed updates survive a resume, and a run
directory in the flat layout (learner.pt and progress.json at the top) still resumes."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import uuid
from collections.abc import Callable
from pathlib import Path

import pytest
from airhockey_training.checkpoints import CKPT_DIR, POINTER, current
from airhockey_training.config import TrainConfig, apply_overrides
from airhockey_training.curves import EpisodeRecord, read_csv, write_csv
from airhockey_training.presets import make_preset
from airhockey_training.trainer import Trainer
from kill_check import SMOKE, audit, leftovers

TRAIN_DIR = Path(__file__).resolve().parents[1] / "training"
KILLED = 9

# Runs train.py with one atomic write of the checkpoint stopped dead (os._exit, as a SIGKILL
# would) in the first save that has both an episode and an update more than the save before,
# so a torn checkpoint would show as duplicate episodes or a learner ahead of its counters.
HOOKED_TRAIN = """
import importlib, os, sys
from contextlib import contextmanager
from pathlib import Path

sys.path.insert(0, {train_dir!r})
from airhockey_training import trainer as trainer_module

armed, last = False, None
original_save = trainer_module.Trainer.save

def save(self):
    global armed, last
    now = (self.progress.episodes, self.progress.updates)
    armed = last is not None and now[0] > last[0] and now[1] > last[1]
    original_save(self)
    last = now

trainer_module.Trainer.save = save
module = importlib.import_module({module!r})
original = getattr(module, {attr!r})

if {inside!r}:  # a context manager: die with the file written, not yet renamed into place
    @contextmanager
    def hooked(path, *args, **kwargs):
        with original(path, *args, **kwargs) as tmp:
            yield tmp
            if armed and Path(path).name == {name!r}:
                os._exit({killed})
else:  # die instead of the write
    def hooked(path, *args, **kwargs):
        if armed and Path(path).name == {name!r}:
            os._exit({killed})
        return original(path, *args, **kwargs)

setattr(module, {attr!r}, hooked)
from train import main
sys.exit(main({argv!r}))
"""

# Where the save dies: in the middle of the unit (the replay written after the learner), after
# the folder's rename but before the pointer names it, and after the pointer (the curve view).
KILL_POINTS = {
    "replay_in_unit": ("airhockey_policy.dreamer.replay", "atomic_path", True, "replay.npz"),
    "before_pointer": ("airhockey_training.checkpoints", "atomic_write_text", False, POINTER),
    "curve_after_pointer": ("airhockey_training.curves", "atomic_path", True, "curve.png"),
}


def smoke(*extra: str) -> TrainConfig:
    config = apply_overrides(make_preset("smoke"), ["backend=inline", "workers=0", *extra])
    config.validate()
    return config


@pytest.mark.slow
@pytest.mark.parametrize("point", list(KILL_POINTS))
def test_kill_in_any_write_of_a_save_resumes_without_duplicates_mismatches_or_temporaries(
    tmp_path: Path, point: str
) -> None:
    from train import main

    module, attr, inside, name = KILL_POINTS[point]
    run = tmp_path / "run"
    argv = [*SMOKE, "--run-dir", str(run), "--steps", "2000", "--set", "checkpoint_every_s=0"]
    script = HOOKED_TRAIN.format(
        train_dir=str(TRAIN_DIR), module=module, attr=attr, inside=inside, name=name,
        killed=KILLED, argv=argv,
    )  # fmt: skip
    done = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=600
    )
    assert done.returncode == KILLED, done.stderr[-3000:]
    duplicates, problems = audit(run)  # what a resume reads is one moment of the run
    assert (duplicates, problems) == (0, [])
    killed_at = json.loads(current(run).progress.read_text())

    assert main([*argv[:-2], "--steps", str(killed_at["env_steps"] + 64)]) == 0
    assert leftovers(run) == []
    assert audit(run) == (0, [])
    ids = [r.episode for r in read_csv(run / "episodes.csv")]
    assert ids == list(range(1, len(ids) + 1)) and len(ids) > killed_at["episodes"]


@pytest.mark.slow
def test_kill_loop_of_three_kills_finds_no_duplicates_mismatches_or_temporaries(
    tmp_path: Path,
) -> None:
    import kill_check

    tally = kill_check.run(tmp_path / "run", kills=3, seed=1, say=lambda line: None)
    assert sum(tally.kills.values()) == 3
    assert (tally.duplicates, tally.mismatches, tally.temporaries_at_end) == (0, 0, 0)
    assert tally.problems == []


def test_resume_restores_owed_updates_and_train_credit_with_the_replay(tmp_path: Path) -> None:
    run = tmp_path / "run"
    first = Trainer(smoke(), run, progress_bar=False)
    first.progress.due_updates, first.ratio.credit = 5, 0.375
    first.save()
    saved = json.loads(current(run).progress.read_text())
    assert (saved["due_updates"], saved["train_credit"]) == (5, 0.375)
    again = Trainer(smoke(), run, progress_bar=False)
    assert (again.progress.due_updates, again.ratio.credit) == (5, 0.375)
    # Without their replay (none saved, a slim snapshot, a task change) owed updates lapse.
    slim = tmp_path / "slim"
    first = Trainer(smoke("save_replay=false"), slim, progress_bar=False)
    first.progress.due_updates, first.ratio.credit = 5, 0.375
    first.save()
    fresh = Trainer(smoke("save_replay=false"), slim, progress_bar=False)
    assert (fresh.progress.due_updates, fresh.ratio.credit) == (0, 0.0)


def _records(n: int) -> list[EpisodeRecord]:
    return [EpisodeRecord(10 * i, i, 0.0, 10, "baseline", 1.0 * i) for i in range(1, n + 1)]


def test_flat_layout_run_resumes_drops_rows_past_its_progress_and_moves_to_ckpt(
    tmp_path: Path,
) -> None:
    run = tmp_path / "run"
    old = Trainer(smoke(), run, progress_bar=False)
    old.agent.updates = old.progress.updates = 7
    old.records, old.progress.episodes, old.progress.env_steps = _records(3), 3, 30
    old.save()
    checkpoint = current(run)
    for name in ("learner.pt", "replay.npz", "episodes.csv", "progress.json"):
        shutil.move(checkpoint.directory / name, run / name)  # as the trainer wrote them before
    shutil.rmtree(run / CKPT_DIR)
    write_csv(_records(4), run / "episodes.csv")  # killed after the log, before progress.json

    resumed = Trainer(smoke(), run, progress_bar=False)
    assert resumed.resumed and current(run).flat
    assert (resumed.agent.updates, resumed.progress.updates, resumed.progress.episodes) == (7, 7, 3)
    assert resumed.records == _records(3)
    resumed.save()
    assert not current(run).flat and (run / CKPT_DIR / POINTER).is_file()
    assert not (run / "learner.pt").exists() and not (run / "replay.npz").exists()
    assert json.loads((run / "progress.json").read_text())["updates"] == 7  # the view
    assert read_csv(run / "episodes.csv") == _records(3)


def test_trainer_start_removes_what_killed_writes_left_and_keeps_the_pointed_checkpoint(
    tmp_path: Path,
) -> None:
    run = tmp_path / "run"
    Trainer(smoke(), run, progress_bar=False).save()
    kept = current(run).directory
    tag = uuid.uuid4().hex
    stale = [
        run / f".learner.pt.{tag}.tmp",
        run / f".replay.npz.{tag}.tmp",
        run / f".curve.png.{tag}.png",
        run / f".progress.json.{tag}.tmp",
        run / "ckpt" / f".LATEST.{tag}.tmp",
        run / "history" / f".ep00000002.{tag}.tmp",
        run / "learner.pt",  # a flat layout's, superseded by the pointer
    ]
    for path in stale:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(b"partial")
    for folder in (
        run / f".policy.{tag}.tmp",
        run / "ckpt" / "00000002.tmp",
        run / "ckpt" / "00000009",
    ):
        folder.mkdir()
        (folder / "agent.pt").write_bytes(b"partial")
    Trainer(smoke(), run, progress_bar=False)
    assert leftovers(run) == [] and not any(p.exists() for p in stale)
    assert current(run).directory == kept
    assert sorted(p.name for p in (run / "ckpt").iterdir()) == sorted([kept.name, POINTER])


def test_pointer_naming_a_missing_checkpoint_is_refused_with_its_reason(tmp_path: Path) -> None:
    from train import main

    run = tmp_path / "run"
    Trainer(smoke(), run, progress_bar=False).save()
    shutil.rmtree(current(run).directory)
    with pytest.raises(ValueError, match="LATEST names 00000001, which is missing"):
        current(run)
    argv = [*SMOKE, "--run-dir", str(run), "--steps", "10"]
    assert main(argv) == 2


def test_kill_check_audit_reports_a_checkpoint_whose_files_disagree(tmp_path: Path) -> None:
    run = tmp_path / "run"
    trainer = Trainer(smoke(), run, progress_bar=False)
    trainer.records, trainer.progress.episodes = _records(2), 2
    trainer.save()
    write_csv([*_records(2), *_records(1)], current(run).episodes)
    duplicates, problems = audit(run)
    assert duplicates == 1
    assert "episodes.csv is" in problems[0] and "manifest" in problems[0]
    assert "3 episode rows, progress 2 episodes" in problems[1:]


def test_a_checkpoint_whose_write_fails_leaves_the_previous_one_named_and_no_folder(
    tmp_path: Path,
) -> None:
    from airhockey_training.checkpoints import commit

    def write(text: str) -> Callable[[Path], None]:
        def fill(folder: Path) -> None:
            (folder / "progress.json").write_text(text)
            if text == "full disk":
                raise OSError(28, "No space left on device")

        return fill

    first = commit(tmp_path, write("first"))
    with pytest.raises(OSError, match="No space left"):
        commit(tmp_path, write("full disk"))
    assert current(tmp_path) == first and first.progress.read_text() == "first"
    assert sorted(p.name for p in (tmp_path / CKPT_DIR).iterdir()) == [
        first.directory.name,
        POINTER,
    ]

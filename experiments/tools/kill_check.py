"""Kill a smoke training run again and again, and check that every kill left a whole checkpoint.

Each round starts train.py on --run-dir (a resume after the first), SIGKILLs it, and audits
what is on disk: the checkpoint a resume would read (checkpoints.current) must be one moment
of the run (its manifest's files at their sizes, learner updates = progress updates, one
episode row per episode with ids 1..N, replay records = env steps + one per episode end), and
the top-level episode log must hold no duplicate ids. Rounds take turns at when they kill:
while a checkpoint folder is being written (`ckpt/<n>.tmp` exists), while a top-level view or
the curve is being written (a temporary there), each after the round's first checkpoint and a
random 0-10 s, and at a random moment of the first 30 s (start-up included). A last run then
resumes to completion, and the run directory must hold no temporaries or stray checkpoint
folders: the trainer removes them at start.

    python experiments/tools/kill_check.py --run-dir /tmp/kills --kills 25
"""

from __future__ import annotations

import argparse
import json
import os
import random
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from airhockey_description.files import is_temporary
from airhockey_training.checkpoints import CKPT_DIR, POINTER, RunCheckpointError, current
from airhockey_training.curves import read_csv

TRAIN = Path(__file__).resolve().parents[2] / "training" / "train.py"
MODES = ("unit", "views", "random")
# Small and fast: 50-step episodes, a checkpoint every second, an update every 16 env steps (few
# enough that the owed updates never hold back new episodes in a round's short life).
SMOKE = ["--preset", "smoke", "--backend", "inline", "--workers", "0", "--no-progress"]
SMOKE += ["--set", "checkpoint_every_s=1", "--set", "dreamer.train_ratio=2"]


@dataclass
class Tally:
    kills: dict[str, int] = field(default_factory=lambda: dict.fromkeys(MODES, 0))
    leftovers_after_kills: int = 0  # temporaries and stray folders the kills left behind
    duplicates: int = 0  # duplicate episode ids, in the checkpoint's log or the top-level one
    mismatches: int = 0  # audits where the checkpoint's files disagree with its progress
    temporaries_at_end: int = 0
    problems: list[str] = field(default_factory=list)
    final: dict = field(default_factory=dict)


def leftovers(root: Path) -> list[Path]:
    """Temporaries in the run directory, ckpt/, history/ and pool/, and checkpoint folders
    the pointer does not name."""
    found = []
    for folder in (root, root / CKPT_DIR, root / "history", root / "pool"):
        if folder.is_dir():
            found += [p for p in folder.iterdir() if is_temporary(p.name)]
    ckpt = root / CKPT_DIR
    if ckpt.is_dir():
        pointer = ckpt / POINTER
        named = pointer.read_text().strip() if pointer.is_file() else None
        found += [p for p in ckpt.iterdir() if p.name not in (POINTER, named) and p not in found]
    return found


def audit(root: Path) -> tuple[int, list[str]]:
    """(duplicate episode ids, mismatches) of the checkpoint a resume would read."""
    import torch

    checkpoint = current(root)
    if checkpoint is None:
        return 0, []
    problems = []
    try:
        checkpoint.verify()
    except RunCheckpointError as exc:
        problems.append(str(exc))
    progress = json.loads(checkpoint.progress.read_text())
    ids = [r.episode for r in read_csv(checkpoint.episodes)]
    duplicates = len(ids) - len(set(ids))
    view = root / "episodes.csv"
    if view.is_file():
        seen = [r.episode for r in read_csv(view)]
        duplicates += len(seen) - len(set(seen))
    learner = torch.load(checkpoint.learner, map_location="cpu", weights_only=True)["updates"]
    if learner != progress["updates"]:
        problems.append(f"learner {learner} updates, progress {progress['updates']}")
    if ids != list(range(1, progress["episodes"] + 1)):
        problems.append(f"{len(ids)} episode rows, progress {progress['episodes']} episodes")
    with np.load(checkpoint.replay) as replay:
        records = int(replay["meta"][5])
    # One replay record per env step, and an extra one at each episode's end (its last obs).
    if records != progress["env_steps"] + progress["episodes"]:
        problems.append(
            f"replay {records} records, progress {progress['env_steps']} env steps "
            f"+ {progress['episodes']} episode ends"
        )
    return duplicates, problems


def save_in_progress(root: Path, mode: str) -> bool:
    """A checkpoint folder being written (unit), or a top-level temporary (views)."""
    if mode == "unit":
        ckpt = root / CKPT_DIR
        return ckpt.is_dir() and any(p.name.endswith(".tmp") for p in ckpt.iterdir())
    return any(is_temporary(p.name) for p in root.iterdir())


def pointed(run_dir: Path) -> str | None:
    pointer = run_dir / CKPT_DIR / POINTER
    return pointer.read_text() if pointer.is_file() else None


def kill_round(run_dir: Path, mode: str, rng: random.Random, log: Path) -> None:
    """Start the trainer and SIGKILL it: in a random moment of its first 30 s (random), or once
    it has committed a checkpoint of its own and a random 0-10 s more have passed, in the next
    save (unit, views)."""
    before = pointed(run_dir)
    with open(log, "a") as out:
        trainer = subprocess.Popen(
            [sys.executable, str(TRAIN), *SMOKE, "--run-dir", str(run_dir), "--steps", "10000000"],
            stdout=out,
            stderr=subprocess.STDOUT,
        )
    deadline = time.monotonic() + (rng.uniform(0.0, 30.0) if mode == "random" else 600.0)
    armed_at = None  # when a save in progress is to be killed
    while time.monotonic() < deadline and trainer.poll() is None:
        if mode != "random":
            if armed_at is None and pointed(run_dir) != before:
                armed_at = time.monotonic() + rng.uniform(0.0, 10.0)
            late = armed_at is not None and time.monotonic() >= armed_at
            if late and save_in_progress(run_dir, mode):
                break
        time.sleep(0.001)
    os.kill(trainer.pid, signal.SIGKILL)
    trainer.wait()


def run(run_dir: Path, kills: int, seed: int, say: Callable[[str], None] = print) -> Tally:
    rng = random.Random(seed)
    tally = Tally()
    log = run_dir.with_name(run_dir.name + ".log")
    for i in range(kills):
        mode = MODES[i % len(MODES)]
        kill_round(run_dir, mode, rng, log)
        tally.kills[mode] += 1
        left = leftovers(run_dir) if run_dir.is_dir() else []
        tally.leftovers_after_kills += len(left)
        duplicates, problems = audit(run_dir)
        tally.duplicates += duplicates
        tally.mismatches += bool(problems)
        tally.problems += [f"kill {i + 1}: {p}" for p in problems]
        checkpoint = current(run_dir)
        at = json.loads(checkpoint.progress.read_text()) if checkpoint else {}
        say(
            f"kill {i + 1}/{kills} ({mode}): checkpoint at {at.get('env_steps', 0)} env steps, "
            f"{at.get('updates', 0)} updates, {at.get('episodes', 0)} episodes; "
            f"{len(left)} leftovers, {duplicates} duplicates, {len(problems)} mismatches"
        )
    steps = json.loads(current(run_dir).progress.read_text())["env_steps"] + 64
    with open(log, "a") as out:
        done = subprocess.run(
            [sys.executable, str(TRAIN), *SMOKE, "--run-dir", str(run_dir), "--steps", str(steps)],
            stdout=out,
            stderr=subprocess.STDOUT,
        )
    if done.returncode != 0:
        tally.problems.append(f"the last resume exited {done.returncode} (see {log})")
    duplicates, problems = audit(run_dir)
    tally.duplicates += duplicates
    tally.mismatches += bool(problems)
    tally.problems += [f"after the last resume: {p}" for p in problems]
    tally.temporaries_at_end = len(leftovers(run_dir))
    tally.final = json.loads(current(run_dir).progress.read_text())
    return tally


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--run-dir", type=Path, required=True, help="a new folder for the run")
    parser.add_argument("--kills", type=int, default=25)
    parser.add_argument("--seed", type=int, default=0, help="seeds the random kill moments")
    args = parser.parse_args(argv)
    if args.run_dir.exists():
        parser.error(f"{args.run_dir} exists: give a new folder")
    tally = run(args.run_dir, args.kills, args.seed, lambda line: print(line, flush=True))
    f, modes = tally.final, ", ".join(f"{k} {v}" for k, v in tally.kills.items())
    print(
        f"{sum(tally.kills.values())} kills ({modes}): "
        f"{tally.leftovers_after_kills} leftovers after kills, "
        f"{tally.duplicates} duplicate episodes, {tally.mismatches} mismatches, "
        f"{tally.temporaries_at_end} temporaries after the last resume; final checkpoint "
        f"{f['env_steps']} env steps, {f['updates']} updates, {f['episodes']} episodes"
    )
    print(json.dumps(asdict(tally)))
    ok = not (tally.duplicates or tally.mismatches or tally.temporaries_at_end or tally.problems)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())

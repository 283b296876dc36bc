"""The two-step multi-strategy procedure as one resumable command.

See docs/training_recipe.md#two-step-procedure.

Step 1 trains balanced, aggressive and defensive agents, each against a pool seeded with the
baseline. Step 2 trains a new balanced agent from scratch with the pool pre-filled with the
baseline plus up to 8 history checkpoints of each step-1 strategy. The final ensemble members
(step-2 balanced, step-1 aggressive and defensive) are copied to <root>/ensemble/<strategy>/,
so `evaluate.py --left ensemble:<root>/ensemble` plays them.

Every sub-run lives in its own run directory and resumes on its own; finished ones are skipped.
With `parallel_step1` the three step-1 agents train side by side in their own processes (one
learner each): a single-threaded learner leaves the other cores of a machine mostly idle.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import signal
from collections.abc import Callable
from pathlib import Path

import numpy as np
from airhockey_description.files import atomic_copy_tree, atomic_write_text

from airhockey_training.config import STRATEGIES, TrainConfig, apply_overrides

CHECKPOINTS_PER_STRATEGY = 8


def pick_checkpoints(history: Path, n: int = CHECKPOINTS_PER_STRATEGY) -> list[Path]:
    """n history snapshots spread evenly over the run, the latest always included."""
    snaps = sorted(p for p in Path(history).glob("ep*") if (p / "agent.pt").is_file())
    if len(snaps) <= n:
        return snaps
    idx = np.unique(np.round(np.linspace(0, len(snaps) - 1, n)).astype(int))
    return [snaps[i] for i in idx]


class Interrupted(RuntimeError):
    """A sub-run stopped before its step budget (SIGTERM): the procedure must not go on."""


def _finished(run_dir: Path, total_steps: int) -> bool:
    progress = run_dir / "progress.json"
    if not progress.exists():
        return False
    return json.loads(progress.read_text())["env_steps"] >= total_steps


def run_two_step(
    base: TrainConfig,
    root: Path,
    step1_steps: int,
    step2_steps: int,
    overrides: list[str] | None = None,
    train: Callable[[TrainConfig, Path], None] | None = None,
    parallel_step1: bool = False,
) -> dict:
    """Run (or resume) both steps; `train(config, run_dir)` runs one sub-run to completion (a
    module-level function when `parallel_step1`: it is handed to child processes)."""
    root = Path(root)
    train = train or _train
    status: dict = {"step1": {}, "step2": {}}
    jobs = []
    for i, strategy in enumerate(STRATEGIES):
        cfg = apply_overrides(base, [*(overrides or []), f"strategy={strategy}"])
        cfg.total_steps = step1_steps
        cfg.seed = base.seed + i
        jobs.append((cfg, root / "step1" / strategy))
        status["step1"][strategy] = str(root / "step1" / strategy)
    if parallel_step1:
        _run_side_by_side(_train_plain if train is _train else train, jobs, step1_steps)
    else:
        for cfg, run_dir in jobs:
            _run_to_completion(train, cfg, run_dir, step1_steps)
    prefill, kinds = [], []
    for strategy in STRATEGIES:
        picked = pick_checkpoints(root / "step1" / strategy / "history")
        if not picked:
            picked = [root / "step1" / strategy / "policy"]
        prefill += [str(p) for p in picked]
        kinds += [strategy] * len(picked)
    cfg = apply_overrides(base, [*(overrides or []), "strategy=balanced"])
    cfg.total_steps = step2_steps
    cfg.seed = base.seed + len(STRATEGIES)
    cfg.selfplay.prefill, cfg.selfplay.prefill_strategies = prefill, kinds
    cfg.selfplay.capacity = max(cfg.selfplay.capacity, len(prefill) + 2)
    run_dir = root / "step2" / "balanced"
    _run_to_completion(train, cfg, run_dir, step2_steps)
    status["step2"] = {"balanced": str(run_dir), "pool_prefill": len(prefill)}
    members = {
        "balanced": run_dir / "policy",
        "aggressive": root / "step1" / "aggressive" / "policy",
        "defensive": root / "step1" / "defensive" / "policy",
    }
    for strategy, src in members.items():
        atomic_copy_tree(src, root / "ensemble" / strategy)
    status["ensemble"] = str(root / "ensemble")
    atomic_write_text(root / "two_step.json", json.dumps(status, indent=1))
    return status


def _run_to_completion(
    train: Callable[[TrainConfig, Path], None], cfg: TrainConfig, run_dir: Path, steps: int
) -> None:
    """Train (or resume) one sub-run; a sub-run that returns early was stopped, so stop too
    rather than start the next one on an unfinished agent."""
    if _finished(run_dir, steps):
        return
    train(cfg, run_dir)
    if not _finished(run_dir, steps):
        raise Interrupted(f"{run_dir} stopped before {steps} env steps; run again to resume")


def _run_side_by_side(
    train: Callable[[TrainConfig, Path], None], jobs: list[tuple[TrainConfig, Path]], steps: int
) -> None:
    """The unfinished sub-runs at once, one process each; SIGTERM is passed on to all of them
    (each checkpoints and stops), and any unfinished one afterwards stops the procedure."""
    todo = [(cfg, run_dir) for cfg, run_dir in jobs if not _finished(run_dir, steps)]
    ctx = mp.get_context("spawn")
    procs = [
        ctx.Process(target=train, args=(cfg, run_dir), name=f"train-{cfg.strategy}")
        for cfg, run_dir in todo
    ]
    previous = signal.getsignal(signal.SIGTERM)

    def forward(signum: int, frame: object) -> None:
        for proc in procs:
            if proc.is_alive():
                proc.terminate()  # SIGTERM: the trainer checkpoints and returns

    signal.signal(signal.SIGTERM, forward)
    try:
        for proc in procs:
            proc.start()
        for proc in procs:
            proc.join()
    finally:
        signal.signal(signal.SIGTERM, previous)
    failed = [p.name for p in procs if p.exitcode not in (0, None)]
    unfinished = [str(run_dir) for _, run_dir in todo if not _finished(run_dir, steps)]
    if unfinished:
        detail = f" (exit codes non-zero: {failed})" if failed else ""
        raise Interrupted(
            f"{', '.join(unfinished)} stopped before {steps} env steps{detail}; run again to resume"
        )


def _train(config: TrainConfig, run_dir: Path) -> None:
    from airhockey_training.trainer import Trainer

    Trainer(config, run_dir).run()


def _train_plain(config: TrainConfig, run_dir: Path) -> None:
    """Side by side, three progress bars would garble one terminal: plain status lines."""
    from airhockey_training.trainer import Trainer

    Trainer(config, run_dir, progress_bar=False).run()

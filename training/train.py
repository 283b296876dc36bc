"""Train one DreamerV3 air hockey agent (docs/training_recipe.md).

Resumes automatically: run it again with the same --run-dir after an interruption (Ctrl-C or
SIGTERM checkpoint cleanly; a kill resumes from the last periodic checkpoint). --task picks what
an episode is (tasks.py): the tournament (default) or a qualifying task (hit, defend), pure RL
against hold. A resumed run may change its task: the same learner is fine-tuned on the new
task (its replay starts empty; progress.json lists the change).
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import asdict
from pathlib import Path

from airhockey_training.checkpoints import current
from airhockey_training.config import STRATEGIES, apply_overrides, load_config
from airhockey_training.presets import PRESETS, describe, make_preset
from airhockey_training.tasks import TASK_NAMES, TOURNAMENT, with_task


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        description=__doc__,
        epilog="presets:\n" + describe(),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--strategy", choices=STRATEGIES, default="balanced")
    parser.add_argument("--preset", choices=list(PRESETS), default="cpu")
    parser.add_argument(
        "--task",
        choices=TASK_NAMES,
        help=f"what an episode is (default {TOURNAMENT}; a resumed run keeps its own unless "
        "given: a change fine-tunes the run's learner on the new task)",
    )
    parser.add_argument("--run-dir", type=Path, required=True, help="where the run lives")
    parser.add_argument("--workers", type=int, help="environment worker processes")
    parser.add_argument("--backend", choices=("inline", "mp", "ray"))
    parser.add_argument("--steps", type=int, help="total environment steps (= --set total_steps)")
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override any config value, e.g. --set dreamer.imag_horizon=50 (repeatable)",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    return parser.parse_args(argv)


def build_config(args: argparse.Namespace):
    overrides = list(args.overrides)
    if args.workers is not None:
        overrides.append(f"workers={args.workers}")
    if args.backend is not None:
        overrides.append(f"backend={args.backend}")
    if args.steps is not None:
        overrides.append(f"total_steps={args.steps}")
    saved = args.run_dir / "config.yaml"
    if current(args.run_dir) is not None and saved.exists():
        base = load_config(saved)
        if (base.strategy, base.preset) != (args.strategy, args.preset):
            print(
                f"resuming {args.run_dir}: keeping its strategy/preset "
                f"{base.strategy}/{base.preset}",
                file=sys.stderr,
            )
        if args.task is not None and args.task != base.task:
            base = with_task(base, args.task)
    else:
        base = make_preset(args.preset)
        base.strategy = args.strategy
        base = with_task(base, args.task or TOURNAMENT)
    return apply_overrides(base, overrides)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    try:
        config = build_config(args)
        config.validate()
    except ValueError as exc:
        print(f"train.py: {exc}", file=sys.stderr)
        return 2
    from airhockey_training.trainer import Trainer

    try:
        trainer = Trainer(config, args.run_dir, progress_bar=not args.no_progress)
    except (ValueError, FileNotFoundError) as exc:  # e.g. a resume with a different model
        print(f"train.py: cannot start {args.run_dir}: {exc}", file=sys.stderr)
        return 2
    if trainer.resumed:
        p = trainer.progress
        print(f"resumed at {p.env_steps} env steps, {p.updates} updates, {p.episodes} episodes")
    try:
        progress = trainer.run()
    except KeyboardInterrupt:
        progress = trainer.progress
        print("interrupted: checkpoint written, run again to resume", file=sys.stderr)
    summary = {"run_dir": str(args.run_dir), "strategy": config.strategy, **asdict(progress)}
    summary["pool"] = trainer.pool.names()
    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    sys.exit(main())

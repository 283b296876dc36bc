"""Both steps of the paper's multi-strategy training as one command (resumable: run it again).

Step 1: balanced, aggressive and defensive agents, each against a pool seeded with the baseline.
Step 2: a new balanced agent against the baseline + 8 checkpoints of each step-1 strategy.
Result: <root>/ensemble/{balanced,aggressive,defensive}/ (use `ensemble:<root>/ensemble`).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from airhockey_training.config import apply_overrides
from airhockey_training.presets import PRESETS, describe, make_preset
from airhockey_training.two_step import Interrupted, run_two_step


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__,
        epilog="presets:\n" + describe(),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--preset", choices=list(PRESETS), default="cpu")
    parser.add_argument("--root", type=Path, required=True, help="holds step1/, step2/, ensemble/")
    parser.add_argument("--step1-steps", type=int, help="env steps per step-1 agent")
    parser.add_argument("--step2-steps", type=int, help="env steps of the step-2 agent")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="K=V")
    parser.add_argument(
        "--parallel-step1",
        action="store_true",
        help="train the three step-1 agents side by side, one process each, with plain status "
        "lines instead of progress bars: uses the cores a 1-thread learner leaves idle",
    )
    args = parser.parse_args(argv)
    try:
        base = apply_overrides(make_preset(args.preset), args.overrides)
        base.validate()
    except ValueError as exc:
        print(f"two_step.py: {exc}", file=sys.stderr)
        return 2
    step1 = args.step1_steps or base.total_steps // 3
    step2 = args.step2_steps or base.total_steps
    try:
        status = run_two_step(
            base, args.root, step1, step2, args.overrides, parallel_step1=args.parallel_step1
        )
    except Interrupted as exc:
        print(f"two_step.py: {exc}", file=sys.stderr)
        return 130
    print(json.dumps(status))
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Evaluate two agents head to head over tournament matches (matches run in parallel processes).

AGENT: baseline | challenge_baseline | hold | ensemble | ensemble:<root> | balanced | aggressive |
defensive | a policy directory (agent.json + agent.pt), e.g. <run>/policy. Writes a JSON results
file (the per-match reports and the summary) and a PNG of the score per match; the last stdout
line is the summary as one JSON object. `--ik-mode posture` puts both arms' guards on the posture
IK step (height first, null-space posture control; default: the step the policy directories
learned with, else posture where challenge_baseline plays only scripted players, else the
paper's).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from airhockey_description.files import atomic_write_text
from airhockey_ik.ik import IK_MODES
from airhockey_policy.agent.registry import match_ik_mode
from airhockey_training.evaluation import argument_error, evaluate, plot_scores
from airhockey_training.worker_pools import default_workers


def _slug(spec: str) -> str:
    name = Path(spec).name if ("/" in spec or spec.startswith(".")) else spec
    return "".join(c if c.isalnum() or c in "-_" else "_" for c in name) or "agent"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--left", required=True, metavar="AGENT")
    parser.add_argument("--right", required=True, metavar="AGENT")
    parser.add_argument("--matches", type=int, default=20)
    parser.add_argument("--steps", type=int, default=45_000, help="control steps per match")
    parser.add_argument("--seed", type=int, default=0, help="match i uses seed + i")
    parser.add_argument("--workers", type=int, default=default_workers())
    parser.add_argument(
        "--no-compute-limit",
        action="store_true",
        help="do not hold late (> 20 ms) answers; times are still measured and reported",
    )
    parser.add_argument(
        "--sample",
        action="store_true",
        help="learned agents sample their actions as in training (seeded per match) instead "
        "of taking the policy's mode",
    )
    parser.add_argument(
        "--ik-mode",
        choices=IK_MODES,
        help="both arms' IK step: paper (the paper's) or posture (height first, null-space "
        "posture control for a faster forward mallet); default: the one the policy "
        "directories learned with (their agent.json), else posture for challenge_baseline "
        "against a scripted player, else paper",
    )
    parser.add_argument(
        "--output", type=Path, help="results JSON (default runs/eval/<left>_vs_<right>.json)"
    )
    args = parser.parse_args(argv)
    counts = {"matches": args.matches, "steps": args.steps, "workers": args.workers}
    error = argument_error((args.left, args.right), **counts)
    try:
        ik_mode = args.ik_mode or match_ik_mode((args.left, args.right))
    except ValueError as exc:
        error = error or f"{exc} with --ik-mode"
    if error is not None:
        print(f"evaluate.py: {error}", file=sys.stderr)
        return 2
    default = Path("runs") / "eval" / f"{_slug(args.left)}_vs_{_slug(args.right)}.json"
    output = args.output or default
    start = time.perf_counter()
    summary, reports = evaluate(
        args.left,
        args.right,
        args.matches,
        args.steps,
        args.seed,
        args.workers,
        enforce_compute_time=not args.no_compute_limit,
        sample=args.sample,
        ik_mode=ik_mode,
    )
    summary["wall_s"] = round(time.perf_counter() - start, 2)
    summary["results"] = str(output)
    summary["plot"] = str(output.with_suffix(".png"))
    atomic_write_text(output, json.dumps({"summary": summary, "matches": reports}, indent=1))
    plot_scores(reports, summary, output.with_suffix(".png"))
    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    sys.exit(main())

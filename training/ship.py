"""Ship a two-step run's agents into airhockey_policy/checkpoints/ with model cards and results.

Copies the ensemble members (balanced: step 2 once it has run, else step 1; aggressive and
defensive: step 1) and the step-1 balanced agent (as `balanced_step1`), evaluates each against
the baseline with the evaluation command's own code (same seeds: `evaluate.py` with the printed
arguments reproduces every row), then the ensemble against the baseline and, when step 2 has
run, the step-2 agent against the step-1 one. Writes <dest>/<name>/MODEL_CARD.md and
evaluation.json, and <dest>/RESULTS.md (the README's results table). Last stdout line: one JSON
object with every summary.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
from pathlib import Path

from airhockey_description.files import atomic_write_text
from airhockey_policy.agent.policy_files import LEARNED
from airhockey_training.evaluation import argument_error, evaluate
from airhockey_training.shipping import plan, record_evaluation, results_table, ship
from airhockey_training.worker_pools import default_workers


def _default_dest() -> Path:
    from airhockey_policy.agent.registry import CHECKPOINTS_DIR

    return CHECKPOINTS_DIR


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--root", type=Path, required=True, help="two_step.py --root folder")
    parser.add_argument("--dest", type=Path, help="default: the package's checkpoints/ folder")
    parser.add_argument("--matches", type=int, default=20, help="evaluation matches per row")
    parser.add_argument("--steps", type=int, default=3000, help="control steps per match")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=default_workers())
    parser.add_argument("--no-eval", action="store_true", help="copy and write cards only")
    parser.add_argument(
        "--snapshot",
        action="append",
        default=[],
        metavar="NAME=DIR",
        help="ship this policy directory of the member's run (e.g. <run>/history/ep00000300, "
        "chosen on other seeds than the evaluation's) instead of its last policy; repeatable",
    )
    args = parser.parse_args(argv)
    error = argument_error((), matches=args.matches, steps=args.steps, workers=args.workers)
    if error is not None:
        print(f"ship.py: {error}", file=sys.stderr)
        return 2
    if any("=" not in s for s in args.snapshot):
        print(
            "ship.py: --snapshot takes NAME=DIR, e.g. balanced=<run>/history/ep00000300",
            file=sys.stderr,
        )
        return 2
    snapshots = {k: Path(v) for k, v in (s.split("=", 1) for s in args.snapshot)}
    try:
        members = plan(args.root, snapshots)
    except (ValueError, FileNotFoundError) as err:
        print(f"ship.py: {err}", file=sys.stderr)
        return 2
    if not members:
        print(f"ship.py: no trained policy under {args.root}/step1 or step2", file=sys.stderr)
        return 2
    dest = args.dest or _default_dest()
    shipped_names = args.dest is None  # the package's own folder: agents go by their names

    def spec(name: str) -> str:
        """The AGENT argument that evaluate.py resolves to this shipped agent."""
        if shipped_names and (name in LEARNED or name == "ensemble"):
            return name
        path = dest / name if name != "ensemble" else dest
        with contextlib.suppress(ValueError):
            path = path.resolve().relative_to(Path.cwd())
        return f"ensemble:{path}" if name == "ensemble" else str(path)

    common = f"--matches {args.matches} --steps {args.steps} --seed {args.seed}"

    def row(left: str, right: str) -> tuple[dict, str]:
        summary, _ = evaluate(left, right, args.matches, args.steps, args.seed, args.workers)
        return summary, f"python training/evaluate.py --left {left} --right {right} {common}"

    rows: list[tuple[str, dict, str]] = []
    measured: dict[Path, tuple[dict, str]] = {}  # one evaluation per trained run
    for member in members:
        target = ship(member, dest)  # copy first: evaluate the shipped files
        if args.no_eval:
            print(f"shipped {member.name} <- {member.run_dir}", flush=True)
            continue
        run = Path(member.run_dir).resolve()
        if run not in measured:  # without step 2, balanced and balanced_step1 are one agent
            measured[run] = row(spec(member.name), "baseline")
        summary, command = measured[run]
        record_evaluation(member, target, summary, command)
        rows.append((member.name, summary, command))
        print(f"{member.name} vs baseline: {json.dumps(summary)}", flush=True)
    names = {m.name for m in members}
    if not args.no_eval and {"balanced", "aggressive", "defensive"} <= names:
        summary, command = row(spec("ensemble"), "baseline")
        rows.insert(0, ("ensemble", summary, command))
        print(f"ensemble vs baseline: {json.dumps(summary)}", flush=True)
    step2 = any(m.name == "balanced" and m.step == 2 for m in members)
    if not args.no_eval and step2 and "balanced_step1" in names:
        summary, command = row(spec("balanced"), spec("balanced_step1"))
        rows.append(("balanced (step 2)", summary, command))
    if rows:
        table = results_table([(name, s) for name, s, _ in rows])
        commands = "\n".join(f"- {name}: `{command}`" for name, _, command in rows)
        text = f"# Results of the shipped agents\n\n{table}\n\nRows measured with:\n\n{commands}\n"
        atomic_write_text(dest / "RESULTS.md", text)
    print(json.dumps({name: s for name, s, _ in rows}))
    return 0


if __name__ == "__main__":
    sys.exit(main())

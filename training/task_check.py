"""How often an agent succeeds at a training task (tasks.py), on seeds not used in training.

  python training/task_check.py --task hit --agent runs/hit/policy --episodes 100 --seed 5000
  python training/task_check.py --task hit --agent demonstrator --episodes 100 --seed 5000
  python training/task_check.py --task defend --agent hold --episodes 100 --seed 5000
  python training/task_check.py --task hit --agent demonstrator --explore-std 0.3 --ik-mode posture

Episode i is one task episode on seed --seed + i (training workers use seeds below 1000 per run
seed), played exactly as in training: a fresh match against `hold`, the agent on the learner's
arm through its strategy's pipeline with the learner's noise. AGENT: a policy directory
(agent.json + agent.pt; its mode action unless --sample), or a scripted reference through the
same pipeline: hold, baseline (the scripted baseline's own play) or demonstrator (the cloning
teacher: the baseline's target as the action). Prints the success rate, the outcomes, the
learner's goals and own fouls, the mean episode length, and in how many episodes the learner's
mallet touched the puck (true positions) with the puck's median top speed after the touch;
the last stdout line is one JSON object (with every episode).

--explore-std S adds Gaussian noise of std S to the agent's normalised action (in [-1, 1]) at
every step, before the EMA filter: what exploration noise of that size costs an agent, e.g. the
demonstrator against a learned actor's policy std.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time

import yaml
from airhockey_ik.ik import IK_MODES
from airhockey_policy.agent.policy_files import recorded_ik_mode
from airhockey_training.config import STRATEGIES
from airhockey_training.task_trials import (
    SCRIPTED,
    strategy_of,
    summarise,
    task_trials,
)
from airhockey_training.tasks import TASKS, make_task
from airhockey_training.worker_pools import default_workers


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--task", choices=list(TASKS), required=True)
    parser.add_argument("--agent", required=True, metavar="AGENT")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--seed", type=int, default=5000, help="episode i uses seed + i")
    parser.add_argument("--workers", type=int, default=default_workers())
    parser.add_argument(
        "--strategy", choices=STRATEGIES, default="aggressive", help="a scripted agent's pipeline"
    )
    parser.add_argument(
        "--rule",
        action="append",
        default=[],
        metavar="K=V",
        help="a task rule override (TrainConfig.task_rules), e.g. max_steps=300; repeatable",
    )
    parser.add_argument("--sample", action="store_true", help="a policy samples its actions")
    parser.add_argument("--no-noise", action="store_true", help="without the learner's noise")
    parser.add_argument(
        "--explore-std",
        type=float,
        default=0.0,
        metavar="S",
        help="Gaussian noise of std S on the normalised action before the EMA filter (default 0)",
    )
    parser.add_argument(
        "--ik-mode",
        choices=IK_MODES,
        help="the learner's IK step (default: the one a policy learned with, recorded in its "
        "agent.json; paper for scripted agents and older policies)",
    )
    args = parser.parse_args(argv)
    try:
        if args.episodes < 1 or args.workers < 1:
            raise ValueError("--episodes and --workers must be >= 1")
        if not (math.isfinite(args.explore_std) and args.explore_std >= 0.0):
            raise ValueError(f"--explore-std must be finite and >= 0, got {args.explore_std}")
        rules = {}
        for item in args.rule:
            key, sep, raw = item.partition("=")
            if not sep:
                raise ValueError(f"--rule {item!r} is not K=V")
            rules[key.strip()] = yaml.safe_load(raw)
        make_task(args.task, rules)
        strategy = strategy_of(args.agent, args.strategy)
        ik_mode = args.ik_mode or recorded_ik_mode((args.agent,))
    except (ValueError, FileNotFoundError) as exc:
        print(f"task_check.py: {exc}", file=sys.stderr)
        return 2
    start = time.perf_counter()
    try:
        trials = task_trials(
            args.task,
            args.agent,
            args.episodes,
            args.seed,
            args.workers,
            args.strategy,
            rules,
            args.sample,
            not args.no_noise,
            ik_mode,
            args.explore_std,
        )
    except ValueError as exc:  # e.g. an unreadable agent.pt (CheckpointError)
        print(f"task_check.py: {exc}", file=sys.stderr)
        return 2
    summary = summarise(trials)
    o = summary["outcomes"]
    print(
        f"{args.agent} ({strategy.name.lower()}) on {args.episodes} {args.task} episodes, seeds "
        f"{args.seed}..{args.seed + args.episodes - 1}: success {summary['success_rate']:.0%} "
        f"(success {o['success']}, conceded {o['conceded']}, own foul {o['own_foul']}, other "
        f"reset {o['reset']}, timeout {o['timeout']}); goals {summary['goals']}, own fouls "
        f"{summary['own_fouls']}, mean steps {summary['mean_steps']}; touched the puck in "
        f"{summary['touched']}, its median top speed after the touch "
        f"{summary['touched_puck_peak_median']:.2f} m/s"
    )
    result = {"task": args.task, "agent": args.agent, "strategy": strategy.name.lower()}
    result |= {"seed": args.seed, "rules": rules, "sampled": args.sample}
    result |= {"noise": not args.no_noise, "scripted": args.agent in SCRIPTED, "ik_mode": ik_mode}
    result |= {"explore_std": args.explore_std}
    result |= {"wall_s": round(time.perf_counter() - start, 1)}
    print(json.dumps(result | summary | {"trials": [dataclasses.asdict(t) for t in trials]}))
    return 0


if __name__ == "__main__":
    sys.exit(main())

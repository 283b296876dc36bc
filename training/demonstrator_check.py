"""How well the demonstrator plays through each strategy's learner pipeline.

The demonstrator (the scripted baseline acting through the learner's EMA filter, workspace, IK
velocity scale and observation noise; `workers.BaselineDemonstrator`) is the teacher of the
cloning term, so its play bounds what a clone can learn. Per strategy, over matches of `--steps`
control steps against `--opponent`:

  python training/demonstrator_check.py --opponent hold --matches 10 --steps 3000
  python training/demonstrator_check.py --strategy aggressive --no-noise

Reports goals, own fouls and penalty points per match for the learner's arm and the opponent,
and the shots from rest: episodes whose puck starts on the learner's half, by how they ended
(goal, own foul, other). The last stdout line is one JSON object.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys

import numpy as np
from airhockey_description.types import Strategy
from airhockey_policy.agent.registry import make_policy
from airhockey_training.config import (
    DEMO_ACTIONS,
    STRATEGIES,
    NoiseConfig,
    TrainConfig,
    apply_overrides,
)
from airhockey_training.env import EnvConfig, TrainingEnv
from airhockey_training.evaluation import argument_error
from airhockey_training.workers import BaselineDemonstrator

PUCK_X = 8  # observation index of the oldest stacked puck x (robot frame, < 0: own half)


def check(
    strategy: Strategy,
    mode: str,
    opponent: str,
    matches: int,
    steps: int,
    noise: bool,
    seed: int,
    planner: dict | None = None,
) -> dict:
    """Play `matches` demonstrator matches; sum the learner's and the opponent's figures."""
    totals = dict.fromkeys(("goals", "fouls", "penalty_points", "opp_goals", "opp_fouls"), 0.0)
    wins = losses = 0
    shots = {"goal": 0, "own_foul": 0, "other": 0}
    for match in range(matches):
        config = EnvConfig(
            strategy=strategy,
            match_steps=steps + 1,  # the report is read after `steps`: the match still on
            noise=dataclasses.replace(NoiseConfig(), enabled=noise),
        )
        rival = make_policy(opponent)  # one per match; each episode start resets it
        env = TrainingEnv(config, lambda rival=rival: (opponent, rival), seed=seed + match)
        demo = BaselineDemonstrator(env, mode, planner)
        obs, first = env.reset(), True
        from_rest, before = obs[PUCK_X] < 0.0, _own(env)
        for _ in range(steps):
            out = env.step(demo.act(obs[None], np.array([first]))[0])
            obs, first = out.obs, False
            if out.is_last:
                after = _own(env)
                if from_rest:
                    scored, fouled = after[0] > before[0], after[1] > before[1]
                    shots["goal" if scored else "own_foul" if fouled else "other"] += 1
                obs, first = env.reset(), True
                from_rest, before = obs[PUCK_X] < 0.0, after
        arms = env.report()["arms"]
        me, them = arms[env.side.value], arms[env.side.other.value]
        for key, value in (
            ("goals", me["goals"]),
            ("fouls", me["faults"]),
            ("penalty_points", me["penalty_points"]),
            ("opp_goals", them["goals"]),
            ("opp_fouls", them["faults"]),
        ):
            totals[key] += value
        wins += me["score"] > them["score"]
        losses += me["score"] < them["score"]
    per_match = {key: round(value / matches, 2) for key, value in totals.items()}
    return {"per_match": per_match, "wins": wins, "losses": losses, "shots_from_rest": shots}


def _own(env: TrainingEnv) -> tuple[int, int]:
    """The learner arm's goals and fouls so far in the match."""
    arm = env.report()["arms"][env.side.value]
    return arm["goals"], arm["faults"]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--strategy",
        choices=STRATEGIES,
        action="append",
        help="repeatable; default: all three",
    )
    parser.add_argument("--mode", choices=DEMO_ACTIONS, default="target", help="demo_action")
    parser.add_argument("--opponent", choices=("hold", "baseline"), default="hold")
    parser.add_argument("--matches", type=int, default=10)
    parser.add_argument("--steps", type=int, default=3000, help="control steps per match")
    parser.add_argument("--seed", type=int, default=0, help="match i uses seed + i")
    parser.add_argument("--no-noise", action="store_true", help="without the learner's noise")
    parser.add_argument(
        "--planner",
        action="append",
        default=[],
        metavar="K=V",
        help="a PlannerConfig override of the demonstrator (TrainConfig.demo_planner), e.g. "
        "line_up_tolerance=0.08; repeatable",
    )
    args = parser.parse_args(argv)
    error = argument_error((), matches=args.matches, steps=args.steps)
    if error is not None:
        print(f"demonstrator_check.py: {error}", file=sys.stderr)
        return 2
    try:
        config = apply_overrides(TrainConfig(), [f"demo_planner.{kv}" for kv in args.planner])
        config.validate()
    except ValueError as exc:
        print(f"demonstrator_check.py: {exc}", file=sys.stderr)
        return 2
    results = {}
    for name in args.strategy or STRATEGIES:
        result = check(
            Strategy[name.upper()],
            args.mode,
            args.opponent,
            args.matches,
            args.steps,
            not args.no_noise,
            args.seed,
            config.demo_planner,
        )
        results[name] = result
        m = result["per_match"]
        print(
            f"{name:10s} vs {args.opponent}: goals {m['goals']:.2f} fouls {m['fouls']:.2f} "
            f"penalty {m['penalty_points']:.2f} | opponent goals {m['opp_goals']:.2f} fouls "
            f"{m['opp_fouls']:.2f} per match | wins {result['wins']} losses {result['losses']} "
            f"of {args.matches} | shots from rest {result['shots_from_rest']}",
            flush=True,
        )
    print(
        json.dumps(
            {
                "mode": args.mode,
                "opponent": args.opponent,
                "noise": not args.no_noise,
                "planner": config.demo_planner,
                "matches": args.matches,
                "steps": args.steps,
                "strategies": results,
            }
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())

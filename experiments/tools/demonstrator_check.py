"""How well the demonstrator plays through each strategy's learner pipeline.

The demonstrator (the scripted baseline acting through the learner's EMA filter, workspace, IK
velocity scale and observation noise; `demonstrator.BaselineDemonstrator`) is the teacher of the
cloning term, so its play bounds what a clone can learn. Per strategy, over matches of `--steps`
control steps against `--opponent`:

  python experiments/tools/demonstrator_check.py --opponent hold --matches 10 --steps 3000
  python experiments/tools/demonstrator_check.py --strategy aggressive --no-noise
  python experiments/tools/demonstrator_check.py --top-speed  # how fast each pipeline moves
  python experiments/tools/demonstrator_check.py --ik-mode posture  # the posture IK's pipeline
  python experiments/tools/demonstrator_check.py --strategy aggressive --opponent baseline \
      --push 0.3 --push-rule bank_image=5 --push-rule behind=0.2  # the double-bank teacher
  python experiments/tools/demonstrator_check.py --strategy aggressive --opponent baseline \
      --serves 40
  python experiments/tools/demonstrator_check.py --strategy aggressive --serves 10 \
      --clone runs/a/policy

Reports goals, own fouls and penalty points per match for the learner's arm and the opponent,
and the shots from rest: episodes whose puck starts on the learner's half, by how they ended
(goal, own foul, other). `--top-speed` instead measures the peak mallet speed each strategy's
pipeline reaches on a step of its target, forwards, diagonally and sideways, in each IK mode
(`--ik-mode`, default both): what bounds the shots a demonstrator or a clone can play.
`--serves N --clone POLICY` lets a trained clone (a policy directory) play the serves while the
demonstrator labels every step beside it, as in DAgger, and adds how far the clone's targets are
from the labels: the median distance, the share of steps where the clone stalls (its target
within 3 cm of its own mallet while the label is over 10 cm away) and the share where the label
itself jumps by over 10 cm from one step to the next (a teacher that no single-mode policy can
follow). The last stdout line is one JSON object.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from airhockey_description.types import Strategy
from airhockey_ik.ik import IK_MODES
from airhockey_policy.agent.action import denormalise
from airhockey_policy.agent.registry import make_policy
from airhockey_policy.baseline.predictor import CONTROL_DT
from airhockey_training.config import (
    DEMO_ACTIONS,
    STRATEGIES,
    NoiseConfig,
    TrainConfig,
    apply_overrides,
)
from airhockey_training.demonstrator import BaselineDemonstrator
from airhockey_training.env import EnvConfig, TrainingEnv
from airhockey_training.evaluation import argument_error
from airhockey_training.starts import serve_spot

PUCK_X = 8  # observation index of the oldest stacked puck x (robot frame, < 0: own half)


@dataclass(frozen=True)
class Teacher:
    """The demonstrator's settings: TrainConfig's demo_action, demo_planner, demo_push and
    demo_push_rule."""

    mode: str = "target"
    planner: dict | None = None
    push: float = 0.0
    push_rule: dict | None = None


def _demonstrated(
    strategy: Strategy,
    teacher: Teacher,
    opponent: str,
    match_steps: int,
    noise: bool,
    seed: int,
    ik_mode: str = "paper",
) -> tuple[TrainingEnv, BaselineDemonstrator]:
    """A training env against `opponent` (a fresh policy, reset at each episode start) and the
    demonstrator that plays its learner arm."""
    config = EnvConfig(
        strategy=strategy,
        match_steps=match_steps,
        noise=dataclasses.replace(NoiseConfig(), enabled=noise),
        ik_mode=ik_mode,
    )
    rival = make_policy(opponent)
    env = TrainingEnv(config, lambda: (opponent, rival), seed=seed)
    demo = BaselineDemonstrator(env, teacher.mode, teacher.planner, teacher.push, teacher.push_rule)
    return env, demo


def check(
    strategy: Strategy,
    teacher: Teacher,
    opponent: str,
    matches: int,
    steps: int,
    noise: bool,
    seed: int,
    ik_mode: str = "paper",
) -> dict:
    """Play `matches` demonstrator matches; sum the learner's and the opponent's figures."""
    totals = dict.fromkeys(("goals", "fouls", "penalty_points", "opp_goals", "opp_fouls"), 0.0)
    wins = losses = 0
    shots = {"goal": 0, "own_foul": 0, "other": 0}
    for match in range(matches):
        # `steps` + 1: the report is read after `steps`, with the match still on
        env, demo = _demonstrated(
            strategy, teacher, opponent, steps + 1, noise, seed + match, ik_mode
        )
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


SERVE_OUTCOMES = ("goal", "conceded", "own_foul", "none")
STALL_NEAR = 0.03  # m: a clone target this close to its own mallet holds it still...
FAR = 0.10  # m: ...while the label is this far from it; also a label jump between two steps


@dataclass
class CloneGap:
    """How far a clone's targets are from its teacher's labels, step by step (metres)."""

    errors: list[float] = field(default_factory=list)
    stalls: int = 0
    jumps: int = 0
    last_label: np.ndarray | None = None

    def add(self, mallet: np.ndarray, target: np.ndarray, label: np.ndarray) -> None:
        self.errors.append(float(np.hypot(*(target - label))))
        own, asked = np.hypot(*(target - mallet)), np.hypot(*(label - mallet))
        self.stalls += bool(own < STALL_NEAR and asked > FAR)
        if self.last_label is not None:
            self.jumps += bool(np.hypot(*(label - self.last_label)) > FAR)
        self.last_label = label

    def summary(self) -> dict[str, float]:
        n = max(len(self.errors), 1)
        return {
            "steps": len(self.errors),
            "label_error_median_m": round(float(np.median(self.errors or [0.0])), 4),
            "stall_share": round(self.stalls / n, 4),
            "label_jump_share": round(self.jumps / n, 4),
        }


def serves(
    strategy: Strategy,
    teacher: Teacher,
    opponent: str,
    count: int,
    steps: int,
    noise: bool,
    seed: int,
    clone: Any | None = None,
    ik_mode: str = "paper",
) -> dict[str, Any]:
    """`count` serves: a resting puck in the rules' start area of the learner's half, played by
    the demonstrator (or by `clone`, a loaded policy from `clone_actor`, with the demonstrator
    labelling beside it) for up to `steps` control steps. How each ended: the learner's goal, a
    goal conceded, its own foul, or none of these in time (the rally goes on); with a clone
    also its `CloneGap` summary under "clone_gap"."""
    rng = np.random.default_rng(seed)
    env, demo = _demonstrated(strategy, teacher, opponent, 10**9, noise, seed, ik_mode)
    gap = CloneGap() if clone is not None else None
    out: dict[str, Any] = dict.fromkeys(SERVE_OUTCOMES, 0)
    for _ in range(count):
        obs, first = env.reset(puck_spot=serve_spot(rng)), True
        before = (*_own(env), _goals(env, env.side.other))
        outcome = "none"
        for _ in range(steps):
            is_first = np.array([first])
            action = label = demo.act(obs[None], is_first)[0]
            if clone is not None:
                action = np.asarray(clone.act(obs[None], is_first), np.float32).reshape(-1)[:2]
                gap.add(
                    env.mallet_position()[:2],
                    denormalise(action, strategy),
                    denormalise(label, strategy),
                )
            step = env.step(action)
            obs, first = step.obs, False
            if step.is_last:
                outcome = _serve_outcome(env, before)
                break
        out[outcome] += 1
    if gap is not None:
        out["clone_gap"] = gap.summary()
    return out


def clone_actor(policy_dir: Path, seed: int) -> Any:
    """The clone's deterministic (mode) policy, as evaluations run it."""
    from airhockey_policy.agent.policy_files import read_policy_dir
    from airhockey_policy.dreamer.inference import Policy

    files = read_policy_dir(policy_dir)
    return Policy(files.weights, n_envs=1, seed=seed, deterministic=True, device="cpu")


# Target steps (robot frame, from -> to) of the top-speed check: forwards along the table,
# diagonally across it, sideways.
SPEED_MOVES = {
    "forward": ((0.7, 0.0), (1.36, 0.0)),
    "diagonal": ((0.7, -0.3), (1.3, 0.3)),
    "sideways": ((0.8, -0.4), (0.8, 0.4)),
}


def top_speeds(
    strategy: Strategy, settle: int = 40, steps: int = 60, ik_mode: str = "paper"
) -> dict[str, float]:
    """Peak mallet speed (m/s, true state) per target step of SPEED_MOVES through the whole
    pipeline with IK step `ik_mode` (EMA, guard, simulated arm), the action moving the EMA
    filter onto the target at once (`ActionFilter.invert`), no noise, opponent holding."""
    noise = dataclasses.replace(NoiseConfig(), enabled=False)
    config = EnvConfig(strategy=strategy, noise=noise, ik_mode=ik_mode)
    rival = make_policy("hold")
    env = TrainingEnv(config, lambda: ("hold", rival), seed=0)
    env.reset()
    out = {}
    for name, (start, end) in SPEED_MOVES.items():
        for _ in range(settle):
            env.step(env.filter.invert(np.array(start)).astype(np.float32))
        last, peak = env.mallet_position(), 0.0
        for _ in range(steps):
            env.step(env.filter.invert(np.array(end)).astype(np.float32))
            now = env.mallet_position()
            peak = max(peak, float(np.hypot(*(now - last))) / CONTROL_DT)
            last = now
        out[name] = round(peak, 2)
    return out


def _serve_outcome(env: TrainingEnv, before: tuple[int, int, int]) -> str:
    """How a serve's episode ended, from the (own goals, own fouls, opponent goals) before it."""
    goals, fouls = _own(env)
    if goals > before[0]:
        return "goal"
    if _goals(env, env.side.other) > before[2]:
        return "conceded"
    return "own_foul" if fouls > before[1] else "none"


def _goals(env: TrainingEnv, side) -> int:
    return env.report()["arms"][side.value]["goals"]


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
    parser.add_argument(
        "--push",
        type=float,
        default=0.0,
        metavar="M",
        help="TrainConfig.demo_push: slow pucks pushed by the memoryless rule, M m past the puck",
    )
    parser.add_argument(
        "--push-rule",
        action="append",
        default=[],
        metavar="K=V",
        help="a PushConfig override of that rule (TrainConfig.demo_push_rule), e.g. "
        "bank_image=5 (double-bank shots) or behind=0.2 (run-up); repeatable",
    )
    parser.add_argument(
        "--serves",
        type=int,
        default=0,
        metavar="N",
        help="instead of matches: N resting pucks in the start area of the learner's half, "
        "each played for up to --serve-steps; how they ended",
    )
    parser.add_argument("--serve-steps", type=int, default=500, help="control steps per serve")
    parser.add_argument(
        "--clone",
        type=Path,
        metavar="POLICY",
        help="with --serves: this policy directory plays, the demonstrator labels beside it",
    )
    parser.add_argument(
        "--top-speed",
        action="store_true",
        help="peak mallet speeds per strategy and IK mode (--ik-mode), no matches",
    )
    parser.add_argument(
        "--ik-mode",
        choices=IK_MODES,
        action="append",
        help="the learner pipeline's IK step (TrainConfig.ik_mode); repeatable; default: "
        "paper, with --top-speed: both",
    )
    args = parser.parse_args(argv)
    if args.top_speed:
        speeds: dict[str, dict] = {}
        for mode in args.ik_mode or IK_MODES:
            for name in args.strategy or STRATEGIES:
                row = top_speeds(Strategy[name.upper()], ik_mode=mode)
                speeds.setdefault(mode, {})[name] = row
                peaks = ", ".join(f"{k} {v}" for k, v in row.items())
                print(f"{mode:8s} {name:10s} peak mallet speed (m/s): {peaks}", flush=True)
        print(json.dumps({"top_speed": speeds, "moves": SPEED_MOVES}))
        return 0
    if args.ik_mode and len(args.ik_mode) > 1:
        print("demonstrator_check.py: --ik-mode once, except with --top-speed", file=sys.stderr)
        return 2
    error = argument_error((), matches=args.matches, steps=args.steps)
    if error is not None:
        print(f"demonstrator_check.py: {error}", file=sys.stderr)
        return 2
    try:
        overrides = [f"demo_planner.{kv}" for kv in args.planner] + [f"demo_push={args.push}"]
        overrides += [f"demo_push_rule.{kv}" for kv in args.push_rule]
        config = apply_overrides(TrainConfig(), overrides)
        config.validate()
    except ValueError as exc:
        print(f"demonstrator_check.py: {exc}", file=sys.stderr)
        return 2
    teacher = Teacher(args.mode, config.demo_planner, config.demo_push, config.demo_push_rule)
    mode = (args.ik_mode or ["paper"])[0]
    clone = None
    if args.clone is not None:
        try:
            if not args.serves:
                raise ValueError("--clone needs --serves")
            clone = clone_actor(args.clone, args.seed)
        except (FileNotFoundError, ValueError, RuntimeError) as exc:
            print(f"demonstrator_check.py: --clone {args.clone}: {exc}", file=sys.stderr)
            return 2
    if args.serves:
        error = argument_error((), **{"serves": args.serves, "serve-steps": args.serve_steps})
        if error is not None:
            print(f"demonstrator_check.py: {error}", file=sys.stderr)
            return 2
        rows = {}
        for name in args.strategy or STRATEGIES:
            rows[name] = serves(
                Strategy[name.upper()],
                teacher,
                args.opponent,
                args.serves,
                args.serve_steps,
                not args.no_noise,
                args.seed,
                clone,
                mode,
            )
            print(f"{name:10s} {args.serves} serves vs {args.opponent}: {rows[name]}", flush=True)
        summary = {"push": config.demo_push, "push_rule": config.demo_push_rule, "mode": args.mode}
        summary["ik_mode"] = mode
        print(json.dumps({"serves": rows, "opponent": args.opponent, **summary}))
        return 0
    results = {}
    for name in args.strategy or STRATEGIES:
        result = check(
            Strategy[name.upper()],
            teacher,
            args.opponent,
            args.matches,
            args.steps,
            not args.no_noise,
            args.seed,
            mode,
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
                "ik_mode": mode,
                "opponent": args.opponent,
                "noise": not args.no_noise,
                "planner": config.demo_planner,
                "push": config.demo_push,
                "push_rule": config.demo_push_rule,
                "matches": args.matches,
                "steps": args.steps,
                "strategies": results,
            }
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())

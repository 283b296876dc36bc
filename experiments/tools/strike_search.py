"""Can any strike through a strategy's pipeline score from a serve? A cross-entropy search.

  python experiments/tools/strike_search.py --strategy aggressive --opponent baseline --serves 10
  python experiments/tools/strike_search.py --rally 1      # from the puck's first return instead

The question behind it: the learned agents never score against the baseline, and hand-made
shots (`baseline_check.py --fast-saves`, `--steep-saves`) say straight and single-bank shots
never beat it. Is that a limit of the arm and the baseline, or of what was tried? Each serve is
a resting puck in the rules' start area of the learner's half. A plan is an open-loop sequence
of `WAYPOINTS` normalised mallet targets, each held for 1-25 control steps, then the home
corner; it is played through the strategy's whole pipeline (EMA filter, workspace, IK velocity
scale, guard), without noise, against the opponent for `HORIZON` steps. The cross-entropy
method keeps the best eighth of each population. Its objective: 10 for a goal, plus the
furthest the puck got past the opponent mallet (m, along the table), so near misses guide it.

With `--rally K` the search starts later: from each serve the baseline demonstrator plays the
learner's arm until the opponent has sent the puck back over the centre line K times (the
states of a rally, a moving puck and an opponent out of its ready pose), then the plan begins.

Per serve it prints the best objective and how many of the rollouts scored; a serve with goals
proves a scoring strike exists there (replay `best_plan` to see it). The last stdout line is
one JSON object. Each rollout replays its serve from a fresh, seeded environment, so the search
is deterministic for a seed.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from dataclasses import dataclass

import numpy as np
from airhockey_description.frames import BASE_OFFSET_X
from airhockey_description.types import Strategy
from airhockey_policy.agent.registry import make_policy
from airhockey_training.config import STRATEGIES, NoiseConfig
from airhockey_training.demonstrator import BaselineDemonstrator
from airhockey_training.env import EnvConfig, TrainingEnv
from airhockey_training.evaluation import argument_error, map_in_processes
from airhockey_training.starts import serve_spot

WAYPOINTS = 4  # targets per plan
HOLD_STEPS = (1, 25)  # control steps each target is held
HORIZON = 160  # control steps a rollout lasts at most (3.2 s)
SETTLE = 15  # steps at the home corner before the plan starts (the opponent gets ready)
RALLY_STEPS = 3000  # at most this long to reach the rally's start state
HOME = np.array([-1.0, 0.0])  # normalised action: the back of the workspace, centred
GOAL_BONUS = 10.0


@dataclass(frozen=True)
class Serve:
    strategy: str
    opponent: str
    spot: tuple[float, float]  # resting puck, the learner's robot frame
    seed: int
    iterations: int
    population: int
    rally: int = 0  # returns by the opponent, played by the demonstrator, before the plan


def serve_spots(count: int, seed: int) -> list[tuple[float, float]]:
    """Rest spots drawn from the rules' start area of the learner's half (robot frame)."""
    rng = np.random.default_rng(seed)
    return [tuple(float(v) for v in serve_spot(rng)) for _ in range(count)]


def plan_actions(theta: np.ndarray) -> list[np.ndarray]:
    """The per-step actions of a plan vector (x, y, hold steps) x WAYPOINTS."""
    actions = []
    for x, y, hold in np.asarray(theta, dtype=float).reshape(WAYPOINTS, 3):
        steps = int(np.clip(round(hold), *HOLD_STEPS))
        actions += [np.clip(np.array([x, y]), -1.0, 1.0)] * steps
    return actions


def start(serve: Serve) -> TrainingEnv | None:
    """A fresh, seeded environment in the serve's start state (None: the rally ended first)."""
    config = EnvConfig(
        strategy=Strategy[serve.strategy.upper()],
        match_steps=10**6,
        noise=dataclasses.replace(NoiseConfig(), enabled=False),
    )
    rival = make_policy(serve.opponent)
    env = TrainingEnv(config, lambda: (serve.opponent, rival), seed=serve.seed)
    obs = env.reset(puck_spot=np.array(serve.spot))
    if serve.rally == 0:
        for _ in range(SETTLE):
            env.step(HOME)
        return env
    demo, first, returns = BaselineDemonstrator(env, "inverse"), True, 0
    before = float(env.learner_view.puck_position[0])
    for _ in range(RALLY_STEPS):
        out = env.step(demo.act(obs[None], np.array([first]))[0])
        obs, first = out.obs, False
        if out.is_last:
            return None
        now = float(env.learner_view.puck_position[0])
        returns += int(before > BASE_OFFSET_X >= now)  # crossed into the learner's half
        if returns == serve.rally:
            return env
        before = now
    return None


def play_plan(serve: Serve, theta: np.ndarray) -> tuple[float, bool]:
    """One rollout of a plan from the serve: (objective, scored)."""
    env = start(serve)
    if env is None:
        raise ValueError(f"serve {serve.spot}: the rally ended before return {serve.rally}")
    actions = plan_actions(theta)
    goals = env.report()["arms"][env.side.value]["goals"]
    furthest = -np.inf
    for t in range(HORIZON):
        out = env.step(actions[t] if t < len(actions) else HOME)
        view = env.learner_view
        furthest = max(furthest, float(view.puck_position[0] - view.opponent_mallet[0]))
        if out.is_last:
            break
    scored = env.report()["arms"][env.side.value]["goals"] > goals
    return GOAL_BONUS * scored + furthest, scored


def search(serve: Serve) -> dict:
    """Cross-entropy search over plans for one serve."""
    if start(serve) is None:
        return {"spot": [round(v, 4) for v in serve.spot], "skipped": "no such rally state"}
    rng = np.random.default_rng(serve.seed)
    mean = np.tile([0.0, 0.0, 10.0], WAYPOINTS)
    std = np.tile([0.6, 0.6, 6.0], WAYPOINTS)
    floor = np.tile([0.05, 0.05, 1.0], WAYPOINTS)  # keeps the search from collapsing
    best, best_plan, goals, rollouts = -np.inf, mean, 0, 0
    for _ in range(serve.iterations):
        plans = mean + std * rng.standard_normal((serve.population, mean.size))
        results = [play_plan(serve, p) for p in plans]
        scores = np.array([r[0] for r in results])
        goals += sum(r[1] for r in results)
        rollouts += len(plans)
        if scores.max() > best:
            best, best_plan = float(scores.max()), plans[int(scores.argmax())]
        elite = plans[np.argsort(scores)[-max(2, serve.population // 8) :]]
        mean, std = elite.mean(axis=0), elite.std(axis=0) + floor
    return {
        "spot": [round(v, 4) for v in serve.spot],
        "best": round(best, 4),
        "goals": int(goals),
        "rollouts": rollouts,
        "best_plan": [round(float(v), 4) for v in best_plan],
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--strategy", choices=STRATEGIES, default="aggressive")
    parser.add_argument("--opponent", default="baseline", help="an agent spec of the registry")
    parser.add_argument("--serves", type=int, default=10, help="rest spots searched")
    parser.add_argument("--iterations", type=int, default=10, help="cross-entropy iterations")
    parser.add_argument("--population", type=int, default=64, help="plans per iteration")
    parser.add_argument(
        "--rally", type=int, default=0, metavar="K", help="start at the opponent's K-th return"
    )
    parser.add_argument("--seed", type=int, default=0, help="spots and search noise")
    parser.add_argument("--workers", type=int, default=2, help="processes, one serve each")
    args = parser.parse_args(argv)
    error = argument_error(
        (args.opponent,),
        serves=args.serves,
        iterations=args.iterations,
        population=args.population,
        workers=args.workers,
    )
    if error is not None:
        print(f"strike_search.py: {error}", file=sys.stderr)
        return 2
    specs = [
        Serve(
            args.strategy,
            args.opponent,
            spot,
            args.seed + i,
            args.iterations,
            args.population,
            args.rally,
        )
        for i, spot in enumerate(serve_spots(args.serves, args.seed))
    ]
    print(
        f"searching {len(specs)} serves x {args.iterations} x {args.population} plans "
        f"({args.strategy} vs {args.opponent}) in {args.workers} processes ...",
        flush=True,
    )
    start = time.perf_counter()
    rows = map_in_processes(search, specs, args.workers)
    skipped = [row for row in rows if "skipped" in row]
    rows = [row for row in rows if "skipped" not in row]
    for row in rows:
        print(
            f"serve at ({row['spot'][0]:.2f}, {row['spot'][1]:+.2f}): best {row['best']:.3f}, "
            f"{row['goals']} goals in {row['rollouts']} rollouts"
        )
    with_goals = sum(row["goals"] > 0 for row in rows)
    print(f"{with_goals} of {len(rows)} serves have a scoring strike ({len(skipped)} skipped)")
    summary = {
        "strategy": args.strategy,
        "opponent": args.opponent,
        "rally": args.rally,
        "skipped": len(skipped),
        "serves_with_goals": with_goals,
        "serves": len(rows),
        "wall_s": round(time.perf_counter() - start, 1),
        "rows": rows,
    }
    print(json.dumps({"strike_search": summary}))
    return 0


if __name__ == "__main__":
    sys.exit(main())

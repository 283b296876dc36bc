"""How well the hit task's aim term (airhockey_training/aim.py) tells scoring shots from misses.

Launches the puck on a grid of straight shots from the learner's half against `hold` (the
learner's arm holding at home), plays each until a puck reset or `--steps`, and compares the
outcome with the aim the hit task pays at launch: its mean over the shots that scored and over
those that did not, the same for the earlier aim (the straight line's distance from the goal's
centre, 0.25 m wide), and how many shots the margin calls goals. Last stdout line: one JSON
object.

    python experiments/tools/aim_check.py [--step 2] [--speeds 1.5,2.5]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from dataclasses import dataclass

import numpy as np
from airhockey_description.types import Strategy
from airhockey_policy.agent.registry import make_policy
from airhockey_training.aim import shot_margin
from airhockey_training.env import EnvConfig, TrainingEnv
from airhockey_training.task_trials import ScriptedLearner
from airhockey_training.tasks import Hit, PuckStart

ORIGINS_X = (1.05, 1.2, 1.3)  # m, the learner's robot frame (the start area, ahead of home)
ORIGINS_Y = (-0.3, -0.15, 0.0, 0.15, 0.3)
EARLIER_WIDTH = 0.25  # m: the earlier aim's width around the goal centre
GOAL_REACH_X = 2.45235  # the puck centre's reach at the opponent's end, robot frame


@dataclass(frozen=True)
class Launch(Hit):
    """A hit episode whose puck starts at `origin` with `velocity` (robot frame)."""

    origin: tuple[float, float] = (1.05, 0.0)
    velocity: tuple[float, float] = (2.0, 0.0)

    def start(self, rng: np.random.Generator) -> PuckStart:
        return PuckStart(np.array(self.origin), np.array(self.velocity))

    def mallet_start(self, rng: np.random.Generator, puck: PuckStart) -> np.ndarray | None:
        return None


def play(task: Hit, steps: int) -> tuple[bool, np.ndarray]:
    """(scored, hold's mallet position at the launch) of one shot."""
    env = TrainingEnv(
        EnvConfig(strategy=Strategy.AGGRESSIVE, task=task, ik_mode="posture"),
        lambda: ("hold", make_policy("hold")),
        seed=1,
    )
    learner = ScriptedLearner(env, make_policy("hold", kinematics=env.kin))
    obs, first = env.reset(), True
    opponent = np.asarray(env.learner_view.opponent_mallet[:2], dtype=float)
    for _ in range(steps):
        action = np.asarray(learner.act(obs[None], np.array([first])), np.float32).reshape(-1)
        out = env.step(action[:2])
        obs, first = out.obs, False
        if out.is_last:
            return bool(out.success), opponent
    return False, opponent


def aims(origin: np.ndarray, velocity: np.ndarray, opponent: np.ndarray, width: float):
    """(this aim, the earlier aim) of a launch."""
    margin = shot_margin(origin, velocity, opponent)
    now = min(1.0, max(0.0, 1.0 + margin / width))
    miss = origin[1] + velocity[1] / velocity[0] * (GOAL_REACH_X - origin[0])
    return now, max(0.0, 1.0 - abs(miss) / EARLIER_WIDTH), margin


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--step", type=float, default=2.0, help="degrees between directions")
    parser.add_argument("--max-angle", type=float, default=50.0, help="degrees off the x axis")
    parser.add_argument("--speeds", default="1.5,2.5", help="launch speeds, m/s")
    parser.add_argument("--steps", type=int, default=150, help="control steps per shot")
    parser.add_argument("--progress", action="store_true", help="one line per shot")
    args = parser.parse_args()
    width = Hit().aim_width
    speeds = [float(s) for s in args.speeds.split(",")]
    angles = np.arange(-args.max_angle, args.max_angle + 1e-9, args.step)
    base = {f.name: getattr(Hit(), f.name) for f in dataclasses.fields(Hit)}
    base["max_steps"] = args.steps
    rows = []
    for x in ORIGINS_X:
        for y in ORIGINS_Y:
            for speed in speeds:
                for angle in angles:
                    a = np.deg2rad(angle)
                    velocity = speed * np.array([np.cos(a), np.sin(a)])
                    task = Launch(**base, origin=(x, y), velocity=tuple(velocity))
                    scored, opponent = play(task, args.steps)
                    now, earlier, margin = aims(np.array([x, y]), velocity, opponent, width)
                    rows.append((scored, now, earlier, margin > 0.0))
                    if args.progress:
                        print(f"{x} {y} {speed} {angle:+.0f}: scored {scored}, aim {now:.2f}")
    scored = np.array([r[0] for r in rows])
    now, earlier = np.array([r[1] for r in rows]), np.array([r[2] for r in rows])
    called = np.array([r[3] for r in rows])
    summary = {
        "shots": len(rows),
        "scored": int(scored.sum()),
        "aim_on_goals": round(float(now[scored].mean()), 3) if scored.any() else None,
        "aim_on_misses": round(float(now[~scored].mean()), 3),
        "earlier_aim_on_goals": round(float(earlier[scored].mean()), 3) if scored.any() else None,
        "earlier_aim_on_misses": round(float(earlier[~scored].mean()), 3),
        "margin_calls_goal": int(called.sum()),
        "margin_calls_goal_and_scored": int((called & scored).sum()),
    }
    print(
        f"{summary['scored']} of {len(rows)} shots scored; aim {summary['aim_on_goals']} on "
        f"goals, {summary['aim_on_misses']} on misses (earlier aim "
        f"{summary['earlier_aim_on_goals']} / {summary['earlier_aim_on_misses']})"
    )
    print(json.dumps(summary))


if __name__ == "__main__":
    main()

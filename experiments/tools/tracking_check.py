"""Arm tracking of this simulation beside the challenge's own env, on one command sequence.

Both envs are driven the same way: a scripted sequence of mallet targets (600 control steps,
12 s: moves from rest between the corners and edges of the aggressive workspace, holds, a fast
circle) goes through this repo's command guard + IK (airhockey_ik.guard.CommandGuard), closed
loop on each env's own observation (measured joints, reported joint velocity). The left (first)
arm plays it; the other arm holds at home, the puck rests out of reach. Both start from this
sim's home posture. Every figure is computed here, with this repo's kinematics, from the
measured joints and the reported velocities of each env:

- sag: commanded minus measured mallet height, FK(q_command) - FK(q_measured), after each step
  (mean and worst, mm);
- joint-2 overshoot: per move from rest (each target segment), the peak reported joint-2 speed
  less the peak commanded one; the worst over the moves (rad/s);
- steps over a bound: steps at which the constraint monitor (sim/monitor.violations) finds any
  violation on the measured state, and how many of them are end-effector / joint-velocity ones.

The challenge's env (github.com/AirHockeyChallenge/air_hockey_challenge, its IiwaPositionDouble,
linear interpolation, order -1 as here) runs in a subprocess under its own Python, since it needs
mushroom-rl, which is no dependency of this project. Set it up outside the repository:

    python3 -m venv /tmp/chvenv
    /tmp/chvenv/bin/pip install "numpy==2.3.*" mujoco mushroom-rl scipy
    git clone https://github.com/AirHockeyChallenge/air_hockey_challenge /tmp/challenge

(a copy whose visual mesh iiwas/assets/link_7.stl is missing runs with any STL put there: it is a
visual-only geom of a body with its own inertia). Then, with ros2_ws/env.sh sourced:

    python experiments/tools/tracking_check.py [--challenge-python /tmp/chvenv/bin/python]
        [--challenge-repo /tmp/challenge] [--margins 0.003 0.006 0.01] [--velocity-scales 1 0.85]

The defaults are those paths (or $CHALLENGE_PYTHON / $CHALLENGE_REPO). When they are absent the
tool says so and measures this sim alone. Last stdout line: one JSON object.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

STEPS = 600
SEGMENT = 40  # control steps per target of the point-to-point part
# Point-to-point targets (robot frame, m): moves from rest to the corners and edges of the box;
# most lie beyond it and are clamped by the guard, so its box margin decides how close to the
# constraint box the mallet arrives at speed.
POINTS = (
    (0.65, 0.0),
    (1.25, 0.50),
    (0.55, 0.50),
    (0.55, -0.50),
    (1.30, -0.50),
    (0.90, 0.0),
    (0.55, 0.0),
    (1.10, 0.50),
    (1.10, -0.50),
    (0.70, 0.30),
)
CIRCLE_CENTRE, CIRCLE_RADIUS, CIRCLE_HZ = (0.95, 0.0), 0.3, 1.0
PUCK_WORLD = (0.5, 0.4)  # at rest on the other half, clear of both mallets
DEFAULT_PYTHON = os.environ.get("CHALLENGE_PYTHON", "/tmp/chvenv/bin/python")
DEFAULT_REPO = os.environ.get("CHALLENGE_REPO", "/tmp/challenge")
TOLERANCE = 0.25  # relative agreement asked of this sim's figures


def target(k: int) -> tuple[float, float]:
    """The mallet target at control step k (robot frame)."""
    points = len(POINTS) * SEGMENT
    if k < points:
        return POINTS[k // SEGMENT]
    k -= points
    if k < 100:
        phase = 2 * math.pi * CIRCLE_HZ * 0.02 * k
        cx, cy = CIRCLE_CENTRE
        return cx + CIRCLE_RADIUS * math.cos(phase), cy + CIRCLE_RADIUS * math.sin(phase)
    return POINTS[0]


def segments() -> list[tuple[int, int]]:
    """Step ranges that start from rest: each point-to-point target, the circle, the last hold."""
    points = len(POINTS) * SEGMENT
    out = [(i * SEGMENT, (i + 1) * SEGMENT) for i in range(len(POINTS))]
    return [*out, (points, points + 100), (points + 100, STEPS)]


# --------------------------------------------------------------------------- the two envs
# An env is a function (q_command, qd_command) -> (q_measured, qd_reported) with a start state.


@dataclass
class Trace:
    """One run: per step the command sent and the state measured after it, (STEPS, 7) each."""

    q_command: np.ndarray
    qd_command: np.ndarray
    q: np.ndarray
    qd: np.ndarray


Stepper = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]


def ours(tracking: str) -> tuple[np.ndarray, np.ndarray, Stepper, Callable[[], None]]:
    """This sim: (q0, qd0, step, close); rules off, the right arm holding."""
    from airhockey_description.frames import Side
    from airhockey_description.types import ArmCommand
    from airhockey_sim_bridge.sim.match import MatchConfig, MatchEnv

    env = MatchEnv(MatchConfig(rules_enabled=False, tracking=tracking), seed=0)
    obs = env.reset(seed=0, puck_position=PUCK_WORLD)
    hold = ArmCommand(env.initial_q, np.zeros(7))

    def step(q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        o = env.step({Side.LEFT: ArmCommand(q, qd), Side.RIGHT: hold}).observations[Side.LEFT]
        return o.joint_positions, o.joint_velocities

    left = obs[Side.LEFT]
    return left.joint_positions, left.joint_velocities, step, lambda: None


def challenge(
    python: str, repo: str, q0: np.ndarray
) -> tuple[np.ndarray, np.ndarray, Stepper, Callable[[], None]]:
    """The challenge's env in a subprocess (this file with --serve under its Python)."""
    proc = subprocess.Popen(
        [python, __file__, "--serve", "--challenge-repo", repo],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    assert proc.stdin is not None and proc.stdout is not None

    def ask(message: dict) -> tuple[np.ndarray, np.ndarray]:
        proc.stdin.write(json.dumps(message) + "\n")
        proc.stdin.flush()
        line = proc.stdout.readline()
        if not line:
            raise RuntimeError("the challenge's env exited (see its stderr above)")
        reply = json.loads(line)
        return np.array(reply["q"]), np.array(reply["qd"])

    q, qd = ask({"q0": q0.tolist(), "puck": PUCK_WORLD})

    def step(q_cmd: np.ndarray, qd_cmd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return ask({"q": q_cmd.tolist(), "qd": qd_cmd.tolist()})

    def close() -> None:
        proc.stdin.close()
        proc.wait(timeout=30)

    return q, qd, step, close


def serve(repo: str) -> None:
    """Runs under the challenge's Python: its two-arm env, one JSON line in, one out per step."""
    sys.path.insert(0, repo)
    from air_hockey_challenge.environments.position_control_wrapper import (  # type: ignore
        IiwaPositionDouble,
    )

    env = IiwaPositionDouble(interpolation_order=(-1, -1), horizon=10**7)
    ids = env.actuator_joint_ids[:7]
    hold = None
    for line in sys.stdin:
        message = json.loads(line)
        if "q0" in message:
            env.init_state = np.array(message["q0"])
            env.reset()
            env._write_data("puck_x_pos", message["puck"][0])
            env._write_data("puck_y_pos", message["puck"][1])
            hold = np.vstack([env.init_state, np.zeros(7)])
        else:
            command = np.vstack([message["q"], message["qd"]])
            env.step(np.stack([command, hold]))
        q = env._data.qpos[ids]
        qd = env.q_vel_prev[:7]  # the filter state: the reported joint velocity
        print(json.dumps({"q": q.tolist(), "qd": qd.tolist()}), flush=True)


# --------------------------------------------------------------------------- one run


def run(
    env: tuple[np.ndarray, np.ndarray, Stepper, Callable[[], None]],
    box_margin: float,
    velocity_scale: float | None,
) -> Trace:
    """The target sequence through the guard, closed loop on this env's observations."""
    from airhockey_description.kinematics import ArmKinematics
    from airhockey_description.types import Strategy
    from airhockey_ik.guard import CommandGuard, GuardConfig

    q, qd, step, close = env
    config = GuardConfig(
        strategy=Strategy.AGGRESSIVE, box_margin=box_margin, velocity_scale=velocity_scale
    )
    guard = CommandGuard(ArmKinematics(), config)
    guard.reset(q)
    rows: list[tuple[np.ndarray, ...]] = []
    try:
        for k in range(STEPS):
            command = guard.step(np.array(target(k)), q, qd).command
            q_cmd = np.asarray(command.position, float)
            qd_cmd = np.asarray(command.velocity, float)
            q, qd = step(q_cmd, qd_cmd)
            rows.append((q_cmd, qd_cmd, np.array(q), np.array(qd)))
    finally:
        close()
    q_c, qd_c, q_m, qd_m = (np.array(col) for col in zip(*rows, strict=True))
    return Trace(q_c, qd_c, q_m, qd_m)


def figures(trace: Trace) -> dict[str, float]:
    """Sag, joint-2 overshoot and steps over a bound of one run (see the module docstring)."""
    from airhockey_description.kinematics import ArmKinematics
    from airhockey_sim_bridge.sim.monitor import Violation, violations

    kin = ArmKinematics()
    sag, found = [], []
    for q_c, q_m, qd_m in zip(trace.q_command, trace.q, trace.qd, strict=True):
        ee, elbow, wrist = kin.ee_and_heights(q_m)
        sag.append(kin.fk(q_c)[2] - ee[2])
        found.append(violations(q_m[None], qd_m[None], [ee.tolist()], [(elbow, wrist)])[0])
    overshoot = max(
        np.abs(trace.qd[a:b, 1]).max() - np.abs(trace.qd_command[a:b, 1]).max()
        for a, b in segments()
    )
    return {
        "mean_sag_mm": 1e3 * float(np.mean(sag)),
        "worst_sag_mm": 1e3 * float(np.max(sag)),
        "joint2_overshoot": float(overshoot),
        "steps_over_a_bound": sum(1 for f in found if f),
        "end_effector_steps": sum(1 for f in found if Violation.END_EFFECTOR in f),
        "joint_velocity_steps": sum(1 for f in found if Violation.JOINT_VELOCITY in f),
    }


# --------------------------------------------------------------------------- report


def _available(python: str, repo: str) -> str | None:
    """None when the challenge's env can run, else why not."""
    if not Path(python).exists():
        return f"no Python for the challenge's env at {python} (--challenge-python)"
    if not (Path(repo) / "air_hockey_challenge").is_dir():
        return f"no challenge repository at {repo} (--challenge-repo)"
    return None


def _row(name: str, f: dict[str, float]) -> str:
    return (
        f"{name:28s} {f['mean_sag_mm']:8.2f} {f['worst_sag_mm']:9.2f} "
        f"{f['joint2_overshoot']:10.3f} {f['steps_over_a_bound']:7d} "
        f"{f['end_effector_steps']:5d} {f['joint_velocity_steps']:5d}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.epilog = __doc__.split("\n\n", 1)[1]
    parser.add_argument("--challenge-python", default=DEFAULT_PYTHON)
    parser.add_argument("--challenge-repo", default=DEFAULT_REPO)
    parser.add_argument("--margins", type=float, nargs="+", default=[0.003])
    parser.add_argument("--velocity-scales", type=float, nargs="+", default=[1.0])
    parser.add_argument("--serve", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.serve:
        serve(args.challenge_repo)
        return
    missing = _available(args.challenge_python, args.challenge_repo)
    if missing:
        print(f"challenge's env ABSENT: {missing}; measuring this sim alone")
    results: list[dict] = []
    print(
        f"{'env':28s} {'mean sag':>8s} {'worst sag':>9s} {'j2 oversh.':>10s} "
        f"{'bounds':>7s} {'ee':>5s} {'qd':>5s}"
    )
    for margin in args.margins:
        for scale in args.velocity_scales:
            runs = {f"ours {t}": ours(t) for t in ("challenge", "ideal")}
            if not missing:
                q0 = runs["ours challenge"][0]
                runs = {
                    "challenge's env": challenge(args.challenge_python, args.challenge_repo, q0),
                    **runs,
                }
            print(f"box_margin {margin * 1e3:.0f} mm, velocity scale {scale:g}")
            row: dict = {"box_margin": margin, "velocity_scale": scale}
            for name, env in runs.items():
                f = figures(run(env, margin, scale))
                row[name] = f
                print(_row(name, f))
            if not missing:
                ref, mine = row["challenge's env"], row["ours challenge"]
                within = {
                    k: abs(mine[k] - ref[k]) <= TOLERANCE * abs(ref[k])
                    for k in (
                        "mean_sag_mm",
                        "worst_sag_mm",
                        "joint2_overshoot",
                        "steps_over_a_bound",
                    )
                }
                row["within_25_percent"] = within
                print("within +-25 % of the challenge's:", within)
            results.append(row)
    print(json.dumps({"tool": "tracking_check", "steps": STEPS, "results": results}))


if __name__ == "__main__":
    main()

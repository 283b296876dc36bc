"""Simulation speed: control steps (20 ms each, 20 physics substeps) per second on one core.

Cases (each on a fresh MatchEnv, same seed):
- hold_bare: both arms holding, rules and monitor off (physics + low-level control only)
- hold: both arms holding, rules and monitor on (the issue's target case: >= 2000 steps/s)
- track: both arms following a 1 Hz joint-space sine at 60 % of the velocity limits, rules and
  monitor on
- ik_track: both arms tracking moving Cartesian targets (a 0.5 Hz ellipse over the balanced
  workspace) through the IK and command guard, closed loop on the observations; rules and
  monitor on. This is what a training or evaluation step costs without the policy.
- hold_bouncing: as `hold` with random puck impulses (p = 0.1 per step, 1.5 m/s) keeping the
  puck moving into rims, mallets and goals (contacts and rule resets included)
- hold_no_friction: as `hold` with the joints' frictionloss off (SceneOptions(joint_friction=False))
- track_cubic: as `track` with cubic (order 3) interpolation (substeps stepped from Python)
- hold_exact: as `hold` with the per-substep reference controller (control="exact")
- hold_ideal, track_ideal: as `hold`, `track` with the ideal arm tracking (tracking="ideal":
  full-model feed-forward, true velocity damped, one mj_step(nstep=20) per affine cycle); the
  other cases run the challenge's tracking (the default), 20 mj_step calls per cycle

Rates are given per wall-clock second and per CPU second of this process (the machine's two
cores are shared, so the CPU rate is the steadier figure).

    make bench BENCH=sim [ARGS="--steps 3000"]

Last stdout line: one JSON object.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from collections.abc import Callable

import numpy as np
from airhockey_description.frames import Side
from airhockey_description.kinematics import ArmKinematics
from airhockey_description.limits import IIWA14
from airhockey_description.types import ArmCommand, Strategy
from airhockey_description.workspaces import WORKSPACES
from airhockey_ik.guard import CommandGuard, GuardConfig
from airhockey_sim_bridge.sim.match import MatchConfig, MatchEnv
from airhockey_sim_bridge.sim.noise import DisturbanceConfig
from airhockey_sim_bridge.sim.scene import SceneOptions

TARGET = 2000.0
WARMUP = 50  # untimed steps before each measurement


def _hold(env: MatchEnv, k: int) -> dict[Side, ArmCommand]:
    del k
    return {s: ArmCommand(env.initial_q, np.zeros(7)) for s in Side}


def _track(env: MatchEnv, k: int) -> dict[Side, ArmCommand]:
    # 1 Hz, peak speed 60 % of the limits: stays clear of the position limits (no clipping)
    amp = 0.6 * IIWA14.velocity / (2 * np.pi)
    phase = 2 * np.pi * 0.02 * k
    q = env.initial_q + amp * np.sin(phase)
    qd = amp * 2 * np.pi * np.cos(phase)
    return {s: ArmCommand(q, qd) for s in Side}


CASES = {
    "hold_bare": (dict(rules_enabled=False, monitor_enabled=False), _hold),
    "hold": ({}, _hold),
    "track": ({}, _track),
    "hold_bouncing": (
        dict(disturbance=DisturbanceConfig(impulse_probability=0.1, impulse_std=1.5)),
        _hold,
    ),
    "hold_no_friction": (dict(scene=SceneOptions(joint_friction=False)), _hold),
    "track_cubic": (dict(interpolation="cubic"), _track),
    "hold_exact": (dict(control="exact"), _hold),
    "hold_ideal": (dict(tracking="ideal"), _hold),
    "track_ideal": (dict(tracking="ideal"), _track),
}


def measure(step: Callable[[int], object], steps: int) -> dict:
    """Rates of `step(k)` over `steps` calls after WARMUP untimed ones (k counts on)."""
    for k in range(WARMUP):
        step(k)
    wall, cpu = time.perf_counter(), time.process_time()
    for k in range(WARMUP, WARMUP + steps):
        step(k)
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    return {"steps_per_s_wall": steps / wall, "steps_per_s_cpu": steps / cpu}


def run_ik_track(steps: int) -> dict:
    """Closed loop through the guard: targets move on an ellipse inside the balanced box."""
    env = MatchEnv(MatchConfig(), seed=0)
    obs = env.reset()
    box = WORKSPACES[Strategy.BALANCED]
    centre = np.array([(box.x_min + box.x_max) / 2, 0.0])
    radius = np.array([0.4 * (box.x_max - box.x_min), 0.8 * box.y_max])
    guards = {
        s: CommandGuard(ArmKinematics(), GuardConfig(strategy=Strategy.BALANCED)) for s in Side
    }
    for side, guard in guards.items():
        guard.reset(obs[side].joint_positions)

    def step(k: int) -> None:
        nonlocal obs
        phase = 2 * np.pi * 0.5 * 0.02 * k
        target = centre + radius * np.array([np.cos(phase), np.sin(phase)])
        commands = {
            side: guard.step(target, obs[side].joint_positions, obs[side].joint_velocities).command
            for side, guard in guards.items()
        }
        obs = env.step(commands).observations

    return measure(step, steps)


def run_case(name: str, steps: int) -> dict:
    if name == "ik_track":
        return run_ik_track(steps)
    overrides, policy = CASES[name]
    env = MatchEnv(MatchConfig(**overrides), seed=0)
    commands = [policy(env, k) for k in range(WARMUP + steps)]  # built outside the timed loop
    return measure(lambda k: env.step(commands[k]), steps)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=2000)
    names = [*CASES, "ik_track"]
    parser.add_argument("--cases", nargs="*", default=names, choices=names)
    args = parser.parse_args()
    results = {}
    for name in args.cases:
        results[name] = run_case(name, args.steps)
        r = results[name]
        print(
            f"{name:18s} {r['steps_per_s_wall']:8.0f} steps/s wall  "
            f"{r['steps_per_s_cpu']:8.0f} steps/s cpu  "
            f"({r['steps_per_s_cpu'] * 0.02:.0f}x real time)"
        )
    summary = {
        "bench": "sim",
        "steps": args.steps,
        "target_steps_per_s": TARGET,
        "load_average_1min": os.getloadavg()[0],
        "cases": {k: {m: round(v, 1) for m, v in r.items()} for k, r in results.items()},
    }
    if "hold" in results:
        summary["hold_meets_target_cpu"] = results["hold"]["steps_per_s_cpu"] >= TARGET
    print(json.dumps(summary))


if __name__ == "__main__":
    main()

"""Per-step compute of the scripted baseline (target: p99 < 2 ms), in a baseline-vs-baseline
match through the command guard.

Times BaselinePolicy.act for both arms, in wall time and in thread CPU time (the latter is what
the policy costs on a machine shared with other processes).

    python benchmarks/bench_baseline.py --steps 1500

Last stdout line: one JSON object.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
from airhockey_description.frames import Side
from airhockey_description.kinematics import ArmKinematics
from airhockey_description.types import Strategy
from airhockey_ik.guard import CommandGuard, GuardConfig
from airhockey_policy.baseline.agent import BaselinePolicy
from airhockey_sim_bridge.sim.match import MatchConfig, MatchEnv


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--steps", type=int, default=1500)
    ap.add_argument("--seed", type=int, default=1000)
    args = ap.parse_args()
    env = MatchEnv(MatchConfig(steps=args.steps), seed=args.seed)
    obs = env.reset(seed=args.seed)
    arms = {}
    for side in Side:
        kin = ArmKinematics()
        guard = CommandGuard(kin, GuardConfig(strategy=Strategy.BASELINE))
        guard.reset(obs[side].joint_positions)
        policy = BaselinePolicy(kin)
        policy.reset(obs[side])
        arms[side] = (policy, guard)
    wall, cpu = [], []
    for _ in range(args.steps):
        commands = {}
        for side, (policy, guard) in arms.items():
            o = obs[side]
            t0, c0 = time.perf_counter(), time.thread_time()
            target = policy.act(o)
            cpu.append(time.thread_time() - c0)
            wall.append(time.perf_counter() - t0)
            commands[side] = guard.step(target.position, o.joint_positions, o.joint_velocities)
            commands[side] = commands[side].command
        result = env.step(commands)
        obs = result.observations
        if result.events.reset_reason is not None and int(result.events.reset_reason) != 0:
            for side, (policy, _) in arms.items():
                policy.reset(obs[side])
    out = {}
    for name, values in (("wall", wall), ("cpu", cpu)):
        t = np.array(values) * 1e3
        out[f"act_{name}_ms"] = {
            "mean": float(t.mean()),
            "p50": float(np.median(t)),
            "p99": float(np.percentile(t, 99)),
            "max": float(t.max()),
        }
        print(
            f"act {name}: mean {t.mean():.3f} p50 {np.median(t):.3f} "
            f"p99 {np.percentile(t, 99):.3f} max {t.max():.3f} ms over {len(t)} calls"
        )
    out["target_p99_ms"] = 2.0
    print(json.dumps(out))


if __name__ == "__main__":
    main()

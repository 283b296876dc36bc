"""Per-step time of the whole ensemble policy: three DreamerV3 members + estimator + rules.

Members have random weights of the chosen size (the timing does not depend on training); each
step runs what the policy node runs per control cycle: three observation builders, three
recurrent network steps, EMA, reset detection, score estimate and strategy rules. The puck
follows a synthetic track with a puck reset every 250 steps. Target (issue 8): p99 <= 5 ms
for the paper's size (size12m).

    python benchmarks/bench_ensemble.py --size size12m --steps 1000

Last stdout line: one JSON object.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

import numpy as np
import torch
from airhockey_description.frames import BASE_OFFSET_X
from airhockey_description.limits import N_JOINTS, Q0
from airhockey_description.types import ArmObservation
from airhockey_policy.agent.policy_files import LEARNED, write_policy_dir
from airhockey_policy.agent.registry import make_policy
from airhockey_policy.dreamer.agent import DreamerAgent
from airhockey_policy.dreamer.checkpoint import save_checkpoint
from airhockey_policy.dreamer.config import preset


def _observations(steps: int) -> list[ArmObservation]:
    out = []
    for step in range(steps):
        phase = step % 250  # a new puck at rest every 250 steps
        t = phase * 0.02
        x = BASE_OFFSET_X - 0.4 + 0.9 * np.sin(0.7 * t) if phase else BASE_OFFSET_X - 0.4
        y = 0.3 * np.sin(1.1 * t)
        v = (
            np.array([0.63 * np.cos(0.7 * t), 0.33 * np.cos(1.1 * t), 0.0])
            if phase
            else np.zeros(3)
        )
        out.append(
            ArmObservation(
                puck_position=np.array([x, y]),
                puck_yaw=0.0,
                puck_velocity=v,
                puck_tracked=True,
                joint_positions=Q0 + 0.01 * np.sin(t + np.arange(N_JOINTS)),
                joint_velocities=np.zeros(N_JOINTS),
                opponent_mallet=np.array([2.37, 0.1 * np.sin(t), 0.1645]),
                time=step * 0.02,
                step=step,
            )
        )
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--size", default="size12m", help="DreamerV3 size preset of the members")
    parser.add_argument("--steps", type=int, default=1000)
    parser.add_argument("--warmup", type=int, default=20)
    parser.add_argument(
        "--threads", type=int, default=1, help="torch intra-op threads (policy_node default: 1)"
    )
    args = parser.parse_args()
    torch.set_num_threads(args.threads)

    agent = DreamerAgent(preset(args.size), obs_dim=40, act_dim=2, seed=0)
    with tempfile.TemporaryDirectory() as root:
        for name in LEARNED:
            write_policy_dir(Path(root) / name, name, lambda path: save_checkpoint(path, agent))
        policy = make_policy("ensemble", checkpoints=root, match_steps=args.steps)
    observations = _observations(args.steps + args.warmup)
    policy.reset(observations[0])
    wall, cpu = [], []
    for i, obs in enumerate(observations):
        start, start_cpu = time.perf_counter(), time.thread_time()
        policy.act(obs)
        if i >= args.warmup:
            wall.append(time.perf_counter() - start)
            cpu.append(time.thread_time() - start_cpu)
    ms = np.array(wall) * 1e3
    figures = {
        "mean": float(ms.mean()),
        "p50": float(np.percentile(ms, 50)),
        "p99": float(np.percentile(ms, 99)),
        "max": float(ms.max()),
        "cpu_mean": float(np.mean(cpu) * 1e3),  # this thread's CPU time: less load-sensitive
    }
    print(
        f"ensemble ({args.size}, {agent.param_count() / 1e6:.2f} M params per member) over "
        f"{ms.size} steps: wall mean {figures['mean']:.2f} ms, p50 {figures['p50']:.2f} ms, "
        f"p99 {figures['p99']:.2f} ms, max {figures['max']:.2f} ms; CPU mean "
        f"{figures['cpu_mean']:.2f} ms (torch threads {torch.get_num_threads()}, "
        f"cpus {os.cpu_count()}, load {os.getloadavg()[0]:.1f})"
    )
    print(
        json.dumps(
            {
                "size": args.size,
                "steps": int(ms.size),
                "step_ms": figures,
                "target_p99_ms": 5.0,
                "torch_threads": torch.get_num_threads(),
                "cpus": os.cpu_count(),
                "load_avg_1min": os.getloadavg()[0],
            }
        )
    )


if __name__ == "__main__":
    main()

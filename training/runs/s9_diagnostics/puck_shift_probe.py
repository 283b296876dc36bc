"""Session-9 probe (a record, not a tool): does a clone's target follow the puck?

  python training/runs/s9_diagnostics/puck_shift_probe.py <policy dir> <serves> <shift m> <axis>

Two copies of the clone (deterministic) run in lockstep on serves against hold: one sees the
true observation and acts, the other sees the same with every stacked puck x (axis 0) or y
(axis 1) shifted by the given metres. Prints how far apart their mallet targets are.
"""

import json
import sys
from pathlib import Path

import numpy as np
from airhockey_description.types import Strategy
from airhockey_policy.agent.action import denormalise
from airhockey_policy.agent.policy_files import read_policy_dir
from airhockey_policy.agent.registry import make_policy
from airhockey_policy.dreamer.inference import Policy
from airhockey_training.env import EnvConfig, TrainingEnv
from airhockey_training.starts import serve_spot

PUCK_STACK = slice(8, 28)  # observation: puck x, y stacked x10 (SPEC 7)
SPANS = ((2.45235 - 0.56765) / 2, 0.48735)  # m per normalised unit, x and y (SPEC 7)


def main() -> None:
    policy_dir, serves, shift = Path(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3])
    axis = int(sys.argv[4]) if len(sys.argv) > 4 else 0
    weights = read_policy_dir(policy_dir).weights
    rng, gaps = np.random.default_rng(2000), []
    for k in range(serves):
        rival = make_policy("hold")
        draw = lambda rival=rival: ("hold", rival)  # noqa: E731
        env = TrainingEnv(EnvConfig(strategy=Strategy.AGGRESSIVE), draw, 2000 + k)
        obs = env.reset(puck_spot=np.array(serve_spot(rng)))
        seen, moved = (Policy(weights, deterministic=True, device="cpu") for _ in range(2))
        first = np.array([True])
        for _ in range(150):
            shifted = obs.copy()
            shifted[PUCK_STACK][axis::2] += shift / SPANS[axis]
            a = np.asarray(seen.act(obs[None], first)).reshape(-1)[:2]
            b = np.asarray(moved.act(shifted[None], first)).reshape(-1)[:2]
            gap = denormalise(b, Strategy.AGGRESSIVE) - denormalise(a, Strategy.AGGRESSIVE)
            gaps.append(float(np.hypot(*gap)))
            step = env.step(a)
            obs, first = step.obs, np.array([False])
            if step.is_last:
                break
    summary = {"policy": str(policy_dir), "shift_m": shift, "axis": "xy"[axis]}
    summary |= {"steps": len(gaps), "target_shift_median_m": round(float(np.median(gaps)), 4)}
    print(json.dumps(summary))


if __name__ == "__main__":
    main()

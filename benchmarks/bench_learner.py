"""DreamerV3 learner speed, eager against torch.compiled (dreamer.compile), per configuration:
updates/s, replayed samples/s (updates x batch x length), matmul GFLOP per update and the
achieved GFLOP/s as a share of this machine's dense fp32 matmul peak, measured in the same run
(per wall second and per CPU second: the second is robust to other processes on the cores).
The compiled mode also reports its compile time (the first update; minutes on a cold cache,
seconds once torch's on-disk cache holds the graph).

Configurations (horizon 15):
    cpu        size1m, batch 8 x 32, imagination from the last 8 steps (the cpu training preset)
    reference  size1m, batch 16 x 64, imagination from every step (the reference recipe's)
    size12m    size12m (~9.7 M params, the paper's model), batch 16 x 64, every step

    make bench BENCH=learner [ARGS="--configs cpu,reference --modes eager,compiled"]

Last stdout line: one JSON object.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from dataclasses import dataclass

import numpy as np
import torch
from airhockey_policy.dreamer.agent import DreamerAgent
from airhockey_policy.dreamer.config import DreamerConfig, preset
from airhockey_policy.dreamer.replay import Replay
from torch.utils.flop_counter import FlopCounterMode

OBS_DIM, ACT_DIM = 40, 2


@dataclass(frozen=True)
class Shape:
    size: str
    batch: int
    length: int
    imag_last: int  # 0 = imagine from every replayed step
    horizon: int = 15

    def config(self, compiled: bool = False) -> DreamerConfig:
        return preset(
            self.size,
            imag_horizon=self.horizon,
            imag_last=self.imag_last,
            batch_size=self.batch,
            batch_length=self.length,
            compile=compiled,
        )


CONFIGS: dict[str, Shape] = {
    "cpu": Shape("size1m", 8, 32, 8),
    "reference": Shape("size1m", 16, 64, 0),
    "size12m": Shape("size12m", 16, 64, 0),
}
MODES = ("eager", "compiled")


def matmul_peak(dtype: torch.dtype, n: int = 2048, reps: int = 5) -> tuple[float, float]:
    """Best-of-`reps` GFLOP/s of an n x n x n matmul per wall second and per CPU second."""
    a, b = torch.randn(n, n, dtype=dtype), torch.randn(n, n, dtype=dtype)
    a @ b
    wall = cpu = float("inf")
    for _ in range(reps):
        w0, c0 = time.perf_counter(), time.process_time()
        a @ b
        wall = min(wall, time.perf_counter() - w0)
        cpu = min(cpu, time.process_time() - c0)
    return 2 * n**3 / wall / 1e9, 2 * n**3 / cpu / 1e9


def filled_replay(agent: DreamerAgent, seed: int = 0) -> Replay:
    cfg = agent.config
    replay = Replay(cfg, OBS_DIM, ACT_DIM, n_envs=1, seed=seed, capacity=4096)
    rng = np.random.default_rng(seed)
    for t in range(2048):
        replay.add(
            0,
            rng.uniform(-1, 1, OBS_DIM),
            rng.uniform(-1, 1, ACT_DIM),
            float(rng.normal()),
            t % 500 == 0,
            t % 500 == 499,
            False,
        )
    return replay


def update_flops(shape: Shape) -> int:
    """Matmul FLOPs of one update (forward + backward), counted on the eager code."""
    agent = DreamerAgent(shape.config(), OBS_DIM, ACT_DIM, seed=0)
    replay = filled_replay(agent)
    with FlopCounterMode(display=False) as counter:
        agent.update(replay)
    return counter.get_total_flops()


def bench(shape: Shape, compiled: bool, updates: int, flops: int) -> dict[str, float]:
    agent = DreamerAgent(shape.config(compiled), OBS_DIM, ACT_DIM, seed=0)
    replay = filled_replay(agent)
    w0 = time.perf_counter()
    agent.update(replay)  # warm-up; the compile when compiled
    first = time.perf_counter() - w0
    agent.update(replay)
    w0, c0 = time.perf_counter(), time.process_time()
    for _ in range(updates):
        agent.update(replay)
    wall = (time.perf_counter() - w0) / updates
    cpu = (time.process_time() - c0) / updates
    return {
        "updates_per_s": round(1.0 / wall, 3),
        "samples_per_s": round(shape.batch * shape.length / wall, 1),
        "s_per_update": round(wall, 4),
        "cpu_s_per_update": round(cpu, 4),
        "first_update_s": round(first, 1),
        "gflop_per_update": round(flops / 1e9, 3),
        "gflops": round(flops / wall / 1e9, 2),
        "gflop_per_cpu_s": round(flops / cpu / 1e9, 2),
        "params": agent.param_count(),
    }


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--updates", type=int, default=10, help="timed updates per config")
    parser.add_argument("--configs", default="cpu,reference,size12m", help=f"of {list(CONFIGS)}")
    parser.add_argument("--modes", default="eager,compiled", help=f"of {list(MODES)}")
    parser.add_argument("--threads", type=int, default=0, help="torch threads (0: default)")
    args = parser.parse_args()
    names, modes = args.configs.split(","), args.modes.split(",")
    for name in names:
        if name not in CONFIGS:
            parser.error(f"unknown config {name!r}; choose from {list(CONFIGS)}")
    for mode in modes:
        if mode not in MODES:
            parser.error(f"unknown mode {mode!r}; choose from {list(MODES)}")
    if args.threads:
        torch.set_num_threads(args.threads)
    threads = torch.get_num_threads()
    peak, peak_cpu = matmul_peak(torch.float32)
    print(
        f"nproc {os.cpu_count()}, torch threads {threads}, load average "
        f"{os.getloadavg()[0]:.1f}; dense fp32 matmul peak {peak:.1f} GFLOP/s "
        f"({peak_cpu:.1f} per CPU second)",
        flush=True,
    )
    out: dict[str, object] = {
        "nproc": os.cpu_count(),
        "torch_threads": threads,
        "load_avg_1min": round(os.getloadavg()[0], 2),
        "peak_gflops_fp32": round(peak, 2),
        "peak_gflop_per_cpu_s_fp32": round(peak_cpu, 2),
    }
    for name in names:
        shape = CONFIGS[name]
        flops = update_flops(shape)
        for mode in modes:
            key = f"{name}_{mode}"
            r = bench(shape, mode == "compiled", args.updates, flops)
            r["peak_fraction"] = round(r["gflops"] / peak, 3)
            r["cpu_peak_fraction"] = round(r["gflop_per_cpu_s"] / peak_cpu, 3)
            out[key] = r
            print(
                f"{key:20s} {r['updates_per_s']:7.2f} updates/s, {r['samples_per_s']:8.0f} "
                f"samples/s, {r['gflop_per_update']:.2f} GFLOP/update, {r['gflops']:.1f} "
                f"GFLOP/s = {100 * r['peak_fraction']:.1f} % of peak (per CPU second "
                f"{100 * r['cpu_peak_fraction']:.1f} %), first update {r['first_update_s']} s",
                flush=True,
            )
    print(json.dumps(out))


if __name__ == "__main__":
    main()

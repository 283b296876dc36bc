"""DreamerV3 learner speed: updates per second, replay bytes per step and the achieved FLOP
rate as a fraction of this machine's dense fp32 matmul peak (measured in the same run), for
size1m and size12m at batch 16 x 64 with imagination horizons 15 and 50 (and size1m at 15
imagined from the last 16 steps of each chunk, as the cpu training preset). bf16 autocast is
timed only where this CPU's bf16 matmul is faster than fp32. Targets (issue 6): size12m >= 60 %
of the peak; size1m at horizon 15 >= 3 updates/s on the 2 cores.

    make bench BENCH=learner [ARGS="--updates 2 --configs size1m:15"]

Last stdout line: one JSON object.
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np
import torch
from airhockey_policy.dreamer.agent import DreamerAgent
from airhockey_policy.dreamer.config import preset
from airhockey_policy.dreamer.replay import Replay
from torch.utils.flop_counter import FlopCounterMode

OBS_DIM, ACT_DIM = 40, 2


def matmul_peak(dtype: torch.dtype, n: int = 2048, reps: int = 5) -> tuple[float, float]:
    """Best-of-`reps` GFLOP/s of an n x n x n matmul per wall second and per CPU second (the
    second is robust to other processes taking the cores, the first is not)."""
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


def bench(size: str, horizon: int, updates: int, bf16: bool, last: int = 0) -> dict[str, float]:
    cfg = preset(
        size, imag_horizon=horizon, imag_last=last, batch_size=16, batch_length=64, bf16=bf16
    )
    agent = DreamerAgent(cfg, OBS_DIM, ACT_DIM, seed=0)
    replay = filled_replay(agent)
    with FlopCounterMode(display=False) as counter:
        agent.update(replay)  # warm-up and FLOP count (matmul FLOPs, forward + backward)
    flops = counter.get_total_flops()
    w0, c0 = time.perf_counter(), time.process_time()
    for _ in range(updates):
        agent.update(replay)
    wall = (time.perf_counter() - w0) / updates
    cpu = (time.process_time() - c0) / updates
    return {
        "updates_per_s": round(1.0 / wall, 3),
        "s_per_update": round(wall, 3),
        "cpu_s_per_update": round(cpu, 3),
        "gflop_per_update": round(flops / 1e9, 2),
        "gflops": round(flops / wall / 1e9, 2),
        "gflop_per_cpu_s": round(flops / cpu / 1e9, 2),
        "replay_bytes_per_step": replay.bytes_per_step,
        "params": agent.param_count(),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--updates", type=int, default=2, help="timed updates per config")
    parser.add_argument(
        "--configs",
        default="size1m:15,size1m:15:16,size1m:50,size12m:15,size12m:50",
        help="size:horizon[:imag_last] list (imag_last 16 = the cpu training preset)",
    )
    parser.add_argument("--threads", type=int, default=0, help="torch threads (0: default)")
    args = parser.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)
    threads = torch.get_num_threads()
    peak, peak_cpu = matmul_peak(torch.float32)
    peak_bf16 = matmul_peak(torch.bfloat16, n=512, reps=2)[0]
    print(
        f"nproc {os.cpu_count()}, torch threads {threads}, load average "
        f"{os.getloadavg()[0]:.1f}; dense matmul peak fp32 {peak:.1f} GFLOP/s "
        f"({peak_cpu:.1f} per CPU second), "
        f"bf16 {peak_bf16:.2f} GFLOP/s"
    )
    out: dict[str, object] = {
        "nproc": os.cpu_count(),
        "torch_threads": threads,
        "load_avg_1min": round(os.getloadavg()[0], 2),
        "peak_gflops_fp32": round(peak, 2),
        "peak_gflop_per_cpu_s_fp32": round(peak_cpu, 2),
        "peak_gflops_bf16": round(peak_bf16, 2),
    }
    modes = [False] + ([True] if peak_bf16 > peak else [])
    for spec in args.configs.split(","):
        size, horizon, *rest = spec.split(":")
        last = int(rest[0]) if rest else 0
        for bf16 in modes:
            tail = f"_last{last}" if last else ""
            key = f"{size}_h{horizon}{tail}_{'bf16' if bf16 else 'fp32'}"
            r = bench(size, int(horizon), args.updates, bf16, last)
            r["peak_fraction"] = round(r["gflops"] / peak, 3)
            r["cpu_peak_fraction"] = round(r["gflop_per_cpu_s"] / peak_cpu, 3)
            out[key] = r
            print(
                f"{key:18s} {r['updates_per_s']:.3f} updates/s ({r['cpu_s_per_update']:.2f} "
                f"CPU s each), {r['gflop_per_update']:.1f} GFLOP/update, {r['gflops']:.1f} "
                f"GFLOP/s = {100 * r['peak_fraction']:.1f} % of peak (per CPU second "
                f"{100 * r['cpu_peak_fraction']:.1f} %), replay "
                f"{r['replay_bytes_per_step']} B/step",
                flush=True,
            )
    if len(modes) == 1:
        print("bf16 skipped: this CPU's bf16 matmul is slower than fp32")
    print(json.dumps(out))


if __name__ == "__main__":
    main()

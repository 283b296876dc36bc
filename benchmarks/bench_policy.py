"""DreamerV3 acting latency: one size12m policy at batch 1 (p50 / p99 ms) with 1 thread and
with the default threads, and the three-model ensemble step (three size12m policies, each with
its own recurrent state, stepped one after the other). Targets (issue 6): one model p50 <= 1.0
ms, ensemble step p99 <= 5 ms. Wall time and this thread's CPU time are both reported: on a
shared, loaded machine the wall figures measure the load as much as the code.

    make bench BENCH=policy [ARGS="--steps 500 --compile"]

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
from airhockey_policy.dreamer.inference import Policy

OBS_DIM, ACT_DIM = 40, 2


def _stats(samples: list[float]) -> dict[str, float]:
    ms = np.asarray(samples) * 1e3
    return {
        "p50_ms": round(float(np.percentile(ms, 50)), 3),
        "p99_ms": round(float(np.percentile(ms, 99)), 3),
        "mean_ms": round(float(ms.mean()), 3),
    }


def measure(policies: list[Policy], steps: int, warmup: int, seed: int) -> dict[str, object]:
    rng = np.random.default_rng(seed)
    obs = rng.uniform(-1, 1, (warmup + steps, 1, OBS_DIM)).astype(np.float32)
    first = np.zeros(1, bool)
    wall, cpu = [], []
    for i in range(warmup + steps):
        w0, c0 = time.perf_counter(), time.thread_time()
        for p in policies:
            p.act(obs[i], first)
        w1, c1 = time.perf_counter(), time.thread_time()
        if i >= warmup:
            wall.append(w1 - w0)
            cpu.append(c1 - c0)
    return {"wall": _stats(wall), "thread_cpu": _stats(cpu)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=400)
    parser.add_argument("--warmup", type=int, default=30)
    parser.add_argument("--size", default="size12m")
    parser.add_argument("--compile", action="store_true", help="also time torch.compile")
    args = parser.parse_args()
    default_threads = torch.get_num_threads()
    agents = [DreamerAgent(preset(args.size), OBS_DIM, ACT_DIM, seed=s) for s in range(3)]
    print(
        f"nproc {os.cpu_count()}, torch default threads {default_threads}, "
        f"load average {os.getloadavg()[0]:.1f}, {args.size} params {agents[0].param_count()}"
    )
    results: dict[str, object] = {
        "size": args.size,
        "nproc": os.cpu_count(),
        "default_threads": default_threads,
        "load_avg_1min": round(os.getloadavg()[0], 2),
    }
    variants = [("eager", False)] + ([("compiled", True)] if args.compile else [])
    for threads in sorted({1, default_threads}):
        torch.set_num_threads(threads)
        for name, compiled in variants:
            single = [Policy(agents[0], n_envs=1, seed=0, compile=compiled)]
            ensemble = [Policy(a, n_envs=1, seed=i, compile=compiled) for i, a in enumerate(agents)]
            key = f"{name}_threads{threads}"
            results[f"single_{key}"] = measure(single, args.steps, args.warmup, 0)
            results[f"ensemble_{key}"] = measure(ensemble, args.steps, args.warmup, 1)
            for kind in ("single", "ensemble"):
                r = results[f"{kind}_{key}"]
                print(
                    f"{kind:8s} {key:18s} wall p50 {r['wall']['p50_ms']:.3f} ms, "
                    f"p99 {r['wall']['p99_ms']:.3f} ms | thread cpu p50 "
                    f"{r['thread_cpu']['p50_ms']:.3f} ms, p99 {r['thread_cpu']['p99_ms']:.3f} ms"
                )
    torch.set_num_threads(default_threads)
    best_single = min(v["wall"]["p50_ms"] for k, v in results.items() if k.startswith("single_"))
    best_ens = min(v["wall"]["p99_ms"] for k, v in results.items() if k.startswith("ensemble_"))
    results["targets"] = {
        "single_p50_le_1ms": best_single <= 1.0,
        "ensemble_p99_le_5ms": best_ens <= 5.0,
    }
    print(json.dumps(results))


if __name__ == "__main__":
    main()

"""DreamerV3 acting latency: one size12m policy at batch 1 (p50 / p99 ms) with 1 thread and
with the default threads, and the three-model ensemble step (three size12m policies, each with
its own recurrent state, stepped one after the other), for each acting backend: "torch" (the
traced step, bit-identical to the modules; the default), "onnx" (ONNX Runtime) and optionally
"compiled" (torch.compile). Targets (issue 6): one model p50 <= 1.0 ms, ensemble step p99 <= 5
ms. Wall time, this thread's CPU time and the process's CPU time (which also counts the helper
threads of a multi-threaded backend) are reported: on a shared, loaded machine the wall
figures measure the load as much as the code. A size12m step reads ~6 M fp32 weights (24 MB,
three times the L3 cache), so the floor is that many bytes over the memory bandwidth; the
"gemv_floor" line times one matmul over as many weights.

    make bench BENCH=policy [ARGS="--steps 500 --variants torch,onnx,compiled"]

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
VARIANTS = {"torch": {}, "onnx": {"backend": "onnx"}, "compiled": {"compile": True}}
CLOCKS = ("wall", "thread_cpu", "process_cpu")


def _stats(samples: list[float]) -> dict[str, float]:
    ms = np.asarray(samples) * 1e3
    return {
        "p50_ms": round(float(np.percentile(ms, 50)), 3),
        "p99_ms": round(float(np.percentile(ms, 99)), 3),
        "mean_ms": round(float(ms.mean()), 3),
    }


def _now() -> tuple[float, float, float]:
    return time.perf_counter(), time.thread_time(), time.process_time()


def measure(policies: list[Policy], steps: int, warmup: int, seed: int) -> dict[str, object]:
    rng = np.random.default_rng(seed)
    obs = rng.uniform(-1, 1, (warmup + steps, 1, OBS_DIM)).astype(np.float32)
    first = np.zeros(1, bool)
    samples: list[list[float]] = [[], [], []]
    for i in range(warmup + steps):
        start = _now()
        for p in policies:
            p.act(obs[i], first)
        end = _now()
        if i >= warmup:
            for s, t0, t1 in zip(samples, start, end, strict=True):
                s.append(t1 - t0)
    return {clock: _stats(s) for clock, s in zip(CLOCKS, samples, strict=True)}


def gemv_floor(n_weights: int, steps: int) -> dict[str, object]:
    """One batch-1 fp32 matmul over `n_weights` weights: the memory-bandwidth floor."""
    rows = 2048
    weight, x = torch.randn(rows, n_weights // rows), torch.randn(1, n_weights // rows)
    samples: list[list[float]] = [[], [], []]
    for i in range(steps + 10):
        start = _now()
        torch.mm(x, weight.t())
        end = _now()
        if i >= 10:
            for s, t0, t1 in zip(samples, start, end, strict=True):
                s.append(t1 - t0)
    return {clock: _stats(s) for clock, s in zip(CLOCKS, samples, strict=True)}


def _acting_weights(policy: Policy) -> int:
    return sum(p.numel() for p in policy.step_module.parameters())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=400)
    parser.add_argument("--warmup", type=int, default=30)
    parser.add_argument("--size", default="size12m")
    parser.add_argument(
        "--variants", default="torch,onnx", help=f"comma-separated, of {','.join(VARIANTS)}"
    )
    args = parser.parse_args()
    variants = args.variants.split(",")
    unknown = sorted(set(variants) - set(VARIANTS))
    if unknown:
        parser.error(f"unknown variants {unknown}; choose from {list(VARIANTS)}")
    default_threads = torch.get_num_threads()
    agents = [DreamerAgent(preset(args.size), OBS_DIM, ACT_DIM, seed=s) for s in range(3)]
    n_weights = _acting_weights(Policy(agents[0]))
    print(
        f"nproc {os.cpu_count()}, torch default threads {default_threads}, "
        f"load average {os.getloadavg()[0]:.1f}, {args.size} params {agents[0].param_count()}, "
        f"acting weights {n_weights} ({n_weights * 4 / 2**20:.1f} MiB fp32)"
    )
    results: dict[str, object] = {
        "size": args.size,
        "nproc": os.cpu_count(),
        "default_threads": default_threads,
        "acting_weights": n_weights,
        "load_avg_1min": round(os.getloadavg()[0], 2),
    }

    def show(label: str, r: dict[str, dict[str, float]]) -> None:
        w, t = r["wall"], r["thread_cpu"]
        print(
            f"{label:28s} wall p50 {w['p50_ms']:.3f} p99 {w['p99_ms']:.3f} ms | thread cpu "
            f"p50 {t['p50_ms']:.3f} p99 {t['p99_ms']:.3f} ms | process cpu p50 "
            f"{r['process_cpu']['p50_ms']:.3f} ms"
        )

    for threads in sorted({1, default_threads}):
        torch.set_num_threads(threads)  # the onnx backend takes it as its intra-op threads
        results[f"gemv_floor_threads{threads}"] = gemv_floor(n_weights, args.steps)
        show(f"gemv_floor threads{threads}", results[f"gemv_floor_threads{threads}"])
        for name in variants:
            kw = VARIANTS[name]
            single = [Policy(agents[0], n_envs=1, seed=0, **kw)]
            ensemble = [Policy(a, n_envs=1, seed=i, **kw) for i, a in enumerate(agents)]
            key = f"{name}_threads{threads}"
            results[f"single_{key}"] = measure(single, args.steps, args.warmup, 0)
            results[f"ensemble_{key}"] = measure(ensemble, args.steps, args.warmup, 1)
            for kind in ("single", "ensemble"):
                show(f"{kind} {key}", results[f"{kind}_{key}"])
    torch.set_num_threads(default_threads)
    results["load_avg_1min_end"] = round(os.getloadavg()[0], 2)

    def best(kind: str, clock: str, stat: str) -> float:
        return min(v[clock][stat] for k, v in results.items() if k.startswith(f"{kind}_"))

    results["targets"] = {
        "single_p50_le_1ms": best("single", "wall", "p50_ms") <= 1.0,
        "ensemble_p99_le_5ms": best("ensemble", "wall", "p99_ms") <= 5.0,
        "single_thread_cpu_p50_le_1ms": best("single", "thread_cpu", "p50_ms") <= 1.0,
        "ensemble_thread_cpu_p99_le_5ms": best("ensemble", "thread_cpu", "p99_ms") <= 5.0,
    }
    print(json.dumps(results))


if __name__ == "__main__":
    main()

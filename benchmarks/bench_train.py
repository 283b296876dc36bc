"""Training throughput: env steps/s and updates/s of the cpu and paper presets, worker scaling.

    make bench BENCH=train [ARGS="--env-steps 600 --updates 3"]

1. Env scaling: N worker processes (N = 1, 2) playing the training env (random actions against
   the baseline) with no learner; total env steps/s.
2. Learner: seconds per DreamerV3 update for each preset's model and batch, on this machine's
   device; the train ratio then gives the env steps/s the learner can sustain.
3. A real run of the cpu preset through the Trainer (1 worker beside the learner, ratio
   enforced, 20,000 env steps by default): env steps/s and updates/s after the first update
   (which holds the learner's compile, timed apart), and the learner's and the worker's busy
   shares, i.e. how the run splits between them.

Last stdout line: one JSON object.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "training"))


def env_scaling(workers: int, steps: int) -> float:
    from airhockey_training.presets import make_preset
    from airhockey_training.worker_pools import ProcessPool

    cfg = make_preset("cpu")
    cfg.workers = workers
    cfg.selfplay.enabled = False
    with tempfile.TemporaryDirectory() as tmp:
        pool = ProcessPool(cfg, Path(tmp))
        try:
            for w in range(workers):  # warm-up: process start, model build, first episode
                pool.request(w, 20, -1)
            got = 0
            while got < workers:
                got += len(pool.poll(60.0))
            start = time.perf_counter()
            for w in range(workers):
                pool.request(w, steps, -1)
            total, done = 0, 0
            while done < workers:
                for chunk in pool.poll(120.0):
                    total += chunk.env_steps
                    done += 1
            return total / (time.perf_counter() - start)
        finally:
            pool.close()


def update_seconds(preset_name: str, updates: int, device: str) -> dict:
    import numpy as np
    import torch
    from airhockey_policy.dreamer.agent import DreamerAgent
    from airhockey_policy.dreamer.config import preset
    from airhockey_policy.dreamer.replay import Replay
    from airhockey_training.presets import make_preset

    cfg = make_preset(preset_name)
    torch.set_num_threads(1 if preset_name == "cpu" else max(1, cfg.torch_threads))
    dcfg = preset(
        cfg.dreamer_size, **{**cfg.dreamer, "replay_capacity": 4000, "replay_mem_gb": 1.0}
    )
    agent = DreamerAgent(dcfg, 40, 2, device=device, seed=0)
    replay = Replay(dcfg, 40, 2, n_envs=1, seed=0)
    rng = np.random.default_rng(0)
    for i in range(3 * dcfg.batch_length):
        replay.add(0, rng.uniform(-1, 1, 40), rng.uniform(-1, 1, 2), 0.0, i == 0, False, False)
    agent.update(replay)  # warm-up
    start = time.perf_counter()
    for _ in range(updates):
        agent.update(replay)
    per_update = (time.perf_counter() - start) / updates
    per_step = dcfg.train_ratio / (dcfg.batch_size * dcfg.batch_length)
    return {
        "params": agent.param_count(),
        "batch": [dcfg.batch_size, dcfg.batch_length],
        "train_ratio": dcfg.train_ratio,
        "imag_horizon": dcfg.imag_horizon,
        "s_per_update": per_update,
        "updates_per_s": 1.0 / per_update,
        "learner_bound_env_steps_per_s": 1.0 / (per_update * per_step),
    }


def short_run(steps: int) -> dict:
    """A real cpu-preset run (1 worker beside the learner). Its first update, which holds the
    compile of a compiled learner, is timed apart: the steady rate is what hours of training
    run at; the busy shares say whether the learner or the env worker limits it."""
    from airhockey_training.config import apply_overrides
    from airhockey_training.presets import make_preset
    from airhockey_training.trainer import Trainer

    cfg = apply_overrides(
        make_preset("cpu"),
        [f"total_steps={steps}", f"prefill_steps={steps // 5}", "workers=1", "log_every_steps=100"],
    )
    with tempfile.TemporaryDirectory() as tmp:
        trainer = Trainer(cfg, Path(tmp) / "run", progress_bar=False)
        start = time.perf_counter()
        prog = trainer.run()
        wall = time.perf_counter() - start
    timing = trainer.timing
    steady = max(wall - timing.first_update_s, 1e-9)
    learner, worker = timing.shares(wall, 1)
    return {
        "env_steps": prog.env_steps,
        "updates": prog.updates,
        "wall_s": round(wall, 1),
        "first_update_s": round(timing.first_update_s, 1),
        "env_steps_per_s": round(prog.env_steps / steady, 1),
        "updates_per_s": round(prog.updates / steady, 2),
        "learner_busy_share": round(learner, 3),
        "worker_busy_share": round(worker, 3),
        "learner_s_per_update": round(timing.updates_s / max(prog.updates - 1, 1), 4),
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--env-steps", type=int, default=600, help="per worker, env scaling")
    parser.add_argument("--updates", type=int, default=3, help="timed updates, cpu preset")
    parser.add_argument("--paper-updates", type=int, default=1, help="timed updates, paper")
    parser.add_argument("--run-steps", type=int, default=20_000, help="cpu-preset short run")
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--skip-paper", action="store_true", help="size12m is slow on CPU")
    args = parser.parse_args()
    result: dict = {"device": args.device}
    scaling = {}
    for n in (1, 2):
        scaling[n] = env_scaling(n, args.env_steps)
        print(f"env only, {n} worker(s): {scaling[n]:.0f} env steps/s")
    result["env_steps_per_s"] = {f"{n}_workers": v for n, v in scaling.items()}
    result["env_scaling_2_over_1"] = scaling[2] / scaling[1]
    for name in ("cpu",) if args.skip_paper else ("cpu", "paper"):
        u = update_seconds(name, args.updates if name == "cpu" else args.paper_updates, args.device)
        print(
            f"{name}: {u['params']} params, {u['s_per_update']:.2f} s/update, "
            f"learner-bound {u['learner_bound_env_steps_per_s']:.1f} env steps/s"
        )
        result[f"{name}_learner"] = u
    run = short_run(args.run_steps)
    print(
        f"cpu preset run, {run['env_steps']} env steps: {run['env_steps_per_s']:.1f} env steps/s, "
        f"{run['updates_per_s']:.2f} updates/s after a first update of "
        f"{run['first_update_s']:.1f} s; busy: learner {100 * run['learner_busy_share']:.0f} %, "
        f"env worker {100 * run['worker_busy_share']:.0f} %"
    )
    result["cpu_short_run"] = run
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())

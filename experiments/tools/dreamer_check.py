"""Proof of learning for the DreamerV3 port: train on the pendulum swing-up (Pendulum-v1
dynamics, solved at about -200 average return) and write a learning curve (CSV + PNG).

    python experiments/tools/dreamer_check.py --steps 20000 --out training/results/dreamer_check

Not part of `make test` (tests/test_dreamer_check_smoke.py runs a few hundred steps)."""

from __future__ import annotations

import argparse
import csv
import json
import os
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from airhockey_policy.dreamer.agent import DreamerAgent, TrainRatio
from airhockey_policy.dreamer.checkpoint import save_checkpoint
from airhockey_policy.dreamer.config import DreamerConfig, preset
from airhockey_policy.dreamer.inference import Policy
from airhockey_policy.dreamer.replay import Replay
from pendulum_task import ACT_DIM, OBS_DIM, SOLVED_RETURN, PendulumBatch, PendulumParams


@dataclass
class CheckConfig:
    steps: int = 10_000
    envs: int = 4
    seed: int = 0
    random_steps: int = 1_000  # uniform random actions before learning starts
    eval_every: int = 1_000
    eval_episodes: int = 4
    episode_steps: int = 200
    size: str = "size1m"
    # Deviations from the reference (lr 4e-5, warm-up 1000, chunks of 64, imagination from
    # every replayed step, ratio 512) that fit the check into about an hour on two shared CPU
    # cores: 0.25 updates per env step, imagination from the last 8 steps of each chunk.
    dreamer: dict[str, Any] = field(
        default_factory=lambda: {
            "batch_length": 32,
            "imag_last": 8,
            "train_ratio": 128.0,
            "lr": 1e-4,
            "warmup": 200,
            "replay_capacity": 10**6,
        }
    )

    def dreamer_config(self) -> DreamerConfig:
        return preset(self.size, **self.dreamer)


@dataclass
class Row:
    kind: str  # "train" (stochastic policy) or "eval" (deterministic policy)
    env_steps: int
    updates: int
    wall_s: float
    episode_return: float


def evaluate(agent: DreamerAgent, episodes: int, seed: int, episode_steps: int = 200) -> float:
    """Mean return of the deterministic policy over `episodes` parallel episodes."""
    env = PendulumBatch(episodes, seed=seed, params=PendulumParams(episode_steps=episode_steps))
    policy = Policy(agent, n_envs=episodes, seed=seed, deterministic=True)
    obs, first = env.reset(), np.ones(episodes, bool)
    done: list[float] = []
    while len(done) < episodes:
        action = policy.act(obs, first)
        obs, _, first, _, finished = env.step(action)
        done += finished
    return float(np.mean(done[:episodes]))


def train(
    cfg: CheckConfig, on_row: Callable[[Row], None] | None = None
) -> tuple[DreamerAgent, list[Row], list[dict[str, float]]]:
    """Collect with the current policy, update at the configured train ratio, log returns."""
    dcfg = cfg.dreamer_config()
    agent = DreamerAgent(dcfg, OBS_DIM, ACT_DIM, device="cpu", seed=cfg.seed)
    replay = Replay(dcfg, OBS_DIM, ACT_DIM, n_envs=cfg.envs, seed=cfg.seed)
    ratio = TrainRatio(dcfg.train_ratio, dcfg.batch_size * dcfg.batch_length)
    env = PendulumBatch(
        cfg.envs, seed=cfg.seed, params=PendulumParams(episode_steps=cfg.episode_steps)
    )
    policy = Policy(agent, n_envs=cfg.envs, seed=cfg.seed + 1)
    rng = np.random.default_rng(cfg.seed + 2)
    rows: list[Row] = []
    metrics: list[dict[str, float]] = []
    obs, first = env.reset(), np.ones(cfg.envs, bool)
    reward = np.zeros(cfg.envs, np.float32)
    last = np.zeros(cfg.envs, bool)
    start, steps, next_eval = time.perf_counter(), 0, cfg.eval_every

    def emit(row: Row) -> None:
        rows.append(row)
        if on_row is not None:
            on_row(row)

    while steps < cfg.steps:
        if steps < cfg.random_steps:
            action = rng.uniform(-1.0, 1.0, (cfg.envs, ACT_DIM)).astype(np.float32)
        else:
            action = policy.act(obs, first)
        for e in range(cfg.envs):
            replay.add(e, obs[e], action[e], float(reward[e]), bool(first[e]), bool(last[e]), False)
        obs, reward, first, last, finished = env.step(action)
        steps += cfg.envs
        wall = time.perf_counter() - start
        for ret in finished:
            emit(Row("train", steps, agent.updates, wall, ret))
        if steps >= cfg.random_steps and replay.can_sample():
            for _ in range(ratio(cfg.envs)):
                metrics.append(agent.update(replay))
        if cfg.eval_every and steps >= next_eval:
            next_eval += cfg.eval_every
            ret = evaluate(agent, cfg.eval_episodes, 10_000 + steps, cfg.episode_steps)
            emit(Row("eval", steps, agent.updates, time.perf_counter() - start, ret))
    return agent, rows, metrics


def _atomic_write(path: Path, write: Callable[[Any], None], mode: str = "w") -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, mode) as f:
            write(f)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_csv(rows: list[Row], path: Path) -> None:
    def write(f: Any) -> None:
        w = csv.writer(f)
        w.writerow(["kind", "env_steps", "updates", "wall_s", "episode_return"])
        for r in rows:
            w.writerow(
                [r.kind, r.env_steps, r.updates, f"{r.wall_s:.1f}", f"{r.episode_return:.2f}"]
            )

    _atomic_write(path, write)


def plot(rows: list[Row], path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    train_rows = [r for r in rows if r.kind == "train"]
    eval_rows = [r for r in rows if r.kind == "eval"]
    if train_rows:
        x = np.array([r.env_steps for r in train_rows])
        y = np.array([r.episode_return for r in train_rows])
        ax.plot(x, y, ".", alpha=0.3, label="train episodes (stochastic)")
        k = min(8, len(y))
        ax.plot(x[k - 1 :], np.convolve(y, np.ones(k) / k, "valid"), label=f"train, mean of {k}")
    if eval_rows:
        ax.plot(
            [r.env_steps for r in eval_rows],
            [r.episode_return for r in eval_rows],
            "o-",
            label="eval (deterministic)",
        )
    ax.axhline(SOLVED_RETURN, color="k", ls="--", lw=1, label="solved (-200)")
    ax.set_xlabel("environment steps")
    ax.set_ylabel("episode return")
    ax.set_title(title)
    ax.legend(loc="lower right")
    fig.tight_layout()
    _atomic_write(path, lambda f: fig.savefig(f, format="png", dpi=100), mode="wb")
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=CheckConfig.steps)
    parser.add_argument("--envs", type=int, default=CheckConfig.envs)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--out", type=Path, default=Path("training/results/dreamer_check"))
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    cfg = CheckConfig(steps=args.steps, envs=args.envs, seed=args.seed)
    args.out.mkdir(parents=True, exist_ok=True)
    csv_path, png_path = args.out / "curve.csv", args.out / "curve.png"
    title = f"DreamerV3 {cfg.size}, pendulum swing-up, seed {cfg.seed}"
    logged: list[Row] = []

    def on_row(row: Row) -> None:
        logged.append(row)
        print(json.dumps(row.__dict__), flush=True)
        write_csv(logged, csv_path)
        if row.kind == "eval":
            plot(logged, png_path, title)

    agent, rows, _ = train(cfg, on_row)
    write_csv(rows, csv_path)
    plot(rows, png_path, title)
    save_checkpoint(args.out / "agent.pt", agent)
    evals = [r.episode_return for r in rows if r.kind == "eval"]
    summary = {
        "env_steps": cfg.steps,
        "updates": agent.updates,
        "wall_s": round(rows[-1].wall_s, 1) if rows else 0.0,
        "final_eval_return": evals[-1] if evals else None,
        "best_eval_return": max(evals) if evals else None,
        "solved_return": SOLVED_RETURN,
        "curve": str(png_path),
    }
    print(json.dumps(summary))


if __name__ == "__main__":
    main()

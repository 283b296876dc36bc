"""The learner: one DreamerV3 agent, one replay, N environment workers, self-play, resume.

Run directory layout (each file written atomically, each checkpoint as one unit):

    config.yaml      the full config of the run
    ckpt/LATEST      names the checkpoint a resume reads (checkpoints.py), ckpt/<n>/ holding
                     progress.json (counters and owed updates), learner.pt (weights + optimiser,
                     dreamer.checkpoint), replay.npz (optional: save_replay), episodes.csv and
                     manifest.json
    progress.json    views: copies of the latest checkpoint's, for readers of the run
    episodes.csv
    curve.png        the learning curve, drawn after each checkpoint
    policy/          the newest exported policy (agent.json + agent.pt): what workers act with
    history/         policy snapshots every `history_every_episodes` (two-step uses them)
    pool/            the self-play opponent pool (pool.json + snapshot policy dirs)
    tb/              TensorBoard
"""

from __future__ import annotations

import json
import signal
import sys
import time
from collections import deque
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from airhockey_description.files import atomic_copy_tree, atomic_write_text

from airhockey_training.checkpoints import Checkpoint, clean, commit, current, publish
from airhockey_training.chunks import ACT_DIM, OBS_DIM, Chunk
from airhockey_training.config import TrainConfig, save_config
from airhockey_training.curves import EpisodeRecord, plot_curve, read_csv, write_csv
from airhockey_training.selfplay import OpponentPool
from airhockey_training.worker_pools import make_pool


@dataclass
class Progress:
    env_steps: int = 0
    updates: int = 0
    episodes: int = 0
    policy_version: int = -1
    wall_s: float = 0.0  # training time summed over resumes
    task: str = "tournament"  # the task the run trains on now (tasks.py)
    # Each task change at a resume: {"from", "to", "env_steps", "updates", "episodes"}.
    task_changes: list[dict] = field(default_factory=list)
    # What the train ratio owes at the checkpoint: whole updates not yet made and the fraction
    # towards the next, paid on the replay that earned them after a resume.
    due_updates: int = 0
    train_credit: float = 0.0


@dataclass
class RunTiming:
    """Where this process's run() time went, for logs and `make bench BENCH=train`: the
    learner's update seconds (the first update apart, as it holds any compile) and the env
    workers' busy seconds (summed over workers, from their chunks)."""

    first_update_s: float = 0.0
    updates_s: float = 0.0  # all updates after the first
    worker_s: float = 0.0

    def shares(self, wall_s: float, workers: int) -> tuple[float, float]:
        """Busy shares of the learner and of the average worker over `wall_s`."""
        wall = max(wall_s, 1e-9)
        busy = self.first_update_s + self.updates_s
        return busy / wall, self.worker_s / (wall * max(1, workers))


@dataclass(frozen=True)
class RunPaths:
    """The run directory's top level; the resume state is in its checkpoint (checkpoints.py)."""

    root: Path

    @property
    def config(self) -> Path:
        return self.root / "config.yaml"

    @property
    def progress(self) -> Path:
        return self.root / "progress.json"

    @property
    def policy(self) -> Path:
        return self.root / "policy"

    @property
    def history(self) -> Path:
        return self.root / "history"

    @property
    def pool(self) -> Path:
        return self.root / "pool"

    @property
    def episodes(self) -> Path:
        return self.root / "episodes.csv"

    @property
    def curve(self) -> Path:
        return self.root / "curve.png"


def load_progress(path: Path) -> Progress:
    return Progress(**json.loads(Path(path).read_text()))


class Trainer:
    """Builds or resumes the run in `run_dir`; `run()` trains until `total_steps`."""

    def __init__(self, config: TrainConfig, run_dir: Path, progress_bar: bool = True) -> None:
        import torch
        from airhockey_policy.dreamer.agent import DreamerAgent, TrainRatio
        from airhockey_policy.dreamer.config import preset
        from airhockey_policy.dreamer.replay import Replay

        config.validate()
        self.config = config
        self.paths = RunPaths(Path(run_dir))
        self.paths.root.mkdir(parents=True, exist_ok=True)
        self.progress_bar = progress_bar
        torch.set_num_threads(max(1, config.torch_threads))
        self.dreamer_config = preset(config.dreamer_size, **config.dreamer)
        self.device = None if config.device == "auto" else config.device  # auto: CUDA if any
        self.agent = DreamerAgent(
            self.dreamer_config, OBS_DIM, ACT_DIM, device=self.device, seed=config.seed
        )
        n_envs = max(1, config.workers)
        self.replay = Replay(self.dreamer_config, OBS_DIM, ACT_DIM, n_envs=n_envs, seed=config.seed)
        bc = self.dreamer_config
        self.ratio = TrainRatio(bc.train_ratio, bc.batch_size * bc.batch_length)
        self.progress = Progress()
        self.records: list[EpisodeRecord] = []
        leftovers = clean(self.paths.root)
        if leftovers:
            print(
                f"removed {len(leftovers)} leftovers of interrupted writes in {self.paths.root}",
                file=sys.stderr,
            )
        checkpoint = current(self.paths.root)
        self.resumed = checkpoint is not None
        if checkpoint is not None:
            self._restore(checkpoint)
        self.progress.task = config.task
        save_config(config, self.paths.config)
        self.pool = OpponentPool.open(self.paths.pool, config.selfplay.capacity, seed=config.seed)
        if not self.resumed:
            self._prefill_pool()
        self._stop = False
        self.timing = RunTiming()

    # -- state --------------------------------------------------------------------------------

    def _restore(self, checkpoint: Checkpoint) -> None:
        from airhockey_policy.dreamer.checkpoint import RESUME_MAY_CHANGE, load_checkpoint

        checkpoint.verify()
        self.progress = load_progress(checkpoint.progress)
        # A task change fine-tunes the same learner (observation and action are the same in
        # every task) on the new task's episodes: the replay is not restored, as its rewards
        # and episode ends are the old task's.
        changed = self.progress.task != self.config.task
        if changed:
            p = self.progress
            p.task_changes.append(
                {
                    "from": p.task,
                    "to": self.config.task,
                    "env_steps": p.env_steps,
                    "updates": p.updates,
                    "episodes": p.episodes,
                }
            )
            print(
                f"task {p.task} -> {self.config.task}: fine-tuning the learner from {p.env_steps} "
                f"env steps, {p.updates} updates, with an empty replay",
                file=sys.stderr,
            )
        if checkpoint.learner.exists():
            self.agent = load_checkpoint(
                checkpoint.learner,
                device=self.device,
                expect_config=self.dreamer_config,
                expect_dims=(OBS_DIM, ACT_DIM),
                may_change=RESUME_MAY_CHANGE,
            )
        if checkpoint.replay.exists() and not changed:
            self.replay.load(checkpoint.replay)
            self.ratio.credit = self.progress.train_credit
        else:  # owed updates lapse with the replay that earned them
            self.progress.due_updates, self.progress.train_credit = 0, 0.0
        if checkpoint.episodes.exists():
            # A flat-layout run killed mid-checkpoint can log episodes past its progress.json.
            self.records = read_csv(checkpoint.episodes)[: self.progress.episodes]

    def _prefill_pool(self) -> None:
        """Two-step, step 2: the pool starts with given checkpoints besides the baseline."""
        sp = self.config.selfplay
        for path, strategy in zip(sp.prefill, sp.prefill_strategies, strict=True):
            self.pool.add(Path(path), strategy)

    def save(self) -> None:
        """Commit a checkpoint (one unit: checkpoints.py), then the views and the curve."""
        self.progress.train_credit = self.ratio.credit
        checkpoint = commit(self.paths.root, self._write_checkpoint)
        publish(self.paths.root, checkpoint)
        self.plot()

    def _write_checkpoint(self, folder: Path) -> None:
        from airhockey_policy.dreamer.checkpoint import save_checkpoint

        unit = Checkpoint(folder)
        save_checkpoint(unit.learner, self.agent)
        if self.config.save_replay:
            self.replay.save(unit.replay)
        write_csv(self.records, unit.episodes)
        atomic_write_text(unit.progress, json.dumps(asdict(self.progress), indent=1))

    def plot(self) -> None:
        title = f"{self.config.strategy}, {self.config.task} ({self.config.preset} preset)"
        plot_curve(self.records, self.paths.curve, title, window=self.config.score_window)

    def export_policy(self) -> Path:
        """Write the acting policy to <run>/policy (workers pick it up at episode starts)."""
        from airhockey_policy.agent.policy_files import write_policy_dir
        from airhockey_policy.dreamer.checkpoint import save_checkpoint

        meta = {
            "dreamer_size": self.config.dreamer_size,
            "dreamer": self.dreamer_config.to_dict(),
            "env_steps": self.progress.env_steps,
            "updates": self.progress.updates,
            "episodes": self.progress.episodes,
            "run": str(self.paths.root),
            "ik_mode": self.config.ik_mode,  # the IK step it learned with: deploy it with that
        }
        write_policy_dir(
            self.paths.policy,
            self.config.strategy,
            lambda p: save_checkpoint(p, self.agent, optimizer=False),
            meta,
        )
        self.progress.policy_version += 1
        return self.paths.policy

    # -- episodes -----------------------------------------------------------------------------

    def _ingest(self, chunk: Chunk, start_wall: float) -> None:
        env_id = chunk.worker % self.replay.n_envs
        for i in range(len(chunk.reward)):
            self.replay.add(
                env_id,
                chunk.obs[i],
                chunk.action[i],
                float(chunk.reward[i]),
                bool(chunk.is_first[i]),
                bool(chunk.is_last[i]),
                bool(chunk.is_terminal[i]),
                chunk.demo_action[i] if chunk.demo[i] else None,
            )
        steps_before = self.progress.env_steps
        self.progress.env_steps += chunk.env_steps
        p = self.progress
        for k, end in enumerate(chunk.episodes):
            p.episodes += 1
            step = steps_before + int(chunk.env_steps * (k + 1) / len(chunk.episodes))
            wall = p.wall_s + time.perf_counter() - start_wall
            self.records.append(
                EpisodeRecord(
                    step,
                    p.episodes,
                    end.reward,
                    end.length,
                    end.opponent,
                    wall,
                    p.updates,
                    self.config.task,
                    end.success,
                )
            )
            self._on_episode()

    def _on_episode(self) -> None:
        cfg = self.config
        n = self.progress.episodes
        pooled = cfg.selfplay.enabled and not cfg.fixed_opponent
        snapshot = pooled and n % cfg.selfplay.snapshot_every_episodes == 0
        history = n % cfg.history_every_episodes == 0
        if not (snapshot or history):
            return
        policy = self.export_policy()
        if snapshot:
            self.pool.add(policy, cfg.strategy)
        if history:
            atomic_copy_tree(policy, self.paths.history / f"ep{n:08d}")

    # -- main loop ----------------------------------------------------------------------------

    def run(self) -> Progress:
        cfg, prog = self.config, self.progress
        from torch.utils.tensorboard import SummaryWriter

        writer = SummaryWriter(str(self.paths.root / "tb"), purge_step=prog.env_steps or None)
        if prog.policy_version < 0 or not self.paths.policy.exists():
            self.export_policy()
        workers = make_pool(cfg, self.paths.root)
        chunk_steps = max(1, int(cfg.chunk_steps))
        per_update = self.ratio.per_step
        backlog_limit = max(1.0, chunk_steps * per_update * workers.size)
        in_flight: dict[int, int] = {}
        start = time.perf_counter()
        last_ckpt = start
        last_log_step = prog.env_steps
        last_log_time, last_log_updates = start, prog.updates
        start_updates = prog.updates
        run_start = start
        metrics_sum: dict[str, float] = {}
        metrics_n = 0
        window = [r for r in self.records[-cfg.score_window :] if r.task == cfg.task]
        recent = deque((r.reward for r in window), cfg.score_window)
        hits = deque((bool(r.success) for r in window), cfg.score_window)
        bar = self._bar()
        previous = signal.getsignal(signal.SIGTERM)
        signal.signal(signal.SIGTERM, self._request_stop)
        try:
            while not self._stop:
                queued = sum(in_flight.values())
                if prog.env_steps >= cfg.total_steps and not in_flight:
                    break
                for w in range(workers.size):
                    if w in in_flight or prog.env_steps + queued >= cfg.total_steps:
                        continue
                    if prog.due_updates > backlog_limit:
                        break
                    n = min(chunk_steps, cfg.total_steps - prog.env_steps - queued)
                    demo = prog.env_steps + queued < cfg.demo_steps
                    workers.request(w, n, prog.policy_version, demo)
                    in_flight[w] = n
                    queued += n
                chunks = workers.poll(0.0 if prog.due_updates > 0 else 0.5)
                for chunk in chunks:
                    in_flight.pop(chunk.worker, None)
                    self.timing.worker_s += chunk.wall_s
                    before = prog.episodes
                    self._ingest(chunk, start)
                    new = self.records[len(self.records) - (prog.episodes - before) :]
                    if len(self.replay) >= cfg.prefill_steps:
                        prog.due_updates += self.ratio(chunk.env_steps)
                    if bar is not None:
                        bar.update(chunk.env_steps)
                    for r in new:
                        recent.append(r.reward)
                        hits.append(bool(r.success))
                        writer.add_scalar("episode/reward", r.reward, r.env_step)
                        writer.add_scalar("episode/length", r.length, r.env_step)
                        writer.add_scalar("episode/success", float(r.success), r.env_step)
                if prog.due_updates > 0 and self.replay.can_sample():
                    first = prog.updates == start_updates
                    if first and self.agent.config.compile:
                        print(
                            "compiling the learner update (minutes on a cold cache, seconds "
                            "once torch's compile cache holds it)...",
                            file=sys.stderr,
                            flush=True,
                        )
                    t0 = time.perf_counter()
                    out = self.agent.update(self.replay)
                    took = time.perf_counter() - t0
                    if first:
                        self.timing.first_update_s = took
                        print(
                            f"first learner update took {took:.1f} s", file=sys.stderr, flush=True
                        )
                    else:
                        self.timing.updates_s += took
                    prog.due_updates -= 1
                    prog.updates += 1
                    metrics_n += 1
                    for k, v in out.items():
                        metrics_sum[k] = metrics_sum.get(k, 0.0) + v
                    if prog.updates % cfg.sync_every_updates == 0:
                        self.export_policy()
                now = time.perf_counter()
                if prog.env_steps - last_log_step >= cfg.log_every_steps:
                    dt = max(now - last_log_time, 1e-9)
                    env_rate = (prog.env_steps - last_log_step) / dt
                    upd_rate = (prog.updates - last_log_updates) / dt
                    score = float(np.mean(recent)) if recent else float("nan")
                    success = float(np.mean(hits)) if hits else float("nan")
                    writer.add_scalar("speed/env_steps_per_s", env_rate, prog.env_steps)
                    writer.add_scalar("speed/updates_per_s", upd_rate, prog.env_steps)
                    writer.add_scalar("episode/recent_score", score, prog.env_steps)
                    writer.add_scalar("episode/recent_success", success, prog.env_steps)
                    writer.add_scalar("episode/recent_success_by_update", success, prog.updates)
                    writer.add_scalar("replay/steps", len(self.replay), prog.env_steps)
                    writer.add_scalar("selfplay/pool_size", len(self.pool), prog.env_steps)
                    for k, v in metrics_sum.items():
                        writer.add_scalar(f"train/{k}", v / max(metrics_n, 1), prog.env_steps)
                    metrics_sum, metrics_n = {}, 0
                    if bar is not None:
                        bar.set_postfix(
                            env_s=f"{env_rate:.0f}",
                            upd_s=f"{upd_rate:.2f}",
                            eps=prog.episodes,
                            score=f"{score:+.3f}",
                            success=f"{success:.2f}",
                            pool=len(self.pool),
                        )
                    else:  # --no-progress (logs to a file): one plain line per log interval
                        learner, worker = self.timing.shares(now - run_start, workers.size)
                        print(
                            f"{cfg.strategy}: {prog.env_steps}/{cfg.total_steps} env steps, "
                            f"{env_rate:.0f} steps/s, {upd_rate:.2f} updates/s, {prog.updates} "
                            f"updates, {prog.episodes} episodes, recent score {score:+.3f}, "
                            f"{cfg.task} success {success:.2f}, pool {len(self.pool)}, busy: "
                            f"learner {100 * learner:.0f} %, workers {100 * worker:.0f} %",
                            flush=True,
                        )
                    last_log_step, last_log_time = prog.env_steps, now
                    last_log_updates = prog.updates
                if now - last_ckpt >= cfg.checkpoint_every_s:
                    prog.wall_s += now - start
                    start = now
                    self.save()
                    last_ckpt = now
        finally:
            signal.signal(signal.SIGTERM, previous)
            workers.close()
            prog.wall_s += time.perf_counter() - start
            self.export_policy()
            self.save()
            writer.close()
            if bar is not None:
                bar.close()
        return prog

    def _request_stop(self, signum: int, frame: object) -> None:
        self._stop = True  # finish the current update, checkpoint, exit

    def _bar(self):
        if not self.progress_bar:
            return None
        from tqdm import tqdm

        return tqdm(
            total=self.config.total_steps,
            initial=self.progress.env_steps,
            unit="step",
            dynamic_ncols=True,
            desc=f"{self.config.strategy}",
        )

"""Environment workers feeding the one learner: inline, multiprocessing or Ray actors.

Pull model: the learner asks a worker for `n` environment steps with the current policy
version; the worker plays them (loading the learner's newest exported policy at episode starts)
and sends the steps back. The learner only asks for as many steps as the train ratio allows, so
the ratio holds whatever the relative speed of acting and learning; while workers play, the
learner trains on what already arrived (one request in flight per worker). A request can ask
for demonstration steps: the scripted baseline then plays the learner's arm through the
learner's own action pipeline, so the replay starts with steps in which the puck is hit and
goals are scored (the rewards stay the sparse ones; only the behaviour differs).
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import os
import time
import traceback
from collections import OrderedDict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple, Protocol

import numpy as np

from airhockey_training.config import TrainConfig
from airhockey_training.selfplay import POOL_FILE, OpponentPool

OBS_DIM, ACT_DIM = 40, 2
DEMO_TAG = "[demo]"  # appended to the opponent name of episodes the demonstrator played


class EpisodeEnd(NamedTuple):
    """How one episode ended, for the episode log."""

    reward: float  # the sparse episode reward (no shaping)
    length: int
    opponent: str
    success: bool  # the task's success (the tournament: the learner scored)


@dataclass
class Chunk:
    """Steps of one worker in time order, in the replay's convention (obs_t, action at obs_t,
    reward that arrived with obs_t, flags of obs_t)."""

    worker: int
    obs: np.ndarray  # (n, 40) float32
    action: np.ndarray  # (n, 2)
    reward: np.ndarray  # (n,)
    is_first: np.ndarray  # (n,) bool
    is_last: np.ndarray
    is_terminal: np.ndarray
    demo: np.ndarray  # (n,) bool: the demonstrator labelled the step
    demo_action: np.ndarray  # (n, 2): its label (the action it chose or would have chosen)
    env_steps: int  # simulation steps played (records minus the extra terminal records)
    episodes: list[EpisodeEnd] = field(default_factory=list)
    wall_s: float = 0.0


class ChunkBuilder:
    def __init__(self) -> None:
        self.rows: list[tuple] = []
        self.episodes: list[EpisodeEnd] = []

    def add(self, obs, action, reward, first, last, terminal, label=None) -> None:
        """`label`: the demonstrator's action for this step, if it labelled it."""
        row = (obs, action, float(reward), bool(first), bool(last), bool(terminal))
        demo = label is not None
        self.rows.append((*row, demo, label if demo else np.zeros(ACT_DIM, np.float32)))

    def build(self, worker: int, env_steps: int, wall_s: float) -> Chunk:
        obs, action, reward, first, last, term, demo, label = zip(*self.rows, strict=True)
        return Chunk(
            worker=worker,
            obs=np.asarray(obs, np.float32),
            action=np.asarray(action, np.float32),
            reward=np.asarray(reward, np.float32),
            is_first=np.asarray(first),
            is_last=np.asarray(last),
            is_terminal=np.asarray(term),
            demo=np.asarray(demo),
            demo_action=np.asarray(label, np.float32),
            env_steps=env_steps,
            episodes=list(self.episodes),
            wall_s=wall_s,
        )


class EnvWorker:
    """One environment with the learner's acting policy and pool opponents."""

    OPPONENT_CACHE = 6  # frozen opponent models kept loaded

    def __init__(self, config: TrainConfig, run_dir: Path, index: int) -> None:
        from airhockey_description.kinematics import ArmKinematics
        from airhockey_description.types import Strategy
        from airhockey_policy.dreamer.config import preset

        from airhockey_training.env import EnvConfig, TrainingEnv
        from airhockey_training.shaping import Shaping
        from airhockey_training.starts import CurriculumStarts
        from airhockey_training.tasks import make_task

        self.config = config
        self.run_dir = Path(run_dir)
        self.index = index
        seed = config.seed * 1000 + index
        self.rng = np.random.default_rng([seed, 7])
        self.opp_kin = ArmKinematics()
        self._opponents: OrderedDict[str, Any] = OrderedDict()
        self._pool: OpponentPool | None = None
        self._pool_mtime = -1.0
        discount = preset(config.dreamer_size, **config.dreamer).discount
        env_config = EnvConfig(
            strategy=Strategy[config.strategy.upper()],
            match_steps=config.match_steps,
            max_episode_steps=config.max_episode_steps,
            noise=config.noise,
            shaping=Shaping(config.reward_shaping, discount),
            starts=CurriculumStarts(config.curriculum_starts),
            task=make_task(config.task, config.task_rules, discount),
            ik_mode=config.ik_mode,
        )
        self.env = TrainingEnv(env_config, self._draw_opponent, seed=seed)
        self._actor: Any = None
        self._actor_version = -1
        self._demonstrator = BaselineDemonstrator(
            self.env,
            config.demo_action,
            config.demo_planner,
            config.demo_push,
            config.demo_push_rule,
        )
        self._episode_demo = False  # the demonstrator plays the current episode
        self._seed = seed
        self.obs: np.ndarray | None = None
        self.first = True
        self.reward = 0.0

    # -- opponents --------------------------------------------------------------------------

    def _refresh_pool(self) -> None:
        file = self.run_dir / "pool" / POOL_FILE
        if not self.config.selfplay.enabled or not file.exists():
            return
        mtime = file.stat().st_mtime
        if mtime != self._pool_mtime:
            try:
                self._pool = OpponentPool.open(file.parent, self.config.selfplay.capacity)
                self._pool_mtime = mtime
            except (FileNotFoundError, ValueError):
                pass  # the learner is replacing a snapshot right now: keep the last pool

    def _draw_opponent(self) -> tuple[str, Any]:
        if self.config.fixed_opponent:
            return self._fixed_opponent()
        self._refresh_pool()
        entry = self._pool.sample(self.rng) if self._pool is not None else None
        pinned = self.config.selfplay.pinned
        if entry is None or entry.is_baseline:
            return pinned, self._opponent(pinned, pinned)
        try:
            assert self._pool is not None
            return entry.name, self._opponent(entry.name, str(self._pool.policy_path(entry)))
        except (FileNotFoundError, ValueError, RuntimeError, OSError):
            return pinned, self._opponent(pinned, pinned)  # replaced meanwhile: the pinned one

    def _fixed_opponent(self) -> tuple[str, Any]:
        spec = self.config.fixed_opponent
        return spec, self._opponent(spec, spec)

    def _opponent(self, name: str, spec: str) -> Any:
        """The opponent `name`, built from a registry spec on first use and kept loaded."""
        if name in self._opponents:
            self._opponents.move_to_end(name)
            return self._opponents[name]
        from airhockey_policy.agent.registry import make_policy

        policy = make_policy(spec, kinematics=self.opp_kin, seed=self._seed, deterministic=False)
        self._opponents[name] = policy
        while len(self._opponents) > self.OPPONENT_CACHE:
            self._opponents.popitem(last=False)
        return policy

    # -- acting -------------------------------------------------------------------------------

    def _load_actor(self, version: int) -> None:
        """The learner's newest exported policy (or a random one before the first export)."""
        if version == self._actor_version and self._actor is not None:
            return
        policy_dir = self.run_dir / "policy"
        if version >= 0 and (policy_dir / "agent.pt").exists():
            from airhockey_policy.agent.policy_files import read_policy_dir
            from airhockey_policy.dreamer.inference import Policy

            try:
                files = read_policy_dir(policy_dir)
                self._actor = Policy(
                    files.weights, n_envs=1, seed=self._seed, deterministic=False, device="cpu"
                )
                self._actor_version = version
                return
            except (FileNotFoundError, ValueError, RuntimeError, OSError):
                pass  # being replaced right now: keep the current actor
        if self._actor is None:
            self._actor = RandomActor(self.rng)

    def collect(self, n_steps: int, version: int, demo: bool = False) -> Chunk:
        """Play `n_steps` with the policy of `version` (the demonstrator when `demo`; a
        switch between the two waits for the next episode start)."""
        start = time.perf_counter()
        out = ChunkBuilder()
        played = 0
        if self.obs is None:
            self._load_actor(version)
            self.obs, self.first, self.reward = self.env.reset(), True, 0.0
        while played < n_steps:
            if self.first:
                self._load_actor(version)
                self._episode_demo = demo
            first = np.array([self.first])
            label = None
            if self._episode_demo or self.config.expert_labels:
                # Called on every labelled step: its puck filter and tactics follow the play.
                label = self._act(self._demonstrator, first)
            action = label if self._episode_demo else self._act(self._actor, first)
            out.add(self.obs, action, self.reward, self.first, False, False, label)
            step = self.env.step(action)
            played += 1
            if step.is_last:
                out.add(step.obs, np.zeros(ACT_DIM), step.reward, False, True, step.is_terminal)
                opponent = step.opponent + (DEMO_TAG if self._episode_demo else "")
                end = EpisodeEnd(step.episode_reward, step.episode_length, opponent, step.success)
                out.episodes.append(end)
                self.obs, self.first, self.reward = self.env.reset(), True, 0.0
            else:
                self.obs, self.first, self.reward = step.obs, False, step.reward
        return out.build(self.index, played, time.perf_counter() - start)

    def _act(self, actor: Any, first: np.ndarray) -> np.ndarray:
        assert self.obs is not None
        return np.asarray(actor.act(self.obs[None], first), np.float32).reshape(-1)[:ACT_DIM]


class BaselineDemonstrator:
    """The scripted baseline on the learner's arm, acting through the learner's own pipeline
    (EMA filter, de-normalisation, guard), so demonstration steps obey the learned dynamics.
    Its mallet target becomes either the normalised target itself (`mode="target"`) or the raw
    action that moves the filter onto it at once (`"inverse"`, `ActionFilter.invert`).
    `planner`: PlannerConfig overrides for this baseline only (`TrainConfig.demo_planner`).
    `push` > 0: where the baseline would SMASH or PREPARE a slow puck, the memoryless push rule
    (`pusher.push_target`, driving `push` m past the puck) gives the target instead;
    `push_rule`: that rule's other PushConfig fields (`TrainConfig.demo_push_rule`)."""

    def __init__(
        self,
        env: Any,
        mode: str = "inverse",
        planner: dict[str, Any] | None = None,
        push: float = 0.0,
        push_rule: dict[str, Any] | None = None,
    ) -> None:
        from airhockey_policy.agent.action import normalise
        from airhockey_policy.baseline.agent import BaselineConfig, BaselinePolicy
        from airhockey_policy.baseline.planner import PlannerConfig
        from airhockey_policy.baseline.tactics import Tactic

        from airhockey_training.pusher import push_config, push_target

        self.env = env
        config = BaselineConfig(planner=PlannerConfig(**(planner or {})))
        self.policy = BaselinePolicy(env.kin, config)
        self._normalise = normalise
        self.mode = mode
        self._push = push_config(push, push_rule) if push > 0.0 else None
        self._push_target = push_target
        self._push_tactics = (Tactic.SMASH, Tactic.PREPARE)

    def act(self, obs: np.ndarray, is_first: np.ndarray) -> np.ndarray:
        view = self.env.learner_view
        if bool(is_first[0]):
            self.policy.reset(view)
        target = np.asarray(self.policy.act(view).position)[:2]  # steps its tracker and tactic
        if self._push is not None and self.policy.tactic in self._push_tactics:
            target = self._pushing(view, target)
        if self.mode == "target":
            action = self._normalise(target, self.env.strategy)  # clipped to [-1, 1]
        else:
            action = self.env.filter.invert(target)
        return action.astype(np.float32)[None]

    def _pushing(self, view: Any, fallback: np.ndarray) -> np.ndarray:
        """The push rule's target from what the learner observes (its noisy readings: the
        mallet the baseline just measured from them); the baseline's own target when a reading
        is unusable."""
        mallet = self.policy.measured_mallet
        puck = np.asarray(view.puck_position, dtype=float)[:2]
        if mallet is None or not np.all(np.isfinite(puck)):
            return fallback
        return self._push_target(mallet, puck, self._push)


class RandomActor:
    """Uniform actions until the learner has exported its first policy."""

    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng

    def act(self, obs: np.ndarray, is_first: np.ndarray) -> np.ndarray:
        return self.rng.uniform(-1.0, 1.0, (len(obs), ACT_DIM)).astype(np.float32)


class WorkerPool(Protocol):
    size: int

    def request(self, worker: int, n_steps: int, version: int, demo: bool = False) -> None: ...

    def poll(self, timeout: float) -> list[Chunk]: ...

    def close(self) -> None: ...


class InlinePool:
    """The environment in the learner's process (workers = 0, and the tests' fast path)."""

    def __init__(self, config: TrainConfig, run_dir: Path) -> None:
        self.size = 1
        self.worker = EnvWorker(config, run_dir, 0)
        self._pending: tuple[int, int, bool] | None = None

    def request(self, worker: int, n_steps: int, version: int, demo: bool = False) -> None:
        self._pending = (n_steps, version, demo)

    def poll(self, timeout: float) -> list[Chunk]:
        if self._pending is None:
            return []
        n, version, demo = self._pending
        self._pending = None
        return [self.worker.collect(n, version, demo)]

    def close(self) -> None:
        pass


def _worker_main(config_dict: dict, run_dir: str, index: int, conn: Any) -> None:
    """Process body: serve collect requests until told to stop (or the learner is gone)."""
    import signal

    import torch

    # The learner owns shutdown: Ctrl-C / SIGTERM reach the whole process group, and the
    # learner must still checkpoint; a worker ends when told to or when its pipe closes.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    torch.set_num_threads(1)
    try:
        worker = EnvWorker(TrainConfig.from_dict(config_dict), Path(run_dir), index)
        while True:
            msg = conn.recv()
            if msg is None:
                break
            n, version, demo = msg
            conn.send(("ok", worker.collect(n, version, demo)))
    except (EOFError, BrokenPipeError):
        pass
    except Exception:  # report the worker's crash to the learner instead of hanging it
        conn.send(("error", traceback.format_exc()))


class ProcessPool:
    """N worker processes (spawned: no fork of the learner's torch state)."""

    def __init__(self, config: TrainConfig, run_dir: Path) -> None:
        ctx = mp.get_context("spawn")
        self.size = config.workers
        self._conns = []
        self._procs = []
        for i in range(self.size):
            parent, child = ctx.Pipe()
            proc = ctx.Process(
                target=_worker_main,
                args=(config.to_dict(), str(run_dir), i, child),
                daemon=True,
                name=f"airhockey-env-{i}",
            )
            proc.start()
            child.close()
            self._conns.append(parent)
            self._procs.append(proc)

    def request(self, worker: int, n_steps: int, version: int, demo: bool = False) -> None:
        self._conns[worker].send((n_steps, version, demo))

    def poll(self, timeout: float) -> list[Chunk]:
        ready = mp.connection.wait(self._conns, timeout)
        chunks = []
        for conn in ready:
            try:
                status, payload = conn.recv()
            except EOFError:
                raise RuntimeError("an environment worker died") from None
            if status == "error":
                raise RuntimeError(f"environment worker failed:\n{payload}")
            chunks.append(payload)
        return chunks

    def close(self) -> None:
        for conn in self._conns:
            with contextlib.suppress(BrokenPipeError, OSError):
                conn.send(None)
        for proc in self._procs:
            proc.join(timeout=10)
            if proc.is_alive():
                proc.terminate()
                proc.join(timeout=5)


class RayPool:
    """Workers as Ray actors: the same script scales from this machine to a cluster."""

    def __init__(self, config: TrainConfig, run_dir: Path) -> None:
        try:
            import ray
        except ImportError:
            raise SystemExit(
                "--backend ray needs Ray, which is not installed: `pip install ray` (it is not "
                "in requirements.txt), or use the default backend (mp)."
            ) from None
        if not ray.is_initialized():
            ray.init(address=os.environ.get("RAY_ADDRESS"), ignore_reinit_error=True)
        self._ray = ray
        remote = ray.remote(num_cpus=1)(EnvWorker)
        self.size = config.workers
        self._actors = [remote.remote(config, Path(run_dir), i) for i in range(self.size)]
        self._pending: dict[Any, int] = {}

    def request(self, worker: int, n_steps: int, version: int, demo: bool = False) -> None:
        self._pending[self._actors[worker].collect.remote(n_steps, version, demo)] = worker

    def poll(self, timeout: float) -> list[Chunk]:
        if not self._pending:
            return []
        done, _ = self._ray.wait(list(self._pending), num_returns=1, timeout=timeout)
        chunks = []
        for ref in done:
            self._pending.pop(ref)
            chunks.append(self._ray.get(ref))
        return chunks

    def close(self) -> None:
        for actor in self._actors:
            self._ray.kill(actor)


def make_pool(config: TrainConfig, run_dir: Path) -> WorkerPool:
    if config.backend == "inline" or config.workers == 0:
        return InlinePool(config, run_dir)
    if config.backend == "ray":
        return RayPool(config, run_dir)
    return ProcessPool(config, run_dir)


def default_workers() -> int:
    """What the cores allow: one core stays with the learner."""
    return max(1, (os.cpu_count() or 2) - 1)

"""One environment worker: plays the learner's newest policy (or the demonstrator) against pool
opponents and hands back chunks of steps."""

from __future__ import annotations

import time
from collections import OrderedDict
from pathlib import Path
from typing import Any

import numpy as np

from airhockey_training.chunks import ACT_DIM, Chunk, ChunkBuilder, EpisodeEnd
from airhockey_training.config import TrainConfig
from airhockey_training.demonstrator import BaselineDemonstrator
from airhockey_training.selfplay import POOL_FILE, OpponentPool

DEMO_TAG = "[demo]"  # appended to the opponent name of episodes the demonstrator played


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


class RandomActor:
    """Uniform actions until the learner has exported its first policy."""

    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng

    def act(self, obs: np.ndarray, is_first: np.ndarray) -> np.ndarray:
        return self.rng.uniform(-1.0, 1.0, (len(obs), ACT_DIM)).astype(np.float32)

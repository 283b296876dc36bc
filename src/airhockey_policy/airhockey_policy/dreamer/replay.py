"""Replay: one ring buffer per environment stream, uniform sampling of fixed-length chunks,
stored latents written back after each update, capacity in steps and in bytes, save/load."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from airhockey_description.files import atomic_path

from .config import DreamerConfig

_FIELDS = (
    "obs",
    "action",
    "reward",
    "is_first",
    "is_last",
    "is_terminal",
    "deter",
    "stoch",
    "has_latent",
    "demo",
    "demo_action",
)


class Replay:
    """Steps are added per environment in time order: obs_t, the action taken at obs_t, the
    reward that arrived with obs_t and the flags of obs_t; for the optional behaviour-cloning
    loss, `demo` marks steps a demonstrator labelled with `demo_action` (what it chose, or would
    have chosen, at obs_t). Latents are stored as float16 deter plus uint8 class indices, so a
    stored step costs `bytes_per_step` bytes."""

    def __init__(
        self,
        config: DreamerConfig,
        obs_dim: int,
        act_dim: int,
        n_envs: int = 1,
        seed: int = 0,
        capacity: int | None = None,
        mem_cap_bytes: int | None = None,
    ) -> None:
        if n_envs < 1:
            raise ValueError("n_envs must be >= 1")
        self.config = config
        self.obs_dim, self.act_dim, self.n_envs = obs_dim, act_dim, n_envs
        self.length = config.batch_length + config.replay_context
        capacity = config.replay_capacity if capacity is None else capacity
        if mem_cap_bytes is None:
            mem_cap_bytes = int(config.replay_mem_gb * 2**30)
        self.bytes_per_step = 4 * (obs_dim + 2 * act_dim + 1) + 5 + 2 * config.deter + config.stoch
        per_env = min(capacity // n_envs, mem_cap_bytes // (self.bytes_per_step * n_envs))
        if per_env < self.length:
            raise ValueError(
                f"replay capacity per env ({per_env} steps after the step and memory caps) "
                f"is shorter than one training chunk ({self.length} steps)"
            )
        self.capacity_per_env = int(per_env)
        self.rng = np.random.default_rng(seed)
        shape = (n_envs, self.capacity_per_env)
        # np.zeros maps pages lazily, so an unfilled replay costs no resident memory.
        self.data: dict[str, np.ndarray] = {
            "obs": np.zeros((*shape, obs_dim), np.float32),
            "action": np.zeros((*shape, act_dim), np.float32),
            "reward": np.zeros(shape, np.float32),
            "is_first": np.zeros(shape, bool),
            "is_last": np.zeros(shape, bool),
            "is_terminal": np.zeros(shape, bool),
            "deter": np.zeros((*shape, config.deter), np.float16),
            "stoch": np.zeros((*shape, config.stoch), np.uint8),
            "has_latent": np.zeros(shape, bool),
            "demo": np.zeros(shape, bool),
            "demo_action": np.zeros((*shape, act_dim), np.float32),
        }
        self.head = np.zeros(n_envs, np.int64)  # next write position
        self.count = np.zeros(n_envs, np.int64)  # stored steps
        self.total_added = 0

    def __len__(self) -> int:
        return int(self.count.sum())

    @property
    def nbytes(self) -> int:
        return len(self) * self.bytes_per_step

    def add(
        self,
        env_id: int,
        obs: np.ndarray,
        action: np.ndarray,
        reward: float,
        is_first: bool,
        is_last: bool,
        is_terminal: bool,
        demo_action: np.ndarray | None = None,
    ) -> None:
        """`demo_action`: a demonstrator's label of this step (None: unlabelled)."""
        if not 0 <= env_id < self.n_envs:
            raise ValueError(f"env_id {env_id} out of range [0, {self.n_envs})")
        obs = np.asarray(obs, np.float32).reshape(-1)
        action = np.asarray(action, np.float32).reshape(-1)
        if obs.shape != (self.obs_dim,) or action.shape != (self.act_dim,):
            raise ValueError(
                f"replay step needs obs ({self.obs_dim},) and action ({self.act_dim},), "
                f"got {obs.shape} and {action.shape}"
            )
        if not (np.isfinite(obs).all() and np.isfinite(action).all() and np.isfinite(reward)):
            raise ValueError("replay step contains non-finite values")
        demo = demo_action is not None
        if demo:
            demo_action = np.asarray(demo_action, np.float32).reshape(-1)
            if demo_action.shape != (self.act_dim,) or not np.isfinite(demo_action).all():
                raise ValueError(
                    f"a demonstrated action must be {self.act_dim} finite values, got {demo_action}"
                )
        i = self.head[env_id]
        d = self.data
        d["obs"][env_id, i] = obs
        d["action"][env_id, i] = action
        d["reward"][env_id, i] = reward
        d["is_first"][env_id, i] = is_first
        d["is_last"][env_id, i] = is_last
        d["is_terminal"][env_id, i] = is_terminal
        d["has_latent"][env_id, i] = False
        d["demo"][env_id, i] = demo
        d["demo_action"][env_id, i] = demo_action if demo else 0.0
        self.head[env_id] = (i + 1) % self.capacity_per_env
        self.count[env_id] = min(self.count[env_id] + 1, self.capacity_per_env)
        self.total_added += 1

    def can_sample(self) -> bool:
        return bool((self.count >= self.length).any())

    def sample(self, batch_size: int | None = None) -> dict[str, np.ndarray]:
        """Uniform over all stored chunks of `batch_length + replay_context` consecutive steps.
        Also returns `env` (B,) and `pos` (B, L), the ring positions for `write_latents`."""
        b = self.config.batch_size if batch_size is None else batch_size
        starts = np.maximum(self.count - self.length + 1, 0)
        total = int(starts.sum())
        if total == 0:
            raise ValueError(f"replay holds no chunk of {self.length} steps yet")
        pick = self.rng.integers(0, total, size=b)
        cum = np.cumsum(starts)
        env = np.searchsorted(cum, pick, side="right")
        offset = pick - (cum[env] - starts[env])
        oldest = (self.head[env] - self.count[env]) % self.capacity_per_env
        pos = (oldest[:, None] + offset[:, None] + np.arange(self.length)) % self.capacity_per_env
        batch = {k: v[env[:, None], pos] for k, v in self.data.items()}
        batch["env"], batch["pos"] = env, pos
        return batch

    def write_latents(
        self, env: np.ndarray, pos: np.ndarray, deter: np.ndarray, stoch: np.ndarray
    ) -> None:
        """Store posterior latents (deter (B, T, D), class indices (B, T, S)) at `pos` (B, T)."""
        e = env[:, None]
        self.data["deter"][e, pos] = deter.astype(np.float16)
        self.data["stoch"][e, pos] = stoch.astype(np.uint8)
        self.data["has_latent"][e, pos] = True

    def save(self, path: str | Path) -> None:
        """Atomic save of the stored steps (in time order per env) and the ring metadata."""
        path = Path(path)
        arrays: dict[str, np.ndarray] = {
            "meta": np.array(
                [
                    self.obs_dim,
                    self.act_dim,
                    self.n_envs,
                    self.config.deter,
                    self.config.stoch,
                    self.total_added,
                ],
                np.int64,
            ),
            "count": self.count,
        }
        for e in range(self.n_envs):
            idx = (self.head[e] - self.count[e] + np.arange(self.count[e])) % self.capacity_per_env
            for k in _FIELDS:
                arrays[f"{k}_{e}"] = self.data[k][e, idx]
        # A file object, not a name: np.savez would append ".npz" to the temporary name.
        with atomic_path(path) as tmp, open(tmp, "wb") as f:
            np.savez(f, **arrays)

    def load(self, path: str | Path) -> None:
        """Replace the contents with a saved replay; shapes must match this replay's."""
        with np.load(Path(path)) as f:
            meta = f["meta"]
            want = [self.obs_dim, self.act_dim, self.n_envs, self.config.deter, self.config.stoch]
            if list(meta[:5]) != want:
                raise ValueError(
                    f"replay file {path} has (obs, act, envs, deter, stoch) = {list(meta[:5])}, "
                    f"this replay expects {want}"
                )
            for e in range(self.n_envs):
                n = min(int(f["count"][e]), self.capacity_per_env)
                if n:
                    for k in _FIELDS:
                        if f"{k}_{e}" not in f and k in ("demo", "demo_action"):
                            self.data[k][e, :n] = 0  # saved before demonstration labels
                            continue
                        self.data[k][e, :n] = f[f"{k}_{e}"][-n:]
                self.count[e] = n
                self.head[e] = n % self.capacity_per_env
            self.total_added = int(meta[5])

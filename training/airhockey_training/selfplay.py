"""The fictitious self-play opponent pool (docs/training_recipe.md#self-play), kept on disk.

Entry 0 is the scripted baseline and is never replaced. Every `snapshot_every_episodes` the
learner's current policy joins; once the pool holds `capacity` entries a uniformly random entry
other than the baseline is replaced. Each episode draws an opponent uniformly.

On disk (`<run>/pool/`): `pool.json` (entries, counters) and one policy directory per snapshot
(the layout of `airhockey_policy.agent.registry`: agent.json + agent.pt). Every write is atomic,
so an interrupted run resumes with a consistent pool.
"""

from __future__ import annotations

import json
import shutil
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from airhockey_description.files import atomic_copy_tree, atomic_write_text

BASELINE = "baseline"
POOL_FILE = "pool.json"


@dataclass(frozen=True)
class PoolEntry:
    name: str
    kind: str  # "baseline" or "policy"
    strategy: str  # strategy the snapshot was trained for ("baseline" for the baseline)
    path: str = ""  # policy directory, relative to the pool directory

    @property
    def is_baseline(self) -> bool:
        return self.kind == BASELINE


class OpponentPool:
    def __init__(self, directory: Path, capacity: int = 25, seed: int = 0) -> None:
        if capacity < 2:
            raise ValueError(f"pool capacity must be >= 2 (baseline + a snapshot), got {capacity}")
        self.directory = Path(directory)
        self.capacity = capacity
        self.entries: list[PoolEntry] = [PoolEntry(BASELINE, BASELINE, BASELINE)]
        self.added = 0  # snapshots ever added (names stay unique across replacements)
        self.seed = seed
        self._rng = np.random.default_rng(seed)

    @classmethod
    def open(cls, directory: Path, capacity: int = 25, seed: int = 0) -> OpponentPool:
        """Load the pool from `directory` if it exists there, else create an empty one."""
        pool = cls(directory, capacity, seed)
        file = pool.directory / POOL_FILE
        if file.exists():
            data = json.loads(file.read_text())
            pool.entries = [PoolEntry(**e) for e in data["entries"]]
            pool.added = int(data["added"])
            if not pool.entries or not pool.entries[0].is_baseline:
                raise ValueError(f"{file}: the first entry must be the pinned baseline")
            missing = [e.path for e in pool.entries if not e.is_baseline and not pool._has(e)]
            if missing:
                raise FileNotFoundError(f"{file}: snapshot directories missing: {missing}")
        else:
            pool.save()
        return pool

    def _has(self, entry: PoolEntry) -> bool:
        return (self.directory / entry.path).is_dir()

    def policy_path(self, entry: PoolEntry) -> Path:
        return self.directory / entry.path

    def __len__(self) -> int:
        return len(self.entries)

    def sample(self, rng: np.random.Generator | None = None) -> PoolEntry:
        """One opponent, uniformly."""
        rng = rng if rng is not None else self._rng
        return self.entries[int(rng.integers(len(self.entries)))]

    def add(self, policy_dir: Path, strategy: str) -> PoolEntry:
        """Copy a policy directory into the pool; replace a random non-baseline entry if full."""
        self.added += 1
        name = f"{strategy}-{self.added:04d}"
        atomic_copy_tree(policy_dir, self.directory / name)
        entry = PoolEntry(name, "policy", strategy, name)
        removed = None
        if len(self.entries) >= self.capacity:
            # Seeded by the add count, so a resumed run replaces what the original would have.
            rng = np.random.default_rng([self.seed, self.added])
            index = 1 + int(rng.integers(len(self.entries) - 1))
            removed = self.entries[index]
            self.entries[index] = entry
        else:
            self.entries.append(entry)
        self.save()
        if removed is not None:
            shutil.rmtree(self.directory / removed.path, ignore_errors=True)
        return entry

    def save(self) -> None:
        data = {"capacity": self.capacity, "added": self.added}
        data["entries"] = [asdict(e) for e in self.entries]
        atomic_write_text(self.directory / POOL_FILE, json.dumps(data, indent=1))

    def names(self) -> list[str]:
        return [e.name for e in self.entries]

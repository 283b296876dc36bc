"""The fictitious self-play pool (docs/training_recipe.md#self-play): growth, cap, pinning, disk."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from airhockey_training.selfplay import BASELINE, OpponentPool


def fake_policy(tmp_path: Path, name: str) -> Path:
    d = tmp_path / "src" / name
    d.mkdir(parents=True)
    (d / "agent.json").write_text(json.dumps({"format": "airhockey-policy/1", "strategy": "x"}))
    (d / "agent.pt").write_bytes(b"weights")
    return d


def test_when_pool_is_new_expect_only_the_baseline(tmp_path):
    pool = OpponentPool.open(tmp_path / "pool")
    assert pool.names() == [BASELINE]
    assert (tmp_path / "pool" / "pool.json").exists()


def test_when_snapshots_are_added_expect_growth_then_cap_with_baseline_pinned(tmp_path):
    pool = OpponentPool.open(tmp_path / "pool", capacity=5, seed=3)
    src = fake_policy(tmp_path, "p")
    for k in range(4):
        pool.add(src, "balanced")
        assert len(pool) == 2 + k
    for _ in range(20):
        pool.add(src, "balanced")
        assert len(pool) == 5
        assert pool.entries[0].name == BASELINE
    assert pool.added == 24
    names = pool.names()
    assert len(set(names)) == 5
    # Replaced snapshots are deleted from disk, kept ones are complete.
    dirs = sorted(p.name for p in (tmp_path / "pool").iterdir() if p.is_dir())
    assert dirs == sorted(names[1:])
    for entry in pool.entries[1:]:
        assert (pool.policy_path(entry) / "agent.pt").read_bytes() == b"weights"


def test_when_pool_is_full_expect_replacement_spread_over_non_baseline_entries(tmp_path):
    pool = OpponentPool.open(tmp_path / "pool", capacity=4, seed=0)
    src = fake_policy(tmp_path, "p")
    for _ in range(3):
        pool.add(src, "balanced")
    replaced = set()
    for _ in range(30):
        before = pool.names()
        pool.add(src, "balanced")
        after = pool.names()
        changed = [i for i in range(4) if before[i] != after[i]]
        assert len(changed) == 1 and changed[0] != 0
        replaced.add(changed[0])
    assert replaced == {1, 2, 3}


def test_when_pool_is_reopened_expect_same_entries_and_counter(tmp_path):
    pool = OpponentPool.open(tmp_path / "pool", capacity=3, seed=1)
    src = fake_policy(tmp_path, "p")
    for _ in range(5):
        pool.add(src, "aggressive")
    again = OpponentPool.open(tmp_path / "pool", capacity=3, seed=1)
    assert again.names() == pool.names()
    assert again.added == 5
    assert all(e.strategy == "aggressive" for e in again.entries[1:])


def test_when_sampling_expect_every_entry_drawn_uniformly(tmp_path):
    import numpy as np

    pool = OpponentPool.open(tmp_path / "pool", capacity=4)
    src = fake_policy(tmp_path, "p")
    for _ in range(3):
        pool.add(src, "balanced")
    rng = np.random.default_rng(0)
    counts = {n: 0 for n in pool.names()}
    for _ in range(4000):
        counts[pool.sample(rng).name] += 1
    assert all(900 < c < 1100 for c in counts.values()), counts


def test_when_snapshot_directory_is_missing_expect_clear_error(tmp_path):
    pool = OpponentPool.open(tmp_path / "pool")
    entry = pool.add(fake_policy(tmp_path, "p"), "balanced")
    import shutil

    shutil.rmtree(pool.policy_path(entry))
    with pytest.raises(FileNotFoundError, match="missing"):
        OpponentPool.open(tmp_path / "pool")

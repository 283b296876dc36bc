"""--backend ray wiring, against a minimal in-process stand-in for the Ray API (Ray itself is
not a dependency): actors are built per worker, requests become remote calls, results come back
through ray.wait/ray.get, and close kills every actor."""

from __future__ import annotations

import sys
import types

from airhockey_training.config import apply_overrides
from airhockey_training.presets import make_preset


class FakeRef:
    def __init__(self, value):
        self.value = value


class FakeRay(types.ModuleType):
    def __init__(self) -> None:
        super().__init__("ray")
        self.initialised = False
        self.killed: list[object] = []

    def is_initialized(self) -> bool:
        return self.initialised

    def init(self, address=None, ignore_reinit_error=False) -> None:
        self.initialised = True

    def remote(self, num_cpus=1):
        def wrap(cls):
            class Handle:
                def __init__(self, obj) -> None:
                    self.obj = obj

                def __getattr__(self, name):
                    method = getattr(self.obj, name)
                    return types.SimpleNamespace(remote=lambda *a: FakeRef(method(*a)))

            return types.SimpleNamespace(remote=lambda *a: Handle(cls(*a)))

        return wrap

    def wait(self, refs, num_returns=1, timeout=None):
        return refs[:num_returns], refs[num_returns:]

    def get(self, ref):
        return ref.value

    def kill(self, actor) -> None:
        self.killed.append(actor)


def test_when_backend_is_ray_expect_chunks_from_every_actor_and_actors_killed(
    tmp_path, monkeypatch
):
    fake = FakeRay()
    monkeypatch.setitem(sys.modules, "ray", fake)
    from airhockey_training.worker_pools import RayPool, make_pool

    cfg = apply_overrides(make_preset("smoke"), ["backend=ray", "workers=2"])
    pool = make_pool(cfg, tmp_path)
    assert isinstance(pool, RayPool) and fake.initialised
    pool.request(0, 5, -1)
    pool.request(1, 7, -1)
    chunks = []
    while len(chunks) < 2:
        chunks += pool.poll(1.0)
    assert sorted((c.worker, c.env_steps) for c in chunks) == [(0, 5), (1, 7)]
    assert all(c.obs.shape[1] == 40 for c in chunks)
    assert pool.poll(0.0) == []
    pool.close()
    assert len(fake.killed) == 2

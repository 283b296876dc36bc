"""Pools of environment workers feeding the one learner: inline, multiprocessing or Ray actors.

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
import traceback
from pathlib import Path
from typing import Any, Protocol

from airhockey_training.chunks import Chunk
from airhockey_training.config import TrainConfig
from airhockey_training.env_worker import EnvWorker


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

"""A single inference thread fed by a queue of depth one: the latest observation wins.

The policy node's executor thread only hands observations over; a slow inference can then
never delay the subscriptions, and it never works through a backlog of stale observations
(a dropped one is counted). Inference times are collected for the node's periodic report.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Generic, TypeVar

import numpy as np

Job = TypeVar("Job")
Result = TypeVar("Result")


@dataclass(frozen=True)
class TimingStats:
    count: int
    mean_ms: float
    p50_ms: float
    p99_ms: float
    max_ms: float
    dropped: int  # observations replaced before the worker took them

    def line(self) -> str:
        return (
            f"inference over {self.count} steps: mean {self.mean_ms:.2f} ms, "
            f"p50 {self.p50_ms:.2f} ms, p99 {self.p99_ms:.2f} ms, max {self.max_ms:.2f} ms; "
            f"dropped {self.dropped}"
        )


class LatestOnlyWorker(Generic[Job, Result]):
    """Runs `deliver(job, infer(job))` on its own thread for the newest submitted job.

    Only `infer` is timed (the policy step), not `deliver` (publishing). Exceptions from either
    go to `on_error(job, exc)` and the worker keeps running, so one bad step cannot silence the
    node.
    """

    def __init__(
        self,
        infer: Callable[[Job], Result],
        deliver: Callable[[Job, Result], None],
        on_error: Callable[[Job, Exception], None],
        window: int = 3000,
    ) -> None:
        self._infer = infer
        self._deliver = deliver
        self._on_error = on_error
        self._cond = threading.Condition()
        self._pending: Job | None = None
        self._has_pending = False
        self._running = True
        self._durations: deque[float] = deque(maxlen=window)
        self._dropped = 0
        self._thread = threading.Thread(target=self._loop, name="policy-inference", daemon=True)
        self._thread.start()

    def submit(self, job: Job) -> None:
        with self._cond:
            if self._has_pending:
                self._dropped += 1
            self._pending = job
            self._has_pending = True
            self._cond.notify()

    def stats(self, reset: bool = True) -> TimingStats | None:
        """Timing of the steps since the last reset (None when there were none)."""
        with self._cond:
            durations = np.array(self._durations, dtype=np.float64) * 1e3
            dropped = self._dropped
            if reset:
                self._durations.clear()
                self._dropped = 0
        if durations.size == 0:
            return None
        return TimingStats(
            count=int(durations.size),
            mean_ms=float(durations.mean()),
            p50_ms=float(np.percentile(durations, 50)),
            p99_ms=float(np.percentile(durations, 99)),
            max_ms=float(durations.max()),
            dropped=dropped,
        )

    def stop(self, timeout: float = 2.0) -> None:
        with self._cond:
            self._running = False
            self._cond.notify()
        self._thread.join(timeout)

    def _loop(self) -> None:
        while True:
            with self._cond:
                while self._running and not self._has_pending:
                    self._cond.wait()
                if not self._running:
                    return
                job = self._pending
                self._pending = None
                self._has_pending = False
            try:
                start = time.perf_counter()
                result = self._infer(job)
                elapsed = time.perf_counter() - start
                with self._cond:
                    self._durations.append(elapsed)
                self._deliver(job, result)
            except Exception as exc:  # reported, then the next job is served
                self._on_error(job, exc)

"""The policy node's inference thread: newest observation wins, errors do not stop it."""

import threading

from airhockey_policy.worker import LatestOnlyWorker


class _Gate:
    """Blocks the worker inside infer() until released, to queue jobs deterministically."""

    def __init__(self) -> None:
        self.entered = threading.Event()
        self.release = threading.Event()
        self.done = threading.Event()
        self.inferred: list[int] = []
        self.delivered: list[tuple[int, int]] = []
        self.errors: list[tuple[int, str]] = []
        self.failed = threading.Event()

    def infer(self, job: int) -> int:
        self.inferred.append(job)
        if job == 0:
            self.entered.set()
            assert self.release.wait(5.0)
        if job < 0:
            raise ValueError("bad job")
        return job * 10

    def deliver(self, job: int, result: int) -> None:
        self.delivered.append((job, result))
        if job == 99:
            self.done.set()

    def error(self, job: int, exc: Exception) -> None:
        self.errors.append((job, str(exc)))
        self.failed.set()


def test_when_jobs_queue_up_while_busy_expect_only_the_newest_run():
    gate = _Gate()
    worker = LatestOnlyWorker(gate.infer, gate.deliver, gate.error)
    try:
        worker.submit(0)
        assert gate.entered.wait(5.0)
        for job in (1, 2, 3, 99):
            worker.submit(job)
        gate.release.set()
        assert gate.done.wait(5.0)
    finally:
        worker.stop()
    assert gate.inferred == [0, 99]
    assert gate.delivered == [(0, 0), (99, 990)]
    stats = worker.stats()
    assert stats.count == 2 and stats.dropped == 3
    assert stats.max_ms >= stats.p50_ms >= 0.0


def test_when_a_step_raises_expect_error_reported_and_worker_keeps_serving():
    gate = _Gate()
    gate.release.set()
    worker = LatestOnlyWorker(gate.infer, gate.deliver, gate.error)
    try:
        worker.submit(-1)
        assert gate.failed.wait(5.0)
        worker.submit(99)
        assert gate.done.wait(5.0)
    finally:
        worker.stop()
    assert gate.errors == [(-1, "bad job")]
    assert gate.delivered == [(99, 990)]


def test_when_no_step_ran_expect_no_stats():
    worker = LatestOnlyWorker(int, lambda job, result: None, lambda job, exc: None)
    worker.stop()
    assert worker.stats() is None

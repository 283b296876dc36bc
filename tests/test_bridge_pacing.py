"""Real-time pacing: steady period, catch-up of small delays, re-sync (no burst) after a stall."""

from __future__ import annotations

import itertools

import pytest
from airhockey_sim_bridge.pacing import RealTimePacer


def run(pacer: RealTimePacer, clock: list[float], until: float, stall_at=None, stall=0.0):
    """Simulated main loop: wait as told, step when due; returns the wall times of the steps."""
    steps = []
    while clock[0] < until:
        wait = pacer.remaining(clock[0])
        if wait > 0:
            clock[0] += wait
            continue
        steps.append(clock[0])
        if stall_at is not None and len(steps) == stall_at:
            clock[0] += stall  # the step itself (or the machine) stalled
        pacer.stepped(clock[0])
    return steps


def test_when_running_freely_expect_one_step_per_period():
    pacer = RealTimePacer(period=0.02, max_lag=0.1)
    clock = [0.0]
    pacer.restart(clock[0])
    steps = run(pacer, clock, 1.0)
    assert len(steps) == pytest.approx(50, abs=1)
    gaps = [b - a for a, b in itertools.pairwise(steps)]
    assert max(gaps) == pytest.approx(0.02) and min(gaps) == pytest.approx(0.02)


def test_when_a_small_delay_occurs_expect_catch_up_to_the_schedule():
    pacer = RealTimePacer(period=0.02, max_lag=0.1)
    clock = [0.0]
    pacer.restart(0.0)
    steps = run(pacer, clock, 1.0, stall_at=10, stall=0.05)
    assert pacer.resyncs == 0
    assert len(steps) == pytest.approx(50, abs=1)  # the lost time is made up


def test_when_stalled_longer_than_max_lag_expect_resync_without_burst():
    pacer = RealTimePacer(period=0.02, max_lag=0.1)
    clock = [0.0]
    pacer.restart(0.0)
    steps = run(pacer, clock, 2.0, stall_at=10, stall=0.5)
    assert pacer.resyncs == 1
    after = [t for t in steps if t > steps[9]]
    gaps = [b - a for a, b in itertools.pairwise(after)]
    assert min(gaps) == pytest.approx(0.02)  # no back-to-back catch-up steps
    assert len(steps) == pytest.approx((2.0 - 0.5) / 0.02, abs=2)


def test_when_period_is_not_positive_expect_error():
    with pytest.raises(ValueError, match="period"):
        RealTimePacer(period=0.0, max_lag=0.1)

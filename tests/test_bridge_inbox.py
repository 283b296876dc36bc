"""Which command a bridge step uses: once each, holds without one, lockstep gating and timeout."""

from __future__ import annotations

import numpy as np
import pytest
from airhockey_description.frames import Side
from airhockey_description.types import ArmCommand
from airhockey_sim_bridge.inbox import CommandInbox

L, R = Side.LEFT, Side.RIGHT


def cmd(value: float) -> ArmCommand:
    return ArmCommand(position=np.full(7, value), velocity=np.zeros(7))


def test_when_no_command_arrived_expect_every_arm_held():
    for lockstep in (False, True):
        inbox = CommandInbox(lockstep, (L, R), timeout=0.5)
        inbox.published(0, now=0.0)
        assert inbox.take().commands == {L: None, R: None}


def test_when_realtime_expect_newest_command_used_once_then_hold():
    inbox = CommandInbox(False, (L, R), timeout=0.5)
    inbox.published(0, now=0.0)
    inbox.put(L, cmd(1.0), 0, now=0.004)
    inbox.put(L, cmd(2.0), 0, now=0.006)
    taken = inbox.take()
    assert taken.commands[L].position[0] == 2.0 and taken.commands[R] is None
    assert taken.response[L] == pytest.approx(0.006)
    assert inbox.take().commands[L] is None  # commands stopped: hold
    assert inbox.counters[R].missing == 2 and inbox.counters[L].missing == 1


def test_when_lockstep_expect_ready_only_once_both_arms_answered_current_stamp():
    inbox = CommandInbox(True, (L, R), timeout=0.5)
    inbox.published(20, now=0.0)
    inbox.put(L, cmd(1.0), 20, now=0.001)
    assert not inbox.ready(now=0.002)
    assert not inbox.put(R, cmd(9.0), 0, now=0.002)  # answers an older observation: stale
    assert not inbox.ready(now=0.003) and inbox.counters[R].stale == 1
    inbox.put(R, cmd(3.0), 20, now=0.004)
    assert inbox.ready(now=0.004)
    taken = inbox.take()
    assert taken.commands[L].position[0] == 1.0 and taken.commands[R].position[0] == 3.0


def test_when_lockstep_arm_is_silent_past_timeout_expect_step_with_that_arm_late():
    inbox = CommandInbox(True, (L, R), timeout=0.5)
    inbox.published(0, now=0.0)
    inbox.put(L, cmd(1.0), 0, now=0.01)
    inbox.put(R, cmd(1.0), 0, now=0.01)
    inbox.take()
    inbox.published(20, now=1.0)
    inbox.put(L, cmd(2.0), 20, now=1.01)
    assert not inbox.ready(now=1.49)
    assert inbox.ready(now=1.5)
    taken = inbox.take()
    assert taken.commands[R] is None and inbox.counters[R].late == 1
    assert taken.late == (R,)


def test_when_lockstep_arm_never_commanded_expect_wait_without_timeout():
    inbox = CommandInbox(True, (L, R), timeout=0.5)
    inbox.published(0, now=0.0)
    inbox.put(L, cmd(1.0), 0, now=0.01)
    assert not inbox.started()
    assert not inbox.ready(now=100.0)


def test_when_only_one_arm_is_controlled_expect_lockstep_to_wait_for_it_alone():
    inbox = CommandInbox(True, (R,), timeout=0.5)
    inbox.published(0, now=0.0)
    inbox.put(R, cmd(1.0), 0, now=0.01)
    assert inbox.ready(now=0.01)
    taken = inbox.take()
    assert taken.commands[L] is None and inbox.counters[L].late == 0


def test_when_rejected_command_arrives_expect_it_answers_the_step_as_hold():
    inbox = CommandInbox(True, (L, R), timeout=0.5)
    inbox.published(0, now=0.0)
    inbox.put(L, None, 0, now=0.01)
    inbox.put(R, cmd(1.0), 0, now=0.01)
    assert inbox.ready(now=0.01)
    assert inbox.take().commands[L] is None


def test_when_reset_expect_pending_commands_dropped():
    inbox = CommandInbox(False, (L, R), timeout=0.5)
    inbox.published(40, now=0.0)
    inbox.put(L, cmd(1.0), 40, now=0.01)
    inbox.forget()
    inbox.published(0, now=0.02)
    assert inbox.take().commands[L] is None


def test_when_realtime_arm_stops_answering_expect_each_step_late_and_charged_its_wait():
    inbox = CommandInbox(False, (L, R), timeout=0.5)
    inbox.published(0, now=0.0)
    inbox.put(L, cmd(1.0), 0, now=0.004)
    inbox.put(R, cmd(1.0), 0, now=0.004)
    inbox.take(now=0.02)
    waits = []
    for k in range(1, 6):  # L answers every observation, R has stopped after its first
        inbox.published(20 * k, now=0.02 * k)
        inbox.put(L, cmd(1.0), 20 * k, now=0.02 * k + 0.003)
        taken = inbox.take(now=0.02 * (k + 1))
        assert taken.late == (R,) and taken.commands[R] is None
        assert taken.response[L] == pytest.approx(0.003)
        waits.append(taken.response[R])
    # R owes the observation of step 1 since 0.02 s: its wait grows with every step
    assert waits == pytest.approx([0.02, 0.04, 0.06, 0.08, 0.10])
    assert inbox.counters[R].late == inbox.counters[R].missing == 5
    assert inbox.counters[L].late == 0
    inbox.put(R, cmd(2.0), 20, now=0.125)  # R answers the old observation: charged from it
    assert inbox.take(now=0.14).response[R] == pytest.approx(0.105)


def test_when_realtime_command_has_a_stamp_never_published_expect_it_used_but_answering_nothing():
    inbox = CommandInbox(False, (L,), timeout=0.5)
    inbox.published(0, now=0.0)
    inbox.put(L, cmd(1.0), 0, now=0.004)
    inbox.take(now=0.02)
    inbox.published(20, now=0.02)
    assert not inbox.knows(999)
    inbox.put(L, cmd(3.0), 999, now=0.025)  # a made-up stamp (or a zero one, 16 steps on)
    taken = inbox.take(now=0.04)
    assert taken.commands[L].position[0] == 3.0  # the newest command moves the arm
    assert taken.late == () and taken.response[L] is None  # its timing is unknown
    assert inbox.counters[L].unmatched == 1 and inbox.counters[L].missing == 0
    taken = inbox.take(now=0.06)  # nothing since: the observation of 0.02 s is still owed
    assert taken.late == (L,) and taken.response[L] == pytest.approx(0.04)


def test_when_realtime_arm_never_commanded_expect_missing_but_not_late():
    inbox = CommandInbox(False, (L, R), timeout=0.5)
    for k in range(3):
        inbox.published(20 * k, now=0.02 * k)
        taken = inbox.take(now=0.02 * (k + 1))
        assert taken.late == () and taken.response == {L: None, R: None}
    assert inbox.counters[L].missing == 3 and inbox.counters[L].late == 0


def test_when_realtime_command_was_sent_in_time_but_received_late_expect_its_sending_charged():
    """The bridge's process stalled, its receive thread too: the command written 7 ms after the
    observation reached it 345 ms after. Its response time runs to the writing."""
    inbox = CommandInbox(False, (L,), timeout=0.5)
    inbox.published(0, now=0.0)
    inbox.put(L, cmd(1.0), 0, now=0.345, sent=0.007)
    assert inbox.take(now=0.36).response[L] == pytest.approx(0.007)


def test_when_realtime_sent_time_is_implausible_expect_the_arrival_charged():
    """A sent time after the arrival, or further back than MAX_TRANSIT (1 s), is another
    clock's: the arrival counts."""
    inbox = CommandInbox(False, (L,), timeout=0.5)
    for k, sent in enumerate((0.05, -10.0)):  # ahead of the arrival; 10 s before the observation
        inbox.published(20 * k, now=float(k))
        inbox.put(L, cmd(1.0), 20 * k, now=k + 0.03, sent=k + sent)
        assert inbox.take(now=k + 0.04).response[L] == pytest.approx(0.03)


def test_when_realtime_step_runs_late_expect_a_late_arm_charged_only_until_it_was_due():
    """The bridge stalled past the step's due time with the arm's answer not yet in: the arm
    owes its wait until the step was due, the stall beyond it is the bridge's."""
    inbox = CommandInbox(False, (L,), timeout=0.5)
    inbox.published(0, now=0.0)
    inbox.put(L, cmd(1.0), 0, now=0.004)
    inbox.take(now=0.02, due=0.02)
    inbox.published(20, now=0.0215)
    taken = inbox.take(now=0.368, due=0.04)
    assert taken.late == (L,) and taken.response[L] == pytest.approx(0.0185)
    inbox.published(40, now=0.37)  # the answer comes: charged from its observation
    inbox.put(L, cmd(2.0), 20, now=0.371, sent=0.03)
    assert inbox.take(now=0.38, due=0.38).response[L] == pytest.approx(0.0085)

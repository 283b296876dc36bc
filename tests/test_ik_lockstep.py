"""LockstepGate: a joint state is answered with the target made from it, or after the wait."""

import pytest
from airhockey_ik.lockstep import LockstepGate


def test_when_target_arrives_after_joint_state_expect_held_state_released_then() -> None:
    gate: LockstepGate[str, str] = LockstepGate(0.5)
    assert gate.joint_state("js20", 20, now=1.0) is None
    assert gate.target(10) is None  # an older target does not answer it
    assert gate.target(20) == "js20"
    assert gate.expired(now=9.0) is None  # answered once only


def test_when_target_is_already_there_expect_joint_state_answered_at_once() -> None:
    gate: LockstepGate[str, str] = LockstepGate(0.5)
    assert gate.target(40) is None
    assert gate.joint_state("js40", 40, now=1.0) == "js40"


def test_when_no_target_comes_expect_release_only_after_the_wait() -> None:
    gate: LockstepGate[str, str] = LockstepGate(0.5)
    gate.joint_state("js60", 60, now=1.0)
    assert gate.expired(now=1.49) is None
    assert gate.expired(now=1.5) == "js60"
    assert gate.target(60) is None  # too late: it was answered without it


def test_when_a_newer_joint_state_arrives_expect_it_replaces_the_held_one() -> None:
    gate: LockstepGate[str, str] = LockstepGate(0.5)
    gate.joint_state("js0", 0, now=1.0)
    gate.joint_state("js20", 20, now=1.1)
    assert gate.target(0) is None
    assert gate.target(20) == "js20"


def test_when_a_stamp_is_offered_again_expect_the_same_answer_repeated() -> None:
    gate: LockstepGate[str, str] = LockstepGate(0.5)
    assert gate.repeat(0) is None
    gate.answered(0, "command0")
    assert gate.repeat(0) == "command0"
    assert gate.repeat(20) is None


def test_when_wait_is_not_positive_expect_value_error() -> None:
    with pytest.raises(ValueError, match="lockstep wait"):
        LockstepGate(0.0)

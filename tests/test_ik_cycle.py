"""The IK node's per-message logic without ROS (airhockey_ik.ik_cycle): joints, watchdog, holds."""

from __future__ import annotations

import numpy as np
import pytest
from airhockey_description.kinematics import ArmKinematics
from airhockey_description.limits import JOINT_NAMES, Q0
from airhockey_description.types import Strategy
from airhockey_ik.guard import SafetyStatus
from airhockey_ik.ik_cycle import (
    IkCycle,
    IkCycleConfig,
    RejectedInput,
    check_frame,
    match_joints,
)

DT = 0.02


@pytest.fixture(scope="module")
def kin() -> ArmKinematics:
    return ArmKinematics()


def test_when_joint_names_are_shuffled_with_extras_expect_match_by_name() -> None:
    order = [6, 2, 0, 5, 1, 4, 3]
    names = ["mallet_joint_x", *[JOINT_NAMES[i] for i in order]]
    q, qd = match_joints(names, [9.0, *Q0[order]], [9.0, *(Q0[order] * 2)])
    np.testing.assert_array_equal(q, Q0)
    np.testing.assert_array_equal(qd, 2 * Q0)
    np.testing.assert_array_equal(match_joints(JOINT_NAMES, Q0, [])[1], np.zeros(7))


@pytest.mark.parametrize(
    ("names", "position", "velocity", "why"),
    [
        (JOINT_NAMES, Q0[:6], [], "positions"),
        (JOINT_NAMES, Q0, [0.0] * 3, "velocities"),
        (JOINT_NAMES[:6], Q0[:6], [], "lacks joints"),
        ((*JOINT_NAMES[:6], "joint1"), Q0, [], "duplicate"),
        (JOINT_NAMES, [*Q0[:6], np.nan], [], "not finite"),
    ],
)
def test_when_joint_state_is_malformed_expect_rejected_with_reason(names, position, velocity, why):
    with pytest.raises(RejectedInput, match=why):
        match_joints(names, position, velocity)


def test_when_first_joint_state_arrives_without_target_expect_hold_of_measured_position(kin):
    cycle = IkCycle(kin)
    r = cycle.on_joint_state(Q0, np.zeros(7), now=0.0)
    assert r.status == SafetyStatus.STALE_TARGET and "no target" in r.message
    np.testing.assert_allclose(r.command.position, Q0, atol=1e-4)  # not zero, not default
    assert np.max(np.abs(r.command.velocity)) < 0.01


def test_when_target_is_fresh_expect_motion_towards_it(kin) -> None:
    cycle = IkCycle(kin)
    q, qd = Q0.copy(), np.zeros(7)
    for i in range(100):
        cycle.on_target([1.0, 0.2], Strategy.BALANCED, now=i * DT)
        r = cycle.on_joint_state(q, qd, now=i * DT + 0.005)
        assert r.status == SafetyStatus.OK
        q, qd = r.command.position, r.command.velocity
    np.testing.assert_allclose(kin.fk(q)[:2], [1.0, 0.2], atol=2e-3)


def test_when_target_stream_stops_expect_decelerated_hold_after_timeout_plus_one_cycle(kin):
    cycle = IkCycle(kin, IkCycleConfig(target_timeout=0.1))
    q, qd = Q0.copy(), np.zeros(7)
    for i in range(10):  # 10 cycles of motion, the last target at t = 0.18 s
        cycle.on_target([1.3, 0.4], Strategy.AGGRESSIVE, now=i * DT)
        r = cycle.on_joint_state(q, qd, now=i * DT)
        q, qd = r.command.position, r.command.velocity
    last_target = 9 * DT
    speed = np.max(np.abs(qd))
    assert speed > 0.5
    statuses = []
    for i in range(10, 60):  # joint states keep coming every cycle, no more targets
        r = cycle.on_joint_state(q, qd, now=i * DT)
        statuses.append((i * DT - last_target, r.status))
        q, qd = r.command.position, r.command.velocity
    fresh = [age for age, s in statuses if s == SafetyStatus.OK]
    stale = [age for age, s in statuses if s == SafetyStatus.STALE_TARGET]
    assert max(fresh) <= 0.1 + 1e-9 and min(stale) <= 0.1 + DT + 1e-9
    assert len(fresh) + len(stale) == len(statuses)
    assert np.max(np.abs(qd)) < 1e-3  # came to rest


def test_when_target_has_unknown_strategy_expect_rejected(kin) -> None:
    with pytest.raises(RejectedInput, match="unknown strategy 17"):
        IkCycle(kin).on_target([0.9, 0.0], 17, now=0.0)


def test_when_target_strategy_changes_expect_guard_box_follows(kin) -> None:
    cycle = IkCycle(kin)
    cycle.on_joint_state(Q0, np.zeros(7), now=0.0)
    cycle.on_target([0.0, 0.0], Strategy.DEFENSIVE, now=0.0)
    cycle.on_joint_state(Q0, np.zeros(7), now=0.0)
    assert cycle.arm.guard.config.strategy == Strategy.DEFENSIVE
    cycle.on_target([0.0, 0.0], Strategy.HOLD, now=0.0)
    cycle.on_joint_state(Q0, np.zeros(7), now=0.0)
    assert cycle.arm.guard.config.strategy == Strategy.BALANCED


def test_when_fault_is_latched_expect_reset_fault_reports_and_clears_it(kin) -> None:
    cycle = IkCycle(kin)
    assert cycle.reset_fault() is False
    lifted = Q0.copy()
    lifted[3] += 0.3  # mallet well above the table: the first command is refused
    cycle.on_target([0.8, 0.0], Strategy.BALANCED, now=0.0)
    assert cycle.on_joint_state(lifted, np.zeros(7), now=0.0).latched
    assert cycle.reset_fault() is True
    assert not cycle.arm.latched


def test_when_timeout_is_out_of_range_expect_value_error() -> None:
    with pytest.raises(ValueError, match="target_timeout"):
        IkCycleConfig(target_timeout=0.0)


def test_when_target_frame_is_not_the_arm_base_expect_rejected() -> None:
    check_frame("left/base", "left/base")
    for wrong in ("world", "", "right/base"):
        with pytest.raises(RejectedInput, match="base frame"):
            check_frame(wrong, "left/base")

"""The bridge's check of incoming joint commands: matched by name, refused with a reason."""

from __future__ import annotations

import math

import numpy as np
import pytest
from airhockey_description.limits import IIWA14, JOINT_NAMES
from airhockey_description.types import ArmCommand
from airhockey_sim_bridge.command_check import Fault, Rejection, check_command

from airhockey_msgs.msg import SafetyStatus

Q = [0.1, -0.2, 0.3, -1.5, 0.2, 0.9, -0.4]
QD = [0.01, 0.02, -0.03, 0.04, -0.05, 0.06, 0.07]


def test_when_fault_codes_are_compared_expect_safety_status_constants():
    for fault in Fault:
        assert getattr(SafetyStatus, fault.name) == fault.value


def test_when_command_is_valid_expect_it_in_joint_order():
    result = check_command(JOINT_NAMES, Q, QD)
    assert isinstance(result, ArmCommand)
    np.testing.assert_array_equal(result.position, Q)
    np.testing.assert_array_equal(result.velocity, QD)


def test_when_names_are_shuffled_expect_values_matched_by_name():
    order = [3, 0, 6, 1, 5, 2, 4]
    result = check_command(
        [JOINT_NAMES[i] for i in order], [Q[i] for i in order], [QD[i] for i in order]
    )
    assert isinstance(result, ArmCommand)
    np.testing.assert_array_equal(result.position, Q)
    np.testing.assert_array_equal(result.velocity, QD)


@pytest.mark.parametrize(
    ("names", "position", "velocity", "fault", "joint", "words"),
    [
        ([*JOINT_NAMES[:6], "joint8"], Q, QD, Fault.MALFORMED_COMMAND, "joint8", "unknown"),
        (JOINT_NAMES[:6], Q[:6], QD[:6], Fault.MALFORMED_COMMAND, "joint7", "missing"),
        ([*JOINT_NAMES[:6], "joint1"], Q, QD, Fault.MALFORMED_COMMAND, "joint1", "duplicate"),
        (JOINT_NAMES, Q[:6], QD, Fault.MALFORMED_COMMAND, "", "wrong lengths"),
        (JOINT_NAMES, Q, [], Fault.MALFORMED_COMMAND, "", "wrong lengths"),
        (JOINT_NAMES, [*Q[:2], math.nan, *Q[3:]], QD, Fault.NONFINITE_INPUT, "joint3", "nan"),
        (JOINT_NAMES, Q, [*QD[:6], math.inf], Fault.NONFINITE_INPUT, "joint7", "inf"),
        (JOINT_NAMES, [*Q[:1], 2.1, *Q[2:]], QD, Fault.JOINT_POSITION, "joint2", "beyond"),
        (JOINT_NAMES, Q, [*QD[:4], -2.5, *QD[5:]], Fault.JOINT_VELOCITY, "joint5", "beyond"),
    ],
)
def test_when_command_is_malformed_expect_rejection_with_reason(
    names, position, velocity, fault, joint, words
):
    result = check_command(names, position, velocity)
    assert isinstance(result, Rejection)
    assert result.fault is fault
    assert result.joint == joint
    assert words in result.reason


def test_when_value_is_exactly_at_the_limit_expect_accepted_and_just_beyond_rejected():
    at = list(Q)
    at[6] = float(IIWA14.position[6])
    assert isinstance(check_command(JOINT_NAMES, at, QD), ArmCommand)
    at[6] = float(np.nextafter(IIWA14.position[6], 10.0))
    rejection = check_command(JOINT_NAMES, at, QD)
    assert isinstance(rejection, Rejection)
    assert rejection.bound == pytest.approx(IIWA14.position[6])
    assert rejection.value == at[6]

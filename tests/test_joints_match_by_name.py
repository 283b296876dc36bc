"""Joint arrays are matched to the arm by name; wrong lengths, duplicates and gaps are refused."""

import numpy as np
import pytest
from airhockey_description.joints import JointMismatch, match_by_name
from airhockey_description.limits import JOINT_NAMES

POSITION = np.arange(1.0, 8.0) / 10


def test_when_names_are_shuffled_with_an_extra_expect_values_in_arm_order() -> None:
    order = [6, 2, 0, 5, 1, 4, 3]
    names = ["mallet_joint_x", *(JOINT_NAMES[i] for i in order)]
    q, qd = match_by_name(names, [5.0, *POSITION[order]], [5.0, *(2 * POSITION[order])])
    np.testing.assert_array_equal(q, POSITION)
    np.testing.assert_array_equal(qd, 2 * POSITION)


def test_when_velocity_is_empty_and_optional_expect_zeros() -> None:
    _, qd = match_by_name(JOINT_NAMES, POSITION, [], velocity_optional=True)
    np.testing.assert_array_equal(qd, np.zeros(7))


def test_when_velocity_is_empty_and_required_expect_mismatch_naming_the_topic() -> None:
    with pytest.raises(JointMismatch, match="joint_states has 7 names but 0 velocities"):
        match_by_name(JOINT_NAMES, POSITION, [], what="joint_states")


@pytest.mark.parametrize(
    ("names", "position", "message"),
    [
        (JOINT_NAMES, POSITION[:6], "7 names but 6 positions"),
        ([*JOINT_NAMES[:6], JOINT_NAMES[0]], POSITION, "duplicate joint names"),
        ([*JOINT_NAMES[:6], "elbow"], POSITION, "lacks joints"),
    ],
)
def test_when_names_do_not_describe_the_arm_expect_mismatch(names, position, message) -> None:
    with pytest.raises(JointMismatch, match=message):
        match_by_name(names, position, np.zeros(len(position)))

"""The one limits table (airhockey_description.limits) against the datasheet values.

See docs/table_and_robot.md#joint-limits-and-dynamics.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
from airhockey_description.limits import CARTESIAN, IIWA14, JOINT_NAMES
from airhockey_description.paths import ARM_MJCF

# Datasheet, typed here independently of the module under test: degrees and deg/s as printed.
POSITION_DEG = [170, 120, 170, 120, 170, 120, 175]
VELOCITY_DEG_S = [85, 85, 100, 75, 130, 135, 135]
TORQUE_NM = [320, 320, 176, 176, 110, 40, 40]


def test_when_reading_position_limits_expect_datasheet_degrees_in_radians() -> None:
    np.testing.assert_allclose(IIWA14.position, np.radians(POSITION_DEG), atol=5e-6)


def test_when_reading_velocity_limits_expect_datasheet_deg_per_s_in_rad_per_s() -> None:
    np.testing.assert_allclose(IIWA14.velocity, np.radians(VELOCITY_DEG_S), rtol=1e-12)
    assert math.isclose(IIWA14.velocity[0], 1.4835298641951802, rel_tol=1e-12)


def test_when_reading_torque_and_acceleration_expect_datasheet_and_ten_times_velocity() -> None:
    np.testing.assert_array_equal(IIWA14.torque, TORQUE_NM)
    np.testing.assert_allclose(IIWA14.acceleration, 10 * np.radians(VELOCITY_DEG_S))


def test_when_reading_constraints_expect_95_percent_of_position_and_velocity() -> None:
    np.testing.assert_allclose(
        IIWA14.position_constraint, 0.95 * np.radians(POSITION_DEG), atol=5e-6
    )
    np.testing.assert_allclose(IIWA14.velocity_constraint, 0.95 * np.radians(VELOCITY_DEG_S))


def test_when_reading_cartesian_constraints_expect_spec_section_5() -> None:
    assert (CARTESIAN.ee_x_min, CARTESIAN.ee_y_abs_max) == (0.58415, 0.47085)
    assert (CARTESIAN.ee_z_min, CARTESIAN.ee_z_max, CARTESIAN.link_z_min) == (0.1445, 0.1845, 0.25)


def test_when_limits_are_written_expect_arrays_read_only() -> None:
    for arr in (IIWA14.position, IIWA14.velocity, IIWA14.acceleration, IIWA14.torque):
        assert not arr.flags.writeable


def test_when_reading_arm_mjcf_expect_joint_ranges_and_motor_torques_equal_the_table() -> None:
    root = ET.parse(ARM_MJCF).getroot()
    joints = {j.get("name"): j for j in root.iter("joint")}
    motors = {m.get("joint"): m for m in root.iter("motor")}
    for i, name in enumerate(JOINT_NAMES):
        lo, hi = map(float, joints[name].get("range").split())
        assert (lo, hi) == (-IIWA14.position[i], IIWA14.position[i])
        lo, hi = map(float, motors[name].get("ctrlrange").split())
        assert (lo, hi) == (-IIWA14.torque[i], IIWA14.torque[i])

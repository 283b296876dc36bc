"""The one limits table of the iiwa14 (datasheet values; docs/table_and_robot.md, constraints).

Everything that checks or enforces a joint limit imports it from here. Units are converted to SI
in this module only: the datasheet gives velocity limits in deg/s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

JOINT_NAMES: tuple[str, ...] = tuple(f"joint{i}" for i in range(1, 8))
N_JOINTS = 7

# Datasheet values, as printed (rad, deg/s, N m).
POSITION_LIMIT_RAD = (2.96706, 2.0944, 2.96706, 2.0944, 2.96706, 2.0944, 3.05433)
VELOCITY_LIMIT_DEG_S = (85.0, 85.0, 100.0, 75.0, 130.0, 135.0, 135.0)
TORQUE_LIMIT_NM = (320.0, 320.0, 176.0, 176.0, 110.0, 40.0, 40.0)
ACCELERATION_FACTOR = 10.0  # acceleration limits = 10 x velocity limits (informational)

# Fraction of the position/velocity limits at which the challenge's constraints trip.
CONSTRAINT_FRACTION = 0.95


@dataclass(frozen=True)
class JointLimits:
    """Per-joint limits in SI units (arrays of shape (7,))."""

    position: np.ndarray  # rad, symmetric: |q| <= position
    velocity: np.ndarray  # rad/s
    acceleration: np.ndarray  # rad/s^2
    torque: np.ndarray  # N m

    @property
    def position_constraint(self) -> np.ndarray:
        """|q| bound used by the constraint monitor and the final guard check (95 %)."""
        return CONSTRAINT_FRACTION * self.position

    @property
    def velocity_constraint(self) -> np.ndarray:
        """|qdot| bound used by the constraint monitor and the final guard check (95 %)."""
        return CONSTRAINT_FRACTION * self.velocity


def _build() -> JointLimits:
    velocity = np.deg2rad(np.asarray(VELOCITY_LIMIT_DEG_S))
    limits = JointLimits(
        position=np.asarray(POSITION_LIMIT_RAD),
        velocity=velocity,
        acceleration=ACCELERATION_FACTOR * velocity,
        torque=np.asarray(TORQUE_LIMIT_NM),
    )
    for arr in (limits.position, limits.velocity, limits.acceleration, limits.torque):
        arr.setflags(write=False)
    return limits


IIWA14 = _build()

# Initial posture (docs/table_and_robot.md), before the sim refines it by IK to put the mallet
# at home.
Q0 = np.array([0.0, -0.1961, 0.0, -1.8436, 0.0, 0.9704, 0.0])
Q0.setflags(write=False)


@dataclass(frozen=True)
class CartesianConstraints:
    """End-effector, elbow and wrist bounds, robot frame, metres (docs/rules_and_penalties.md)."""

    ee_x_min: float = 0.58415
    ee_y_abs_max: float = 0.47085
    ee_z_min: float = 0.1445
    ee_z_max: float = 0.1845
    link_z_min: float = 0.25  # elbow (link 4) and wrist (link 7) origins


CARTESIAN = CartesianConstraints()

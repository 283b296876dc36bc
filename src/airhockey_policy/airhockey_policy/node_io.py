"""Messages <-> plain types for the policy node, with the input checks that guard the policy.

Pure functions (no rclpy node needed), so the validation is unit tested: a malformed or
non-finite message is turned into a `Rejected` reason, never into an observation, and the node
publishes nothing from it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from airhockey_description.joints import JointMismatch, match_by_name
from airhockey_description.types import ArmObservation, MalletTargetCommand, Strategy
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PointStamped
from sensor_msgs.msg import JointState

from airhockey_msgs.msg import MalletTarget, PuckState

CONTROL_DT = 0.02  # s per control step (docs/control.md#timing); an observation's step = stamp / dt


class Rejected(ValueError):
    """An input message that must not reach the policy; the text is the logged reason."""


@dataclass(frozen=True)
class Joints:
    position: np.ndarray  # (7,) in JOINT_NAMES order
    velocity: np.ndarray  # (7,)
    stamp: Time


@dataclass(frozen=True)
class Puck:
    position: np.ndarray  # (2,)
    yaw: float
    velocity: np.ndarray  # (3,) vx, vy, yaw rate
    tracked: bool
    stamp: Time


@dataclass(frozen=True)
class Opponent:
    position: np.ndarray  # (3,)
    stamp: Time


def stamp_seconds(stamp: Time) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def _finite(name: str, values: np.ndarray) -> np.ndarray:
    if not np.all(np.isfinite(values)):
        raise Rejected(f"{name} has non-finite values {values.tolist()}")
    return values


def _check_frame(what: str, frame_id: str, expected: str) -> None:
    if frame_id and frame_id != expected:
        raise Rejected(f"{what} is in frame {frame_id!r}, expected {expected!r}")


def joints_from_msg(msg: JointState) -> Joints:
    """The arm's 7 joints, matched by name (extra joints are ignored)."""
    try:
        q, qd = match_by_name(msg.name, msg.position, msg.velocity, what="joint_states")
    except JointMismatch as exc:
        raise Rejected(str(exc)) from None
    position = _finite("joint_states.position", q)
    velocity = _finite("joint_states.velocity", qd)
    return Joints(position=position, velocity=velocity, stamp=msg.header.stamp)


def puck_from_msg(msg: PuckState, frame: str) -> Puck:
    _check_frame("puck", msg.header.frame_id, frame)
    position = _finite("puck.position", np.array([msg.position.x, msg.position.y]))
    velocity = _finite("puck.velocity", np.array([msg.velocity.x, msg.velocity.y, msg.yaw_rate]))
    if not math.isfinite(msg.yaw):
        raise Rejected(f"puck.yaw is not finite ({msg.yaw})")
    return Puck(position, float(msg.yaw), velocity, bool(msg.tracked), msg.header.stamp)


def opponent_from_msg(msg: PointStamped, frame: str) -> Opponent:
    _check_frame("opponent_mallet", msg.header.frame_id, frame)
    point = msg.point
    position = _finite("opponent_mallet.point", np.array([point.x, point.y, point.z]))
    return Opponent(position=position, stamp=msg.header.stamp)


def build_observation(joints: Joints, puck: Puck, opponent: Opponent) -> ArmObservation:
    """The observation at the joint state's stamp (the step the policy answers)."""
    t = stamp_seconds(joints.stamp)
    return ArmObservation(
        puck_position=puck.position.copy(),
        puck_yaw=puck.yaw,
        puck_velocity=puck.velocity.copy(),
        puck_tracked=puck.tracked,
        joint_positions=joints.position.copy(),
        joint_velocities=joints.velocity.copy(),
        opponent_mallet=opponent.position.copy(),
        time=t,
        step=round(t / CONTROL_DT),
    )


def target_to_msg(command: MalletTargetCommand, stamp: Time, frame: str) -> MalletTarget:
    """Raises Rejected for a non-finite target: the policy's output is checked too."""
    xy = np.asarray(command.position, dtype=np.float64).reshape(-1)
    if xy.size < 2 or not np.all(np.isfinite(xy[:2])):
        raise Rejected(f"policy produced a non-finite or short target {xy.tolist()}")
    msg = MalletTarget()
    msg.header.stamp = stamp
    msg.header.frame_id = frame
    msg.position.x = float(xy[0])
    msg.position.y = float(xy[1])
    msg.strategy = int(Strategy(command.strategy))
    return msg

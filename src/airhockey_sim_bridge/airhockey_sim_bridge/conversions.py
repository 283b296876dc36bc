"""Messages <-> the simulation's plain types. Stamps are integer nanoseconds of sim time.

Everything an arm receives is in its own robot frame (frame_id "<arm>/base"), stamped with the
sim time of the measurement, exactly as MatchEnv reports it. The per-step builders fill `out`
when given: the node reuses one message per topic (publishing serialises at once), because
constructing rclpy messages, with their nested headers, cost more than publishing them.
"""

from __future__ import annotations

import json
import math
from array import array

import numpy as np
from airhockey_description.frames import BASE_FRAMES, Side
from airhockey_description.geometry import TABLE
from airhockey_description.limits import JOINT_NAMES
from airhockey_description.types import ArmCommand, ArmObservation
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PointStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Header

from airhockey_bringup import interfaces
from airhockey_msgs.msg import GameState, JointCommand, MatchReport, PuckState, SafetyStatus
from airhockey_msgs.srv import ResetMatch

from .command_check import Fault, Rejection, check_command
from .sim.match import GameStatus

_NS = 1_000_000_000
FRAMES = {side: interfaces.base_frame(side) for side in Side}
# z of the table surface in each robot frame (where PuckState.position.z lies)
TABLE_Z = {side: float(BASE_FRAMES[side].to_robot(np.zeros(3))[2]) for side in Side}
_JOINT_NAMES = list(JOINT_NAMES)
_WINNER = {"left": MatchReport.WINNER_LEFT, "right": MatchReport.WINNER_RIGHT}
# the playing field's inner rim faces less a puck radius: where a requested puck may be placed
_PLACE_X = TABLE.half_length - TABLE.puck_radius
_PLACE_Y = TABLE.half_width - TABLE.puck_radius


def stamp_ns(seconds: float) -> int:
    """Sim time as integer nanoseconds (MatchEnv's time accumulates 1 ms steps in floats)."""
    return round(seconds * _NS)


def to_time(ns: int) -> Time:
    sec, nanosec = divmod(ns, _NS)
    return Time(sec=sec, nanosec=nanosec)


def from_time(stamp: Time) -> int:
    return stamp.sec * _NS + stamp.nanosec


def clock_msg(stamp: Time, out: Clock | None = None) -> Clock:
    out = out or Clock()
    out.clock = stamp
    return out


def joint_state_msg(obs: ArmObservation, stamp: Time, out: JointState | None = None) -> JointState:
    if out is None:
        out = JointState(name=_JOINT_NAMES)
    out.header.stamp = stamp
    out.position = array("d", obs.joint_positions)
    out.velocity = array("d", obs.joint_velocities)
    return out


def puck_msg(
    obs: ArmObservation, side: Side, stamp: Time, out: PuckState | None = None
) -> PuckState:
    if out is None:
        out = PuckState(header=Header(frame_id=FRAMES[side]))
        out.position.z = TABLE_Z[side]
    out.header.stamp = stamp
    out.position.x, out.position.y = obs.puck_position.tolist()
    out.velocity.x, out.velocity.y, out.yaw_rate = obs.puck_velocity.tolist()
    out.yaw = float(obs.puck_yaw)
    out.tracked = bool(obs.puck_tracked)
    return out


def opponent_msg(
    obs: ArmObservation, side: Side, stamp: Time, out: PointStamped | None = None
) -> PointStamped:
    if out is None:
        out = PointStamped(header=Header(frame_id=FRAMES[side]))
    out.header.stamp = stamp
    out.point.x, out.point.y, out.point.z = obs.opponent_mallet.tolist()
    return out


def game_state_msg(status: GameStatus, stamp: Time, out: GameState | None = None) -> GameState:
    if out is None:
        out = GameState(header=Header(frame_id=interfaces.WORLD_FRAME))
    side = status.fault_side
    out.header.stamp = stamp
    out.step = status.step
    out.score_left = status.score[Side.LEFT]
    out.score_right = status.score[Side.RIGHT]
    out.faults_left = status.faults[Side.LEFT]
    out.faults_right = status.faults[Side.RIGHT]
    out.fault_timer = float(status.fault_timer)
    out.fault_side = GameState.SIDE_NONE if side is None else side.sign
    out.penalty_points_left = float(status.penalty_points[Side.LEFT])
    out.penalty_points_right = float(status.penalty_points[Side.RIGHT])
    out.match_over = status.match_over
    out.last_reset_reason = int(status.last_reset_reason)
    return out


def match_report_msg(report: dict, stamp: Time) -> MatchReport:
    left, right = report["arms"]["left"], report["arms"]["right"]
    return MatchReport(
        header=Header(stamp=stamp, frame_id=interfaces.WORLD_FRAME),
        winner=_WINNER.get(report["winner"], MatchReport.WINNER_DRAW),
        score_left=left["score"],
        score_right=right["score"],
        penalty_points_left=float(left["penalty_points"]),
        penalty_points_right=float(right["penalty_points"]),
        steps=report["steps"],
        report_json=json.dumps(report, sort_keys=True),
    )


def command_from_msg(msg: JointCommand) -> ArmCommand | Rejection:
    return check_command(msg.name, msg.position, msg.velocity)


def status_msg(rejection: Rejection | None, stamp: Time) -> SafetyStatus:
    """The bridge's input check as a SafetyStatus (never latched: a bad command holds one step)."""
    if rejection is None:
        return SafetyStatus(header=Header(stamp=stamp), status=int(Fault.OK), message="ok")
    return SafetyStatus(
        header=Header(stamp=stamp),
        status=int(rejection.fault),
        joint=rejection.joint,
        value=float(rejection.value),
        bound=float(rejection.bound),
        latched=False,
        message=rejection.reason,
    )


def reset_arguments(request: ResetMatch.Request) -> dict:
    """MatchEnv.reset keyword arguments from a reset request; ValueError says what is wrong."""
    side = {0: None, -1: Side.LEFT, 1: Side.RIGHT}.get(request.start_side, "bad")
    if side == "bad":
        raise ValueError(f"start_side must be -1, 0 or 1, got {request.start_side}")
    if not request.place_puck:
        return {"start_side": side}
    p, v = request.puck_position, request.puck_velocity
    values = (p.x, p.y, v.x, v.y)
    if not all(math.isfinite(c) for c in values):
        raise ValueError(f"puck position and velocity must be finite, got {values}")
    if abs(p.x) > _PLACE_X or abs(p.y) > _PLACE_Y:
        raise ValueError(
            f"puck position ({p.x:g}, {p.y:g}) is off the table (|x| <= {_PLACE_X:.4f}, "
            f"|y| <= {_PLACE_Y:.4f})"
        )
    return {
        "puck_position": np.array([p.x, p.y]),
        "puck_velocity": np.array([v.x, v.y]),
        "start_side": side,
    }

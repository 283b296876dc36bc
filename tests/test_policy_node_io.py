"""Input checks and conversions of the policy node (pure, no ROS processes)."""

import numpy as np
import pytest
from airhockey_description.limits import JOINT_NAMES
from airhockey_description.types import MalletTargetCommand, Strategy
from airhockey_policy.node_io import (
    Rejected,
    build_observation,
    joints_from_msg,
    opponent_from_msg,
    puck_from_msg,
    target_to_msg,
)
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PointStamped
from sensor_msgs.msg import JointState

from airhockey_msgs.msg import MalletTarget, PuckState

FRAME = "left/base"


def _joint_state(names=JOINT_NAMES, positions=None, velocities=None) -> JointState:
    msg = JointState()
    msg.header.stamp = Time(sec=3, nanosec=20_000_000)
    msg.name = list(names)
    n = len(names)
    msg.position = list(positions if positions is not None else np.linspace(0.1, 0.7, n))
    msg.velocity = list(velocities if velocities is not None else np.zeros(n))
    return msg


def _puck(x=1.8, y=0.1, frame=FRAME) -> PuckState:
    msg = PuckState()
    msg.header.stamp = Time(sec=3, nanosec=20_000_000)
    msg.header.frame_id = frame
    msg.position.x, msg.position.y = x, y
    msg.velocity.x, msg.velocity.y = -0.5, 0.2
    msg.yaw, msg.yaw_rate, msg.tracked = 0.3, 1.0, True
    return msg


def _opponent(frame=FRAME) -> PointStamped:
    msg = PointStamped()
    msg.header.stamp = Time(sec=3, nanosec=20_000_000)
    msg.header.frame_id = frame
    msg.point.x, msg.point.y, msg.point.z = 2.3, -0.1, 0.1645
    return msg


def test_when_joints_arrive_in_another_order_expect_them_matched_by_name():
    names = list(reversed(JOINT_NAMES))
    positions = [float(i) / 10 for i in range(7)]  # joint7 = 0.0 ... joint1 = 0.6
    joints = joints_from_msg(_joint_state(names, positions))
    np.testing.assert_allclose(joints.position, positions[::-1])


def test_when_extra_joints_are_present_expect_them_ignored():
    names = ["mallet_joint_x", *JOINT_NAMES]
    positions = [9.0, *np.linspace(0.1, 0.7, 7)]
    joints = joints_from_msg(_joint_state(names, positions, np.zeros(8)))
    np.testing.assert_allclose(joints.position, np.linspace(0.1, 0.7, 7))


@pytest.mark.parametrize(
    ("msg", "reason"),
    [
        (_joint_state(JOINT_NAMES[:6]), "lacks joints"),
        (_joint_state(positions=[0.0] * 6), "7 names but 6 positions"),
        (_joint_state(velocities=[]), "velocities"),
        (_joint_state(positions=[0, 0, float("nan"), 0, 0, 0, 0]), "non-finite"),
        (_joint_state(velocities=[0, 0, 0, float("inf"), 0, 0, 0]), "non-finite"),
        (_joint_state(names=[*JOINT_NAMES[:6], "joint1"]), "duplicate"),
    ],
)
def test_when_joint_state_is_malformed_expect_rejected_with_reason(msg, reason):
    with pytest.raises(Rejected, match=reason):
        joints_from_msg(msg)


def test_when_puck_is_non_finite_or_in_wrong_frame_expect_rejected():
    with pytest.raises(Rejected, match="non-finite"):
        puck_from_msg(_puck(x=float("nan")), FRAME)
    bad_yaw = _puck()
    bad_yaw.yaw = float("inf")
    with pytest.raises(Rejected, match="yaw"):
        puck_from_msg(bad_yaw, FRAME)
    with pytest.raises(Rejected, match="frame 'world'"):
        puck_from_msg(_puck(frame="world"), FRAME)


def test_when_opponent_is_non_finite_expect_rejected():
    msg = _opponent()
    msg.point.z = float("nan")
    with pytest.raises(Rejected, match="non-finite"):
        opponent_from_msg(msg, FRAME)
    with pytest.raises(Rejected, match="frame"):
        opponent_from_msg(_opponent(frame="right/base"), FRAME)


def test_when_messages_are_valid_expect_observation_at_the_joint_stamp():
    obs = build_observation(
        joints_from_msg(_joint_state()),
        puck_from_msg(_puck(), FRAME),
        opponent_from_msg(_opponent(), FRAME),
    )
    assert obs.time == pytest.approx(3.02)
    assert obs.step == 151
    np.testing.assert_allclose(obs.puck_position, [1.8, 0.1])
    np.testing.assert_allclose(obs.puck_velocity, [-0.5, 0.2, 1.0])
    np.testing.assert_allclose(obs.opponent_mallet, [2.3, -0.1, 0.1645])
    assert obs.puck_tracked and obs.puck_yaw == pytest.approx(0.3)


def test_when_target_is_converted_expect_stamp_frame_and_strategy_carried():
    stamp = Time(sec=7, nanosec=40_000_000)
    msg = target_to_msg(
        MalletTargetCommand(np.array([0.9, -0.2]), Strategy.DEFENSIVE), stamp, FRAME
    )
    assert isinstance(msg, MalletTarget)
    assert msg.header.stamp == stamp and msg.header.frame_id == FRAME
    assert (msg.position.x, msg.position.y) == (0.9, -0.2)
    assert msg.strategy == MalletTarget.STRATEGY_DEFENSIVE


def test_when_policy_output_is_nan_expect_no_target_message():
    with pytest.raises(Rejected, match="non-finite"):
        target_to_msg(MalletTargetCommand(np.array([np.nan, 0.0]), Strategy.HOLD), Time(), FRAME)

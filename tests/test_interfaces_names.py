"""Shared names and QoS: every node takes them from airhockey_bringup.interfaces."""

import importlib
from pathlib import Path

import pytest
from airhockey_description.frames import Side
from ament_index_python.packages import get_package_share_directory
from rclpy.qos import DurabilityPolicy, HistoryPolicy, ReliabilityPolicy

from airhockey_bringup import interfaces as ifc


def test_when_arm_given_expect_topics_under_its_namespace():
    assert ifc.joint_states("left") == "/left/joint_states"
    assert ifc.joint_command("right") == "/right/joint_command"
    assert ifc.mallet_target("left") == "/left/mallet_target"
    assert ifc.puck("right") == "/right/puck"
    assert ifc.opponent_mallet("left") == "/left/opponent_mallet"
    assert ifc.safety_status("right") == "/right/safety_status"
    assert ifc.bridge_status("left") == "/left/bridge_status"
    assert ifc.ik_reset_fault("left") == "/left/ik/reset_fault"
    assert ifc.ik_go_home("right") == "/right/ik/go_home"
    assert ifc.namespace("right") == "/right"
    assert ifc.base_frame("left") == "left/base"


def test_when_side_enum_given_expect_same_names_as_string():
    assert ifc.joint_states(Side.RIGHT) == ifc.joint_states("right")
    assert [t.name for t in ifc.arm_topics(Side.LEFT)] == [t.name for t in ifc.arm_topics("left")]


@pytest.mark.parametrize("arm", ["", "Left", "centre", None, 1])
def test_when_arm_unknown_expect_value_error(arm):
    with pytest.raises(ValueError, match="unknown arm"):
        ifc.joint_command(arm)


def test_when_state_qos_expect_reliable_keep_last_1_volatile():
    qos = ifc.STATE_QOS
    assert qos.reliability == ReliabilityPolicy.RELIABLE
    assert qos.history == HistoryPolicy.KEEP_LAST and qos.depth == 1
    assert qos.durability == DurabilityPolicy.VOLATILE


def test_when_latched_qos_expect_reliable_keep_last_1_transient_local():
    qos = ifc.LATCHED_QOS
    assert qos.reliability == ReliabilityPolicy.RELIABLE
    assert qos.history == HistoryPolicy.KEEP_LAST and qos.depth == 1
    assert qos.durability == DurabilityPolicy.TRANSIENT_LOCAL


def test_when_status_topics_expect_latched_and_state_topics_volatile():
    topics = {t.name: t for a in ifc.ARMS for t in ifc.arm_topics(a)}
    topics |= {t.name: t for t in ifc.global_topics()}
    latched = {n for n, t in topics.items() if t.qos is ifc.LATCHED_QOS}
    assert latched == {
        "/game_state",
        "/match_report",
        "/left/safety_status",
        "/right/safety_status",
        "/left/bridge_status",
        "/right/bridge_status",
    }
    assert topics["/left/joint_command"].qos is ifc.STATE_QOS
    assert len(topics) == 2 * 7 + 3  # no name collisions between arms or with global topics


def test_when_every_airhockey_message_type_expect_a_topic_that_carries_it():
    share = Path(get_package_share_directory("airhockey_msgs"))
    msg_module = importlib.import_module("airhockey_msgs.msg")
    srv_module = importlib.import_module("airhockey_msgs.srv")
    msg_types = {getattr(msg_module, p.stem) for p in share.glob("msg/*.msg")}
    srv_types = {getattr(srv_module, p.stem) for p in share.glob("srv/*.srv")}
    carried = {t.type for a in ifc.ARMS for t in ifc.arm_topics(a)}
    carried |= {t.type for t in ifc.global_topics()}
    assert msg_types and msg_types <= carried
    assert srv_types and srv_types <= {s.type for s in ifc.services()}


def test_when_services_listed_expect_sim_control_and_per_arm_reset_and_home():
    names = [s.name for s in ifc.services()]
    assert names == [
        "/sim/reset",
        "/sim/pause",
        "/sim/step",
        "/left/ik/reset_fault",
        "/right/ik/reset_fault",
        "/left/ik/go_home",
        "/right/ik/go_home",
    ]

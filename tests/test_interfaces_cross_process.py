"""Proof that the interfaces work across processes: every airhockey_msgs type and every service."""

import importlib
import random
from pathlib import Path

import pytest
from airhockey_bringup.interfaces import LATCHED_QOS
from ament_index_python.packages import get_package_share_directory
from ros_harness import NODES, fill_random
from std_srvs.srv import SetBool, Trigger

from airhockey_msgs.msg import GameState
from airhockey_msgs.srv import ResetMatch, StepSim

pytestmark = pytest.mark.ros


def _message_types() -> list[type]:
    share = Path(get_package_share_directory("airhockey_msgs")) / "msg"
    module = importlib.import_module("airhockey_msgs.msg")
    return [getattr(module, p.stem) for p in sorted(share.glob("*.msg"))]


def test_when_every_message_type_sent_to_other_process_expect_identical_echo(
    ros_processes, ros_probe
):
    ros_processes.start_script(NODES / "echo_node.py", name="echo", namespace="/proof")
    types = _message_types()
    assert len(types) >= 6
    rng = random.Random(2)
    sent, outs, pubs = {}, {}, {}
    for msg_type in types:
        name = msg_type.__name__
        outs[name] = ros_probe.subscribe(f"/proof/out/{name}", msg_type)
        pubs[name] = ros_probe.publisher(f"/proof/in/{name}", msg_type)
        sent[name] = fill_random(msg_type(), rng)
    for name, pub in pubs.items():
        ros_probe.wait_for_subscribers(pub)
        outs[name].wait_for_publishers()
    for name, pub in pubs.items():
        pub.publish(sent[name])
    for name, collector in outs.items():
        received = collector.wait(1)[0]
        assert received == sent[name], name
    ros_processes.assert_alive()


def test_when_services_called_across_processes_expect_answers_from_request(
    ros_processes, ros_probe
):
    ros_processes.start_script(NODES / "echo_node.py", name="echo", namespace="/proof")
    reset = ResetMatch.Request(place_puck=True, start_side=-1)
    reset.puck_position.x = 0.25
    answer = ros_probe.call("/proof/srv/ResetMatch", ResetMatch, reset)
    assert answer.success and answer.message == "x=0.25 side=-1"
    answer = ros_probe.call("/proof/srv/StepSim", StepSim, StepSim.Request(steps=5))
    assert answer.success and answer.step == 1005
    answer = ros_probe.call("/proof/srv/SetBool", SetBool, SetBool.Request(data=True))
    assert answer.success and answer.message == "paused"
    answer = ros_probe.call("/proof/srv/Trigger", Trigger, Trigger.Request())
    assert answer.success and answer.message == "fault cleared"


def test_when_every_airhockey_service_type_expect_echo_node_serves_it():
    share = Path(get_package_share_directory("airhockey_msgs")) / "srv"
    source = (NODES / "echo_node.py").read_text()
    for path in share.glob("*.srv"):
        assert f"({path.stem}, on_" in source, f"echo_node does not serve {path.stem}"


def test_when_subscriber_joins_late_on_latched_topic_expect_last_value(ros_processes, ros_probe):
    ros_processes.start_script(NODES / "echo_node.py", name="echo", namespace="/proof")
    ros_probe.wait_for_publishers("/proof/latched/game_state")
    state = ros_probe.subscribe("/proof/latched/game_state", GameState, LATCHED_QOS)
    assert state.wait(1)[0].score_left == 7

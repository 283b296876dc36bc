"""MCAP recording: what is written reads back with the ROS 2 schema, the file appears only whole."""

from __future__ import annotations

from pathlib import Path

from airhockey_sim_bridge.recording import (
    McapRecorder,
    message_definition,
    read_messages,
    type_name,
)
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, PointStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import Header

from airhockey_msgs.msg import GameState


def test_when_definition_is_built_expect_nested_types_once_each():
    text = message_definition(PointStamped)
    assert text.count("MSG: std_msgs/Header") == 1
    assert text.count("MSG: builtin_interfaces/Time") == 1
    assert text.count("MSG: geometry_msgs/Point\n") == 1
    assert type_name(GameState) == "airhockey_msgs/msg/GameState"
    assert "RESET_REQUESTED=8" in message_definition(GameState)


def test_when_messages_are_recorded_expect_them_read_back_by_the_ros2_decoder(tmp_path: Path):
    path = tmp_path / "rec" / "run.mcap"
    recorder = McapRecorder(path, {"/left/joint_states": JointState, "/pt": PointStamped})
    for k in range(3):
        stamp = Time(sec=k, nanosec=20_000_000)
        recorder.write(
            "/left/joint_states",
            JointState(header=Header(stamp=stamp), name=["joint1"], position=[0.5 * k]),
            k * 10**9,
            k * 10**9,
        )
        recorder.write("/pt", PointStamped(point=Point(x=float(k))), k * 10**9, k * 10**9)
    assert not path.exists()  # only the .part file while recording
    assert recorder.close() == path
    assert not path.with_name("run.mcap.part").exists()
    got = list(read_messages(path))
    assert len(got) == 6
    joints = [msg for topic, _, msg in got if topic == "/left/joint_states"]
    assert [list(j.position) for j in joints] == [[0.0], [0.5], [1.0]]
    assert [j.header.stamp.sec for j in joints] == [0, 1, 2]
    assert [msg.point.x for topic, _, msg in got if topic == "/pt"] == [0.0, 1.0, 2.0]

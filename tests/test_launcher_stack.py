"""End to end: the launcher brings up the real stack (sim bridge, IK and policy nodes per arm)."""

import json

import pytest

from airhockey_bringup import interfaces as ifc
from airhockey_msgs.msg import GameState, JointCommand, MalletTarget

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def test_when_match_baseline_launched_expect_commands_flowing_and_clean_stop(
    ros_processes, ros_probe, ros_log_dir
):
    commands = {a: ros_probe.subscribe(ifc.joint_command(a), JointCommand) for a in ifc.ARMS}
    targets = {a: ros_probe.subscribe(ifc.mallet_target(a), MalletTarget) for a in ifc.ARMS}
    game = ros_probe.subscribe(ifc.GAME_STATE, GameState, ifc.LATCHED_QOS)
    launcher = ros_processes.start_launcher("match-baseline", "--ready-timeout", "60")
    for arm in ifc.ARMS:
        assert targets[arm].wait(3, timeout=90)[-1].strategy == MalletTarget.STRATEGY_BASELINE
        command = commands[arm].wait(3, timeout=60)[-1]
        assert len(command.name) == 7 and len(command.position) == 7
    assert game.wait(1, timeout=30)[-1].step > 0
    ros_processes.assert_alive()
    assert ros_processes.stop(launcher) == 0
    (run,) = (ros_log_dir / "runs").glob("*/run.json")
    nodes = json.loads(run.read_text())["nodes"]
    assert [n["label"] for n in nodes] == [
        "sim_bridge",
        "left/ik_node",
        "right/ik_node",
        "left/policy_node",
        "right/policy_node",
    ]
    assert all(n["ended_by"] == "SIGINT" and n["returncode"] == 0 for n in nodes), nodes

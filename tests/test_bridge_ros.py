"""The sim bridge node over ROS: lockstep replays the Python API exactly, bad commands are refused
while the match goes on, arms hold until commanded, the services work, the recording reads back.
"""

from __future__ import annotations

import importlib.util
import json
import math
import time
from pathlib import Path

import numpy as np
import pytest
from airhockey_bringup.interfaces import (
    GAME_STATE,
    LATCHED_QOS,
    MATCH_REPORT,
    SIM_PAUSE,
    SIM_RESET,
    SIM_STEP,
    bridge_status,
    joint_command,
    joint_states,
    puck,
)
from airhockey_description.frames import Side
from airhockey_description.limits import JOINT_NAMES
from airhockey_description.types import ArmCommand
from airhockey_sim_bridge.recording import read_messages
from airhockey_sim_bridge.sim.match import MatchConfig, MatchEnv, StepResult
from geometry_msgs.msg import Point, Vector3
from rclpy.qos import QoSProfile, ReliabilityPolicy
from ros_harness import NODES
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool

from airhockey_msgs.msg import GameState, JointCommand, MatchReport, PuckState, SafetyStatus
from airhockey_msgs.srv import ResetMatch, StepSim

pytestmark = pytest.mark.ros

COMMANDER = NODES / "bridge_commander.py"
_spec = importlib.util.spec_from_file_location("bridge_commander", COMMANDER)
commander = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(commander)

STEP_NS = 20_000_000
DEEP_QOS = QoSProfile(depth=500, reliability=ReliabilityPolicy.RELIABLE)
PUCK_START = (-0.35, 0.12)
PUCK_SHOT = (1.6, 1.1)  # m/s, world frame: crosses the table, bounces off the rims


def start_bridge(ros_processes, **params):
    return ros_processes.start_node(
        "airhockey_sim_bridge", "sim_bridge", "sim_bridge", params=params
    )


def start_commanders(ros_processes, modes: dict[str, str]) -> None:
    for arm, mode in modes.items():
        ros_processes.start_script(COMMANDER, arm, mode, label=f"commander_{arm}")


def placed_puck_request(position=PUCK_START, velocity=PUCK_SHOT) -> ResetMatch.Request:
    request = ResetMatch.Request(place_puck=True, start_side=0)
    request.puck_position = Point(x=float(position[0]), y=float(position[1]))
    request.puck_velocity = Vector3(x=float(velocity[0]), y=float(velocity[1]))
    return request


def python_match(
    seed: int, steps: int, reset: dict | None, malformed_left: bool = False
) -> tuple[MatchEnv, list]:
    """The same match through the Python API: observations at steps 0..steps."""
    env = MatchEnv(MatchConfig(steps=steps), seed=seed)
    # the bridge starts from reset(seed); its reset service continues the random streams
    history = [env.reset(**reset) if reset else env.reset(seed=seed)]
    for k in range(steps):
        q, qd = commander.scripted_command(k)
        command = ArmCommand(position=np.array(q), velocity=np.array(qd))
        left = None if malformed_left and k in commander.MALFORMED else command
        result: StepResult = env.step({Side.LEFT: left, Side.RIGHT: command})
        history.append(result.observations)
    return env, history


def recorded(path: Path) -> dict[str, dict[int, object]]:
    """Per topic, the last message recorded for each stamp (a reset re-publishes stamp 0)."""
    out: dict[str, dict[int, object]] = {}
    for topic, _log_time, msg in read_messages(path):
        header = getattr(msg, "header", None)
        if header is not None:
            ns = header.stamp.sec * 1_000_000_000 + header.stamp.nanosec
            out.setdefault(topic, {})[ns] = msg
    return out


def assert_same_trajectory(recording: dict, history: list) -> None:
    for side in Side:
        joints, pucks = recording[joint_states(side)], recording[puck(side)]
        assert sorted(joints) == [k * STEP_NS for k in range(len(history))]
        for k, observations in enumerate(history):
            obs = observations[side]
            msg, puck_msg = joints[k * STEP_NS], pucks[k * STEP_NS]
            assert list(msg.name) == list(JOINT_NAMES)
            np.testing.assert_array_equal(msg.position, obs.joint_positions, f"step {k}")
            np.testing.assert_array_equal(msg.velocity, obs.joint_velocities, f"step {k}")
            np.testing.assert_array_equal(
                [puck_msg.position.x, puck_msg.position.y], obs.puck_position, f"step {k}"
            )


@pytest.mark.slow
def test_when_lockstep_match_runs_over_ros_expect_the_python_api_trajectory(
    ros_processes, ros_probe, tmp_path
):
    seed, steps = 11, 150
    mcap = tmp_path / "match.mcap"
    bridge = start_bridge(
        ros_processes,
        mode="lockstep",
        seed=seed,
        match_steps=steps,
        start_paused=True,
        lockstep_timeout=30.0,
        record_mcap=str(mcap),
    )
    start_commanders(ros_processes, {"left": "script", "right": "script"})
    reports = ros_probe.subscribe(MATCH_REPORT, MatchReport, LATCHED_QOS)
    assert ros_probe.call(SIM_RESET, ResetMatch, placed_puck_request()).success
    assert ros_probe.call(SIM_PAUSE, SetBool, SetBool.Request(data=False)).success
    report = json.loads(reports.wait(1, timeout=120)[0].report_json)
    assert ros_processes.stop(bridge) == 0
    reset = {"puck_position": np.array(PUCK_START), "puck_velocity": np.array(PUCK_SHOT)}
    env, history = python_match(seed, steps, reset)
    assert_same_trajectory(recorded(mcap), history)
    assert report["arms"] == env.report()["arms"]
    for arm in ("left", "right"):
        assert report["bridge"]["arms"][arm]["late_commands"] == 0
        assert report["bridge"]["arms"][arm]["rejected_commands"] == 0
    # the puck really travelled: it crossed to the right half during the match
    right_x = [m.position.x for m in recorded(mcap)[puck(Side.LEFT)].values()]
    assert max(right_x) > 1.51 + 0.2


@pytest.mark.slow
def test_when_commands_are_malformed_expect_rejected_logged_and_the_match_going_on(
    ros_processes, ros_probe, tmp_path
):
    seed, steps = 5, 20
    mcap = tmp_path / "bad.mcap"
    bridge = start_bridge(
        ros_processes,
        mode="lockstep",
        seed=seed,
        match_steps=steps,
        lockstep_timeout=30.0,
        record_mcap=str(mcap),
    )
    statuses = ros_probe.subscribe(bridge_status(Side.LEFT), SafetyStatus, DEEP_QOS)
    reports = ros_probe.subscribe(MATCH_REPORT, MatchReport, LATCHED_QOS)
    statuses.wait_for_publishers()  # no status may go out before this subscription hears it
    start_commanders(ros_processes, {"left": "malformed", "right": "script"})
    report = json.loads(reports.wait(1, timeout=120)[0].report_json)

    def bad_ones_then_ok() -> bool:
        codes = [s.status for s in statuses.messages]
        return len(codes) - codes.count(SafetyStatus.OK) >= 5 and codes[-1] == SafetyStatus.OK

    # valid commands after the last bad one clear the status
    ros_probe.spin_until(bad_ones_then_ok, 15, "5 rejections on bridge_status, then OK")
    assert ros_processes.stop(bridge) == 0
    left = report["bridge"]["arms"]["left"]
    assert left["rejected_commands"] == len(commander.MALFORMED)
    assert left["late_commands"] == 0  # a refused command answers its step: no waiting
    assert report["steps"] == steps
    codes = [s.status for s in statuses.messages]
    for code in (
        SafetyStatus.NONFINITE_INPUT,
        SafetyStatus.MALFORMED_COMMAND,
        SafetyStatus.JOINT_POSITION,
        SafetyStatus.JOINT_VELOCITY,
    ):
        assert code in codes
    log = bridge.log_path.read_text()
    for words in ("is nan", "unknown joint name", "wrong lengths", "joint6 is", "joint7 is"):
        assert words in log
    _, history = python_match(seed, steps, None, malformed_left=True)
    assert_same_trajectory(recorded(mcap), history)  # each refused step held the left arm


@pytest.mark.slow
def test_when_an_arm_hangs_in_realtime_expect_its_steps_late_and_computation_time_penalised(
    ros_processes, ros_probe
):
    rtf, steps = 2.0, 500  # one whole penalty episode
    bridge = start_bridge(
        ros_processes, mode="realtime", real_time_factor=rtf, seed=4, match_steps=steps
    )
    reports = ros_probe.subscribe(MATCH_REPORT, MatchReport, LATCHED_QOS)
    start_commanders(ros_processes, {"left": "stall", "right": "script"})
    report = json.loads(reports.wait(1, timeout=120)[0].report_json)
    assert ros_processes.stop(bridge) == 0
    hung_steps = commander.STALL_S * rtf / 0.02  # 1 s of wall time at 2x: 100 steps
    assert report["bridge"]["arms"]["left"]["late_commands"] >= 0.8 * hung_steps
    left, right = report["arms"]["left"], report["arms"]["right"]
    # the wait is charged as computation time, in sim seconds (wall x rtf): 2 s at most
    assert left["computation_time"]["max_s"] >= 0.8 * commander.STALL_S * rtf
    assert right["computation_time"]["max_s"] < 0.4 * commander.STALL_S * rtf
    # a computation time over 0.2 s costs its episode 2 points
    assert left["penalised_episodes"]["computation_time"] >= 1
    assert left["penalty_points"] >= 2.0


def test_when_the_bridge_itself_stalls_in_realtime_expect_no_penalty_for_an_arm_that_answered(
    ros_processes, ros_probe
):
    """The bridge runs in this process, driven like its main loop, and stalls 0.15 s right
    after publishing every 20th observation; the commander answers each within milliseconds.
    Dated by their arrival in the process, not by when the stalled loop got to them, those
    answers are on time: no computation-time violation is charged to the arm."""
    from airhockey_sim_bridge.node import SimBridgeNode
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    params = {"mode": "realtime", "real_time_factor": 0.5, "controlled_arms": ["left"]}
    params |= {"seed": 4, "match_steps": 500}
    overrides = [Parameter(k, value=v) for k, v in params.items()]
    bridge = SimBridgeNode(context=ros_probe.context, parameter_overrides=overrides)
    executor = SingleThreadedExecutor(context=ros_probe.context)
    executor.add_node(bridge)
    start_commanders(ros_processes, {"left": "script"})
    stalls, seen = 0, 0
    try:
        bridge.start()
        deadline = time.monotonic() + 60.0
        while not bridge.env.match_over and time.monotonic() < deadline:
            wait = bridge.advance()
            if bridge.env.step_count != seen:
                seen = bridge.env.step_count
                answering = bridge.inbox.counters[Side.LEFT].response.count > 0
                if answering and seen % 20 == 0:
                    time.sleep(0.15)  # the bridge stalls, its observation already out
                    stalls += 1
            executor.spin_once(timeout_sec=min(max(wait, 0.0), 0.1))
        report = bridge.report()
    finally:
        executor.remove_node(bridge)
        bridge.close()
        bridge.destroy_node()
    assert bridge.env.match_over and stalls >= 10
    arms = report["bridge"]["arms"]["left"]
    assert arms["response_time"]["count"] >= 250 and arms["unmatched_commands"] == 0
    # charged, each stall would be a 0.15-s computation time: 10 violations or more
    assert report["arms"]["left"]["violations"]["computation_time"] <= 2


def test_when_the_bridge_process_is_stopped_in_realtime_expect_no_penalty_for_an_arm_that_answered(
    ros_processes, ros_probe
):
    """The bridge process is stopped (SIGSTOP, every thread of it, its middleware's receive
    threads too) for 0.15 s right after it published every 20th observation; the commander
    answers each within `SLOW_S` (5 ms), while the bridge is stopped. That answer then reaches
    the bridge 0.15 s late, before or after its overdue step: charged from its reception, or
    the late step charged up to when it ran, each stall would be a violation (0.075 sim s at
    rtf 0.5). Dated by its sending, and the late step charged only up to when it was due, the
    arm that answered is charged nothing."""
    import os
    import signal

    params = {"mode": "realtime", "real_time_factor": 0.5, "controlled_arms": ["left"]}
    bridge = start_bridge(ros_processes, seed=4, match_steps=240, **params)
    reports = ros_probe.subscribe(MATCH_REPORT, MatchReport, LATCHED_QOS)
    stalls: list[int] = []

    def stall_after(msg: GameState) -> None:
        if msg.step > 0 and msg.step % 20 == 0 and not msg.match_over:
            os.kill(bridge.pid, signal.SIGSTOP)
            time.sleep(0.15)
            os.kill(bridge.pid, signal.SIGCONT)
            stalls.append(int(msg.step))

    games = ros_probe.node.create_subscription(GameState, GAME_STATE, stall_after, DEEP_QOS)
    start_commanders(ros_processes, {"left": "slow"})
    try:
        report = json.loads(reports.wait(1, timeout=60)[0].report_json)
    finally:
        ros_probe.node.destroy_subscription(games)
        os.kill(bridge.pid, signal.SIGCONT)
    assert ros_processes.stop(bridge) == 0
    assert len(stalls) >= 10
    arms = report["bridge"]["arms"]["left"]
    assert arms["response_time"]["count"] >= 200 and arms["unmatched_commands"] == 0
    # charged, each stall would be a 0.075-s computation time: 10 violations or more
    assert report["arms"]["left"]["violations"]["computation_time"] <= 2


def test_when_no_command_arrived_expect_arms_held_until_one_does(ros_processes, ros_probe):
    start_bridge(ros_processes, mode="realtime", real_time_factor=4.0, seed=2)
    home = MatchEnv(MatchConfig(steps=10), seed=2).initial_q
    game = ros_probe.subscribe(GAME_STATE, GameState, LATCHED_QOS)
    left = ros_probe.subscribe(joint_states(Side.LEFT), JointState, DEEP_QOS)
    right = ros_probe.subscribe(joint_states(Side.RIGHT), JointState, DEEP_QOS)
    ros_probe.spin_until(
        lambda: (
            game.last is not None
            and game.last.step >= 40
            and min(len(left.messages), len(right.messages)) >= 10
        ),
        30,
        "40 steps and 10 joint states of each arm",
    )
    for msg in [*left.messages, *right.messages]:
        # Held at home: under the challenge's tracking the PD alone carries the mallet's weight,
        # so a held arm settles ~1.75 mrad from home within 5 steps and stays there.
        np.testing.assert_allclose(msg.position, home, rtol=0, atol=3e-3)
        np.testing.assert_allclose(msg.velocity, 0.0, rtol=0, atol=0.05)
    for arm in (left, right):
        np.testing.assert_allclose(arm.messages[-1].position, arm.messages[-2].position, atol=1e-4)
    left_held = np.array(left.last.position)
    pub = ros_probe.publisher(joint_command(Side.RIGHT), JointCommand)
    ros_probe.wait_for_subscribers(pub)
    target = home.copy()
    target[0] += 0.2
    pub.publish(JointCommand(name=list(JOINT_NAMES), position=target.tolist(), velocity=[0.0] * 7))
    ros_probe.spin_until(
        lambda: right.last.position[0] > home[0] + 0.01, 15, "the right arm to move"
    )
    seen = len(right.messages)
    ros_probe.spin_until(lambda: len(right.messages) >= seen + 25, 15, "25 more joint states")
    # one command is one cycle (at most ~0.03 rad at joint1's speed limit), then a hold: the arm
    # settles there instead of going on to the 0.2 rad target
    settled = [m.position[0] - home[0] for m in right.messages[-3:]]
    assert 0.01 < settled[-1] < 0.05
    assert max(settled) - min(settled) < 1e-4
    # the other arm goes on holding where it had settled
    np.testing.assert_allclose(left.last.position, left_held, rtol=0, atol=1e-4)


def test_when_services_are_called_expect_pause_step_reset_and_report_on_sigint(
    ros_processes, ros_probe, tmp_path
):
    report_path, mcap = tmp_path / "report.json", tmp_path / "services.mcap"
    bridge = start_bridge(
        ros_processes,
        mode="realtime",
        real_time_factor=2.0,
        report_path=str(report_path),
        record_mcap=str(mcap),
    )
    game = ros_probe.subscribe(GAME_STATE, GameState, DEEP_QOS)
    pucks = {s: ros_probe.subscribe(puck(s), PuckState, DEEP_QOS) for s in Side}
    refused = ros_probe.call(SIM_STEP, StepSim, StepSim.Request(steps=3))
    assert not refused.success and "pause" in refused.message
    assert ros_probe.call(SIM_PAUSE, SetBool, SetBool.Request(data=True)).success
    first = ros_probe.call(SIM_STEP, StepSim, StepSim.Request(steps=5))
    second = ros_probe.call(SIM_STEP, StepSim, StepSim.Request(steps=3))
    assert first.success and second.step == first.step + 3  # nothing ran in between
    ros_probe.spin_until(lambda: game.last and game.last.step == second.step, 10, "stepped state")

    bad = placed_puck_request(position=(math.nan, 0.0))
    refused = ros_probe.call(SIM_RESET, ResetMatch, bad)
    assert not refused.success and "finite" in refused.message
    assert ros_probe.call(SIM_RESET, ResetMatch, placed_puck_request((-0.5, 0.2), (0, 0))).success
    ros_probe.spin_until(
        lambda: game.last.step == 0 and game.last.last_reset_reason == GameState.RESET_REQUESTED,
        10,
        "the reset game state",
    )
    ros_probe.spin_until(lambda: all(p.last is not None for p in pucks.values()), 10, "pucks")
    left, right = pucks[Side.LEFT].last, pucks[Side.RIGHT].last
    assert (left.position.x, left.position.y) == pytest.approx((1.01, 0.2))
    assert (right.position.x, right.position.y) == pytest.approx((2.01, -0.2))
    assert left.header.frame_id == "left/base" and left.header.stamp.sec == 0

    assert ros_probe.call(SIM_PAUSE, SetBool, SetBool.Request(data=False)).success
    ros_probe.spin_until(lambda: game.last.step >= 10, 15, "running again")
    assert ros_processes.stop(bridge) == 0
    report = json.loads(report_path.read_text())
    assert report["match_over"] is False and report["steps"] >= 10
    topics = {topic for topic, _, _ in read_messages(mcap)}
    assert {"/clock", GAME_STATE, joint_states(Side.LEFT), puck(Side.RIGHT)} <= topics


def test_when_a_parameter_is_bad_expect_exit_2_with_one_line(ros_processes):
    bridge = start_bridge(ros_processes, mode="fast")
    assert bridge.popen.wait(timeout=30) == 2
    assert "mode must be one of realtime | lockstep" in bridge.log_path.read_text()

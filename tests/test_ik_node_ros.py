"""ik_node over ROS: start-up hold, stale-target watchdog, silence without joint states, faults,
return home.

The probe plays both the bridge (joint states, fed back from the commands: a perfect tracker)
and the policy (mallet targets), paced at the 20 ms control cycle.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from airhockey_description.kinematics import ArmKinematics
from airhockey_description.limits import JOINT_NAMES, Q0
from builtin_interfaces.msg import Time
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from airhockey_bringup import interfaces
from airhockey_msgs.msg import JointCommand, MalletTarget, SafetyStatus

pytestmark = pytest.mark.ros

ARM = "left"
CYCLE = 0.02
# Slack for message delivery on a loaded 2-core test machine; the watchdog rule itself is
# tested exactly (injected clock) in test_ik_cycle.py.
DELIVERY_SLACK = 0.1


class Bridge:
    """Probe-side joint states and targets; collects the node's commands and statuses."""

    def __init__(self, probe) -> None:
        self.probe = probe
        self.joints = probe.publisher(interfaces.joint_states(ARM), JointState)
        self.targets = probe.publisher(interfaces.mallet_target(ARM), MalletTarget)
        self.commands = probe.subscribe(interfaces.joint_command(ARM), JointCommand)
        self.status = probe.subscribe(
            interfaces.safety_status(ARM), SafetyStatus, interfaces.LATCHED_QOS
        )
        for pub in (self.joints, self.targets):
            probe.wait_for_subscribers(pub, timeout=30.0)
        probe.wait_for_publishers(interfaces.joint_command(ARM), timeout=30.0)
        self.q = Q0.copy()
        self.sent: dict[int, float] = {}  # step -> monotonic send time of its joint state

    @staticmethod
    def stamp(step: int) -> Time:
        ns = step * 20_000_000
        return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)

    def send_target(self, x: float, y: float, strategy: int = MalletTarget.STRATEGY_BALANCED):
        msg = MalletTarget(strategy=strategy)
        msg.header.frame_id = interfaces.base_frame(ARM)
        msg.position.x, msg.position.y, msg.position.z = x, y, 0.1645
        self.targets.publish(msg)
        return time.monotonic()

    def send_joints(self, step: int, q: np.ndarray | None = None, names=JOINT_NAMES) -> None:
        msg = JointState()
        msg.header.stamp = self.stamp(step)
        msg.name = list(names)
        msg.position = [float(v) for v in (self.q if q is None else q)][: len(names)]
        msg.velocity = [0.0] * len(msg.position)
        self.sent[step] = time.monotonic()
        self.joints.publish(msg)

    def command_for(self, step: int, timeout: float = 10.0) -> JointCommand:
        stamp = self.stamp(step)
        self.probe.spin_until(
            lambda: any(m.header.stamp == stamp for m in self.commands.messages),
            timeout,
            f"a joint command stamped {stamp}",
        )
        cmd = next(m for m in self.commands.messages if m.header.stamp == stamp)
        assert list(cmd.name) == list(JOINT_NAMES)
        self.q = np.asarray(cmd.position)  # perfect tracking
        return cmd

    def pace(self, start: float, step: int) -> None:
        """Spin until the wall-clock slot of `step` (a 20 ms control cycle) begins."""
        due = start + step * CYCLE
        self.probe.spin_until(lambda: time.monotonic() >= due, 5.0, f"slot of step {step}")

    def status_for(self, code: int, timeout: float = 10.0) -> SafetyStatus:
        self.probe.spin_until(
            lambda: any(m.status == code for m in self.status.messages),
            timeout,
            f"safety status {code} (got {[m.status for m in self.status.messages]})",
        )
        return next(m for m in self.status.messages if m.status == code)


def _step(stamp: Time) -> int:
    return (stamp.sec * 10**9 + stamp.nanosec) // 20_000_000


def _start(ros_processes, **params):
    return ros_processes.start_node(
        "airhockey_ik", "ik_node", name="ik_node", namespace=f"/{ARM}", params=params or None
    )


def test_when_first_joint_state_arrives_expect_hold_at_measured_position_with_its_stamp(
    ros_processes, ros_probe
):
    node = _start(ros_processes)
    bridge = Bridge(ros_probe)
    assert bridge.commands.messages == []  # nothing before a joint state
    bridge.send_joints(1)
    cmd = bridge.command_for(1)
    np.testing.assert_allclose(cmd.position, Q0, atol=1e-4)  # the measured position, not zeros
    assert np.max(np.abs(cmd.velocity)) < 0.01
    assert bridge.status_for(SafetyStatus.STALE_TARGET).header.stamp == bridge.stamp(1)
    # a joint state with joints missing: rejected, no command for it, a status says why
    bridge.send_joints(2, names=JOINT_NAMES[:6])
    assert "lacks joints" in bridge.status_for(SafetyStatus.MALFORMED_COMMAND).message
    bridge.send_joints(3)
    bridge.command_for(3)
    assert not any(m.header.stamp == bridge.stamp(2) for m in bridge.commands.messages)
    ros_processes.assert_alive()
    assert ros_processes.stop(node) == 0  # SIGINT: a clean shutdown


def test_when_target_is_rejected_or_clamped_expect_a_status_saying_why(ros_processes, ros_probe):
    _start(ros_processes)
    bridge = Bridge(ros_probe)
    bridge.send_joints(1)
    bridge.status_for(SafetyStatus.STALE_TARGET)  # the status stream is there
    wrong = MalletTarget(strategy=MalletTarget.STRATEGY_BALANCED)
    wrong.header.frame_id = "world"
    bridge.targets.publish(wrong)
    rejected = bridge.status_for(SafetyStatus.MALFORMED_COMMAND)
    assert "target rejected" in rejected.message and "'world'" in rejected.message
    bogus = MalletTarget(strategy=77)
    bogus.header.frame_id = interfaces.base_frame(ARM)
    bridge.targets.publish(bogus)
    ros_probe.spin_until(
        lambda: any("unknown strategy 77" in m.message for m in bridge.status.messages),
        10.0,
        "a status naming the unknown strategy",
    )

    def clamped() -> bool:
        return any(
            m.status == SafetyStatus.OK and "clamped to (1.360" in m.message
            for m in bridge.status.messages
        )

    for step in range(1, 51):
        bridge.send_target(1e9, 0.0)
        bridge.send_joints(step)
        bridge.command_for(step)
        if clamped():
            break
    ros_probe.spin_until(clamped, 5.0, "an OK status saying the target was clamped")
    ros_processes.assert_alive()


def test_when_target_stream_stops_expect_decelerated_hold_within_timeout_plus_one_cycle(
    ros_processes, ros_probe
):
    _start(ros_processes, target_timeout=0.1)
    bridge = Bridge(ros_probe)
    start = time.monotonic()
    last_target = None
    for step in range(1, 26):  # 0.5 s of a moving target stream ...
        bridge.pace(start, step)
        last_target = bridge.send_target(1.2, 0.3 if step % 2 else -0.3)
        bridge.send_joints(step)
        bridge.command_for(step)
    moving = np.max(np.abs(bridge.command_for(25).velocity))
    assert moving > 0.2
    for step in range(26, 66):  # ... then joint states only
        bridge.pace(start, step)
        bridge.send_joints(step)
        bridge.command_for(step)
    stale_steps = [
        _step(m.header.stamp)
        for m in bridge.status.messages
        if m.status == SafetyStatus.STALE_TARGET and _step(m.header.stamp) > 25
    ]
    assert stale_steps, [m.status for m in bridge.status.messages]
    stale_step = stale_steps[0]
    assert bridge.sent[stale_step] - last_target <= 0.1 + CYCLE + DELIVERY_SLACK
    assert bridge.sent[stale_step] - last_target > 0.1 - DELIVERY_SLACK
    speeds = [np.max(np.abs(bridge.command_for(s).velocity)) for s in range(stale_step, 66)]
    assert speeds[-1] < 1e-3 < moving  # decelerated to a hold
    ros_processes.assert_alive()


def test_when_fault_latches_expect_reset_service_then_silence_when_bridge_dies(
    ros_processes, ros_probe
):
    _start(ros_processes)
    bridge = Bridge(ros_probe)
    # Starting with the mallet far off the table: holding there is refused, the fault latches.
    lifted = Q0.copy()
    lifted[3] += 0.3
    bridge.send_target(0.8, 0.0)
    bridge.send_joints(1, q=lifted)
    np.testing.assert_allclose(bridge.command_for(1).velocity, 0.0)  # a hold
    fault = bridge.status_for(SafetyStatus.END_EFFECTOR_BOX)
    assert fault.latched and "refused" in fault.message
    reply = ros_probe.call(interfaces.ik_reset_fault(ARM), Trigger, Trigger.Request())
    assert reply.success and reply.message == "fault cleared"
    bridge.q = Q0.copy()
    for step in range(2, 7):
        bridge.send_target(0.9, 0.1)
        bridge.send_joints(step)
        bridge.command_for(step)
    np.testing.assert_allclose(bridge.command_for(2).position, Q0, atol=0.05)
    count = len(bridge.commands.messages)
    quiet_until = time.monotonic() + 0.5  # the bridge is gone; the policy keeps sending
    while time.monotonic() < quiet_until:
        bridge.send_target(1.3, -0.4)
        ros_probe.executor.spin_once(timeout_sec=CYCLE)
    assert len(bridge.commands.messages) == count  # silence, not blind commands
    assert "no command sent" in bridge.status_for(SafetyStatus.NO_JOINT_STATE).message
    ros_processes.assert_alive()


def test_when_go_home_is_called_expect_commands_to_reach_home_at_rest(ros_processes, ros_probe):
    _start(ros_processes)
    bridge = Bridge(ros_probe)
    refused = ros_probe.call(interfaces.ik_go_home(ARM), Trigger, Trigger.Request())
    assert not refused.success and "no joint state" in refused.message
    for step in range(1, 31):  # away from home
        bridge.send_target(0.95, 0.3)
        bridge.send_joints(step)
        bridge.command_for(step)
    assert np.max(np.abs(bridge.q - Q0)) > 0.1
    reply = ros_probe.call(interfaces.ik_go_home(ARM), Trigger, Trigger.Request())
    assert reply.success and reply.message.startswith("going home")
    cycles = int(reply.message.split(", ")[-1].split()[0])
    for step in range(31, 31 + cycles):
        bridge.send_target(0.95, 0.3)  # ignored until home
        bridge.send_joints(step)
        cmd = bridge.command_for(step)
    np.testing.assert_array_equal(cmd.position, Q0)
    np.testing.assert_array_equal(cmd.velocity, 0.0)
    assert any(m.message.startswith("going home") for m in bridge.status.messages)
    ros_processes.assert_alive()


@pytest.mark.slow
def test_when_real_bridge_runs_then_dies_expect_mallet_reaches_target_then_ik_node_silent(
    ros_processes, ros_probe
):
    bridge = ros_processes.start_node("airhockey_sim_bridge", "sim_bridge", name="sim_bridge")
    _start(ros_processes)
    states = ros_probe.subscribe(interfaces.joint_states(ARM), JointState)
    commands = ros_probe.subscribe(interfaces.joint_command(ARM), JointCommand)
    status = ros_probe.subscribe(
        interfaces.safety_status(ARM), SafetyStatus, interfaces.LATCHED_QOS
    )
    targets = ros_probe.publisher(interfaces.mallet_target(ARM), MalletTarget)
    ros_probe.wait_for_subscribers(targets, timeout=30.0)
    ros_probe.wait_for_publishers(interfaces.joint_command(ARM), timeout=30.0)
    states.wait(1, timeout=30.0)

    def send_target() -> None:
        msg = MalletTarget(strategy=MalletTarget.STRATEGY_BALANCED)
        msg.header.frame_id = interfaces.base_frame(ARM)
        msg.position.x, msg.position.y = 1.0, 0.25
        targets.publish(msg)

    start = time.monotonic()
    for step in range(1, 151):  # 3 s of targets at the control rate
        due = start + step * CYCLE
        ros_probe.spin_until(lambda due=due: time.monotonic() >= due, 5.0, "next cycle")
        send_target()
    assert len(commands.messages) > 50
    last = states.last
    q = np.array([last.position[list(last.name).index(n)] for n in JOINT_NAMES])
    np.testing.assert_allclose(ArmKinematics().fk(q)[:2], [1.0, 0.25], atol=0.02)
    assert ros_processes.stop(bridge) == 0
    settle = time.monotonic() + 0.2  # commands still in flight from the last joint states
    while time.monotonic() < settle:
        send_target()
        ros_probe.executor.spin_once(timeout_sec=CYCLE)
    count = len(commands.messages)
    quiet_until = time.monotonic() + 0.5
    while time.monotonic() < quiet_until:
        send_target()
        ros_probe.executor.spin_once(timeout_sec=CYCLE)
    assert len(commands.messages) == count  # no joint states, no commands
    ros_probe.spin_until(
        lambda: any(m.status == SafetyStatus.NO_JOINT_STATE for m in status.messages),
        5.0,
        "a NO_JOINT_STATE status",
    )

"""Test-only node: answers every /<arm>/joint_states with a JointCommand stamped with its stamp.

Usage: ``bridge_commander.py ARM MODE`` with MODE one of

- ``echo``: the received joint positions, zero velocity (the trivial controller of the benchmark);
- ``script``: `scripted_command(step)`, a deterministic sway of three joints, where step is the
  control step of the answered observation (its stamp / 20 ms), so a replay through the Python
  API can apply exactly the same commands;
- ``malformed``: like ``script`` but the steps in `MALFORMED` get the broken command listed there;
- ``stall``: like ``script`` but stops for `STALL_S` wall seconds before answering step
  `STALL_STEP` (an IK node that hangs for a while);
- ``slow``: like ``script`` but every answer takes `SLOW_S` wall seconds (an IK node's work).
"""

from __future__ import annotations

import contextlib
import math
import sys
import time

import rclpy
from airhockey_bringup.interfaces import STATE_QOS, joint_command, joint_states
from airhockey_description.limits import IIWA14, JOINT_NAMES, Q0
from rclpy.executors import ExternalShutdownException
from sensor_msgs.msg import JointState

from airhockey_msgs.msg import JointCommand

STEP_NS = 20_000_000
BASE = tuple(Q0.tolist())
SWAY = {0: (0.35, 0.4), 1: (0.08, 0.7), 3: (0.1, 0.55)}  # joint index: (amplitude rad, Hz)
# step -> kind of broken command the "malformed" mode sends instead (see malformed_command)
MALFORMED = {
    3: "nan",
    5: "unknown",
    7: "length",
    9: "position",
    11: "velocity",
}
STALL_STEP, STALL_S = 40, 1.0
SLOW_S = 0.005


def scripted_command(step: int) -> tuple[list[float], list[float]]:
    """(q, qdot) for the command answering the observation of control step `step`."""
    t = (step + 1) * STEP_NS / 1e9  # the command is the desired state at the end of the cycle
    q, qd = list(BASE), [0.0] * len(BASE)
    for joint, (amplitude, hz) in SWAY.items():
        w = 2 * math.pi * hz
        q[joint] += amplitude * math.sin(w * t)
        qd[joint] = amplitude * w * math.cos(w * t)
    return q, qd


def malformed_command(kind: str, q: list[float], qd: list[float]) -> tuple[list, list, list]:
    names = list(JOINT_NAMES)
    if kind == "nan":
        q = [*q[:2], math.nan, *q[3:]]
    elif kind == "unknown":
        names = [*names[:6], "bogus_joint"]
    elif kind == "length":
        q = q[:6]
    elif kind == "position":
        q = [*q[:5], float(IIWA14.position[5]) + 0.1, q[6]]
    elif kind == "velocity":
        qd = [*qd[:6], float(IIWA14.velocity[6]) * 1.5]
    return names, q, qd


def main() -> int:
    arm, mode = sys.argv[1], sys.argv[2]
    rclpy.init()
    node = rclpy.create_node(f"commander_{arm}")
    pub = node.create_publisher(JointCommand, joint_command(arm), STATE_QOS)

    def answer(msg: JointState) -> None:
        step = (msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec) // STEP_NS
        names = list(JOINT_NAMES)
        if mode == "echo":
            q, qd = list(msg.position), [0.0] * len(msg.position)
        else:
            q, qd = scripted_command(step)
            if mode == "malformed" and step in MALFORMED:
                names, q, qd = malformed_command(MALFORMED[step], q, qd)
            if mode == "stall" and step == STALL_STEP:
                time.sleep(STALL_S)
            if mode == "slow":
                time.sleep(SLOW_S)
        pub.publish(JointCommand(header=msg.header, name=names, position=q, velocity=qd))

    node.create_subscription(JointState, joint_states(arm), answer, STATE_QOS)
    with contextlib.suppress(KeyboardInterrupt, ExternalShutdownException):
        rclpy.spin(node)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())

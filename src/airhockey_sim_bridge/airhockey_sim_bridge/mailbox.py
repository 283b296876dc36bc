"""Realtime mode's command intake: each command with the times it was sent and received.

A subscription callback runs when the bridge's executor gets to it, so a bridge that stalls
(a busy core, a flood on another topic) would date every command that waited behind the stall
as late, and charge its own stall to the arms. The mailbox's subscriptions belong to a node
that no executor spins: the bridge drains them right before each step, and every message
comes with the middleware's times from its message info, on the system clock, converted here
to the monotonic clock the bridge's inbox and pacer use: `source_timestamp`, taken by the
writer when it sent the command, and `received_timestamp`, taken by this process's DDS receive
thread. The reception alone is not enough: when the whole bridge process stalls (its threads
starved of a core), the receive thread stalls with it, and a command sent in time is received
late; the inbox charges the sending (inbox.py).
"""

from __future__ import annotations

import time
from typing import Any

from airhockey_description.frames import Side
from rclpy.qos import QoSProfile

from airhockey_bringup import interfaces
from airhockey_msgs.msg import JointCommand

DEPTH = 16  # commands kept per arm between two drains (the inbox uses the newest)


class CommandMailbox:
    def __init__(self, name: str, qos: QoSProfile, context: Any = None) -> None:
        import rclpy

        self._node = rclpy.create_node(name, context=context, start_parameter_services=False)
        deep = QoSProfile(
            reliability=qos.reliability,
            history=qos.history,
            durability=qos.durability,
            depth=DEPTH,
        )
        self._subs = {
            side: self._node.create_subscription(
                JointCommand, interfaces.joint_command(side), _never_called, deep
            )
            for side in Side
        }

    def drain(self) -> list[tuple[Side, JointCommand, float, float | None]]:
        """Every command received since the last drain as (arm, message, arrival, sent),
        oldest first; in time.monotonic() seconds (arrival: now, where the middleware gave no
        time; sent: None)."""
        now_ns = time.monotonic_ns()
        offset = time.time_ns() - now_ns  # system clock minus monotonic clock
        out = []
        for side, sub in self._subs.items():
            with sub.handle:
                while (taken := sub.handle.take_message(sub.msg_type, sub.raw)) is not None:
                    msg, info = taken
                    received = int(info.get("received_timestamp") or 0)
                    source = int(info.get("source_timestamp") or 0)
                    arrival = received - offset if received > 0 else now_ns
                    sent = (source - offset) / 1e9 if source > 0 else None
                    out.append((side, msg, min(arrival, now_ns) / 1e9, sent))
        out.sort(key=lambda item: item[2])
        return out

    def close(self) -> None:
        self._node.destroy_node()


def _never_called(msg: JointCommand) -> None:
    """The subscriptions need a callback; no executor ever runs it."""

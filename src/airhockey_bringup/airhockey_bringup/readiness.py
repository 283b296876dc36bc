"""Readiness from the ROS graph: wait until a topic has a publisher (optionally a given node's).

Gating on the graph, not on sleeps: discovery over loopback takes from milliseconds to a few
seconds, depending on when the peers started.
"""

from __future__ import annotations

import time
from collections.abc import Callable

from rclpy.node import Node


def publisher_nodes(node: Node, topic: str) -> list[str]:
    """Fully qualified names of the nodes publishing `topic`, e.g. ["/left/ik_node"]."""
    names = []
    for info in node.get_publishers_info_by_topic(topic):
        ns = info.node_namespace.rstrip("/")
        names.append(f"{ns}/{info.node_name}")
    return names


def wait_for_publisher(
    node: Node,
    topic: str,
    timeout: float,
    from_node: str | None = None,
    abort: Callable[[], bool] | None = None,
    poll: float = 0.05,
) -> bool:
    """True once `topic` has a publisher (from fully qualified node `from_node` if given).

    False on timeout or as soon as `abort()` is true (e.g. the node process died).
    """
    deadline = time.monotonic() + timeout
    while True:
        publishers = publisher_nodes(node, topic)
        if (from_node is None and publishers) or (from_node in publishers):
            return True
        if (abort is not None and abort()) or time.monotonic() >= deadline:
            return False
        time.sleep(poll)

"""Test-only node: publishes its `text` parameter as std_msgs/String on its `topic` parameter.

Command-line options (before --ros-args) shape how it ends, to test the launcher's supervision:
``--ignore SIGINT,SIGTERM`` ignores those signals, ``--exit-after S --exit-code N`` exits by itself
(``--reason TEXT``: its last line then, as real nodes say why they refuse their input).
Any signal it does not ignore ends it cleanly with code 0.
"""

from __future__ import annotations

import argparse
import signal
import sys
import time

import rclpy
from airhockey_bringup.interfaces import STATE_QOS
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import remove_ros_args
from std_msgs.msg import String


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--ignore", default="", help="comma-separated signal names to ignore")
    parser.add_argument("--exit-after", type=float, default=0.0)
    parser.add_argument("--exit-code", type=int, default=0)
    parser.add_argument("--reason", default="", help="a last line on stderr when exiting by itself")
    args = parser.parse_args(remove_ros_args(sys.argv)[1:])

    stop = []
    ignored = {s for s in args.ignore.split(",") if s}
    for sig in (signal.SIGINT, signal.SIGTERM):
        if sig.name in ignored:
            signal.signal(sig, signal.SIG_IGN)
        else:
            signal.signal(sig, lambda signum, _frame: stop.append(signum))

    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("dummy_node")
    text = node.declare_parameter("text", "hello").value
    topic = node.declare_parameter("topic", "chatter").value
    pub = node.create_publisher(String, topic, STATE_QOS)
    node.create_timer(0.05, lambda: pub.publish(String(data=text)))
    node.get_logger().info(f"publishing {text!r} on {pub.topic_name}; ignoring {sorted(ignored)}")
    end = time.monotonic() + args.exit_after if args.exit_after > 0 else None
    while not stop:
        rclpy.spin_once(node, timeout_sec=0.05)
        if end is not None and time.monotonic() >= end:
            node.get_logger().info(f"exiting by itself with code {args.exit_code}")
            if args.reason:
                print(args.reason, file=sys.stderr, flush=True)
            return args.exit_code
    node.get_logger().info(f"stopped by signal {stop[0]}")
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())

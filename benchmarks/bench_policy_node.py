"""Round-trip latency of policy_node over ROS 2: joint state published -> mallet target received.

Starts one policy_node (``--policy``, default baseline) in its own ROS domain, then plays a
synthetic puck track in lockstep: per step it publishes the puck, the opponent mallet and the
joint state with one stamp and waits for the target carrying that stamp. The figure covers
both DDS hops, the node's input checks and synchronisation, its inference thread and the
publish: what a lockstep match pays per arm and step on top of the IK.

    python benchmarks/bench_policy_node.py --policy baseline --steps 500

Last stdout line: one JSON object.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

import numpy as np
from airhockey_bringup.resolve import find_executable

from airhockey_bringup import interfaces, processes


def _puck_track(steps: int) -> np.ndarray:
    """A puck bouncing between the rims (robot frame), x in [0.7, 2.3], y in +-0.4."""
    t = np.arange(steps) * 0.02
    x = 1.5 + 0.8 * np.abs(((t * 0.9) % 2.0) - 1.0) * 2.0 - 0.8
    y = 0.4 * np.sin(t * 1.3)
    return np.stack([x, y], axis=1)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--policy", default="baseline", help="policy parameter of the node")
    parser.add_argument("--steps", type=int, default=500)
    parser.add_argument("--arm", default="left", choices=interfaces.ARMS)
    parser.add_argument("--domain", type=int, default=140, help="ROS_DOMAIN_ID to use")
    parser.add_argument("--timeout", type=float, default=2.0, help="s to wait for each target")
    args = parser.parse_args()

    os.environ["ROS_DOMAIN_ID"] = str(args.domain)
    import rclpy
    from airhockey_description.limits import JOINT_NAMES, Q0
    from geometry_msgs.msg import PointStamped
    from sensor_msgs.msg import JointState

    from airhockey_msgs.msg import MalletTarget, PuckState

    exe = find_executable("airhockey_policy", "policy_node")
    log = Path(tempfile.mkdtemp(prefix="bench_policy_node_")) / "policy_node.log"
    argv = [str(exe), "--ros-args", "-r", f"__ns:=/{args.arm}", "-p", f"policy:={args.policy}"]
    child = processes.start("policy_node", argv, log, processes.child_env())
    rclpy.init(domain_id=args.domain)
    node = rclpy.create_node("bench_policy_node")
    qos = interfaces.STATE_QOS
    pubs = {
        "joints": node.create_publisher(JointState, interfaces.joint_states(args.arm), qos),
        "puck": node.create_publisher(PuckState, interfaces.puck(args.arm), qos),
        "opponent": node.create_publisher(PointStamped, interfaces.opponent_mallet(args.arm), qos),
    }
    received: dict[tuple[int, int], float] = {}

    def on_target(msg: MalletTarget) -> None:
        received[(msg.header.stamp.sec, msg.header.stamp.nanosec)] = time.perf_counter()

    node.create_subscription(MalletTarget, interfaces.mallet_target(args.arm), on_target, qos)
    frame = interfaces.base_frame(args.arm)
    latencies, lost = [], 0
    try:
        deadline = time.monotonic() + 60.0
        while not (
            all(p.get_subscription_count() > 0 for p in pubs.values())
            and node.count_publishers(interfaces.mallet_target(args.arm)) > 0
        ):
            if not child.alive() or time.monotonic() > deadline:
                raise SystemExit(f"policy_node did not come up; log:\n{child.log_tail()}")
            rclpy.spin_once(node, timeout_sec=0.05)
        for step, (x, y) in enumerate(_puck_track(args.steps), start=1):
            ns = step * 20_000_000
            key = (ns // 1_000_000_000, ns % 1_000_000_000)
            puck = PuckState(tracked=True)
            opponent = PointStamped()
            joints = JointState(name=list(JOINT_NAMES), position=Q0.tolist(), velocity=[0.0] * 7)
            for msg in (puck, opponent, joints):
                msg.header.stamp.sec, msg.header.stamp.nanosec = key
                msg.header.frame_id = frame
            puck.position.x, puck.position.y, puck.position.z = float(x), float(y), 0.1
            opponent.point.x, opponent.point.z = 2.37, 0.1645
            pubs["puck"].publish(puck)
            pubs["opponent"].publish(opponent)
            sent = time.perf_counter()
            pubs["joints"].publish(joints)
            wait_until = time.monotonic() + args.timeout
            while key not in received and time.monotonic() < wait_until:
                rclpy.spin_once(node, timeout_sec=0.01)
            if key in received:
                latencies.append(received[key] - sent)
            else:
                lost += 1
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        processes.stop_all([child])
    ms = np.array(latencies) * 1e3
    result = {
        "policy": args.policy,
        "steps": args.steps,
        "answered": int(ms.size),
        "lost": lost,
        "latency_ms": {
            "mean": float(ms.mean()) if ms.size else None,
            "p50": float(np.percentile(ms, 50)) if ms.size else None,
            "p99": float(np.percentile(ms, 99)) if ms.size else None,
            "max": float(ms.max()) if ms.size else None,
        },
        "cpus": os.cpu_count(),
    }
    if ms.size:
        print(
            f"policy_node ({args.policy}) round trip over {ms.size} steps: mean {ms.mean():.2f} "
            f"ms, p50 {np.percentile(ms, 50):.2f} ms, p99 {np.percentile(ms, 99):.2f} ms, "
            f"max {ms.max():.2f} ms; lost {lost}"
        )
    print(f"node log: {log}")
    print(json.dumps(result))


if __name__ == "__main__":
    main()

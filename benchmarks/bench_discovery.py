"""Discovery latency: seconds from starting a node process to its first message at a probe.

Each case runs in a fresh process (the Fast DDS profile is read once per process): `profile` uses
ros2_ws/fastdds_profile.xml (what env.sh sets), `default` runs without any profile file. In each
case `--nodes` test nodes are started one after another while the probe is already up, the way
the launcher and the test harness start nodes after their peers.

    make bench BENCH=discovery [ARGS="--nodes 5"]

Last stdout line: one JSON object.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
PROFILE = REPO / "ros2_ws" / "fastdds_profile.xml"


def one_case(nodes: int) -> list[float]:
    """Runs inside the case process: start `nodes` nodes in turn, time their first message."""
    sys.path.insert(0, str(REPO / "tests"))
    import ros_harness
    from std_msgs.msg import String

    from airhockey_bringup import processes

    lease = ros_harness.claim_domain()
    os.environ["ROS_DOMAIN_ID"] = str(lease.domain_id)
    probe = ros_harness.RosProbe(lease.domain_id)
    latencies = []
    with tempfile.TemporaryDirectory() as logs:
        for i in range(nodes):
            collector = probe.subscribe(f"/bench_{i}", String)
            start = time.monotonic()
            argv = [sys.executable, str(ros_harness.NODES / "dummy_node.py")]
            argv += ["--ros-args", "-p", f"topic:=/bench_{i}"]
            child = processes.start(f"n{i}", argv, Path(logs) / f"n{i}.log")
            collector.wait(1, timeout=30)
            latencies.append(time.monotonic() - start)
            processes.stop_all([child])
    probe.close()
    lease.release()
    return latencies


def run_case(name: str, nodes: int) -> list[float]:
    env = dict(os.environ)
    if name == "profile":
        env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(PROFILE)
    else:
        env.pop("FASTRTPS_DEFAULT_PROFILES_FILE", None)
    out = subprocess.run(
        [sys.executable, __file__, "--case", str(nodes)],
        env=env,
        capture_output=True,
        text=True,
        check=True,
        timeout=600,
    )
    return json.loads(out.stdout.splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--nodes", type=int, default=5, help="nodes started per case")
    parser.add_argument("--case", type=int, default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.case is not None:
        print(json.dumps(one_case(args.case)))
        return
    result = {"nodes_per_case": args.nodes, "cpus": os.cpu_count()}
    for name in ("default", "profile"):
        latencies = run_case(name, args.nodes)
        print(f"{name:8s}: " + " ".join(f"{x:.2f}" for x in latencies) + " s")
        result[f"{name}_mean_s"] = round(statistics.mean(latencies), 3)
        result[f"{name}_max_s"] = round(max(latencies), 3)
    print(json.dumps(result))


if __name__ == "__main__":
    main()

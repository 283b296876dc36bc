"""Lockstep match speed of the sim bridge over ROS 2, in control steps (20 ms) per wall second.

Starts the sim_bridge (lockstep, ``--steps`` long, exits at the end of the match) and two
trivial controllers (tests/nodes/bridge_commander.py in ``echo`` mode: each answers a joint state
with its positions and zero velocity) in their own ROS domain, and reads the bridge's match
report: wall time from the first to the last step and the part of it spent in MatchEnv.step.
For comparison it first runs the same echo match through the Python API in-process.

    python benchmarks/bench_bridge.py --steps 2000
    python benchmarks/bench_bridge.py --steps 500 --realtime 1.0   # pacing accuracy instead

Last stdout line: one JSON object.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from airhockey_bringup.resolve import find_executable
from airhockey_description.frames import Side
from airhockey_description.types import ArmCommand
from airhockey_sim_bridge.sim.match import MatchConfig, MatchEnv

from airhockey_bringup import processes

TESTS = Path(__file__).resolve().parent.parent / "tests"
COMMANDER = TESTS / "nodes" / "bridge_commander.py"


def in_process(steps: int) -> float:
    """Steps/s of the same echo match through the Python API (no ROS)."""
    env = MatchEnv(MatchConfig(steps=steps), seed=0)
    obs = env.reset()
    zero = np.zeros(7)
    start = time.perf_counter()
    for _ in range(steps):
        commands = {s: ArmCommand(obs[s].joint_positions, zero) for s in Side}
        obs = env.step(commands).observations
    return steps / (time.perf_counter() - start)


def over_ros(steps: int, domain: int, timeout: float, record: bool, rtf: float | None) -> dict:
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    folder = Path(tempfile.mkdtemp(prefix="bench_bridge_"))
    report_path = folder / "report.json"
    mode = ["mode:=lockstep"] if rtf is None else ["mode:=realtime", f"real_time_factor:={rtf}"]
    params = [
        *mode,
        f"match_steps:={steps}",
        "exit_on_match_end:=true",
        "lockstep_timeout:=5.0",
        f"report_path:={report_path}",
    ]
    if record:
        params.append(f"record_mcap:={folder / 'bench.mcap'}")
    argv = [str(find_executable("airhockey_sim_bridge", "sim_bridge")), "--ros-args"]
    for p in params:
        argv += ["-p", p]
    env = processes.child_env()
    children = [processes.start("sim_bridge", argv, folder / "sim_bridge.log", env)]
    for arm in ("left", "right"):
        cmd = [sys.executable, str(COMMANDER), arm, "echo"]
        children.append(processes.start(arm, cmd, folder / f"commander_{arm}.log", env))
    try:
        code = children[0].popen.wait(timeout=timeout)
    finally:
        processes.stop_all(children[::-1], processes.StopPolicy())
    if code != 0 or not report_path.exists():
        raise SystemExit(f"sim_bridge ended with code {code}; logs in {folder}")
    return json.loads(report_path.read_text())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument(
        "--domain", type=int, help="ROS_DOMAIN_ID (default: a free one, locked as the tests do)"
    )
    parser.add_argument("--timeout", type=float, default=600.0, help="s to wait for the match")
    parser.add_argument("--record", action="store_true", help="also record an MCAP file")
    parser.add_argument(
        "--realtime", type=float, metavar="RTF", help="realtime mode at this factor instead"
    )
    args = parser.parse_args()

    python_rate = in_process(min(args.steps, 1000))
    print(f"Python API, echo commands:        {python_rate:8.1f} steps/s")
    lease = None
    if args.domain is None:  # a domain no test or other benchmark uses meanwhile
        sys.path.insert(0, str(TESTS))
        from ros_harness import claim_domain

        lease = claim_domain()
    try:
        domain = args.domain if lease is None else lease.domain_id
        report = over_ros(args.steps, domain, args.timeout, args.record, args.realtime)
    finally:
        if lease is not None:
            lease.release()
    bridge = report["bridge"]
    steps, wall, physics = report["steps"], bridge["wall_time_s"], bridge["physics_time_s"]
    late = sum(a["late_commands"] for a in bridge["arms"].values())
    stale = sum(a["stale_commands"] for a in bridge["arms"].values())
    held = sum(a["held_commands"] for a in report["arms"].values())  # steps an arm held
    response = {arm: a["response_time"]["mean_s"] * 1e3 for arm, a in bridge["arms"].items()}
    rate = steps / wall
    mode = "lockstep" if args.realtime is None else f"realtime x{args.realtime:g}"
    print(f"over ROS, {mode}, 2 echo nodes: {rate:8.1f} steps/s ({rate * 0.02:.2f}x real time)")
    if args.realtime is not None:
        print(f"  pacing re-syncs: {bridge['pacing_resyncs']}")
    print(f"  per step: {wall / steps * 1e3:.3f} ms wall, {physics / steps * 1e3:.3f} ms physics")
    print(f"  mean command response (ms): {response}")
    print(f"  late commands {late}, stale {stale}; held arm-steps {held}")
    print(
        json.dumps(
            {
                "bench": "bridge",
                "steps": steps,
                "mode": mode,
                "record_mcap": args.record,
                "real_time_factor_achieved": round(rate * 0.02, 4),
                "pacing_resyncs": bridge["pacing_resyncs"],
                "python_api_steps_per_s": round(python_rate, 1),
                "ros_steps_per_s": round(rate, 1),
                "wall_ms_per_step": round(wall / steps * 1e3, 4),
                "physics_ms_per_step": round(physics / steps * 1e3, 4),
                "mean_response_ms": {k: round(v, 4) for k, v in response.items()},
                "late_commands": late,
                "stale_commands": stale,
                "held_steps": held,
                "load_average_1min": round(os.getloadavg()[0], 2),
            }
        )
    )


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""The main job (`make run`): for now a smoke run of the launcher; the full match comes later.

Today it starts the `sim-only` profile (the sim bridge) if the `sim_bridge` node is installed and
its code exists, otherwise a stand-in test node, lets it run for --steps control cycles of 20 ms
of wall time, stops it through the launcher's normal shutdown and prints what ran. It does NOT
play a match yet (no IK or policy nodes run): --opponent is accepted and reported as not used;
--seed and --record go to the sim bridge (its `seed` and `record_mcap` parameters).
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib.metadata
import importlib.util
import json
import os
import sys
from pathlib import Path

from airhockey_bringup.domains import claim_domain
from airhockey_bringup.launcher import Launcher, LaunchOptions, default_log_root
from airhockey_bringup.profiles import NodeSpec, Profile, default_config_dir, load_profile
from airhockey_bringup.resolve import ResolveError, find_executable

CYCLE_S = 0.02
REPO = Path(__file__).resolve().parent.parent
STAND_IN = REPO / "tests" / "nodes" / "dummy_node.py"


def node_available(package: str, executable: str) -> bool:
    """True if `executable` is installed for `package` and the module it runs exists."""
    try:
        find_executable(package, executable)
    except ResolveError:
        return False
    for ep in importlib.metadata.entry_points(group="console_scripts", name=executable):
        if ep.dist is not None and ep.dist.name.replace("-", "_") == package:
            try:
                return importlib.util.find_spec(ep.module) is not None
            except ModuleNotFoundError:
                return False
    return False


def smoke_profile(seed: int, record: Path | None) -> tuple[Profile, str]:
    """The sim-only profile with the run's bridge parameters, or the stand-in profile."""
    if node_available("airhockey_sim_bridge", "sim_bridge"):
        profile = load_profile("sim-only", default_config_dir())
        # No controllers run in this profile, so the bridge paces itself (realtime mode).
        params = {"seed": seed, "mode": "realtime"}
        if record is not None:
            params["record_mcap"] = str(record.resolve())
        nodes = tuple(dataclasses.replace(n, params={**n.params, **params}) for n in profile.nodes)
        return Profile(profile.name, profile.description, nodes, profile.path), "sim-only"
    stand_in = NodeSpec(
        name="sim_stand_in",
        command=(sys.executable, str(STAND_IN)),
        params={"topic": "/smoke", "text": "stand-in for the sim bridge"},
        ready_topic="/smoke",
    )
    profile = Profile(
        "smoke", "stand-in test node (sim_bridge not available yet)", (stand_in,), STAND_IN
    )
    return profile, "smoke (stand-in: the sim_bridge node is not available yet)"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="airhockey_match",
        description=(
            "Run the main job. For now: a smoke run of the launcher (sim-only profile, or a "
            "stand-in node until the sim bridge exists). The full match arrives later."
        ),
    )
    parser.add_argument("--steps", type=int, default=250, help="20 ms cycles to run (default 250)")
    parser.add_argument(
        "--opponent", default="baseline", help="opponent of the agent (not used yet)"
    )
    parser.add_argument(
        "--realtime",
        action="store_true",
        help="pace the sim at wall-clock speed (the smoke run always does: no controllers run)",
    )
    parser.add_argument(
        "--record", type=Path, default=None, help="MCAP file the sim bridge records to"
    )
    parser.add_argument("--seed", type=int, default=0, help="seed passed to the sim bridge")
    parser.add_argument("--log-dir", type=Path, default=None, help="parent of the run folder")
    args = parser.parse_args(argv)
    if args.steps <= 0:
        parser.error(f"--steps must be positive, got {args.steps}")

    if "ROS_DOMAIN_ID" not in os.environ:  # a free domain of our own: parallel runs stay apart
        lease = claim_domain()  # held until this process exits
        os.environ["ROS_DOMAIN_ID"] = str(lease.domain_id)
        print(f"[match] ROS_DOMAIN_ID={lease.domain_id} (export it to watch the topics)")
    profile, what = smoke_profile(args.seed, args.record)
    duration = args.steps * CYCLE_S
    print(f"[match] smoke run: profile {what}, {args.steps} cycles = {duration:g} s wall time")
    options = LaunchOptions(
        profile=profile.name,
        log_root=args.log_dir or default_log_root(),
        duration=duration,
    )
    launcher = Launcher(profile, options)
    try:
        status = launcher.run()
    except ResolveError as exc:
        print(f"airhockey_match: error: {exc}", file=sys.stderr)
        return 2
    if launcher.run_dir is not None:
        summary = json.loads((launcher.run_dir / "run.json").read_text())
        for node in summary["nodes"]:
            print(f"[match] ran {node['label']}: exit {node['returncode']} ({node['ended_by']})")
        print(f"[match] logs: {launcher.run_dir}")
    if args.record is not None and args.record.exists():
        print(f"[match] recording: {args.record} ({args.record.stat().st_size} bytes)")
    unused = [f"--opponent {args.opponent}"]
    if args.record is not None and not args.record.exists():
        unused.append(f"--record {args.record} (no recording was written)")
    print(
        "[match] NOTE: this was a smoke run of the launcher only; no match was played "
        f"({', '.join(unused)} not used yet). The full match arrives later."
    )
    return status


if __name__ == "__main__":
    sys.exit(main())

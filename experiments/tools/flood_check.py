"""Does a 1 kHz flood of mallet targets cost an arm that answered every observation points?

  python experiments/tools/flood_check.py --runs 3 --seconds 40
  python experiments/tools/flood_check.py --runs 1 --seconds 30 --flood left right --rate 2000
  python experiments/tools/flood_check.py --publish-only --flood left   # into a running stack

Each run plays one match of the real stack in realtime mode, started as
`make run ARGS=--realtime` starts it (scripts/airhockey_match.py's `match` profile through the
launcher, the bridge released by that script's observer once every node is up): the sim
bridge, per arm the IK node and the policy node (--left, --opponent). A flooded run adds a
separate process that, from the release to the end of the match, publishes valid targets on
/<arm>/mallet_target of each --flood arm at --rate Hz (the arm's base frame, a point sweeping
sideways in front of its goal). Each seed plays a run without the flood first (the baseline)
unless --no-baseline. The observer does not listen to targets once the match runs: the flood
loads the stack, not this process.

Per run and arm it reports, from the bridge's match report: computation-time violations (steps
with a response over 20 ms), the penalty points, the part of them that is computation time,
the late, missing and unmatched commands and the bridge's response times; and from the send
times of the arm's joint states (the bridge's) and joint commands (its IK node's), as their
writers dated them (`source_timestamp`), independent of any receiver's scheduling: the
observations its IK left unanswered, the answers sent over 20 ms after their observation, and
`answered_in_time` (every observation answered within 20 ms). `max_observation_gap_ms` is the
longest gap between two observations the bridge sent (20 ms while it keeps pace; a stalled
bridge shows as a long gap). `charged_although_answered_in_time` lists the arms charged
computation-time points that answered every observation in time: the bridge's fault, and what
must stay empty. The last stdout line is one JSON object with every run and, per condition
(baseline, flood) and arm, the figures of all runs side by side.

Exit status: 0 when every match was played to its end, 1 otherwise, 2 for bad input.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.util
import itertools
import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from types import ModuleType
from typing import Any

REPO = Path(__file__).resolve().parents[2]
MATCH_SCRIPT = REPO / "scripts" / "airhockey_match.py"
ARMS = ("left", "right")
DEFAULT_SECONDS = 40.0
STEPS_PER_S = 50  # control steps of 20 ms
BUDGET_S = 0.02  # a response over this is a computation-time violation
STEP_NS = 20_000_000
RESYNC_S = 0.05  # the flood's schedule restarts after falling this far behind (no bursts)
FLOOD_X = 0.71  # m, robot frame: in front of the arm's own goal
FLOOD_SWEEP_Y = 0.1  # m, amplitude of the sideways sweep
FLOOD_SWEEP_PERIOD = 4.0  # s
EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2


def load_match_script() -> ModuleType:
    """scripts/airhockey_match.py as a module: its profile, observer and watchdog are reused."""
    spec = importlib.util.spec_from_file_location("airhockey_match", MATCH_SCRIPT)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["airhockey_match"] = module  # dataclasses look their module up by name
    spec.loader.exec_module(module)
    return module


# -- figures (no ROS) ----------------------------------------------------------------------------
def computation_time_points(arm_report: dict[str, Any]) -> float:
    """The part of an arm's penalty points charged for computation time: the total less the
    fixed points of the episodes penalised for each state constraint."""
    from airhockey_sim_bridge.sim.monitor import POINTS

    state = sum(
        points * arm_report["penalised_episodes"][violation.value]
        for violation, points in POINTS.items()
    )
    return round(arm_report["penalty_points"] - state, 6)


def answer_figures(
    observed: dict[int, float], answered: dict[int, float], steps: int
) -> dict[str, Any]:
    """From the send times (s) per stamp (ns) of one arm's joint states (the bridge's) and joint
    commands (its IK node's): the observations a step answered (not the first, sent while the
    bridge waits to be released, nor the final one, sent after the match ends), those without
    an answer, the answers sent over 20 ms after their observation, the slowest answer, and the
    longest gap between two observations sent."""
    last = (steps - 1) * STEP_NS
    due = sorted(s for s in observed if 0 < s <= last)  # 0: sent at start, before the release
    waits = [answered[s] - observed[s] for s in due if s in answered]
    gaps = [observed[b] - observed[a] for a, b in itertools.pairwise(due)]
    return {
        "observations": len(due),
        "unanswered": len(due) - len(waits),
        "answers_over_20ms": sum(w > BUDGET_S for w in waits),
        "answered_in_time": bool(due) and len(waits) == len(due) and max(waits) <= BUDGET_S,
        "max_answer_ms": round(1e3 * max(waits, default=0.0), 1),
        "max_observation_gap_ms": round(1e3 * max(gaps, default=0.0), 1),
    }


def arm_figures(report: dict[str, Any], arm: str) -> dict[str, Any]:
    """An arm's figures from the bridge's match report."""
    scored = report["arms"][arm]
    counters = report["bridge"]["arms"][arm]
    response = counters["response_time"]
    return {
        "computation_time_violations": scored["violations"]["computation_time"],
        "penalty_points": scored["penalty_points"],
        "computation_time_points": computation_time_points(scored),
        "late_commands": counters["late_commands"],
        "missing_commands": counters["missing_commands"],
        "unmatched_commands": counters["unmatched_commands"],
        "rejected_commands": counters["rejected_commands"],
        "held_commands": scored["held_commands"],
        "responses": response["count"],
        "response_mean_ms": round(1e3 * response["mean_s"], 2),
        "response_max_ms": round(1e3 * response["max_s"], 1),
    }


POINTS_KEY = "computation_time_points"
SUMMARY_KEYS = (
    "computation_time_violations",
    "computation_time_points",
    "penalty_points",
    "late_commands",
    "missing_commands",
    "unmatched_commands",
    "unanswered",
    "answers_over_20ms",
    "answered_in_time",
    "response_max_ms",
    "max_observation_gap_ms",
)


def summarize(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """Per condition and arm, each figure of the played runs as a list (run order); and the
    arms charged computation-time points although they answered every observation in time."""
    out: dict[str, Any] = {}
    for condition in ("baseline", "flood"):
        played = [r for r in runs if r["condition"] == condition and r.get("match_over")]
        if not played:
            continue
        out[condition] = {
            "runs": len(played),
            "steps_per_s": [r["steps_per_s"] for r in played],
            "pacing_resyncs": [r["pacing_resyncs"] for r in played],
            "flood_hz": [r["flood"]["achieved_hz"] if r["flood"] else None for r in played],
            **{arm: {k: [r["arms"][arm][k] for r in played] for k in SUMMARY_KEYS} for arm in ARMS},
        }
    out["charged_although_answered_in_time"] = [
        {"condition": r["condition"], "seed": r["seed"], "arm": arm, "points": a[POINTS_KEY]}
        for r in runs
        if r.get("match_over")
        for arm, a in r["arms"].items()
        if a["answered_in_time"] and a[POINTS_KEY] > 0
    ]
    return out


def sweep_target(t: float) -> tuple[float, float]:
    """The flood's target (robot frame, m) at t s: a slow sideways sweep in front of the goal,
    inside the workspace, so every target is valid and the IK has work to do."""
    return FLOOD_X, FLOOD_SWEEP_Y * math.sin(2.0 * math.pi * t / FLOOD_SWEEP_PERIOD)


# -- the flood (its own process) -----------------------------------------------------------------
def publish_flood(arms: list[str], rate: float, seconds: float | None) -> dict[str, Any]:
    """Publish targets on each arm's target topic at `rate` Hz until `seconds` are over or
    SIGINT/SIGTERM; the schedule is absolute and restarts after a stall instead of bursting."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from airhockey_bringup import interfaces as ifc
    from airhockey_msgs.msg import MalletTarget

    stop: list[int] = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda number, _frame: stop.append(number))
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("_airhockey_target_flood", start_parameter_services=False)
    pubs = {
        arm: node.create_publisher(MalletTarget, ifc.mallet_target(arm), ifc.STATE_QOS)
        for arm in arms
    }
    msgs = {arm: MalletTarget() for arm in arms}
    for arm, msg in msgs.items():
        msg.header.frame_id = ifc.base_frame(arm)
        msg.strategy = MalletTarget.STRATEGY_BASELINE
    period, sent, resyncs, worst_gap = 1.0 / rate, 0, 0, 0.0
    start = last = due = time.monotonic()
    try:
        while not stop and (seconds is None or time.monotonic() - start < seconds):
            now = time.monotonic()
            if due > now:
                time.sleep(due - now)
                now = time.monotonic()
            elif now - due > RESYNC_S:
                resyncs, due = resyncs + 1, now
            x, y = sweep_target(now - start)
            stamp = node.get_clock().now().to_msg()
            for arm, pub in pubs.items():
                msg = msgs[arm]
                msg.header.stamp = stamp
                msg.position.x, msg.position.y = x, y
                pub.publish(msg)
            sent += 1
            worst_gap, last = max(worst_gap, now - last), now
            due += period
    finally:
        elapsed = time.monotonic() - start
        node.destroy_node()
        rclpy.try_shutdown()
    return {
        "arms": arms,
        "rate_hz": rate,
        "seconds": round(elapsed, 2),
        "sent_per_arm": sent,
        "achieved_hz": round(sent / elapsed, 1) if elapsed > 0 else 0.0,
        "max_gap_ms": round(1e3 * worst_gap, 1),
        "resyncs": resyncs,
    }


def start_flood(arms: list[str], rate: float) -> subprocess.Popen:
    """The flood as a child process of its own (its own interpreter and DDS participant)."""
    argv = [sys.executable, str(Path(__file__).resolve()), "--publish-only", "--rate", str(rate)]
    return subprocess.Popen([*argv, "--flood", *arms], stdout=subprocess.PIPE, text=True)


def stop_flood(child: subprocess.Popen) -> dict[str, Any] | None:
    """SIGINT the flood and read its figures (its last stdout line)."""
    if child.poll() is None:
        child.send_signal(signal.SIGINT)
    try:
        out, _ = child.communicate(timeout=20)
    except subprocess.TimeoutExpired:
        child.kill()
        out, _ = child.communicate()
    lines = [line for line in out.splitlines() if line.startswith("{")]
    return json.loads(lines[-1]) if lines else None


# -- send times --------------------------------------------------------------------------------
class SendTimes:
    """Each arm's joint states and joint commands as their writers dated them (the message
    info's `source_timestamp`, system clock): the IK node's answer time per observation, free
    of this process's and the bridge's scheduling. A node no executor spins, drained by a
    thread of its own every DRAIN_PERIOD s (as the bridge's mailbox, mailbox.py)."""

    DRAIN_PERIOD = 0.02
    DEPTH = 200

    def __init__(self, context: Any) -> None:
        import rclpy
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState

        from airhockey_bringup import interfaces as ifc
        from airhockey_msgs.msg import JointCommand

        self._node = rclpy.create_node(
            "_airhockey_flood_send_times", context=context, start_parameter_services=False
        )
        reliable, keep_last = ReliabilityPolicy.RELIABLE, HistoryPolicy.KEEP_LAST
        deep = QoSProfile(reliability=reliable, history=keep_last, depth=self.DEPTH)
        self.sent: dict[tuple[str, str], dict[int, float]] = {}
        self._subs = {}
        for arm in ARMS:
            for kind, msg_type, topic in (
                ("observation", JointState, ifc.joint_states(arm)),
                ("answer", JointCommand, ifc.joint_command(arm)),
            ):
                self.sent[arm, kind] = {}
                self._subs[arm, kind] = self._node.create_subscription(
                    msg_type, topic, _never_called, deep
                )
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="send-times", daemon=True)
        self._thread.start()

    def drain(self) -> None:
        for key, sub in self._subs.items():
            times = self.sent[key]
            with sub.handle:
                while (taken := sub.handle.take_message(sub.msg_type, sub.raw)) is not None:
                    msg, info = taken
                    stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
                    times.setdefault(stamp, int(info.get("source_timestamp") or 0) / 1e9)

    def _run(self) -> None:
        while not self._stop.wait(self.DRAIN_PERIOD):
            self.drain()

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5.0)
        self.drain()
        self._node.destroy_node()


def _never_called(msg: Any) -> None:
    """The subscriptions need a callback; no executor ever runs it."""


# -- one match -----------------------------------------------------------------------------------
def make_observer_class(match: ModuleType) -> type:
    class FloodObserver(match.Observer):
        """The match script's observer, deaf to targets once the match runs: it must not
        receive the flood itself (its load would be this process's, not the stack's)."""

        def _release(self, executor: Any) -> bool:
            released = super()._release(executor)
            for sub in list(self.node.subscriptions):
                if sub.topic_name.endswith("/mallet_target"):
                    self.node.destroy_subscription(sub)
            return released

    return FloodObserver


def play(
    match: ModuleType, args: argparse.Namespace, seed: int, flooded: list[str], domain: int
) -> dict[str, Any]:
    """One realtime match (flooded on the `flooded` arms, none: the baseline); its figures."""
    from airhockey_bringup.launcher import Launcher, LaunchOptions
    from airhockey_bringup.profiles import default_config_dir

    steps = round(args.seconds * STEPS_PER_S)
    scratch = Path(tempfile.mkdtemp(prefix="airhockey_flood_"))
    opts = match.MatchOptions(
        steps=steps,
        left=args.left,
        opponent=args.opponent,
        seed=seed,
        realtime=True,
        report_path=scratch / "report.json",
        ik_mode=args.ik_mode,
    )
    profile = match.match_profile(opts, default_config_dir())
    launch = LaunchOptions(
        profile=profile.name,
        log_root=args.log_dir or REPO / "runs",
        ready_timeout=match.READY_TIMEOUT,
    )
    launcher = Launcher(profile, launch)
    observer = make_observer_class(match)(domain, keep_states=False)
    send_times = SendTimes(observer.context)
    child: list[subprocess.Popen] = []

    def flood_at_release() -> None:
        while observer.released_at is None and observer.report is None:
            time.sleep(0.05)
        if observer.released_at is not None and flooded:
            child.append(start_flood(flooded, args.rate))

    observer.start()
    threading.Thread(target=match._watch, args=(observer, steps), daemon=True).start()
    starter = threading.Thread(target=flood_at_release, daemon=True)
    starter.start()
    started = time.monotonic()
    flood = None
    try:
        status = launcher.run()
    finally:
        send_times.close()
        observer.close()
        starter.join(timeout=5.0)
        if child:
            flood = stop_flood(child[0])
    report = observer.report
    if report is None and opts.report_path.exists():
        report = json.loads(opts.report_path.read_text())
    run: dict[str, Any] = {
        "condition": "flood" if flooded else "baseline",
        "seed": seed,
        "flooded": flooded,
        "launcher_status": status,
        "wall_s": round(time.monotonic() - started, 1),
        "logs": str(launcher.run_dir) if launcher.run_dir else None,
        "flood": flood,
        "match_over": bool(report and report.get("match_over")),
    }
    if observer.error:
        run["error"] = observer.error
    if args.save_times is not None:
        args.save_times.mkdir(parents=True, exist_ok=True)
        path = args.save_times / f"{run['condition']}-seed{seed}.json"
        times = {
            f"{arm}.{kind}": {str(k): v for k, v in t.items()}
            for (arm, kind), t in send_times.sent.items()
        }
        path.write_text(json.dumps(times))
        run["send_times"] = str(path)
    if report is None:
        return run
    bridge = report["bridge"]
    run.update(
        steps=report["steps"],
        steps_per_s=round(bridge["steps_per_wall_s"], 1),
        pacing_resyncs=bridge["pacing_resyncs"],
        arms={
            arm: {
                **arm_figures(report, arm),
                **answer_figures(
                    send_times.sent[arm, "observation"],
                    send_times.sent[arm, "answer"],
                    report["steps"],
                ),
            }
            for arm in ARMS
        },
    )
    return run


def say(text: str) -> None:
    with contextlib.suppress(OSError):
        print(f"[flood] {text}", flush=True)


def run_line(run: dict[str, Any]) -> str:
    if "arms" not in run:
        return f"{run['condition']} seed {run['seed']}: no match report ({run.get('error')})"
    parts = [f"{run['condition']} seed {run['seed']}: {run['steps_per_s']} steps/s"]
    if run["flood"]:
        parts.append(f"flood {run['flood']['achieved_hz']} Hz on {'+'.join(run['flooded'])}")
    for arm in ARMS:
        a = run["arms"][arm]
        parts.append(
            f"{arm} {a['computation_time_violations']} comp-time violations "
            f"({a['computation_time_points']:g} of {a['penalty_points']:g} points), "
            f"late {a['late_commands']}, unmatched {a['unmatched_commands']}, "
            f"unanswered {a['unanswered']}, answers > 20 ms {a['answers_over_20ms']}, "
            f"obs gap max {a['max_observation_gap_ms']} ms"
        )
    return "; ".join(parts)


# -- command line --------------------------------------------------------------------------------
def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="flood_check.py",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--runs", type=int, default=3, help="seeds (flood and baseline each): 3")
    parser.add_argument(
        "--seconds", type=float, help="match length, s (40); with --publish-only: flood length"
    )
    parser.add_argument(
        "--flood", nargs="+", choices=ARMS, default=["left"], help="arms flooded (left)"
    )
    parser.add_argument("--rate", type=float, default=1000.0, help="targets per s and arm (1000)")
    parser.add_argument("--left", default="baseline", metavar="POLICY", help="left policy")
    parser.add_argument("--opponent", default="baseline", metavar="POLICY", help="right policy")
    parser.add_argument("--seed", type=int, default=0, help="run i plays seed + i (0)")
    parser.add_argument(
        "--ik-mode", choices=("paper", "posture"), default="paper", help="IK step of both arms"
    )
    parser.add_argument("--no-baseline", action="store_true", help="flooded runs only")
    parser.add_argument("--log-dir", type=Path, help="parent of the run folders (runs/)")
    parser.add_argument(
        "--save-times",
        type=Path,
        metavar="DIR",
        help="write each run's send times per stamp (s, system clock) to DIR/<run>.json",
    )
    parser.add_argument(
        "--publish-only",
        action="store_true",
        help="only flood, into whatever stack runs in this ROS domain, until Ctrl-C or "
        "--seconds; prints the flood's figures",
    )
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not (args.rate > 0 and math.isfinite(args.rate)):
        parser.error(f"--rate must be positive, got {args.rate}")
    if args.seconds is not None and not args.seconds * STEPS_PER_S >= 1:
        parser.error(f"--seconds must be at least 0.02, got {args.seconds}")
    if args.publish_only:
        print(json.dumps(publish_flood(args.flood, args.rate, args.seconds)), flush=True)
        return EXIT_OK
    if args.seconds is None:
        args.seconds = DEFAULT_SECONDS
    if args.runs < 1:
        parser.error(f"--runs must be at least 1, got {args.runs}")
    match = load_match_script()
    for spec in (args.left, args.opponent):
        try:
            match.check_policy(spec)
        except (ValueError, FileNotFoundError) as exc:
            print(f"flood_check.py: error: {spec}: {exc}", file=sys.stderr)
            return EXIT_BAD_INPUT
    from airhockey_bringup.domains import claim_domain, try_claim

    lease = None
    if "ROS_DOMAIN_ID" in os.environ:
        lease = try_claim(int(os.environ["ROS_DOMAIN_ID"]))  # keeps lease-taking runs away
    else:
        lease = claim_domain()  # held until this process exits
        os.environ["ROS_DOMAIN_ID"] = str(lease.domain_id)
    domain = int(os.environ["ROS_DOMAIN_ID"])
    say(f"ROS_DOMAIN_ID={domain}; {args.runs} seed(s) of {args.seconds:g} s, realtime")
    runs = []
    for i in range(args.runs):
        conditions = ([] if args.no_baseline else [[]]) + [list(args.flood)]
        for flooded in conditions:
            run = play(match, args, args.seed + i, flooded, domain)
            say(run_line(run))
            runs.append(run)
    result = {
        "command": "flood_check.py " + " ".join(argv if argv is not None else sys.argv[1:]),
        "seconds": args.seconds,
        "rate_hz": args.rate,
        "left": args.left,
        "opponent": args.opponent,
        "summary": summarize(runs),
        "runs": runs,
    }
    print(json.dumps(result), flush=True)
    if lease is not None:
        lease.release()
    return EXIT_OK if all(r["match_over"] for r in runs) else EXIT_FAILED


if __name__ == "__main__":
    sys.exit(main())

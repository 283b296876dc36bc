#!/usr/bin/env python3
"""The main job (`make run`): one full match over ROS 2, started through the launcher.

Nodes (the `match` profile with this run's parameters): the sim bridge (lockstep by default:
every step waits for both arms' commands, so the match is reproducible and runs as fast as the
nodes allow; --realtime paces it on the wall clock instead), per arm the IK node and the policy
node: left = --left (default: the trained ensemble), right = --opponent (default: the scripted
baseline). The bridge starts paused and is released once every node is up, so no node misses
the start. While the match runs, an observer node in this process measures the end-to-end
latency (wall time from the bridge publishing an observation to the joint command stamped with
it arriving), collects the states for --video, and at the end prints the score, goals, faults,
penalty points, inference time (from the policy nodes' timing reports) and latencies, then one
JSON object as the last stdout line.

Exit status: 0 after a played match; 1 when a node died or the match did not finish; 2 for bad
input (e.g. a policy that does not exist).
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import math
import os
import re
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from airhockey_bringup.domains import claim_domain
from airhockey_bringup.launcher import Launcher, LaunchOptions, default_log_root
from airhockey_bringup.profiles import Profile, ProfileError, default_config_dir, load_profile
from airhockey_bringup.resolve import ResolveError
from airhockey_ik.ik import IK_MODES
from airhockey_policy.agent.registry import match_ik_mode

CONTROL_DT = 0.02  # s per control step (docs/control.md#timing)
READY_TIMEOUT = 120.0  # s for all nodes to come up (a DreamerV3 policy loads torch first)
STALL_TIMEOUT = 60.0  # s without a step before the run is given up
PROGRESS_EVERY = 10.0  # s between progress lines while the match plays
LEARNED = ("balanced", "aggressive", "defensive")
EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2
_INFERENCE = re.compile(
    r"inference over (\d+) steps: mean ([\d.]+) ms, p50 ([\d.]+) ms, p99 ([\d.]+) ms, "
    r"max ([\d.]+) ms; dropped (\d+)"
)


# -- policies ------------------------------------------------------------------------------------
def missing_checkpoints(spec: str) -> str | None:
    """Why a named learned policy cannot run (its shipped checkpoint is absent), else None."""
    from airhockey_policy.agent.registry import shipped_checkpoint

    names = LEARNED if spec == "ensemble" else (spec,) if spec in LEARNED else ()
    for name in names:
        try:
            shipped_checkpoint(name)
        except FileNotFoundError as exc:
            return str(exc)
    return None


def check_policy(spec: str) -> None:
    """Fail fast (ValueError / FileNotFoundError) on a policy the node could not load."""
    from airhockey_policy.agent.registry import make_policy

    make_policy(spec)


# -- profile -------------------------------------------------------------------------------------
@dataclass(frozen=True)
class MatchOptions:
    steps: int = 3000
    left: str = "ensemble"
    opponent: str = "baseline"
    seed: int = 0
    realtime: bool = False
    rtf: float = 1.0
    record: Path | None = None
    report_path: Path | None = None
    ik_mode: str | None = None  # None: the mode the policies learned with (as evaluate.py)


def bridge_params(opts: MatchOptions) -> dict[str, Any]:
    params: dict[str, Any] = {
        "seed": opts.seed,
        "mode": "realtime" if opts.realtime else "lockstep",
        "real_time_factor": opts.rtf,
        "match_steps": opts.steps,
        "start_paused": True,  # released by the observer once every node is up
        # Longer than the IK nodes' lockstep_wait (0.5 s), so a slow policy step on a loaded
        # machine is waited for rather than held (which would make the match irreproducible).
        "lockstep_timeout": 2.0,
        "exit_on_match_end": True,
    }
    if opts.record is not None:
        params["record_mcap"] = str(opts.record.resolve())
    if opts.report_path is not None:
        params["report_path"] = str(opts.report_path.resolve())
    return params


def match_profile(opts: MatchOptions, config_dir: Path) -> Profile:
    """The `match` profile with this run's parameters; the bridge's exit ends the run."""
    base = load_profile("match", config_dir)
    policies = {"/left": opts.left, "/right": opts.opponent}
    nodes = []
    for node in base.nodes:
        extra: dict[str, Any] = {}
        changes: dict[str, Any] = {}
        if node.name == "sim_bridge":
            extra, changes["on_exit"] = bridge_params(opts), "shutdown"
        elif node.name == "ik_node":
            extra = {"lockstep": not opts.realtime, "ik_mode": opts.ik_mode or "paper"}
        elif node.name == "policy_node":
            extra = {
                "policy": policies[node.namespace],
                "match_steps": opts.steps,
                "seed": opts.seed,
            }
        nodes.append(dataclasses.replace(node, params={**node.params, **extra}, **changes))
    description = f"{opts.left} (left) vs {opts.opponent} (right), {opts.steps} steps"
    return Profile("match-run", description, tuple(nodes), base.path)


# -- statistics ----------------------------------------------------------------------------------
def percentiles_ms(seconds: list[float]) -> dict[str, float | int]:
    """count, p50, p99, mean and max in ms of a list of durations in seconds."""
    if not seconds:
        return {"count": 0}
    ms = 1e3 * np.asarray(seconds, dtype=float)
    return {
        "count": int(ms.size),
        "p50_ms": round(float(np.percentile(ms, 50)), 3),
        "p99_ms": round(float(np.percentile(ms, 99)), 3),
        "mean_ms": round(float(ms.mean()), 3),
        "max_ms": round(float(ms.max()), 3),
    }


def inference_stats(log_text: str) -> dict[str, float | int]:
    """Combine a policy node's periodic timing reports: weighted mean, worst p99 and max."""
    reports = [tuple(float(v) for v in m.groups()) for m in _INFERENCE.finditer(log_text)]
    count = int(sum(r[0] for r in reports))
    if count == 0:
        return {"count": 0}
    return {
        "count": count,
        "mean_ms": round(sum(r[0] * r[1] for r in reports) / count, 3),
        "worst_period_p99_ms": max(r[3] for r in reports),
        "max_ms": max(r[4] for r in reports),
        "dropped": int(sum(r[5] for r in reports)),
    }


def stamp_ns(stamp: Any) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


# -- observer ------------------------------------------------------------------------------------
@dataclass
class ArmTrace:
    """Wall arrival times per stamp (first arrival only) and the joint positions per stamp."""

    observed: dict[int, float] = field(default_factory=dict)
    targets: dict[int, float] = field(default_factory=dict)
    commands: dict[int, float] = field(default_factory=dict)
    joints: dict[int, np.ndarray] = field(default_factory=dict)

    def latencies(self, arrivals: dict[int, float], steps: int) -> list[float]:
        """Of the observations a step answered (not the final one, published after the end).

        An answer that reached this observer before its observation did counts as 0 s: the
        two travel on different topics, and the true latency is below what this node can see."""
        last = (steps - 1) * round(CONTROL_DT * 1e9)
        return [
            max(0.0, t - self.observed[s])
            for s, t in arrivals.items()
            if s in self.observed and s <= last
        ]


class Observer:
    """An rclpy node on its own thread: releases the paused bridge, watches the match."""

    ARMS = ("left", "right")

    def __init__(self, domain_id: int, keep_states: bool) -> None:
        import rclpy
        from rclpy.signals import SignalHandlerOptions

        self.context = rclpy.Context()
        rclpy.init(
            context=self.context,
            domain_id=domain_id,
            signal_handler_options=SignalHandlerOptions.NO,
        )
        self.node = rclpy.create_node("_airhockey_match_observer", context=self.context)
        self.keep_states = keep_states
        self.traces = {arm: ArmTrace() for arm in self.ARMS}
        self.pucks: dict[int, tuple[float, float, float]] = {}  # stamp -> left-frame x, y, yaw
        self.report: dict | None = None
        self.released_at: float | None = None
        self.last_step_at = time.monotonic()
        self.step = 0
        self.game: Any = None  # the newest GameState
        self.error: str | None = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="match-observer", daemon=True)

    def _subscribe(self) -> None:
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState

        from airhockey_bringup import interfaces as ifc
        from airhockey_msgs.msg import GameState, JointCommand, MalletTarget, MatchReport, PuckState

        # A deep queue: the observer is not part of the lockstep chain and must not lose samples.
        deep = QoSProfile(
            reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=200
        )
        node = self.node
        for arm in self.ARMS:
            trace = self.traces[arm]
            node.create_subscription(
                JointState, ifc.joint_states(arm), lambda m, t=trace: self._on_joints(t, m), deep
            )
            node.create_subscription(
                MalletTarget, ifc.mallet_target(arm), lambda m, t=trace: _first(t.targets, m), deep
            )
            node.create_subscription(
                JointCommand, ifc.joint_command(arm), lambda m, t=trace: _first(t.commands, m), deep
            )
        if self.keep_states:
            node.create_subscription(PuckState, ifc.puck("left"), self._on_puck, deep)
        node.create_subscription(GameState, ifc.GAME_STATE, self._on_game, deep)
        node.create_subscription(MatchReport, ifc.MATCH_REPORT, self._on_report, ifc.LATCHED_QOS)

    def _on_joints(self, trace: ArmTrace, msg: Any) -> None:
        ns = stamp_ns(msg.header.stamp)
        if ns not in trace.commands:  # the latest offer before the answer (stamp 0 is re-offered)
            trace.observed[ns] = time.perf_counter()
        else:  # the answer overtook its observation on the way to this node (other topic)
            trace.observed.setdefault(ns, time.perf_counter())
        if self.keep_states:
            trace.joints.setdefault(ns, np.asarray(msg.position, dtype=float))

    def _on_puck(self, msg: Any) -> None:
        self.pucks.setdefault(stamp_ns(msg.header.stamp), (msg.position.x, msg.position.y, msg.yaw))

    def _on_game(self, msg: Any) -> None:
        self.game = msg
        if msg.step != self.step:
            self.step, self.last_step_at = int(msg.step), time.monotonic()

    def _on_report(self, msg: Any) -> None:
        self.report = json.loads(msg.report_json)

    def _all_up(self) -> bool:
        """Every node of the match has its publishers and subscriptions on the graph."""
        from airhockey_bringup import interfaces as ifc

        n = self.node
        for arm in self.ARMS:
            if n.count_publishers(ifc.mallet_target(arm)) < 1:  # the policy node
                return False
            if n.count_publishers(ifc.joint_command(arm)) < 1:  # the IK node
                return False
            if n.count_subscribers(ifc.mallet_target(arm)) < 2:  # the IK node and this one
                return False
            if n.count_subscribers(ifc.opponent_mallet(arm)) < 1:  # the policy node
                return False
        return n.count_publishers(ifc.CLOCK) >= 1

    def _release(self, executor: Any) -> bool:
        """Unpause the bridge once every node is up (False if stopped or it never answered)."""
        from std_srvs.srv import SetBool

        from airhockey_bringup import interfaces as ifc

        while not self._stop.is_set() and not self._all_up():
            executor.spin_once(timeout_sec=0.1)
        client = self.node.create_client(SetBool, ifc.SIM_PAUSE)
        while not self._stop.is_set() and not client.service_is_ready():
            executor.spin_once(timeout_sec=0.1)
        if self._stop.is_set():
            return False
        future = client.call_async(SetBool.Request(data=False))
        deadline = time.monotonic() + 30.0
        while not future.done() and time.monotonic() < deadline and not self._stop.is_set():
            executor.spin_once(timeout_sec=0.1)
        if not (future.done() and future.result().success):
            self.error = "the sim bridge did not answer the request to start the match"
            return False
        self.released_at = self.last_step_at = time.monotonic()
        return True

    def _run(self) -> None:
        from rclpy.executors import SingleThreadedExecutor

        try:
            from rclpy.experimental import EventsExecutor

            executor: Any = EventsExecutor(context=self.context)
        except ImportError:
            executor = SingleThreadedExecutor(context=self.context)
        executor.add_node(self.node)
        try:
            self._subscribe()
            if self._release(executor):
                while not self._stop.is_set():
                    executor.spin_once(timeout_sec=0.1)
        except Exception as exc:  # reported in the summary; the launcher still stops the nodes
            self.error = f"observer failed: {exc!r}"
        finally:
            executor.shutdown()

    def start(self) -> None:
        self._thread.start()

    def stalled(self) -> bool:
        return self.released_at is not None and time.monotonic() - self.last_step_at > STALL_TIMEOUT

    def close(self) -> None:
        import rclpy

        self._stop.set()
        self._thread.join(timeout=10.0)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def _first(arrivals: dict[int, float], msg: Any) -> None:
    arrivals.setdefault(stamp_ns(msg.header.stamp), time.perf_counter())


# -- video ---------------------------------------------------------------------------------------
def trajectory_from_states(
    joints: dict[str, dict[int, np.ndarray]], pucks: dict[int, tuple[float, float, float]]
) -> np.ndarray:
    """Full qpos per step (arms, flat mallets, puck) rebuilt from the observed topics."""
    import airhockey_sim_bridge.sim.render  # noqa: F401 (sets MUJOCO_GL before mujoco loads)
    import mujoco
    from airhockey_description.frames import BASE_FRAMES, Side
    from airhockey_sim_bridge.sim.control import mallet_flat_angles
    from airhockey_sim_bridge.sim.scene import SceneOptions, arm_indices, build_model, puck_indices

    model = build_model(SceneOptions(visual=True))
    data = mujoco.MjData(model)
    arms = {side: arm_indices(model, side) for side in Side}
    puck = puck_indices(model)
    stamps = sorted(set(joints["left"]) & set(joints["right"]) & set(pucks))
    frames = []
    for ns in stamps:
        for side in Side:
            data.qpos[arms[side].qpos] = joints[side.value][ns]
        x, y, yaw = pucks[ns]
        world = BASE_FRAMES[Side.LEFT].to_world(np.array([x, y, 0.0]))  # left base: not rotated
        data.qpos[puck.qpos] = (world[0], world[1], yaw)
        mujoco.mj_kinematics(model, data)
        for side in Side:
            wrist = data.xmat[[arms[side].wrist_body]]
            data.qpos[arms[side].mallet_qpos] = mallet_flat_angles(wrist)
        frames.append(data.qpos.copy())
    return np.array(frames)


def write_match_video(path: Path, qpos: np.ndarray) -> str:
    from airhockey_sim_bridge.sim.render import render_frames, write_video

    every = 2
    count = write_video(render_frames(qpos, every=every), path, fps=1.0 / (CONTROL_DT * every))
    return f"{count} frames"


# -- run -----------------------------------------------------------------------------------------
def arm_summary(report: dict, arm: str) -> dict[str, Any]:
    a = report["arms"][arm]
    return {
        "score": a["score"],
        "goals": a["goals"],
        "faults": a["faults"],
        "penalty_points": a["penalty_points"],
        "violations": a["violations"],
        "held_commands": a["held_commands"],
        "limiter_cycles": a["limiter_cycles"],
    }


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="airhockey_match",
        description=(
            "Play one air hockey match over ROS 2 (`make run`): the sim bridge, per arm an IK "
            "node and a policy node, started by the launcher. Prints the score, goals, faults, "
            "penalty points, inference time and end-to-end latency (observation published -> "
            "joint command stamped with it received, p50/p99); the last line is one JSON object. "
            "By default the bridge runs in lockstep: each step waits for both arms, so the match "
            "is reproducible and equals training/evaluate.py's for the same seed and agents. "
            "Exit status 0 after a played match, 1 if a node died or the match did not finish, "
            "2 for bad input."
        ),
        epilog=(
            "POLICY: ensemble | balanced | aggressive | defensive | <checkpoint directory> | "
            "baseline | challenge_baseline | hold. While the trained checkpoints are not shipped, "
            "a named learned policy on the left falls back to baseline (said in the summary). "
            "Example: "
            "make run ARGS='--steps 1000 --opponent hold --video /tmp/match.gif'"
        ),
    )
    parser.add_argument("--steps", type=int, default=3000, help="control steps of 20 ms (3000)")
    parser.add_argument(
        "--left", default="ensemble", metavar="POLICY", help="the agent, left arm (ensemble)"
    )
    parser.add_argument(
        "--opponent", default="baseline", metavar="POLICY", help="the right arm (baseline)"
    )
    parser.add_argument("--seed", type=int, default=0, help="match seed (as evaluate.py's)")
    parser.add_argument(
        "--realtime",
        action="store_true",
        help="pace the sim on the wall clock instead of lockstep (late answers are held)",
    )
    parser.add_argument(
        "--rtf", type=float, default=1.0, help="with --realtime: sim seconds per wall second"
    )
    parser.add_argument(
        "--record", type=Path, metavar="PATH.mcap", help="write an MCAP recording of the match"
    )
    parser.add_argument(
        "--video",
        type=Path,
        metavar="PATH.gif",
        help="render the match afterwards to a .gif (or .mp4 with ffmpeg)",
    )
    parser.add_argument(
        "--ik-mode",
        choices=IK_MODES,
        help="both IK nodes' IK step (default: the one the policy directories learned with, "
        "recorded in their agent.json, else paper; as evaluate.py)",
    )
    parser.add_argument("--log-dir", type=Path, help="parent of the run folder (default runs/)")
    return parser


def parse(argv: list[str] | None) -> tuple[argparse.Namespace, MatchOptions]:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.steps <= 0:
        parser.error(f"--steps must be positive, got {args.steps}")
    if not (math.isfinite(args.rtf) and args.rtf > 0):
        parser.error(f"--rtf must be a positive number, got {args.rtf}")
    if args.rtf != 1.0 and not args.realtime:
        parser.error("--rtf needs --realtime")
    if args.record is not None and args.record.suffix != ".mcap":
        parser.error(f"--record needs a .mcap path, got {args.record}")
    if args.video is not None and args.video.suffix.lower() not in (".gif", ".mp4"):
        parser.error(f"--video needs a .gif or .mp4 path, got {args.video}")
    opts = MatchOptions(
        steps=args.steps,
        left=args.left,
        opponent=args.opponent,
        seed=args.seed,
        realtime=args.realtime,
        rtf=args.rtf,
        record=args.record,
        ik_mode=args.ik_mode,
    )
    return args, opts


def say(text: str) -> None:
    with contextlib.suppress(OSError):
        print(f"[match] {text}", flush=True)


def main(argv: list[str] | None = None) -> int:
    args, opts = parse(argv)
    notes: list[str] = []
    missing = missing_checkpoints(opts.left)
    if missing is not None:
        say(
            f"the trained agents are not shipped yet ({missing.split(':')[0]}): left plays baseline"
        )
        notes.append(f"--left {opts.left} fell back to baseline: trained checkpoints not shipped")
        opts = dataclasses.replace(opts, left="baseline")
    for side, spec in (("left", opts.left), ("opponent", opts.opponent)):
        try:
            check_policy(spec)
        except (ValueError, FileNotFoundError) as exc:
            print(f"airhockey_match: error: --{side} {spec}: {exc}", file=sys.stderr)
            return EXIT_BAD_INPUT
    try:
        ik_mode = opts.ik_mode or match_ik_mode((opts.left, opts.opponent))
    except ValueError as exc:
        print(f"airhockey_match: error: {exc} with --ik-mode", file=sys.stderr)
        return EXIT_BAD_INPUT
    opts = dataclasses.replace(opts, ik_mode=ik_mode)

    if "ROS_DOMAIN_ID" not in os.environ:  # a free domain of our own: parallel runs stay apart
        lease = claim_domain()  # held until this process exits
        os.environ["ROS_DOMAIN_ID"] = str(lease.domain_id)
        say(f"ROS_DOMAIN_ID={lease.domain_id} (export it to watch the topics)")
    domain = int(os.environ["ROS_DOMAIN_ID"])
    scratch = Path(tempfile.mkdtemp(prefix="airhockey_match_"))
    opts = dataclasses.replace(opts, report_path=scratch / "report.json")
    try:
        profile = match_profile(opts, default_config_dir())
    except ProfileError as exc:
        print(f"airhockey_match: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    mode = f"realtime x{opts.rtf:g}" if opts.realtime else "lockstep"
    say(f"{profile.description}, seed {opts.seed}, {mode}")
    launcher = Launcher(
        profile,
        LaunchOptions(
            profile=profile.name,
            log_root=args.log_dir or default_log_root(),
            ready_timeout=READY_TIMEOUT,
        ),
    )
    observer = Observer(domain, keep_states=args.video is not None)
    observer.start()
    watchdog = threading.Thread(target=_watch, args=(observer, opts.steps), daemon=True)
    watchdog.start()
    started = time.monotonic()
    try:
        status = launcher.run()
    except ResolveError as exc:
        print(f"airhockey_match: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    finally:
        observer.close()
    wall = time.monotonic() - started
    report = observer.report
    if report is None and opts.report_path is not None and opts.report_path.exists():
        report = json.loads(opts.report_path.read_text())  # written at exit even when unfinished
    return finish(args, opts, launcher, observer, report, status, wall, notes)


def progress_line(game: Any, steps: int) -> str:
    """One line on how far the match is: step, score, fouls, penalty points (left : right)."""
    return (
        f"step {game.step}/{steps}, score {game.score_left} : {game.score_right}, "
        f"fouls {game.faults_left} : {game.faults_right}, "
        f"penalty points {game.penalty_points_left:g} : {game.penalty_points_right:g}"
    )


def _watch(observer: Observer, steps: int) -> None:
    """Say how the match goes every PROGRESS_EVERY s; stop the launcher (SIGINT to this
    process) when the match makes no progress."""
    import signal

    said_at = time.monotonic()
    while True:
        time.sleep(1.0)
        game = observer.game
        if game is not None and time.monotonic() - said_at >= PROGRESS_EVERY:
            said_at = time.monotonic()
            if not game.match_over:
                say(progress_line(game, steps))
        if observer.stalled() or observer.error is not None:
            observer.error = observer.error or f"no step for {STALL_TIMEOUT:g} s"
            os.kill(os.getpid(), signal.SIGINT)
            return
        if observer.report is not None:
            return


def finish(
    args: argparse.Namespace,
    opts: MatchOptions,
    launcher: Launcher,
    observer: Observer,
    report: dict | None,
    status: int,
    wall: float,
    notes: list[str],
) -> int:
    run_dir = launcher.run_dir
    played = report is not None and report.get("match_over", False)
    if status == EXIT_OK and not played:
        status = EXIT_FAILED
    if observer.error:
        notes.append(observer.error)
    run_json = run_dir / "run.json" if run_dir is not None else None
    if status != EXIT_OK and run_json is not None and run_json.exists():
        notes.append(f"launcher: {json.loads(run_json.read_text())['reason']}")
    summary: dict[str, Any] = {
        "left": opts.left,
        "right": opts.opponent,
        "seed": opts.seed,
        "mode": "realtime" if opts.realtime else "lockstep",
        "steps_requested": opts.steps,
        "exit_status": status,
        "logs": str(run_dir) if run_dir else None,
    }
    if report is not None:
        bridge = report.get("bridge", {})
        summary.update(
            steps=report["steps"],
            match_over=report["match_over"],
            winner=report["winner"],
            steps_per_s=round(bridge.get("steps_per_wall_s", 0.0), 1),
            arms={arm: arm_summary(report, arm) for arm in Observer.ARMS},
        )
        for arm in Observer.ARMS:
            counters = bridge.get("arms", {}).get(arm, {})
            summary["arms"][arm]["late_commands"] = counters.get("late_commands")
            summary["arms"][arm]["rejected_commands"] = counters.get("rejected_commands")
    latency: dict[str, Any] = {}
    for arm, trace in observer.traces.items():
        latency[arm] = {
            "observation_to_command": percentiles_ms(trace.latencies(trace.commands, opts.steps)),
            "observation_to_target": percentiles_ms(trace.latencies(trace.targets, opts.steps)),
        }
        if run_dir is not None:
            log = run_dir / f"{arm}.policy_node.log"
            text = log.read_text(errors="replace") if log.exists() else ""
            latency[arm]["inference"] = inference_stats(text)
    summary["latency"] = latency
    summary["wall_s"] = round(wall, 1)
    if args.record is not None:
        summary["record"] = str(args.record) if args.record.exists() else None
    if args.video is not None:
        try:
            qpos = trajectory_from_states(
                {arm: t.joints for arm, t in observer.traces.items()}, observer.pucks
            )
            what = write_match_video(args.video, qpos)
            summary["video"] = str(args.video)
            say(f"video: {args.video} ({what})")
        except Exception as exc:  # e.g. no offscreen GL: the match result still stands
            notes.append(f"no video: {exc!r}")
            summary["video"] = None
    summary["notes"] = notes
    print_summary(summary)
    with contextlib.suppress(OSError):
        print(json.dumps(summary), flush=True)
    return status


def print_summary(s: dict[str, Any]) -> None:
    say(f"{s['left']} (left) vs {s['right']} (right), seed {s['seed']}, {s['mode']}")
    if "arms" not in s:
        say("no match report: the match did not run")
    else:
        left, right = s["arms"]["left"], s["arms"]["right"]
        done = "" if s["match_over"] else f" (unfinished, of {s['steps_requested']})"
        say(
            f"{s['steps']} steps{done} at {s['steps_per_s']} steps/s; winner {s['winner']}; "
            f"score {left['score']}:{right['score']}"
        )
        for arm in ("left", "right"):
            a = s["arms"][arm]
            say(
                f"  {arm:<5} goals {a['goals']}, faults {a['faults']}, penalty points "
                f"{a['penalty_points']:g}, held commands {a['held_commands']}, late commands "
                f"{a['late_commands']}"
            )
    for arm, lat in s["latency"].items():
        cmd, tgt = lat["observation_to_command"], lat["observation_to_target"]
        inf = lat.get("inference", {"count": 0})
        line = f"  {arm:<5} latency obs->command "
        line += f"p50 {cmd['p50_ms']} ms, p99 {cmd['p99_ms']} ms" if cmd["count"] else "n/a"
        line += "; obs->target " + (f"p50 {tgt['p50_ms']} ms" if tgt["count"] else "n/a")
        if inf["count"]:
            line += f"; inference mean {inf['mean_ms']} ms, max {inf['max_ms']} ms"
        say(line)
    for note in s["notes"]:
        say(f"NOTE: {note}")
    say(f"logs: {s['logs']}")


if __name__ == "__main__":
    sys.exit(main())

"""Full matches over ROS 2 through the launcher: `make run`'s script and the match-level faults.

Every test starts the real nodes (sim bridge in lockstep, IK nodes, policy nodes) in its own ROS
domain. The kill/restart and malformed-target tests run the bridge and the IK nodes through the
launcher and the left arm's policy outside it, so that the test can kill it (the launcher would
end the run on a node's death, as it should).
"""

from __future__ import annotations

import json
import math
import os
import re
import signal
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from airhockey_description.frames import Side
from airhockey_description.limits import JOINT_NAMES
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from ros_harness import REPO
from sensor_msgs.msg import JointState

from airhockey_bringup import interfaces as ifc
from airhockey_msgs.msg import GameState, JointCommand, MalletTarget, SafetyStatus

pytestmark = [pytest.mark.ros, pytest.mark.slow]

MATCH = REPO / "scripts" / "airhockey_match.py"
DEEP = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=500
)
DEEP_LATCHED = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE,
    history=HistoryPolicy.KEEP_LAST,
    depth=500,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
STEP_NS = 20_000_000
COMPARED = ("score", "goals", "faults", "penalty_points", "violations", "limiter_cycles")


def in_process_match(left: str, right: str, steps: int, seed: int, monkeypatch) -> tuple:
    """training/evaluate.py's match and the observations of every step.

    Computation time is not charged (lockstep does not charge it either): on this shared
    machine a policy step can take over 20 ms, which the in-process run would hold and
    penalise, making its result depend on the load.
    """
    sys.path.insert(0, str(REPO / "training"))
    from airhockey_sim_bridge.sim.match import MatchEnv
    from airhockey_training.evaluation import MatchSpec, play_match

    history: list[dict] = []
    step = MatchEnv.step

    def recording_step(env, *args, **kwargs):
        result = step(env, *args, **kwargs)
        history.append(result.observations)
        return result

    monkeypatch.setattr(MatchEnv, "step", recording_step)
    spec = MatchSpec(left, right, steps, seed, 0, enforce_compute_time=False)
    return play_match(spec), history


def recorded_states(path: Path) -> dict[str, dict[int, object]]:
    """Per topic, the message of each stamp in an MCAP recording of the bridge."""
    from airhockey_sim_bridge.recording import read_messages

    out: dict[str, dict[int, object]] = {}
    for topic, _log_time, msg in read_messages(path):
        header = getattr(msg, "header", None)
        if header is not None:
            out.setdefault(topic, {})[stamp_ns(msg)] = msg
    return out


def run_match_script(ros_processes, tmp_path: Path, *args: str, timeout: float = 300.0) -> dict:
    child = ros_processes.start("match", [sys.executable, str(MATCH), *args])
    code = child.popen.wait(timeout=timeout)
    lines = child.log_path.read_text().strip().splitlines()
    assert code == 0, "\n".join(lines[-30:])
    return json.loads(lines[-1])


def test_when_lockstep_match_runs_over_ros_expect_in_process_result_and_latency_measured(
    ros_processes, tmp_path, monkeypatch
):
    seed, steps = 3, 500
    mcap = tmp_path / "match.mcap"
    summary = run_match_script(
        ros_processes,
        tmp_path,
        *("--left", "baseline", "--opponent", "baseline", "--record", str(mcap)),
        *("--steps", str(steps), "--seed", str(seed), "--log-dir", str(tmp_path / "runs")),
    )
    reference, history = in_process_match("baseline", "baseline", steps, seed, monkeypatch)
    assert summary["match_over"] and summary["steps"] == steps == len(history)
    for arm in ("left", "right"):
        ros, local = summary["arms"][arm], reference["arms"][arm]
        assert {k: ros[k] for k in COMPARED} == {k: local[k] for k in COMPARED}, arm
        assert ros["late_commands"] == 0 and ros["held_commands"] == 0
    recording = recorded_states(mcap)
    for side in Side:
        joints, pucks = recording[ifc.joint_states(side)], recording[ifc.puck(side)]
        for k, observations in enumerate(history, start=1):
            obs, ns = observations[side], k * STEP_NS
            np.testing.assert_array_equal(joints[ns].position, obs.joint_positions, f"step {k}")
            puck = [pucks[ns].position.x, pucks[ns].position.y]
            np.testing.assert_array_equal(puck, obs.puck_position, f"step {k}")
        travel = np.ptp([o[side].joint_positions for o in history], axis=0).max()
        assert travel > 0.05, "the arms barely moved: the comparison would say little"
    for arm in ("left", "right"):
        latency = summary["latency"][arm]["observation_to_command"]
        assert latency["count"] == steps  # every answered observation was measured
        print(
            f"{arm}: end-to-end latency observation -> joint command over {steps} lockstep "
            f"steps: p50 {latency['p50_ms']} ms, p99 {latency['p99_ms']} ms"
        )


def write_profile(tmp_path: Path, name: str) -> Path:
    """Bridge (lockstep, long match) and both IK nodes in lockstep; only the right policy."""
    profile = {
        "description": "test: bridge, IK nodes, right policy",
        "nodes": [
            {
                "name": "sim_bridge",
                "package": "airhockey_sim_bridge",
                "executable": "sim_bridge",
                "params": {"mode": "lockstep", "match_steps": 45000, "lockstep_timeout": 2.0},
                "ready_topic": "/clock",
            },
            {
                "name": "ik_node",
                "package": "airhockey_ik",
                "executable": "ik_node",
                "per_arm": True,
                "params": {"arm": "{arm}", "use_sim_time": True, "lockstep": True},
                "ready_topic": "/{arm}/joint_command",
            },
            {
                "name": "right_policy",
                "package": "airhockey_policy",
                "executable": "policy_node",
                "params": {"arm": "right", "use_sim_time": True, "policy": "baseline"},
                "ready_topic": "/right/mallet_target",
            },
        ],
    }
    config = tmp_path / "profiles"
    config.mkdir()
    (config / f"{name}.yaml").write_text(yaml.safe_dump(profile))
    return config


def start_left_policy(ros_processes):
    params = {"policy": "baseline", "use_sim_time": True}
    return ros_processes.start_node(
        "airhockey_policy", "policy_node", "policy_node", "/left", params
    )


def stamp_ns(msg) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def test_when_policy_node_is_killed_expect_ik_holding_match_going_on_and_restart_resuming(
    ros_processes, ros_probe, tmp_path
):
    config = write_profile(tmp_path, "kill")
    targets = ros_probe.subscribe(ifc.mallet_target("left"), MalletTarget, DEEP)
    commands = ros_probe.subscribe(ifc.joint_command("left"), JointCommand, DEEP)
    statuses = ros_probe.subscribe(ifc.safety_status("left"), SafetyStatus, DEEP_LATCHED)
    game = ros_probe.subscribe(ifc.GAME_STATE, GameState, DEEP_LATCHED)
    launcher = ros_processes.start_launcher("kill", "--ready-timeout", "90", config_dir=config)
    policy = start_left_policy(ros_processes)
    targets.wait(30, timeout=120)

    policy.signal_group(signal.SIGKILL)
    policy.popen.wait(timeout=10)
    killed_at = stamp_ns(targets.messages[-1])
    ros_probe.spin_until(
        lambda: sum(stamp_ns(c) > killed_at for c in commands.messages) >= 12,
        60,
        "12 joint commands after the policy node was killed",
    )
    after = [c for c in commands.messages if stamp_ns(c) > killed_at]
    assert launcher.alive(), "the launcher must not end the match when an outside node dies"
    assert game.messages[-1].step * STEP_NS > killed_at  # the match went on
    assert any(s.status == SafetyStatus.STALE_TARGET for s in statuses.messages)
    assert max(abs(v) for v in after[-1].velocity) < 1e-2  # decelerated to a hold
    assert all(math.isfinite(p) for c in after for p in c.position)
    assert len({stamp_ns(c) for c in after}) == len(after)  # one answer per joint state

    restarted_at = stamp_ns(commands.messages[-1])
    start_left_policy(ros_processes)
    ros_probe.spin_until(
        lambda: sum(stamp_ns(t) > restarted_at for t in targets.messages) >= 30,
        120,
        "30 targets from the restarted policy node",
    )
    new = [t for t in targets.messages if stamp_ns(t) > restarted_at]
    assert all(t.strategy == MalletTarget.STRATEGY_BASELINE for t in new)
    ros_probe.spin_until(
        lambda: stamp_ns(commands.messages[-1]) >= stamp_ns(new[-1]), 30, "commands for them"
    )
    assert statuses.messages[-1].status == SafetyStatus.OK  # steering to targets again
    assert launcher.alive()
    assert ros_processes.stop(launcher) == 0


def test_when_malformed_targets_are_published_expect_rejected_without_crash_and_match_going_on(
    ros_processes, ros_probe, ros_log_dir, tmp_path
):
    """The probe is the left arm's policy: it answers every joint state with a target stamped
    with it, malformed ones for some steps, so each one really reaches the IK node."""
    config = write_profile(tmp_path, "malformed")
    commands = ros_probe.subscribe(ifc.joint_command("left"), JointCommand, DEEP)
    statuses = ros_probe.subscribe(ifc.safety_status("left"), SafetyStatus, DEEP_LATCHED)
    publisher = ros_probe.publisher(ifc.mallet_target("left"), MalletTarget)
    frame = ifc.base_frame("left")
    answered: list[int] = []

    def bad(step: int) -> dict:
        for first, change in (
            (20, {"x": math.nan}),
            (25, {"frame": "world"}),
            (30, {"strategy": 42}),
            (35, {"y": math.inf}),
        ):
            if first <= step < first + 5:
                return change
        return {}

    def answer(msg: JointState) -> None:
        step = round(stamp_ns(msg) / STEP_NS)
        if step in answered:
            return
        answered.append(step)
        change = bad(step)
        target = MalletTarget()
        target.header.stamp = msg.header.stamp
        target.header.frame_id = change.get("frame", frame)
        target.position.x = change.get("x", 0.75)
        target.position.y = change.get("y", 0.05)
        target.strategy = change.get("strategy", MalletTarget.STRATEGY_BALANCED)
        publisher.publish(target)

    ros_probe.node.create_subscription(JointState, ifc.joint_states("left"), answer, DEEP)
    launcher = ros_processes.start_launcher("malformed", "--ready-timeout", "90", config_dir=config)
    ros_probe.spin_until(
        lambda: any(stamp_ns(c) >= 60 * STEP_NS for c in commands.messages),
        180,
        "joint commands up to step 60",
    )
    stamps = sorted({stamp_ns(c) // STEP_NS for c in commands.messages})
    assert stamps[:61] == list(range(61))  # every joint state answered, bad targets included
    for command in commands.messages:
        assert list(command.name) == list(JOINT_NAMES)
        assert all(math.isfinite(v) for v in [*command.position, *command.velocity])
    codes = [s.status for s in statuses.messages]
    assert SafetyStatus.NONFINITE_INPUT in codes
    assert codes[-1] == SafetyStatus.OK  # valid targets after the bad ones steer again
    assert launcher.alive()
    assert ros_processes.stop(launcher) == 0
    (ik_log,) = (ros_log_dir / "runs").glob("*/left.ik_node.log")
    log = ik_log.read_text()
    assert "is not the arm's base frame" in log and "unknown strategy 42" in log


def test_when_a_launched_node_dies_mid_match_expect_match_script_to_exit_non_zero(
    ros_processes, ros_probe, tmp_path
):
    game = ros_probe.subscribe(ifc.GAME_STATE, GameState, DEEP_LATCHED)
    runs = tmp_path / "runs"
    args = ["--left", "baseline", "--steps", "3000", "--log-dir", str(runs)]
    child = ros_processes.start("match", [sys.executable, str(MATCH), *args])
    ros_probe.spin_until(
        lambda: game.last is not None and game.last.step >= 20, 120, "20 steps played"
    )
    (launcher_log,) = runs.glob("*/launcher.log")
    started = re.search(r"started right/policy_node \(pid (\d+)\)", launcher_log.read_text())
    assert started is not None
    os.killpg(int(started.group(1)), signal.SIGKILL)
    assert child.popen.wait(timeout=120) == 1
    summary = json.loads(child.log_path.read_text().strip().splitlines()[-1])
    assert summary["exit_status"] == 1 and not summary.get("match_over", False)
    assert any("right/policy_node exited unexpectedly" in note for note in summary["notes"])

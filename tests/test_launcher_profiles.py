"""Profiles, command lines and process stopping, in-process (no ROS graph needed)."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from airhockey_bringup.launcher import parse_options
from airhockey_bringup.processes import StopPolicy
from airhockey_bringup.profiles import NodeSpec, ProfileError, default_config_dir, load_profile
from airhockey_bringup.resolve import command_line
from ros_harness import make_ament_prefix

from airhockey_bringup import interfaces as ifc
from airhockey_bringup import processes


def test_when_match_profile_loaded_expect_ready_topics_from_the_shared_interfaces():
    profile = load_profile("match", default_config_dir())
    ready = {n.label: n.ready_topic for n in profile.nodes}
    assert ready == {
        "sim_bridge": ifc.CLOCK,
        "left/ik_node": ifc.joint_command("left"),
        "right/ik_node": ifc.joint_command("right"),
        "left/policy_node": ifc.mallet_target("left"),
        "right/policy_node": ifc.mallet_target("right"),
    }
    left_ik = profile.nodes[1]
    assert left_ik.namespace == ifc.namespace("left")
    assert left_ik.params["arm"] == "left"


def test_when_one_arm_chosen_expect_per_arm_nodes_for_that_arm_only():
    profile = load_profile("match", default_config_dir(), arms=("right",))
    assert [n.label for n in profile.nodes] == ["sim_bridge", "right/ik_node", "right/policy_node"]


def test_when_sim_only_profile_loaded_expect_sim_bridge_alone():
    profile = load_profile("sim-only", default_config_dir())
    assert [(n.package, n.executable) for n in profile.nodes] == [
        ("airhockey_sim_bridge", "sim_bridge")
    ]


def test_when_no_timeouts_given_expect_ros2_launch_escalation_of_5_s_each():
    options = parse_options(["match"])
    assert options.stop == StopPolicy(sigint_timeout=5.0, sigterm_timeout=5.0) == StopPolicy()
    assert parse_options(["match", "--sigint-timeout", "1"]).stop.sigint_timeout == 1.0


def test_when_profile_duplicates_a_node_expect_error(tmp_path):
    node = "  - {name: a, command: [x]}\n"
    (tmp_path / "dup.yaml").write_text("nodes:\n" + node + node)
    with pytest.raises(ProfileError, match="duplicate node"):
        load_profile("dup", tmp_path)


def test_when_ros2_cli_on_path_expect_started_through_ros2_run(tmp_path, monkeypatch):
    prefix = make_ament_prefix(tmp_path / "prefix", "pkg", {"e": tmp_path / "x.py"})
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    (bin_dir / "ros2").write_text("#!/bin/sh\n")
    (bin_dir / "ros2").chmod(0o755)
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(prefix))
    monkeypatch.setenv("PATH", f"{bin_dir}:{os.environ['PATH']}")
    spec = NodeSpec(name="n", namespace="/left", package="pkg", executable="e")
    params = [tmp_path / "a.yaml"]
    argv = command_line(spec, params)
    tail = ["--ros-args", "-r", "__node:=n", "-r", "__ns:=/left", "--params-file", str(params[0])]
    assert argv == [str(bin_dir / "ros2"), "run", "pkg", "e", *tail]
    assert command_line(spec, params, use_ros2_cli=False) == [str(prefix / "lib/pkg/e"), *tail]


PARENT = """
import subprocess, sys, time
child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
print(child.pid, flush=True)
time.sleep(60)
"""


def _start(tmp_path: Path, code: str) -> processes.ChildProcess:
    return processes.start("t", [sys.executable, "-c", code], tmp_path / "t.log")


def _first_output(child: processes.ChildProcess, timeout: float = 30.0) -> str:
    """The child's first output line, once it has written one (it says it is set up)."""
    deadline = time.monotonic() + timeout
    while not child.log_path.read_text().strip():
        assert child.alive() and time.monotonic() < deadline, child.log_tail()
        time.sleep(0.01)
    return child.log_path.read_text().split()[0]


def test_when_stopped_expect_whole_process_group_ended_including_grandchildren(tmp_path):
    child = _start(tmp_path, PARENT)
    grandchild = int(_first_output(child))
    # A generous SIGINT wait: a loaded CI machine may take seconds to run the child's exit.
    processes.stop_all([child], StopPolicy(30.0, 5.0))
    assert child.stopped_by == "SIGINT"
    deadline = time.monotonic() + 10
    while _running(grandchild):  # not ours to reap: wait until it is gone or a zombie
        assert time.monotonic() < deadline, "grandchild survived the stop"
        time.sleep(0.01)


def _running(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return False
    return state not in ("Z", "X")


def test_when_child_ignores_sigint_expect_sigterm(tmp_path):
    code = (
        "import signal, time\nsignal.signal(signal.SIGINT, signal.SIG_IGN)\nprint(1, flush=True)\n"
    )
    child = _start(tmp_path, code + "time.sleep(60)")
    _first_output(child)
    processes.stop_all([child], StopPolicy(0.3, 5.0))
    assert child.stopped_by == "SIGTERM" and child.poll() == -signal.SIGTERM


def test_when_child_already_exited_expect_left_as_exited(tmp_path):
    child = _start(tmp_path, "raise SystemExit(4)")
    child.popen.wait(timeout=30)
    processes.stop_all([child])
    assert child.stopped_by == "exited" and child.poll() == 4


def test_when_child_env_built_expect_loopback_discovery_and_unbuffered_output(monkeypatch):
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET")
    env = processes.child_env({"ROS_DOMAIN_ID": "7"})
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    assert env["PYTHONUNBUFFERED"] == "1" and env["ROS_DOMAIN_ID"] == "7"
    assert subprocess.run(["true"], env=env).returncode == 0

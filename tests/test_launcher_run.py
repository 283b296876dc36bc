"""The launcher starts real node processes from a profile, gates on readiness and stops them.

Test nodes (tests/nodes/dummy_node.py) are installed into a throw-away ament prefix, so they are
found through the ament index exactly like built nodes.
"""

import json
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from ros_harness import NODES, REPO, make_ament_prefix
from std_msgs.msg import String

pytestmark = pytest.mark.ros
LAUNCH = REPO / "scripts" / "airhockey_launch.py"


def _setup(tmp_path: Path, ros_env: dict, profile: str, files: dict | None = None):
    prefix = make_ament_prefix(
        tmp_path / "prefix", "fake_nodes", {"dummy": NODES / "dummy_node.py"}
    )
    config = tmp_path / "config"
    config.mkdir()
    (config / "test.yaml").write_text(profile)
    for name, text in (files or {}).items():
        (config / name).write_text(text)
    env = dict(ros_env)
    env["AMENT_PREFIX_PATH"] = f"{prefix}:{env.get('AMENT_PREFIX_PATH', '')}"
    return config, env


def _popen(config: Path, env: dict, tmp_path: Path, *args: str) -> subprocess.Popen:
    argv = [sys.executable, str(LAUNCH), "test", "--config-dir", str(config)]
    argv += ["--log-dir", str(tmp_path / "runs"), *args]
    return subprocess.Popen(
        argv, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )


def _finish(launcher: subprocess.Popen, tmp_path: Path) -> tuple[int, str, dict, Path]:
    try:
        out, err = launcher.communicate(timeout=60)
    finally:
        if launcher.poll() is None:
            launcher.kill()
            launcher.wait()
    (run_dir,) = (tmp_path / "runs").iterdir()
    summary = json.loads((run_dir / "run.json").read_text())
    return launcher.returncode, out + err, summary, run_dir


PROFILE = """description: gated start, params, per-arm namespaces
nodes:
  - name: first
    package: fake_nodes
    executable: dummy
    params: {topic: /first_ready, text: one}
    ready_topic: /first_ready
  - name: worker
    package: fake_nodes
    executable: dummy
    per_arm: true
    params_files: [worker.yaml]
    params: {text: "arm {arm}"}
    ready_topic: "/{arm}/status"
"""


def test_when_profile_runs_expect_gated_start_params_namespaces_and_clean_sigint_stop(
    tmp_path, ros_env, ros_probe
):
    files = {"worker.yaml": "/**:\n  ros__parameters:\n    topic: status\n"}
    config, env = _setup(tmp_path, ros_env, PROFILE, files)
    override = tmp_path / "override.yaml"
    override.write_text("/**:\n  ros__parameters:\n    text: overridden\n")
    left = ros_probe.subscribe("/left/status", String)
    right = ros_probe.subscribe("/right/status", String)
    first = ros_probe.subscribe("/first_ready", String)
    launcher = _popen(config, env, tmp_path, "--params", f"right/worker={override}")
    try:
        assert first.wait(1)[0].data == "one"
        assert left.wait(1)[0].data == "arm left"
        assert right.wait(1)[0].data == "overridden"
        ros_probe.spin_until(
            lambda: "all nodes started" in _launcher_log(tmp_path), 30, "all nodes started"
        )
    finally:
        launcher.send_signal(signal.SIGINT)
    code, output, summary, run_dir = _finish(launcher, tmp_path)
    assert code == 0, output
    assert [n["label"] for n in summary["nodes"]] == ["first", "left/worker", "right/worker"]
    for node in summary["nodes"]:
        assert node["ended_by"] == "SIGINT" and node["returncode"] == 0, node
        assert "publishing" in Path(node["log"]).read_text()
    assert {p.name for p in run_dir.glob("*.log")} == {
        "launcher.log",
        "first.log",
        "left.worker.log",
        "right.worker.log",
    }
    assert len(list((run_dir / "ros").glob("*.log"))) == 3  # ROS's own log files, one per node
    log = (run_dir / "launcher.log").read_text()
    assert log.index("first ready") < log.index("started left/worker")
    assert log.index("left/worker ready") < log.index("started right/worker")


def _launcher_log(tmp_path: Path) -> str:
    logs = list((tmp_path / "runs").glob("*/launcher.log"))
    return logs[0].read_text() if logs else ""


STUBBORN = """description: nodes that ignore signals
nodes:
  - name: ignores_sigint
    command: ["{python}", "DUMMY", "--ignore", "SIGINT"]
    params: {topic: /a}
    ready_topic: /a
  - name: ignores_both
    command: ["{python}", "DUMMY", "--ignore", "SIGINT,SIGTERM"]
    params: {topic: /b}
    ready_topic: /b
""".replace("DUMMY", str(NODES / "dummy_node.py"))


@pytest.mark.slow
def test_when_nodes_ignore_sigint_expect_escalation_to_sigterm_then_sigkill(tmp_path, ros_env):
    config, env = _setup(tmp_path, ros_env, STUBBORN)
    # 1 s escalation steps instead of the 5 s defaults (tested in test_launcher_profiles).
    timeouts = ["--sigint-timeout", "1", "--sigterm-timeout", "1"]
    launcher = _popen(config, env, tmp_path, "--duration", "0.5", *timeouts)
    code, output, summary, _ = _finish(launcher, tmp_path)
    assert code == 0, output
    ended = {n["label"]: (n["ended_by"], n["returncode"]) for n in summary["nodes"]}
    assert ended == {"ignores_sigint": ("SIGTERM", 0), "ignores_both": ("SIGKILL", -9)}
    assert "duration of 0.5 s over" in output


DIES = """description: a node that dies
nodes:
  - name: steady
    package: fake_nodes
    executable: dummy
    ready_topic: /chatter
  - name: dies
    command: ["{python}", "DUMMY", "--exit-after", "1.0", "--exit-code", "3"]
    params: {topic: dying}
""".replace("DUMMY", str(NODES / "dummy_node.py"))


def test_when_node_dies_unexpectedly_expect_exit_1_and_others_stopped(tmp_path, ros_env):
    config, env = _setup(tmp_path, ros_env, DIES)
    code, output, summary, _ = _finish(_popen(config, env, tmp_path), tmp_path)
    assert code == 1, output
    assert "dies exited unexpectedly with code 3" in output
    assert "last lines of" in output and "exiting by itself with code 3" in output
    ended = {n["label"]: (n["ended_by"], n["returncode"]) for n in summary["nodes"]}
    assert ended == {"steady": ("SIGINT", 0), "dies": ("exited", 3)}


def test_when_node_with_on_exit_shutdown_finishes_expect_exit_0(tmp_path, ros_env):
    profile = DIES.replace('"3"]', '"0"]') + "    on_exit: shutdown\n"
    config, env = _setup(tmp_path, ros_env, profile)
    code, output, summary, _ = _finish(_popen(config, env, tmp_path), tmp_path)
    assert code == 0, output
    assert "dies finished" in output
    assert summary["nodes"][0]["ended_by"] == "SIGINT"


REFUSES = """description: a node that refuses its input at start
nodes:
  - name: steady
    package: fake_nodes
    executable: dummy
    ready_topic: /chatter
  - name: refuses
    command: ["{python}", "DUMMY", "--exit-after", "0.5", "--exit-code", "2", "--reason", "REASON"]
    params: {topic: refusing}
""".replace("DUMMY", str(NODES / "dummy_node.py"))


def test_when_node_exits_2_at_start_expect_exit_2_with_its_reason_in_one_line(tmp_path, ros_env):
    reason = "refuses: parameter target_timeout must be a double, got 'abc'"
    config, env = _setup(tmp_path, ros_env, REFUSES.replace("REASON", reason))
    launcher = _popen(config, env, tmp_path)
    try:
        out, err = launcher.communicate(timeout=60)
    finally:
        if launcher.poll() is None:
            launcher.kill()
            launcher.wait()
    assert launcher.returncode == 2, out + err
    (line,) = err.splitlines()  # one line, no log tail
    assert line.startswith(f"airhockey_launch: error: refuses refused its input: {reason} (log ")
    (run_dir,) = (tmp_path / "runs").iterdir()
    summary = json.loads((run_dir / "run.json").read_text())
    assert summary["exit_status"] == 2
    ended = {n["label"]: (n["ended_by"], n["returncode"]) for n in summary["nodes"]}
    assert ended == {"steady": ("SIGINT", 0), "refuses": ("exited", 2)}


NEVER_READY = """description: a node that never publishes its ready topic
nodes:
  - name: silent
    package: fake_nodes
    executable: dummy
    ready_topic: /never
  - name: never_started
    package: fake_nodes
    executable: dummy
"""


def test_when_ready_topic_never_appears_expect_exit_1_and_next_node_not_started(tmp_path, ros_env):
    config, env = _setup(tmp_path, ros_env, NEVER_READY)
    launcher = _popen(config, env, tmp_path, "--ready-timeout", "2")
    code, output, summary, _ = _finish(launcher, tmp_path)
    assert code == 1, output
    assert "silent not ready: no publisher of /never after 2 s" in output
    assert [n["label"] for n in summary["nodes"]] == ["silent"]
    assert summary["nodes"][0]["ended_by"] == "SIGINT"


EARLY_DEATH = """description: a node dies while the next one is still starting
nodes:
  - name: dies
    command: ["{python}", "DUMMY", "--exit-after", "1.0", "--exit-code", "5"]
  - name: waiting
    package: fake_nodes
    executable: dummy
    ready_topic: /never
    ready_timeout: 120
""".replace("DUMMY", str(NODES / "dummy_node.py"))


def test_when_node_dies_while_next_is_starting_expect_exit_1_naming_the_dead_node(
    tmp_path, ros_env
):
    config, env = _setup(tmp_path, ros_env, EARLY_DEATH)
    code, output, summary, _ = _finish(_popen(config, env, tmp_path), tmp_path)
    assert code == 1, output
    assert "dies exited unexpectedly with code 5" in output
    assert "not ready" not in output
    assert summary["nodes"][1]["ended_by"] == "SIGINT"


def test_when_launcher_stdout_closed_expect_nodes_still_stopped_cleanly(
    tmp_path, ros_env, ros_probe
):
    config, env = _setup(tmp_path, ros_env, PROFILE.split("  - name: worker")[0])
    first = ros_probe.subscribe("/first_ready", String)
    argv = [sys.executable, str(LAUNCH), "test", "--config-dir", str(config)]
    argv += ["--log-dir", str(tmp_path / "runs")]
    launcher = subprocess.Popen(argv, env=env, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
    launcher.stdout.close()  # like `airhockey_launch.py ... | head -1` after the first line
    try:
        first.wait(1)
        ros_probe.spin_until(
            lambda: "all nodes started" in _launcher_log(tmp_path), 30, "all nodes started"
        )
    finally:
        launcher.send_signal(signal.SIGINT)
    assert launcher.wait(timeout=60) == 0
    (run_dir,) = (tmp_path / "runs").iterdir()
    summary = json.loads((run_dir / "run.json").read_text())
    assert [n["ended_by"] for n in summary["nodes"]] == ["SIGINT"]

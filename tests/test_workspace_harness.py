"""The test harness itself: unique domains, non-trivial random messages, test-only ament prefix."""

import importlib
import os
import random
import subprocess
from pathlib import Path

import pytest
import ros_harness
from ament_index_python.packages import get_package_share_directory


def test_when_domains_claimed_together_expect_distinct_ids_in_allowed_ranges():
    leases = [ros_harness.claim_domain() for _ in range(5)]
    try:
        ids = [lease.domain_id for lease in leases]
        assert len(set(ids)) == 5
        assert all(0 <= i <= 101 or 215 <= i <= 232 for i in ids)
    finally:
        for lease in leases:
            lease.release()


def test_when_domain_held_by_other_process_expect_claim_refused_until_released():
    lease = ros_harness.claim_domain()
    domain = lease.domain_id
    lease.release()
    holder = subprocess.Popen(
        ["flock", "-x", str(ros_harness.LOCK_DIR / f"{domain}.lock"), "-c", "echo held; cat"],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout.readline() == "held\n"
        assert ros_harness.try_claim(domain) is None
    finally:
        holder.stdin.close()
        holder.wait(timeout=10)
    again = ros_harness.try_claim(domain)
    assert again is not None and again.domain_id == domain
    again.release()


def test_when_every_message_type_filled_expect_no_field_left_default():
    share = Path(get_package_share_directory("airhockey_msgs")) / "msg"
    module = importlib.import_module("airhockey_msgs.msg")
    for path in share.glob("*.msg"):
        msg_type = getattr(module, path.stem)
        msg = ros_harness.fill_random(msg_type(), random.Random(0))
        default = msg_type()
        for name in msg.get_fields_and_field_types():
            assert getattr(msg, name) != getattr(default, name), f"{path.stem}.{name}"


def test_when_fill_seeded_expect_same_message():
    from airhockey_msgs.msg import GameState

    a = ros_harness.fill_random(GameState(), random.Random(5))
    b = ros_harness.fill_random(GameState(), random.Random(5))
    assert a == b


def test_when_ament_prefix_made_expect_executable_resolved_like_a_built_node(tmp_path, monkeypatch):
    from airhockey_bringup.resolve import find_executable

    script = tmp_path / "node.py"
    script.write_text("import sys\nprint('ran', sys.argv[1:])\n")
    prefix = ros_harness.make_ament_prefix(tmp_path / "prefix", "t_pkg", {"t_exe": script})
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(prefix))
    exe = find_executable("t_pkg", "t_exe")
    assert exe == prefix / "lib" / "t_pkg" / "t_exe"
    out = subprocess.run([str(exe), "--x"], capture_output=True, text=True, check=True)
    assert out.stdout == "ran ['--x']\n"


@pytest.mark.ros
def test_when_node_started_by_package_expect_name_namespace_params_applied(
    tmp_path, monkeypatch, ros_processes, ros_probe
):
    from std_msgs.msg import String

    dummy = {"dummy": ros_harness.NODES / "dummy_node.py"}
    prefix = ros_harness.make_ament_prefix(tmp_path / "prefix", "fake_nodes", dummy)
    monkeypatch.setenv("AMENT_PREFIX_PATH", f"{prefix}:{os.environ['AMENT_PREFIX_PATH']}")
    out = ros_probe.subscribe("/ns/chatter", String)
    child = ros_processes.start_node("fake_nodes", "dummy", "named", "/ns", {"text": "via index"})
    assert out.wait(1)[0].data == "via index"
    ros_probe.spin_until(
        lambda: "/ns/named" in {f"{ns.rstrip('/')}/{n}" for n, ns in _node_names(ros_probe)},
        15,
        "node /ns/named on the graph",
    )
    assert ros_processes.stop(child) == 0
    assert child.stopped_by == "SIGINT"
    assert "publishing 'via index' on /ns/chatter" in child.log_path.read_text()


def _node_names(probe: ros_harness.RosProbe) -> list[tuple[str, str]]:
    return probe.node.get_node_names_and_namespaces()


@pytest.mark.ros
def test_when_launcher_started_by_harness_expect_nodes_up_and_stopped_with_it(
    tmp_path, monkeypatch, ros_processes, ros_probe, ros_log_dir
):
    from std_msgs.msg import String

    dummy = {"dummy": ros_harness.NODES / "dummy_node.py"}
    prefix = ros_harness.make_ament_prefix(tmp_path / "prefix", "fake_nodes", dummy)
    monkeypatch.setenv("AMENT_PREFIX_PATH", f"{prefix}:{os.environ['AMENT_PREFIX_PATH']}")
    ros_processes.env["AMENT_PREFIX_PATH"] = os.environ["AMENT_PREFIX_PATH"]
    config = tmp_path / "config"
    config.mkdir()
    (config / "one.yaml").write_text(
        "nodes:\n  - {name: n, package: fake_nodes, executable: dummy, per_arm: true,"
        ' params: {text: "{arm}"}, ready_topic: "/{arm}/chatter"}\n'
    )
    left = ros_probe.subscribe("/left/chatter", String)
    right = ros_probe.subscribe("/right/chatter", String)
    launcher = ros_processes.start_launcher("one", config_dir=config)
    assert left.wait(1)[0].data == "left" and right.wait(1)[0].data == "right"
    assert ros_processes.stop(launcher) == 0
    (summary,) = (ros_log_dir / "runs").glob("*/run.json")
    assert "ended by SIGINT" in launcher.log_path.read_text()
    assert summary.read_text().count('"ended_by": "SIGINT"') == 2

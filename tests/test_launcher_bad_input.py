"""Launcher bad input: exit status 2 and exactly one clear line on stderr, nothing started."""

import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from ros_harness import NODES, REPO, make_ament_prefix

LAUNCH = REPO / "scripts" / "airhockey_launch.py"


def _launch(
    *args: str, prefix: Path | None = None, env: dict[str, str] | None = None
) -> subprocess.CompletedProcess:
    env = dict(os.environ if env is None else env)
    if prefix is not None:
        env["AMENT_PREFIX_PATH"] = f"{prefix}:{env.get('AMENT_PREFIX_PATH', '')}"
    return subprocess.run(
        [sys.executable, str(LAUNCH), *args],
        capture_output=True,
        text=True,
        env=env,
        timeout=60,
    )


def _one_error_line(result: subprocess.CompletedProcess) -> str:
    assert result.returncode == 2, result
    assert result.stdout == ""
    lines = result.stderr.splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("airhockey_launch: error: ")
    return lines[0]


def _profile(tmp_path: Path, body: str) -> Path:
    config = tmp_path / "config"
    config.mkdir(exist_ok=True)
    (config / "test.yaml").write_text(body)
    return config


NODE = """description: t
nodes:
  - name: n
    package: {package}
    executable: {executable}
"""


def test_when_profile_unknown_expect_one_line_naming_known_profiles():
    line = _one_error_line(_launch("no-such-profile"))
    assert "unknown profile 'no-such-profile'" in line
    assert "match" in line and "sim-only" in line


def test_when_package_missing_expect_one_line_naming_package(tmp_path):
    config = _profile(tmp_path, NODE.format(package="no_such_pkg", executable="x"))
    line = _one_error_line(_launch("test", "--config-dir", str(config)))
    assert "package 'no_such_pkg' not found" in line


def test_when_package_name_invalid_expect_one_line(tmp_path):
    config = _profile(tmp_path, NODE.format(package="'bad name'", executable="x"))
    line = _one_error_line(_launch("test", "--config-dir", str(config)))
    assert "'bad name' is not a valid ROS package name" in line


def test_when_executable_missing_expect_one_line_naming_executable(tmp_path):
    prefix = make_ament_prefix(
        tmp_path / "prefix", "fake_nodes", {"dummy": NODES / "dummy_node.py"}
    )
    config = _profile(tmp_path, NODE.format(package="fake_nodes", executable="no_such_exe"))
    line = _one_error_line(_launch("test", "--config-dir", str(config), prefix=prefix))
    assert "has no executable 'no_such_exe'" in line


@pytest.mark.parametrize(
    ("content", "expected"),
    [
        ("a: [1, 2\n", "not valid YAML at line"),
        ("- just\n- a list\n", "expected a mapping of node names"),
        ("/**:\n  parameters: {a: 1}\n", "needs a 'ros__parameters' mapping"),
    ],
)
def test_when_parameter_file_bad_expect_one_line_naming_it(tmp_path, content, expected):
    bad = tmp_path / "bad.yaml"
    bad.write_text(content)
    line = _one_error_line(_launch("sim-only", "--params", f"sim_bridge={bad}"))
    assert expected in line and str(bad) in line


def test_when_parameter_file_missing_expect_one_line(tmp_path):
    line = _one_error_line(_launch("sim-only", "--params", f"sim_bridge={tmp_path}/none.yaml"))
    assert "cannot read parameter file" in line


def test_when_profile_names_bad_parameter_file_expect_one_line(tmp_path):
    config = _profile(
        tmp_path, NODE.format(package="p", executable="e") + "    params_files: [p.yaml]\n"
    )
    (config / "p.yaml").write_text("{not: closed\n")
    line = _one_error_line(_launch("test", "--config-dir", str(config)))
    assert "p.yaml is not valid YAML" in line


def test_when_profile_has_unknown_key_expect_one_line(tmp_path):
    config = _profile(tmp_path, NODE.format(package="p", executable="e") + "    redy_topic: /x\n")
    line = _one_error_line(_launch("test", "--config-dir", str(config)))
    assert "unknown key(s) redy_topic" in line


def test_when_option_malformed_expect_one_line():
    assert "--params expects NODE=FILE" in _one_error_line(_launch("match", "--params", "x.yaml"))
    assert "--duration must be positive" in _one_error_line(_launch("match", "--duration", "-1"))
    assert "unrecognized arguments" in _one_error_line(_launch("match", "--bogus"))
    assert "unknown arm 'middle'" in _one_error_line(_launch("match", "--arms", "left,middle"))


def test_when_params_name_no_node_of_the_profile_expect_one_line_naming_the_nodes(tmp_path):
    good = tmp_path / "good.yaml"
    good.write_text("/**:\n  ros__parameters:\n    seed: 1\n")
    line = _one_error_line(_launch("match", "--params", f"nosuchnode={good}", "--dry-run"))
    assert "--params for 'nosuchnode': profile 'match' has no such node" in line
    assert "left/ik_node" in line and "sim_bridge" in line
    assert _launch("match", "--params", f"left/ik_node={good}", "--dry-run").returncode == 0


ALONE = """description: one real node per arm
nodes:
  - name: {node}
    package: {package}
    executable: {node}
    per_arm: true
    params: {{arm: "{{arm}}"}}
"""

# A real node given bad input at start: (package, node, its parameters, what its line says).
REFUSED = {
    "wrong_type": ("airhockey_ik", "ik_node", {"target_timeout": "abc"}, "expecting type 'DOUBLE'"),
    "out_of_range": ("airhockey_ik", "ik_node", {"target_timeout": -1.0}, "out of range"),
    "bogus_mode": ("airhockey_sim_bridge", "sim_bridge", {"mode": "bogus"}, "got 'bogus'"),
    "bogus_ik_mode": (
        "airhockey_ik",
        "ik_node",
        {"ik_mode": "fast"},
        "ik_mode must be one of paper, posture, got 'fast'",
    ),
    "corrupt_checkpoint": ("airhockey_policy", "policy_node", {"policy": "CORRUPT"}, "agent.pt"),
}


@pytest.mark.ros
@pytest.mark.parametrize("case", list(REFUSED))
def test_when_a_real_node_refuses_its_input_at_start_expect_exit_2_with_its_reason(
    tmp_path, ros_env, case
):
    package, node, params, expected = REFUSED[case]
    corrupt = tmp_path / "corrupt"
    corrupt.mkdir()
    (corrupt / "agent.json").write_text('{"format": "airhockey-policy/1", "strategy": "balanced"}')
    (corrupt / "agent.pt").write_bytes(os.urandom(4096))
    params = {k: str(corrupt) if v == "CORRUPT" else v for k, v in params.items()}
    config = _profile(tmp_path, ALONE.format(node=node, package=package))
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump({"/**": {"ros__parameters": params}}))
    argv = ["test", "--config-dir", str(config), "--arms", "left", "--params", f"{node}={bad}"]
    result = _launch(*argv, "--log-dir", str(tmp_path / "runs"), env=ros_env)
    assert result.returncode == 2, result
    (line,) = result.stderr.splitlines()
    assert line.startswith(f"airhockey_launch: error: left/{node} refused its input: {node}: ")
    assert expected in line, line


def test_when_help_expect_profiles_and_options_listed():
    result = _launch("--help")
    assert result.returncode == 0
    for word in ("match", "sim-only", "--params", "--duration", "--log-dir", "--arms"):
        assert word in result.stdout


def test_when_match_dry_run_expect_installed_executables_in_order_and_namespaced():
    result = _launch("match", "--dry-run")
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    labels = [line.split(":", 1)[0] for line in lines]
    assert labels == [
        "sim_bridge",
        "left/ik_node",
        "right/ik_node",
        "left/policy_node",
        "right/policy_node",
    ]
    for line in lines:
        exe = Path(line.split()[1])
        assert exe.is_file() and os.access(exe, os.X_OK), line
    assert "-r __ns:=/right" in lines[2]


def test_when_installed_launcher_run_like_ros2_run_expect_same_cli():
    from airhockey_bringup.resolve import find_executable

    exe = find_executable("airhockey_bringup", "airhockey_launch")
    result = subprocess.run([str(exe), "nope"], capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    assert result.stderr.startswith("airhockey_launch: error: unknown profile 'nope'")

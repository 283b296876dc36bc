"""Workspace: wheel repair, setup failing with the step named, env.sh, package layout."""

import importlib.util
import os
import re
import subprocess
import sysconfig
from pathlib import Path

import pytest
from ros_harness import REPO

_spec = importlib.util.spec_from_file_location("repair", REPO / "scripts" / "repair_ros_wheels.py")
repair_ros_wheels = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(repair_ros_wheels)

BUILDER_CMAKE = """set(_include "/opt/python/cp311-cp311/include/python3.11")
set(_site "/opt/python/cp311-cp311/lib/python3.11/site-packages/rosidl_generator_py")
"""


def _cmake(prefix: Path, package: str, text: str) -> Path:
    path = prefix / "share" / package / "cmake" / f"{package}Export.cmake"
    path.parent.mkdir(parents=True)
    path.write_text(text)
    return path


def test_when_cmake_names_builder_paths_expect_this_interpreters_paths(tmp_path):
    broken = _cmake(tmp_path, "rosidl_generator_py", BUILDER_CMAKE)
    clean = _cmake(tmp_path, "other", 'set(x "/usr/include")\n')
    assert repair_ros_wheels.repair(tmp_path) == 1
    text = broken.read_text()
    assert "/opt/python" not in text
    assert sysconfig.get_paths()["include"] in text
    assert f"{sysconfig.get_paths()['purelib']}/rosidl_generator_py" in text
    assert clean.read_text() == 'set(x "/usr/include")\n'
    assert not list(tmp_path.rglob("*.tmp"))


def test_when_repair_runs_twice_expect_second_run_changes_nothing(tmp_path):
    path = _cmake(tmp_path, "pkg", BUILDER_CMAKE)
    repair_ros_wheels.repair(tmp_path)
    first = path.read_text()
    assert repair_ros_wheels.repair(tmp_path) == 0
    assert path.read_text() == first


def test_when_builder_path_unrecognised_expect_stop_naming_the_file(tmp_path):
    path = _cmake(tmp_path, "pkg", 'set(py "/opt/python/cp311-cp311/bin/python3")\n')
    with pytest.raises(SystemExit, match=r"unrecognised builder path left in .*pkgExport\.cmake"):
        repair_ros_wheels.repair(tmp_path)
    assert "/opt/python" in path.read_text()  # left as it was, not half-written


def _fake_root(tmp_path: Path, venv_python: str | None) -> Path:
    root = tmp_path / "repo"
    (root / "scripts").mkdir(parents=True)
    (root / "scripts" / "setup.sh").write_text((REPO / "scripts" / "setup.sh").read_text())
    (root / "requirements.lock").write_text("")
    (root / "requirements.txt").write_text("")
    if venv_python is not None:
        python = root / ".venv" / "bin" / "python"
        python.parent.mkdir(parents=True)
        python.write_text(venv_python)
        python.chmod(0o755)
    return root


def _setup(root: Path, **env: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        ["bash", str(root / "scripts" / "setup.sh")],
        capture_output=True,
        text=True,
        env={**os.environ, **env},
        timeout=60,
    )


def test_when_dependency_install_fails_expect_setup_stops_naming_that_step(tmp_path):
    root = _fake_root(tmp_path, "#!/bin/sh\necho 'ERROR: no network' >&2\nexit 1\n")
    result = _setup(root)
    assert result.returncode != 0
    assert "[setup] FAILED at step: install pinned dependencies" in result.stderr
    assert not (root / ".venv" / ".deps-stamp").exists()
    assert "colcon" not in result.stdout


def test_when_interpreter_missing_expect_setup_stops_naming_that_step(tmp_path):
    root = _fake_root(tmp_path, None)
    result = _setup(root, AIRHOCKEY_PYTHON="python3.11-does-not-exist")
    assert result.returncode != 0
    assert "python3.11-does-not-exist not found" in result.stderr
    assert "FAILED at step: create venv" in result.stderr


def test_when_env_sh_sourced_expect_loopback_discovery_fastrtps_and_install():
    script = (
        f"source {REPO}/ros2_ws/env.sh && echo $ROS_AUTOMATIC_DISCOVERY_RANGE $RMW_IMPLEMENTATION"
        " && python -c 'import airhockey_msgs.msg, airhockey_bringup.interfaces; print(1)'"
    )
    result = subprocess.run(["bash", "-c", script], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    assert result.stdout.split() == ["LOCALHOST", "rmw_fastrtps_cpp", "1"]


PACKAGES = sorted(p.parent for p in (REPO / "src").glob("*/package.xml"))


@pytest.mark.parametrize("package", PACKAGES, ids=lambda p: p.name)
def test_when_package_in_src_expect_format_3_and_scripts_in_lib_pkg(package: Path):
    xml = (package / "package.xml").read_text()
    assert '<package format="3">' in xml
    assert f"<name>{package.name}</name>" in xml
    build_type = re.search(r"<build_type>(\w+)</build_type>", xml).group(1)
    if build_type == "ament_python":
        cfg = (package / "setup.cfg").read_text()
        assert f"script_dir=$base/lib/{package.name}" in cfg
        assert f"install_scripts=$base/lib/{package.name}" in cfg
        assert (package / "resource" / package.name).is_file()
    else:
        assert build_type == "ament_cmake"
        assert (package / "CMakeLists.txt").is_file()

"""Shared pytest fixtures: the topic-level ROS harness (API documented in tests/ros_harness.py)."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import pytest
import ros_harness


@pytest.hookimpl(wrapper=True, tryfirst=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo):
    """Keep each phase's report on the item, so fixtures can tell at teardown if the test failed."""
    report = yield
    setattr(item, f"rep_{report.when}", report)
    return report


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Topic-level tests run real node processes over DDS on a shared 2-core machine, where
    discovery and scheduling timing vary: each gets one retry (pytest-rerunfailures). A retry is
    reported ("rerun" in the summary), so flakiness stays visible instead of failing CI at
    random."""
    for item in items:
        if item.get_closest_marker("ros") and not item.get_closest_marker("flaky"):
            item.add_marker(pytest.mark.flaky(reruns=1))


def _failed(request: pytest.FixtureRequest) -> bool:
    return any(
        getattr(getattr(request.node, f"rep_{when}", None), "failed", False)
        for when in ("setup", "call")
    )


@pytest.fixture
def ros_domain(monkeypatch: pytest.MonkeyPatch) -> Iterator[int]:
    if "AIRHOCKEY_ROOT" not in os.environ:
        pytest.fail("ROS tests need the workspace: source ros2_ws/env.sh (or run `make test`)")
    lease = ros_harness.claim_domain()
    monkeypatch.setenv("ROS_DOMAIN_ID", str(lease.domain_id))
    try:
        yield lease.domain_id
    finally:
        lease.release()


@pytest.fixture
def ros_log_dir(tmp_path: Path) -> Path:
    path = tmp_path / "ros_logs"
    path.mkdir()
    return path


@pytest.fixture
def ros_env(ros_domain: int, ros_log_dir: Path) -> dict[str, str]:
    from airhockey_bringup.processes import child_env

    return child_env({"ROS_DOMAIN_ID": str(ros_domain), "ROS_LOG_DIR": str(ros_log_dir)})


@pytest.fixture
def ros_processes(
    request: pytest.FixtureRequest, ros_env: dict[str, str], ros_log_dir: Path
) -> Iterator[ros_harness.ProcessGroup]:
    group = ros_harness.ProcessGroup(env=ros_env, log_dir=ros_log_dir)
    try:
        yield group
    finally:
        group.stop_all()
        if _failed(request):
            import sys

            print(f"===== node logs ({ros_log_dir})\n{group.logs()}", file=sys.stderr)


@pytest.fixture
def ros_probe(ros_domain: int) -> Iterator[ros_harness.RosProbe]:
    probe = ros_harness.RosProbe(ros_domain)
    try:
        yield probe
    finally:
        probe.close()

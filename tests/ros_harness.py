"""Topic-level test harness: real node processes, one ROS domain and one log folder per test.

Fixtures (registered by tests/conftest.py; all function-scoped):

``ros_domain -> int``
    A ROS_DOMAIN_ID no other test on this machine holds right now (a file lock per id under
    /tmp/airhockey-ros-domains, ids 1..101 and 215..232). It is exported as ROS_DOMAIN_ID for the
    test, so child processes and the in-test probe share it.
``ros_log_dir -> Path``
    The test's log folder (``tmp_path/ros_logs``); each process logs to ``<label>.log`` there and
    ROS_LOG_DIR points at it.
``ros_env -> dict[str, str]``
    The environment for children: ours (source ros2_ws/env.sh first; `make test` does) plus the
    domain, the log folder, LOCALHOST discovery and unbuffered output. Use it for any subprocess
    that talks ROS (e.g. the launcher).
``ros_processes -> ProcessGroup``
    Starts node processes; all are stopped at teardown (SIGINT, SIGTERM after 5 s, SIGKILL after 5
    s more) and, if the test failed, every process's log is printed (shown under "Captured stderr
    teardown"). Methods:

    - ``start_script(path, *args, label=None, name=None, namespace="", params=None)``: run a Python
      node script with the venv interpreter; ``name``/``namespace`` become ``__node``/``__ns``
      remaps and ``params`` (a dict) a ``--params-file``.
    - ``start_node(package, executable, name, namespace="", params=None)``: like ``ros2 run``
      (resolved through the ament index, as the launcher does).
    - ``start(label, argv)``: any command line.
    - ``start_launcher(profile, *args, config_dir=None)``: the launcher for a profile, its run
      folder under ``<log dir>/runs`` (given more time to stop: it stops its own nodes); the nodes'
      logs are part of the failure dump.
    - ``stop(child) -> int``: stop one now (same escalation); returns its exit code.
    - ``assert_alive()``: fail with the logs of any process that already exited.
``ros_probe -> RosProbe``
    An rclpy node inside the test process (own context, same domain) to observe and drive the
    nodes. Every wait spins the probe and raises ``HarnessTimeout`` (an AssertionError) with a
    clear message when its timeout passes; there are no fixed sleeps.

    - ``subscribe(topic, msg_type, qos=STATE_QOS) -> Collector`` with ``.messages``, ``.last``,
      ``.wait(count=1, timeout=15.0) -> list`` and ``.wait_for_publishers(count=1)`` (matched
      with this subscription: the gate before a peer publishes something volatile).
    - ``publisher(topic, msg_type, qos=STATE_QOS)``; ``wait_for_subscribers(publisher, count=1)``.
    - ``wait_for_publishers(topic, count=1, timeout=15.0)``: gate on the ROS graph.
    - ``call(service, srv_type, request, timeout=15.0) -> response``, once the server is up.
    - ``spin_until(predicate, timeout, what)``: spin until ``predicate()`` is true.

Helpers: ``make_ament_prefix(root, package, {exe: script})`` installs test node scripts as a package
in a throw-away ament prefix (put it first on AMENT_PREFIX_PATH) so that they resolve exactly like
built nodes; ``fill_random(msg, random.Random(seed))`` sets every field of a message to a seeded
non-default value; ``write_params(path, dict)`` writes a ROS parameter file; ``NODES`` is the
folder of the test-only node scripts (tests/nodes).

Example::

    def test_when_echo_runs_expect_message_back(ros_processes, ros_probe):
        ros_processes.start_script(NODES / "echo_node.py", name="echo", namespace="/echo")
        out = ros_probe.subscribe("/echo/out/PuckState", PuckState)
        pub = ros_probe.publisher("/echo/in/PuckState", PuckState)
        ros_probe.wait_for_subscribers(pub)  # volatile QoS: both directions must be matched
        out.wait_for_publishers()
        pub.publish(PuckState(tracked=True))
        assert out.wait(1)[0].tracked
"""

from __future__ import annotations

import random
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from airhockey_bringup.domains import DOMAIN_IDS, LOCK_DIR, DomainLease, claim_domain, try_claim
from airhockey_bringup.processes import ChildProcess, StopPolicy

from airhockey_bringup import processes

__all__ = ["DOMAIN_IDS", "LOCK_DIR", "DomainLease", "claim_domain", "try_claim"]  # re-exported
REPO = Path(__file__).resolve().parent.parent
NODES = REPO / "tests" / "nodes"
LAUNCHER_STOP = StopPolicy(sigint_timeout=15.0, sigterm_timeout=5.0)


_INT_RANGES = {
    "int8": (-128, 127),
    "uint8": (0, 255),
    "int16": (-(2**15), 2**15 - 1),
    "uint16": (0, 2**16 - 1),
    "int32": (-(2**31), 2**31 - 1),
    "uint32": (0, 2**32 - 1),
    "int64": (-(2**63), 2**63 - 1),
    "uint64": (0, 2**64 - 1),
}


def _random_value(slot_type: Any, rng: random.Random, current: Any) -> Any:
    from rosidl_parser import definition as d

    if isinstance(slot_type, d.NamespacedType):
        fill_random(current, rng)
        return current
    if isinstance(slot_type, d.AbstractGenericString):
        return "".join(rng.choice("abcxyz/_019") for _ in range(rng.randint(1, 12)))
    if isinstance(slot_type, d.AbstractNestedType):
        size = slot_type.size if isinstance(slot_type, d.Array) else rng.randint(1, 4)
        element = slot_type.value_type
        if isinstance(element, d.NamespacedType):
            template = type(current[0]) if len(current) else None
            if template is None:
                return current  # sequences of messages: no type at hand; not used by our msgs
            return [_random_value(element, rng, template()) for _ in range(size)]
        return [_random_value(element, rng, None) for _ in range(size)]
    name = slot_type.typename
    if name in ("double", "float", "long double"):
        return round(rng.uniform(-100.0, 100.0), 3)
    if name == "boolean":
        return True  # the non-default value, so a dropped field shows
    if name in _INT_RANGES:
        low, high = _INT_RANGES[name]
        return rng.randint(max(low, -1000), min(high, 100000)) or 1
    if name in ("octet", "char"):
        return bytes([rng.randint(1, 255)]) if name == "octet" else rng.randint(1, 127)
    raise TypeError(f"no random value for {name}")


def fill_random(msg: Any, rng: random.Random) -> Any:
    """Set every field of `msg` (recursively) to a seeded, non-default value; returns `msg`."""
    for (field_name, _), slot_type in zip(
        msg.get_fields_and_field_types().items(), msg.SLOT_TYPES, strict=True
    ):
        setattr(msg, field_name, _random_value(slot_type, rng, getattr(msg, field_name)))
    return msg


class HarnessTimeout(AssertionError):
    """A wait of the harness ran out of time."""


def make_ament_prefix(root: Path, package: str, executables: dict[str, Path]) -> Path:
    """An ament prefix with `package` registered and each script as ``lib/<package>/<exe>``.

    Each executable is a wrapper whose shebang is this interpreter, like a colcon console script.
    """
    marker = root / "share" / "ament_index" / "resource_index" / "packages" / package
    marker.parent.mkdir(parents=True, exist_ok=True)
    marker.touch()
    lib = root / "lib" / package
    lib.mkdir(parents=True, exist_ok=True)
    for exe, script in executables.items():
        wrapper = lib / exe
        wrapper.write_text(
            f"#!{sys.executable}\nimport runpy, sys\nsys.argv[0] = {str(script)!r}\n"
            f"runpy.run_path({str(script)!r}, run_name='__main__')\n"
        )
        wrapper.chmod(0o755)
    return root


def write_params(path: Path, params: dict[str, Any]) -> Path:
    """A ROS 2 parameter file that applies to any node name."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.safe_dump({"/**": {"ros__parameters": params}}))
    return path


@dataclass
class ProcessGroup:
    """The node processes of one test."""

    env: dict[str, str]
    log_dir: Path
    stop_policy: StopPolicy = field(default_factory=StopPolicy)
    children: list[ChildProcess] = field(default_factory=list)
    _launchers: list[ChildProcess] = field(default_factory=list)

    def start(self, label: str, argv: list[str]) -> ChildProcess:
        log = self.log_dir / f"{label.strip('/').replace('/', '.')}.log"
        child = processes.start(label, argv, log, self.env)
        self.children.append(child)
        return child

    def _ros_args(
        self, label: str, name: str | None, namespace: str, params: dict | None
    ) -> list[str]:
        args = []
        if name:
            args += ["-r", f"__node:={name}"]
        if namespace:
            args += ["-r", f"__ns:={namespace}"]
        if params:
            file = write_params(self.log_dir / "params" / f"{label.replace('/', '.')}.yaml", params)
            args += ["--params-file", str(file)]
        return ["--ros-args", *args] if args else []

    def start_script(
        self,
        path: Path | str,
        *args: str,
        label: str | None = None,
        name: str | None = None,
        namespace: str = "",
        params: dict | None = None,
    ) -> ChildProcess:
        label = label or f"{namespace.strip('/')}/{name or Path(path).stem}".strip("/")
        argv = [sys.executable, str(path), *args, *self._ros_args(label, name, namespace, params)]
        return self.start(label, argv)

    def start_node(
        self,
        package: str,
        executable: str,
        name: str,
        namespace: str = "",
        params: dict | None = None,
    ) -> ChildProcess:
        from airhockey_bringup.resolve import find_executable

        label = f"{namespace.strip('/')}/{name}".strip("/")
        exe = find_executable(package, executable)
        return self.start(label, [str(exe), *self._ros_args(label, name, namespace, params)])

    def start_launcher(
        self, profile: str, *args: str, config_dir: Path | None = None
    ) -> ChildProcess:
        """Run scripts/airhockey_launch.py for `profile`; its run folder is under log_dir/runs."""
        argv = [sys.executable, str(REPO / "scripts" / "airhockey_launch.py"), profile]
        if config_dir is not None:
            argv += ["--config-dir", str(config_dir)]
        argv += ["--log-dir", str(self.log_dir / "runs"), *args]
        child = self.start(f"launcher.{profile}", argv)
        self._launchers.append(child)
        return child

    def _policy(self, child: ChildProcess) -> StopPolicy:
        # A launcher needs up to 10 s itself to stop stubborn nodes; never kill it before that.
        return LAUNCHER_STOP if child in self._launchers else self.stop_policy

    def stop(self, child: ChildProcess) -> int:
        processes.stop_all([child], self._policy(child))
        return child.popen.returncode

    def stop_all(self) -> None:
        ordered = list(reversed(self.children))
        processes.stop_all([c for c in ordered if c in self._launchers], LAUNCHER_STOP)
        processes.stop_all([c for c in ordered if c not in self._launchers], self.stop_policy)

    def logs(self) -> str:
        parts = []
        for child in self.children:
            parts.append(
                f"----- {child.label} (pid {child.pid}, code {child.poll()}, "
                f"ended by {child.stopped_by}) {child.log_path}\n{child.log_tail()}"
            )
        for log in sorted((self.log_dir / "runs").glob("*/*.log")):
            if log.name != "launcher.log":
                parts.append(
                    f"----- launched node {log}\n{log.read_text(errors='replace')[-4000:]}"
                )
        return "\n".join(parts)

    def assert_alive(self) -> None:
        dead = [c for c in self.children if not c.alive()]
        if dead:
            names = ", ".join(f"{c.label} (code {c.poll()})" for c in dead)
            raise AssertionError(f"process(es) exited: {names}\n{self.logs()}")


class Collector:
    """Messages received on one subscription, in arrival order."""

    def __init__(self, probe: RosProbe, topic: str) -> None:
        self.probe = probe
        self.topic = topic
        self.messages: list[Any] = []
        self.subscription: Any = None

    def wait_for_publishers(self, count: int = 1, timeout: float = 15.0) -> None:
        """Until `count` publishers are matched with this subscription (not just on the graph)."""
        self.probe.spin_until(
            lambda: self.subscription.get_publisher_count() >= count,
            timeout,
            f"{count} publisher(s) matched on {self.topic}",
        )

    def __call__(self, msg: Any) -> None:
        self.messages.append(msg)

    @property
    def last(self) -> Any:
        return self.messages[-1] if self.messages else None

    def wait(self, count: int = 1, timeout: float = 15.0) -> list[Any]:
        self.probe.spin_until(
            lambda: len(self.messages) >= count,
            timeout,
            lambda: f"{count} message(s) on {self.topic} (got {len(self.messages)})",
        )
        return self.messages


class RosProbe:
    """An rclpy node in the test process, in the test's domain."""

    def __init__(self, domain_id: int, name: str = "test_probe") -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions

        self.context = rclpy.Context()
        rclpy.init(
            context=self.context,
            domain_id=domain_id,
            signal_handler_options=SignalHandlerOptions.NO,
        )
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._keep: list[Any] = []

    def close(self) -> None:
        import rclpy

        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)

    def spin_until(
        self, predicate: Callable[[], bool], timeout: float, what: str | Callable[[], str]
    ) -> None:
        """Spin until `predicate()`; `what` (text or a function giving it) names it on timeout."""
        deadline = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() >= deadline:
                text = what() if callable(what) else what
                raise HarnessTimeout(f"timed out after {timeout:g} s waiting for {text}")
            self.executor.spin_once(timeout_sec=0.02)

    def subscribe(self, topic: str, msg_type: type, qos: Any = None) -> Collector:
        from airhockey_bringup.interfaces import STATE_QOS

        collector = Collector(self, topic)
        collector.subscription = self.node.create_subscription(
            msg_type, topic, collector, qos or STATE_QOS
        )
        return collector

    def publisher(self, topic: str, msg_type: type, qos: Any = None) -> Any:
        from airhockey_bringup.interfaces import STATE_QOS

        return self.node.create_publisher(msg_type, topic, qos or STATE_QOS)

    def wait_for_subscribers(self, publisher: Any, count: int = 1, timeout: float = 15.0) -> None:
        self.spin_until(
            lambda: publisher.get_subscription_count() >= count,
            timeout,
            f"{count} subscriber(s) of {publisher.topic_name}",
        )

    def wait_for_publishers(self, topic: str, count: int = 1, timeout: float = 15.0) -> None:
        self.spin_until(
            lambda: self.node.count_publishers(topic) >= count,
            timeout,
            f"{count} publisher(s) of {topic}",
        )

    def call(self, service: str, srv_type: type, request: Any, timeout: float = 15.0) -> Any:
        client = self.node.create_client(srv_type, service)
        self._keep.append(client)
        self.spin_until(client.service_is_ready, timeout, f"service {service}")
        future = client.call_async(request)
        self.spin_until(future.done, timeout, f"response of {service}")
        return future.result()

"""Child processes of the launcher and the test harness: start in an own process group, stop by
escalation SIGINT -> SIGTERM -> SIGKILL (the `ros2 launch` timings, 5 s each).

Each child gets its own session (process group) so a signal reaches the whole tree, e.g. both
`ros2 run` and the node it execs, and so a Ctrl-C in the terminal is handled by the launcher
alone (which then stops the children in order). No rclpy in here.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path


@dataclass(frozen=True)
class StopPolicy:
    """Seconds to wait after SIGINT and after SIGTERM before escalating."""

    sigint_timeout: float = 5.0
    sigterm_timeout: float = 5.0


@dataclass
class ChildProcess:
    """A running node process and where its output goes."""

    label: str
    argv: list[str]
    log_path: Path
    popen: subprocess.Popen = field(repr=False)
    stopped_by: str | None = None  # signal name that ended it during stop(), or "exited"

    @property
    def pid(self) -> int:
        return self.popen.pid

    def poll(self) -> int | None:
        return self.popen.poll()

    def alive(self) -> bool:
        return self.popen.poll() is None

    def signal_group(self, sig: signal.Signals) -> None:
        """Send `sig` to the child's process group; a group already gone is fine."""
        with contextlib.suppress(ProcessLookupError):
            os.killpg(self.popen.pid, sig)

    def log_tail(self, max_chars: int = 4000) -> str:
        try:
            text = self.log_path.read_text(errors="replace")
        except OSError as exc:
            return f"<no log: {exc}>"
        return text[-max_chars:]


def child_env(extra: Mapping[str, str] | None = None) -> dict[str, str]:
    """The environment of every child: ours, confined to loopback, unbuffered output."""
    env = dict(os.environ)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["PYTHONUNBUFFERED"] = "1"
    env["RCUTILS_LOGGING_BUFFERED_STREAM"] = "0"
    if extra:
        env.update(extra)
    return env


def _default_sigint() -> None:
    """In the child before exec: SIGINT back to its default. A launcher started in the
    background by a non-interactive shell inherits SIGINT as ignored, and so would every node
    (Python then installs no KeyboardInterrupt handler), making the SIGINT stop step a no-op."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def start(
    label: str, argv: Sequence[str], log_path: Path, env: Mapping[str, str] | None = None
) -> ChildProcess:
    """Start `argv` in its own session with stdout and stderr into `log_path`."""
    log_path.parent.mkdir(parents=True, exist_ok=True)
    with open(log_path, "ab") as log:
        popen = subprocess.Popen(
            list(argv),
            stdin=subprocess.DEVNULL,
            stdout=log,
            stderr=subprocess.STDOUT,
            env=dict(env) if env is not None else child_env(),
            start_new_session=True,
            preexec_fn=_default_sigint,
        )
    return ChildProcess(label=label, argv=list(argv), log_path=log_path, popen=popen)


def _wait_all(children: Iterable[ChildProcess], timeout: float) -> None:
    deadline = time.monotonic() + timeout
    for child in children:
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            return
        try:
            child.popen.wait(timeout=remaining)
        except subprocess.TimeoutExpired:
            return


def stop_all(children: Sequence[ChildProcess], policy: StopPolicy = StopPolicy()) -> None:
    """Stop all children together: SIGINT, then SIGTERM, then SIGKILL for those still running.

    Records on each child which signal ended it. Children that already exited are left as they
    are (stopped_by="exited"). Reaps every process it signalled.
    """
    steps = (
        (signal.SIGINT, policy.sigint_timeout),
        (signal.SIGTERM, policy.sigterm_timeout),
        (signal.SIGKILL, None),
    )
    for child in children:
        if not child.alive() and child.stopped_by is None:
            child.stopped_by = "exited"
    running = [c for c in children if c.alive()]
    for sig, timeout in steps:
        pending = [c for c in children if c.alive()]
        if not pending:
            break
        for child in pending:
            child.signal_group(sig)
        if timeout is None:
            for child in pending:
                child.popen.wait()
        else:
            _wait_all(pending, timeout)
        for child in pending:
            if not child.alive():
                child.stopped_by = sig.name
    # A group may keep grandchildren after its leader exited (e.g. `ros2 run` and its node). Only
    # groups whose leader ran a moment ago: an id reaped long ago may belong to someone else now.
    for child in running:
        child.signal_group(signal.SIGKILL)

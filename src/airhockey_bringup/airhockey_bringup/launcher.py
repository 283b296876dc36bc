"""The launcher: start a profile's nodes one by one, supervise them, stop them in escalation.

Per run: a folder ``<log-dir>/<timestamp>/`` with ``launcher.log``, one ``<label>.log`` per node
(``left.ik_node.log``: its stdout and stderr), the generated parameter files under ``params/``,
ROS's own log files under ``ros/`` and ``run.json`` (what ran, how each node ended). Nodes start
in profile order; a node with ``ready_topic`` must show up on the ROS graph as a publisher of that
topic before the next one starts.

Exit status: 0 after a requested stop (SIGINT/SIGTERM, --duration over, or a node with
``on_exit: shutdown`` finished cleanly); 1 when a node died unexpectedly or never became ready;
2 for bad input, reported as one line on stderr: an unknown profile, a missing package or
executable, a bad parameter file, ``--params`` for a node the profile does not have, or a node
that exits with status 2, the nodes' own code for refusing their input (a parameter of the
wrong type or out of range, a policy that does not load); the line is then the node's last line,
its one-line reason.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import signal
import sys
import time
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

import yaml
from airhockey_description.files import atomic_write_text

from airhockey_bringup import processes
from airhockey_bringup.interfaces import ARMS
from airhockey_bringup.processes import ChildProcess, StopPolicy
from airhockey_bringup.profiles import (
    NodeSpec,
    Profile,
    ProfileError,
    available_profiles,
    check_params_file,
    default_config_dir,
    load_profile,
)
from airhockey_bringup.resolve import ResolveError, command_line

PROG = "airhockey_launch"
EXIT_OK, EXIT_NODE_FAILED, EXIT_BAD_INPUT = 0, 1, 2


@dataclass
class LaunchOptions:
    profile: str
    config_dir: Path = field(default_factory=default_config_dir)
    arms: tuple[str, ...] = ARMS
    log_root: Path = field(default_factory=lambda: default_log_root())
    extra_params: dict[str, list[Path]] = field(default_factory=dict)  # label or name -> files
    duration: float | None = None  # s; None: until SIGINT/SIGTERM
    ready_timeout: float | None = None  # overrides every node's ready_timeout
    stop: StopPolicy = field(default_factory=StopPolicy)
    dry_run: bool = False


def default_log_root() -> Path:
    return Path(os.environ.get("AIRHOCKEY_ROOT", ".")) / "runs"


def make_run_dir(root: Path) -> Path:
    """A fresh ``root/<UTC timestamp>[-n]`` folder."""
    stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%SZ")
    root.mkdir(parents=True, exist_ok=True)
    for n in range(1000):
        path = root / (stamp if n == 0 else f"{stamp}-{n}")
        try:
            path.mkdir()
            return path
        except FileExistsError:
            continue
    raise RuntimeError(f"cannot create a run folder under {root}")


class Launcher:
    """One run of one profile. `run()` returns the exit status."""

    def __init__(self, profile: Profile, options: LaunchOptions) -> None:
        check_params_targets(profile, options.extra_params)
        self.profile = profile
        self.options = options
        self.children: list[tuple[NodeSpec, ChildProcess]] = []
        self.run_dir: Path | None = None
        self._stop_requested = False
        self._log_file = None
        self._culprit: ChildProcess | None = None  # the node whose exit or silence failed the run

    # -- output --------------------------------------------------------------------------------
    def say(self, text: str) -> None:
        """Report to stdout and launcher.log; a closed stdout must never stop the shutdown."""
        line = f"[launch] {text}"
        with contextlib.suppress(OSError):  # e.g. BrokenPipeError when piped into `head`
            print(line, flush=True)
        if self._log_file is not None:
            self._log_file.write(line + "\n")
            self._log_file.flush()

    # -- preparation ---------------------------------------------------------------------------
    def _params_files(self, spec: NodeSpec, run_dir: Path | None) -> list[Path]:
        files = list(spec.params_files)
        if spec.params and run_dir is not None:
            path = run_dir / "params" / f"{spec.label.replace('/', '.')}.yaml"
            path.parent.mkdir(exist_ok=True)
            atomic_write_text(path, yaml.safe_dump({"/**": {"ros__parameters": spec.params}}))
            files.append(path)
        elif spec.params:
            files.append(Path(f"<params of {spec.label}>"))
        files += self.options.extra_params.get(spec.name, [])
        if spec.label != spec.name:  # equal outside the arm namespaces: already added
            files += self.options.extra_params.get(spec.label, [])
        return files

    def commands(self, run_dir: Path | None) -> list[list[str]]:
        """Command lines of all nodes; raises ResolveError before anything has started."""
        return [command_line(s, self._params_files(s, run_dir)) for s in self.profile.nodes]

    # -- running -------------------------------------------------------------------------------
    def _on_signal(self, signum: int, _frame: object) -> None:
        if not self._stop_requested:
            self.say(f"received {signal.Signals(signum).name}: stopping")
        self._stop_requested = True

    def run(self) -> int:
        if self.options.dry_run:
            for spec, argv in zip(self.profile.nodes, self.commands(None), strict=True):
                print(f"{spec.label}: {' '.join(argv)}")
            return EXIT_OK
        self.run_dir = make_run_dir(self.options.log_root)
        argvs = self.commands(self.run_dir)
        self._log_file = open(self.run_dir / "launcher.log", "a")  # noqa: SIM115 (closed in finally)
        previous = {s: signal.signal(s, self._on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
        status, reason = EXIT_NODE_FAILED, "not started"
        try:
            self.say(f"profile {self.profile.name}: {len(argvs)} node(s); logs in {self.run_dir}")
            status, reason = self._start_and_supervise(argvs)
        finally:
            self._shutdown()
            for sig, handler in previous.items():
                signal.signal(sig, handler)
            self._write_summary(status, reason)
            self.say(f"exit {status}: {reason}")
            if status == EXIT_BAD_INPUT:
                with contextlib.suppress(OSError):
                    print(f"{PROG}: error: {reason}", file=sys.stderr)
            elif self._culprit is not None:
                tail = self._culprit.log_tail(2000).rstrip().splitlines()[-10:]
                with contextlib.suppress(OSError):
                    print(
                        f"last lines of {self._culprit.log_path}:",
                        *tail,
                        sep="\n  ",
                        file=sys.stderr,
                    )
            self._log_file.close()
        return status

    def _start_and_supervise(self, argvs: list[list[str]]) -> tuple[int, str]:
        import rclpy
        from rclpy.signals import SignalHandlerOptions

        from airhockey_bringup.readiness import wait_for_publisher

        context = rclpy.Context()
        rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
        try:
            graph = rclpy.create_node("_airhockey_launcher", context=context)
            for spec, argv in zip(self.profile.nodes, argvs, strict=True):
                if self._stop_requested:
                    return EXIT_OK, "stopped during start-up"
                assert self.run_dir is not None
                log = self.run_dir / f"{spec.label.replace('/', '.')}.log"
                env = processes.child_env({"ROS_LOG_DIR": str(self.run_dir / "ros")})
                child = processes.start(spec.label, argv, log, env)
                self.children.append((spec, child))
                self.say(f"started {spec.label} (pid {child.pid}): {' '.join(argv)}")
                if spec.ready_topic is None:
                    continue
                timeout = self.options.ready_timeout or spec.ready_timeout
                fqn = f"{spec.namespace}/{spec.name}"
                ready = wait_for_publisher(
                    graph,
                    spec.ready_topic,
                    timeout,
                    from_node=fqn,
                    abort=lambda: (
                        self._stop_requested or any(not c.alive() for _, c in self.children)
                    ),
                )
                outcome = self._exit_outcome()
                if outcome is not None:
                    return outcome
                if ready:
                    self.say(f"{spec.label} ready: publishes {spec.ready_topic}")
                elif not self._stop_requested:
                    self._culprit = child
                    return EXIT_NODE_FAILED, (
                        f"{spec.label} not ready: no publisher of {spec.ready_topic} "
                        f"after {timeout:g} s (log {child.log_path})"
                    )
            graph.destroy_node()
        finally:
            rclpy.shutdown(context=context)
        return self._supervise()

    def _exit_outcome(self) -> tuple[int, str] | None:
        """What the first node that has exited means for the run; None while all run.

        Any exit before a stop is unexpected, except a clean one of an ``on_exit: shutdown`` node.
        """
        for spec, child in self.children:
            code = child.poll()
            if code is None:
                continue
            child.stopped_by = "exited"
            if spec.on_exit == "shutdown" and code == 0:
                return EXIT_OK, f"{spec.label} finished"
            if code == EXIT_BAD_INPUT:
                return EXIT_BAD_INPUT, (
                    f"{spec.label} refused its input: {last_line(child)} (log {child.log_path})"
                )
            self._culprit = child
            return EXIT_NODE_FAILED, (
                f"{spec.label} exited unexpectedly with code {code} (log {child.log_path})"
            )
        return None

    def _supervise(self) -> tuple[int, str]:
        if self._stop_requested:
            return EXIT_OK, "stop requested"
        self.say("all nodes started")
        end = None if self.options.duration is None else time.monotonic() + self.options.duration
        while not self._stop_requested:
            outcome = self._exit_outcome()
            if outcome is not None:
                return outcome
            if end is not None and time.monotonic() >= end:
                return EXIT_OK, f"duration of {self.options.duration:g} s over"
            time.sleep(0.1)
        return EXIT_OK, "stop requested"

    def _shutdown(self) -> None:
        running = [c for _, c in self.children if c.alive()]
        if running:
            self.say(f"stopping {len(running)} node(s): SIGINT, then SIGTERM, then SIGKILL")
        processes.stop_all([c for _, c in reversed(self.children)], self.options.stop)
        for _, child in self.children:
            self.say(f"{child.label}: code {child.poll()}, ended by {child.stopped_by}")

    def _write_summary(self, status: int, reason: str) -> None:
        if self.run_dir is None:
            return
        summary = {
            "profile": self.profile.name,
            "exit_status": status,
            "reason": reason,
            "nodes": [
                {
                    "label": c.label,
                    "argv": c.argv,
                    "pid": c.pid,
                    "returncode": c.poll(),
                    "ended_by": c.stopped_by,
                    "log": str(c.log_path),
                }
                for _, c in self.children
            ],
        }
        atomic_write_text(self.run_dir / "run.json", json.dumps(summary, indent=2) + "\n")


def last_line(child: ChildProcess) -> str:
    """The last non-empty line of a node's output: a node that refuses its input says why in
    one line just before it exits."""
    lines = [line.strip() for line in child.log_tail().splitlines() if line.strip()]
    return lines[-1] if lines else "<no output>"


def check_params_targets(profile: Profile, extra_params: dict[str, list[Path]]) -> None:
    """Raise ProfileError for a ``--params`` target that is no node name or label of the
    profile: such a file would silently apply to nothing."""
    known = {s.name for s in profile.nodes} | {s.label for s in profile.nodes}
    unknown = sorted(set(extra_params) - known)
    if unknown:
        raise ProfileError(
            f"--params for {', '.join(map(repr, unknown))}: profile {profile.name!r} has no "
            f"such node (names or labels: {', '.join(sorted(known))})"
        )


# -- command line ------------------------------------------------------------------------------
class _OneLineParser(argparse.ArgumentParser):
    """Usage errors as one line on stderr, exit status 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see --help)\n")


def _profiles_epilog(config_dir: Path) -> str:
    lines = [f"profiles (in {config_dir}):"]
    for name, _path in available_profiles(config_dir).items():
        try:
            description = load_profile(name, config_dir).description
        except ProfileError as exc:
            description = f"<broken: {exc}>"
        lines.append(f"  {name:<12} {description}")
    return "\n".join(lines)


def build_parser(config_dir: Path) -> argparse.ArgumentParser:
    parser = _OneLineParser(
        prog=PROG,
        description="Start the airhockey stack node by node (like `ros2 run` per node).",
        epilog=_profiles_epilog(config_dir),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("profile", help="profile name (see the list below)")
    parser.add_argument("--config-dir", type=Path, default=config_dir, help="profile folder")
    parser.add_argument(
        "--arms", default=",".join(ARMS), help="comma-separated arms for per-arm nodes"
    )
    parser.add_argument(
        "--params",
        action="append",
        default=[],
        metavar="NODE=FILE",
        help="extra ROS parameter file for a node (name, e.g. ik_node, or label, left/ik_node)",
    )
    parser.add_argument("--log-dir", type=Path, default=None, help="parent of the run folder")
    parser.add_argument("--duration", type=float, default=None, help="stop after S seconds")
    parser.add_argument("--ready-timeout", type=float, default=None, help="readiness timeout, s")
    parser.add_argument("--sigint-timeout", type=float, default=5.0, help="s before SIGTERM")
    parser.add_argument("--sigterm-timeout", type=float, default=5.0, help="s before SIGKILL")
    parser.add_argument("--dry-run", action="store_true", help="print the command lines only")
    return parser


def parse_options(argv: list[str]) -> LaunchOptions:
    """Options from the command line; raises ProfileError for bad values."""
    pre = argparse.ArgumentParser(add_help=False)
    pre.add_argument("--config-dir", type=Path, default=default_config_dir())
    known, _ = pre.parse_known_args(argv)
    args = build_parser(known.config_dir).parse_args(argv)
    extra: dict[str, list[Path]] = {}
    for item in args.params:
        node, sep, file = item.partition("=")
        if not sep or not node or not file:
            raise ProfileError(f"--params expects NODE=FILE, got {item!r}")
        path = Path(file).resolve()
        check_params_file(path)
        extra.setdefault(node, []).append(path)
    for value, what in ((args.duration, "--duration"), (args.ready_timeout, "--ready-timeout")):
        if value is not None and not value > 0:
            raise ProfileError(f"{what} must be positive, got {value:g}")
    return LaunchOptions(
        profile=args.profile,
        config_dir=args.config_dir,
        arms=tuple(a for a in args.arms.split(",") if a),
        log_root=args.log_dir or default_log_root(),
        extra_params=extra,
        duration=args.duration,
        ready_timeout=args.ready_timeout,
        stop=StopPolicy(args.sigint_timeout, args.sigterm_timeout),
        dry_run=args.dry_run,
    )


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    try:
        options = parse_options(argv)
        profile = load_profile(options.profile, options.config_dir, options.arms)
        launcher = Launcher(profile, options)
        launcher.commands(None)  # resolve every executable before anything starts
    except (ProfileError, ResolveError) as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    return launcher.run()

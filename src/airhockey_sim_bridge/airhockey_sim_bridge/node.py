"""sim_bridge: the tournament simulation (MatchEnv) served over ROS 2; a thin shell.

Per control step it publishes, per arm, the joint states (filtered velocities), the puck in the
arm's robot frame and the opponent's mallet, then /game_state and /clock, all stamped with the
sim time of the measurement; it applies each arm's JointCommand for one step (checked by
command_check: a bad one is refused with a logged reason and a SafetyStatus on
/<arm>/bridge_status, and the arm holds). Which command a step uses and when the step runs is
decided by the inbox (lockstep) or the pacer (realtime); see inbox.py and pacing.py. When a match
ends the report goes to /match_report and the log (and `report_path`); SIGINT or SIGTERM ends the
node cleanly: the report of the match so far is logged/written and the MCAP recording finished.

Parameters: see config.PARAMETERS (all read-only, logged at start) and config/sim_bridge.yaml.
"""

from __future__ import annotations

import json
import signal
import sys
import time
from functools import partial
from typing import Any

from airhockey_description.files import atomic_write_text
from airhockey_description.frames import Side
from airhockey_description.rejections import RejectionLog
from airhockey_description.types import ArmObservation
from geometry_msgs.msg import PointStamped
from rcl_interfaces.msg import ParameterDescriptor, ParameterType
from rclpy.node import Node
from rclpy.publisher import Publisher
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool

from airhockey_bringup import interfaces
from airhockey_msgs.msg import GameState, JointCommand, MatchReport, PuckState, SafetyStatus
from airhockey_msgs.srv import ResetMatch, StepSim

from . import conversions as conv
from .command_check import Rejection
from .config import PARAMETERS, BridgeConfig, ConfigError, Parameter, bridge_config
from .inbox import CommandInbox
from .mailbox import CommandMailbox
from .pacing import RealTimePacer
from .recording import McapRecorder
from .sim.match import MatchEnv
from .sim.rules import ResetReason
from .sim.scene import CONTROL_DT

EXIT_BAD_CONFIG = 2
IDLE_WAIT = 0.1  # s: longest spin between checks of the stop flag, pause and deadlines
REOFFER_PERIOD = 0.5  # s: lockstep re-publishes the observation until every arm has answered once
_STEP_NS = round(CONTROL_DT * 1e9)


def _descriptor(parameter: Parameter) -> ParameterDescriptor:
    value = parameter.default
    if isinstance(value, bool):
        kind = ParameterType.PARAMETER_BOOL
    elif isinstance(value, int):
        kind = ParameterType.PARAMETER_INTEGER
    elif isinstance(value, float):
        kind = ParameterType.PARAMETER_DOUBLE
    elif isinstance(value, str):
        kind = ParameterType.PARAMETER_STRING
    else:
        kind = {
            str: ParameterType.PARAMETER_STRING_ARRAY,
            int: ParameterType.PARAMETER_INTEGER_ARRAY,
            float: ParameterType.PARAMETER_DOUBLE_ARRAY,
        }[type(value[0])]
    return ParameterDescriptor(type=kind, description=parameter.description, read_only=True)


class SimBridgeNode(Node):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__("sim_bridge", **kwargs)
        values = {}
        for parameter in PARAMETERS:
            try:
                values[parameter.name] = self.declare_parameter(
                    parameter.name, parameter.default, _descriptor(parameter)
                ).value
            except Exception as exc:  # wrong type in a parameter file: say which one
                raise ConfigError(f"parameter {parameter.name}: {exc}") from exc
        self.config: BridgeConfig = bridge_config(values)
        self.get_logger().info(
            "parameters: " + ", ".join(f"{name}={value!r}" for name, value in values.items())
        )
        cfg = self.config
        self.env = MatchEnv(cfg.match, seed=cfg.seed)
        self.inbox = CommandInbox(cfg.lockstep, cfg.controlled_arms, cfg.lockstep_timeout)
        self.pacer = RealTimePacer(CONTROL_DT / cfg.real_time_factor, cfg.max_lag)
        self.paused = cfg.start_paused
        self.done = False  # exit_on_match_end fired
        self.rejections = {side: RejectionLog(self.get_logger().warning) for side in Side}
        self._unmatched = {side: RejectionLog(self.get_logger().warning) for side in Side}
        self._faulted = dict.fromkeys(Side, False)  # last status sent was a rejection
        self._reported = False
        self._record_offset_ns = 0  # keeps recording log times increasing across resets
        self._last_ns = 0
        self._republish_at = 0.0
        self._out: dict[object, Any] = {}  # one reused message per published topic
        self._match_started: float | None = None  # perf_counter at the match's first step
        self._physics_s = 0.0  # wall time spent inside MatchEnv.step this match

        state, latched = interfaces.STATE_QOS, interfaces.LATCHED_QOS
        self._topics: dict[str, type] = {}
        self._clock = self._publisher(interfaces.CLOCK, Clock, state)
        self._game = self._publisher(interfaces.GAME_STATE, GameState, latched)
        self._report_pub = self._publisher(interfaces.MATCH_REPORT, MatchReport, latched)
        self._arm_pubs: dict[Side, tuple[Publisher, ...]] = {}
        self._status_pubs: dict[Side, Publisher] = {}
        for side in Side:
            self._arm_pubs[side] = (
                self._publisher(interfaces.joint_states(side), JointState, state),
                self._publisher(interfaces.puck(side), PuckState, state),
                self._publisher(interfaces.opponent_mallet(side), PointStamped, state),
            )
            self._status_pubs[side] = self._publisher(
                interfaces.bridge_status(side), SafetyStatus, latched
            )
            if cfg.lockstep:  # a command may make the step due: its callback wakes the loop
                self.create_subscription(
                    JointCommand,
                    interfaces.joint_command(side),
                    partial(self._on_command, side),
                    state,
                )
        # realtime: commands are dated by their arrival, drained before each step (mailbox.py)
        self._mailbox = None
        if not cfg.lockstep:
            self._mailbox = CommandMailbox(f"{self.get_name()}_commands", state, self.context)
        self.create_service(ResetMatch, interfaces.SIM_RESET, self._on_reset)
        self.create_service(SetBool, interfaces.SIM_PAUSE, self._on_pause)
        self.create_service(StepSim, interfaces.SIM_STEP, self._on_step)
        self.recorder = None
        if cfg.record_mcap:
            try:
                self.recorder = McapRecorder(cfg.record_mcap, self._topics)
            except OSError as exc:
                raise ConfigError(f"record_mcap: cannot write {cfg.record_mcap!r}: {exc}") from exc
        for side in Side:
            self._emit(self._status_pubs[side], conv.status_msg(None, conv.to_time(0)), 0)
        # The state MatchEnv(seed) starts in, as in the in-process evaluation (a second reset
        # without a seed would place a different first puck than `seed` does there).
        self._last = (self.env.reset(seed=cfg.seed), self.env.status())

    def start(self) -> None:
        """Publish the first state and start the clock; call once the node is in its executor,
        so that no answer to this first observation can arrive before it listens."""
        self._publish(*self._last)
        self.pacer.restart(time.monotonic())

    # -- publishing ----------------------------------------------------------------------------

    def _publisher(self, topic: str, msg_type: type, qos: Any) -> Publisher:
        self._topics[topic] = msg_type
        return self.create_publisher(msg_type, topic, qos)

    def _emit(self, pub: Publisher, msg: Any, ns: int, record: bool = True) -> None:
        pub.publish(msg)
        if record and self.recorder is not None:
            self.recorder.write(pub.topic_name, msg, self._record_offset_ns + ns, ns)

    def _fill(self, key: object, build: Any, *args: Any) -> Any:
        """`build(*args, out)` into this topic's reused message (made on first use)."""
        msg = self._out[key] = build(*args, self._out.get(key))
        return msg

    def _publish(self, observations: dict[Side, ArmObservation], game: Any, record: bool = True):
        ns = conv.stamp_ns(observations[Side.LEFT].time)
        stamp = conv.to_time(ns)
        self._last_ns = ns
        self._emit(self._clock, self._fill("clock", conv.clock_msg, stamp), ns, record)
        for side, (joints, puck, opponent) in self._arm_pubs.items():
            obs = observations[side]
            msg = self._fill((side, "joints"), conv.joint_state_msg, obs, stamp)
            self._emit(joints, msg, ns, record)
            msg = self._fill((side, "puck"), conv.puck_msg, obs, side, stamp)
            self._emit(puck, msg, ns, record)
            msg = self._fill((side, "opponent"), conv.opponent_msg, obs, side, stamp)
            self._emit(opponent, msg, ns, record)
        self._emit(self._game, self._fill("game", conv.game_state_msg, game, stamp), ns, record)
        now = time.monotonic()
        self.inbox.published(ns, now)
        self._republish_at = now + REOFFER_PERIOD

    # -- commands ------------------------------------------------------------------------------

    def _collect(self) -> None:
        """Realtime: hand the commands received since the last call to the inbox."""
        if self._mailbox is not None:
            for side, msg, arrived, sent in self._mailbox.drain():
                self._on_command(side, msg, arrived, sent)

    def _on_command(
        self,
        side: Side,
        msg: JointCommand,
        arrived: float | None = None,
        sent: float | None = None,
    ) -> None:
        now = time.monotonic() if arrived is None else arrived
        checked = conv.command_from_msg(msg)
        ns = conv.from_time(msg.header.stamp)
        if isinstance(checked, Rejection):
            self._reject(side, checked, msg)
            self.inbox.put(side, None, ns, now, sent)
            return
        if self._faulted[side]:
            self._faulted[side] = False
            self._emit(self._status_pubs[side], conv.status_msg(None, msg.header.stamp), ns)
        if not self.config.lockstep and not self.inbox.knows(ns):
            self._unmatched[side].reject(
                "stamp",
                f"{side.value} command stamped {ns / 1e9:.3f} s answers no observation the "
                "bridge published (stamp it with the joint state it answers): it moves the "
                "arm, its response time is unknown",
            )
        self.inbox.put(side, checked, ns, now, sent)

    def _reject(self, side: Side, rejection: Rejection, msg: JointCommand) -> None:
        """Count and report every rejection; log each arm, kind and joint at most once a second."""
        self._faulted[side] = True
        ns = conv.from_time(msg.header.stamp)
        self._emit(self._status_pubs[side], conv.status_msg(rejection, msg.header.stamp), ns)
        self.rejections[side].reject(
            (int(rejection.fault), rejection.joint),
            f"rejected {side.value} command (stamp {ns / 1e9:.3f}): {rejection.reason}; holding",
        )

    # -- stepping ------------------------------------------------------------------------------

    def _step(self, due: float | None = None) -> None:
        """One control step; `due`: when realtime pacing wanted it (a late arm is charged its
        wait until then, not the bridge's own delay past it)."""
        self._collect()
        taken = self.inbox.take(time.monotonic(), due)
        for side in taken.late:
            if self.config.lockstep:
                self.get_logger().warning(
                    f"step {self.env.step_count}: no {side.value} command within "
                    f"{self.config.lockstep_timeout} s; holding "
                    f"({self.inbox.counters[side].late} late)"
                )
        times = None
        if not self.config.lockstep:  # realtime: a late answer is late in sim time too
            rtf = self.config.real_time_factor
            times = {s: r * rtf for s, r in taken.response.items() if r is not None}
        started = time.perf_counter()
        if self.env.step_count == 0:
            self._match_started = started
        result = self.env.step(taken.commands, times)
        self._physics_s += time.perf_counter() - started
        self._last = (result.observations, result.game)
        self._publish(*self._last)
        events = result.events
        if events.reset_reason is not None and events.reset_reason is not ResetReason.NONE:
            game = result.game
            self.get_logger().info(
                f"step {game.step}: {events.reset_reason.name.lower()}, score "
                f"{game.score[Side.LEFT]}:{game.score[Side.RIGHT]}"
            )
        if events.match_over:
            self._finish_match()

    def advance(self) -> float:
        """Run a step if one is due; seconds until something needs doing again."""
        if self.paused or self.env.match_over:
            return IDLE_WAIT
        now = time.monotonic()
        if self.config.lockstep:
            if self.inbox.ready(now):
                self._step()
                return 0.0
            if not self.inbox.started():  # nodes still coming up: re-offer the observation
                if now >= self._republish_at:
                    self._publish(*self._last, record=False)
                return IDLE_WAIT
            return self.inbox.seconds_to_deadline(now)
        remaining = self.pacer.remaining(now)
        if remaining > 0:
            return remaining
        self._step(due=now + remaining)
        self.pacer.stepped(now)
        return self.pacer.remaining(time.monotonic())

    # -- match report --------------------------------------------------------------------------

    def report(self) -> dict:
        report = self.env.report()
        wall = 0.0 if self._match_started is None else time.perf_counter() - self._match_started
        report["bridge"] = {
            "mode": self.config.mode,
            "seed": self.config.seed,
            "pacing_resyncs": self.pacer.resyncs,
            "wall_time_s": wall,  # first step to now (or to the end of the match)
            "physics_time_s": self._physics_s,
            "steps_per_wall_s": report["steps"] / wall if wall > 0 else 0.0,
            "arms": {
                side.value: {"rejected_commands": self.rejections[side].count, **counters.summary()}
                for side, counters in self.inbox.counters.items()
            },
        }
        return report

    def _write_report(self, report: dict) -> None:
        self.get_logger().info("match report: " + json.dumps(report, sort_keys=True))
        if self.config.report_path:
            text = json.dumps(report, indent=2, sort_keys=True) + "\n"
            atomic_write_text(self.config.report_path, text)

    def _finish_match(self) -> None:
        report = self.report()
        self._reported = True
        stamp = conv.to_time(self._last_ns)
        self._emit(self._report_pub, conv.match_report_msg(report, stamp), self._last_ns)
        self._write_report(report)
        arms = report["arms"]
        self.get_logger().info(
            f"match over after {report['steps']} steps: winner {report['winner']}, score "
            f"{arms['left']['score']}:{arms['right']['score']}"
        )
        if self.config.exit_on_match_end:
            self.done = True

    def close(self) -> None:
        """End of the process: the report of an unfinished match, then finish the recording."""
        if self._mailbox is not None:
            self._mailbox.close()
        if not self._reported:
            self._write_report(self.report())
        if self.recorder is not None:
            path = self.recorder.close()
            self.get_logger().info(f"recording closed: {path} ({self.recorder.messages} messages)")

    # -- services ------------------------------------------------------------------------------

    def _on_reset(self, request: ResetMatch.Request, response: ResetMatch.Response):
        try:
            kwargs = conv.reset_arguments(request)
        except ValueError as exc:
            response.success, response.message = False, f"reset refused: {exc}"
            self.get_logger().warning(response.message)
            return response
        self._record_offset_ns += self._last_ns + _STEP_NS
        observations = self.env.reset(**kwargs)
        self.env.last_reset_reason = ResetReason.REQUESTED
        self._collect()  # commands of the old match: dropped with the rest
        self.inbox.forget()
        self._reported = False
        self._match_started, self._physics_s = None, 0.0
        self._last = (observations, self.env.status())
        self._publish(*self._last)
        self.pacer.restart(time.monotonic())
        puck = self.env.puck_state().position
        response.success = True
        response.message = (
            f"match reset (random streams continue from seed {self.config.seed}), puck at "
            f"({puck[0]:.3f}, {puck[1]:.3f})"
        )
        self.get_logger().info(response.message)
        return response

    def _on_pause(self, request: SetBool.Request, response: SetBool.Response):
        self.paused = bool(request.data)
        if not self.paused:
            self.pacer.restart(time.monotonic())
        response.success = True
        response.message = "paused" if self.paused else "running"
        self.get_logger().info(f"simulation {response.message} at step {self.env.step_count}")
        return response

    def _on_step(self, request: StepSim.Request, response: StepSim.Response):
        if not self.paused:
            response.success, response.message = False, "not paused: pause first (/sim/pause)"
        elif self.env.match_over:
            response.success, response.message = False, "the match is over: reset first"
        else:
            steps = 0
            while steps < request.steps and not self.env.match_over:
                self._step()
                steps += 1
            response.success = True
            response.message = f"stepped {steps}" + (" (match over)" if self.env.match_over else "")
        response.step = self.env.step_count
        return response


def make_executor() -> Any:
    """rclpy's events executor where available: one spin costs ~0.1 ms instead of 1-2 ms with
    the wait-set based SingleThreadedExecutor, which dominated the lockstep step time. Both run
    every callback in this thread."""
    try:
        from rclpy.experimental import EventsExecutor
    except ImportError:
        from rclpy.executors import SingleThreadedExecutor

        return SingleThreadedExecutor()
    return EventsExecutor()


def main(args: list[str] | None = None) -> None:
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop: list[int] = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda number, _frame: stop.append(number))
    try:
        node = SimBridgeNode()
    except ConfigError as exc:
        print(f"sim_bridge: {exc}", file=sys.stderr, flush=True)
        rclpy.try_shutdown()
        sys.exit(EXIT_BAD_CONFIG)
    executor = make_executor()
    executor.add_node(node)
    node.start()
    try:
        while not stop and not node.done:
            executor.spin_once(timeout_sec=min(max(node.advance(), 0.0), IDLE_WAIT))
    finally:
        node.close()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()

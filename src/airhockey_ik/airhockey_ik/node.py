"""ik_node: one arm's IK and command guard as a ROS 2 node (thin shell around `IkCycle`).

Subscribes ``/<arm>/mallet_target`` and ``/<arm>/joint_states``; for every valid joint state it
publishes one ``/<arm>/joint_command`` stamped with that joint state's stamp (so latency can be
measured end to end) and, when it changes (and once a second), ``/<arm>/safety_status``.
It starts by holding the measured position and never sends a default or zero command; without
joint states it publishes nothing (a dead bridge means silence, not blind commands; targets
arriving then give a NO_JOINT_STATE status). A target
older than ``target_timeout`` on the steady clock gives a decelerated hold. A latched guard
fault holds until ``/<arm>/ik/reset_fault`` (std_srvs/Trigger); ``/<arm>/ik/go_home``
(std_srvs/Trigger) returns the arm to the home posture along a jerk-limited trajectory
(homing.py), refused with the reason while a fault is latched or where the path would break a
constraint.

Parameters (read-only, logged at start): ``arm`` (left | right; default: the namespace),
``target_timeout`` (s), ``soft_limit_gain`` (1/s), ``box_margin`` (m), ``weights``
(paper | singular_values), ``ik_mode`` (paper | posture: the IK step, see ik.py),
``lockstep`` (answer each joint state with the target made from it, waiting up to
``lockstep_wait`` s; see lockstep.py) and the limits actually enforced
(``limits.*``, informational).
"""

from __future__ import annotations

import sys
import time
from typing import Any

from airhockey_description.limits import CARTESIAN, IIWA14, JOINT_NAMES
from airhockey_description.rejections import RejectionLog, first_words
from airhockey_description.workspaces import PAPER_WEIGHTS
from rcl_interfaces.msg import (
    FloatingPointRange,
    ParameterDescriptor,
    ParameterType,
)
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from airhockey_bringup import interfaces
from airhockey_ik.arm import guard_configs
from airhockey_ik.guard import GuardResult, SafetyStatus
from airhockey_ik.homing import HomingError
from airhockey_ik.ik import check_ik_mode
from airhockey_ik.ik_cycle import (
    IkCycle,
    IkCycleConfig,
    RejectedInput,
    check_frame,
    match_joints,
)
from airhockey_ik.lockstep import LockstepGate
from airhockey_msgs.msg import JointCommand, MalletTarget
from airhockey_msgs.msg import SafetyStatus as SafetyStatusMsg

EXIT_BAD_CONFIG = 2
STATUS_REPEAT = 1.0  # s of steady time between repeats of an unchanged safety status
LOCKSTEP_POLL = 0.005  # s of steady time between checks of a held joint state's wait


class ConfigError(RuntimeError):
    """The node cannot start with these parameters."""


def _range(lo: float, hi: float) -> list[FloatingPointRange]:
    return [FloatingPointRange(from_value=lo, to_value=hi, step=0.0)]


class IkNode(Node):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__("ik_node", **kwargs)
        arm = self._param("arm", "", ParameterType.PARAMETER_STRING, "left | right (empty: ns)")
        timeout = self._param(
            "target_timeout", 0.1, ParameterType.PARAMETER_DOUBLE,
            "s (steady clock) after which a target is stale: decelerate to hold", _range(0.02, 1.0),
        )  # fmt: skip
        gain = self._param(
            "soft_limit_gain", 20.0, ParameterType.PARAMETER_DOUBLE,
            "1/s; joint velocity bound k x distance to the 95 % position bound", _range(1.0, 45.0),
        )  # fmt: skip
        margin = self._param(
            "box_margin", 0.003, ParameterType.PARAMETER_DOUBLE,
            "m; targets kept this far inside the end-effector constraint box", _range(0.0, 0.02),
        )  # fmt: skip
        weights = self._param(
            "weights", "paper", ParameterType.PARAMETER_STRING,
            "IK weights: paper (0.25, 0.25, 0.5) | singular_values",
        )  # fmt: skip
        ik_mode = self._param(
            "ik_mode", "paper", ParameterType.PARAMETER_STRING,
            "IK step: paper (the paper's) | posture (height first, null-space posture control "
            "for a faster forward mallet)",
        )  # fmt: skip
        lockstep = self._param(
            "lockstep", False, ParameterType.PARAMETER_BOOL,
            "answer each joint state with the target stamped with its stamp (waits up to "
            "lockstep_wait): reproducible matches with the sim bridge in lockstep",
        )  # fmt: skip
        lockstep_wait = self._param(
            "lockstep_wait", 0.5, ParameterType.PARAMETER_DOUBLE,
            "s (steady clock) a joint state waits for its target in lockstep; keep it below the "
            "bridge's lockstep_timeout", _range(0.02, 5.0),
        )  # fmt: skip
        self._declare_limits()

        self.arm = arm or self.get_namespace().strip("/")
        if self.arm not in interfaces.ARMS:
            raise ConfigError(
                f"cannot tell the arm: set parameter arm or use namespace /left or /right "
                f"(got arm={arm!r}, namespace={self.get_namespace()!r})"
            )
        self.frame = interfaces.base_frame(self.arm)
        if weights not in ("paper", "singular_values"):
            raise ConfigError(f"weights must be paper or singular_values, got {weights!r}")
        w = PAPER_WEIGHTS if weights == "paper" else None
        try:
            check_ik_mode(ik_mode)
        except ValueError as exc:
            raise ConfigError(str(exc)) from None
        guards = guard_configs(weights=w, soft_limit_gain=gain, box_margin=margin, ik_mode=ik_mode)
        try:
            self.cycle = IkCycle(config=IkCycleConfig(target_timeout=timeout, guard=guards))
        except ValueError as exc:
            raise ConfigError(str(exc)) from exc
        self.get_logger().info(
            f"arm={self.arm} target_timeout={timeout} soft_limit_gain={gain} "
            f"box_margin={margin} weights={weights} ik_mode={ik_mode} lockstep={lockstep} "
            f"lockstep_wait={lockstep_wait}; limits: position 95 % "
            f"{[round(v, 4) for v in IIWA14.position_constraint.tolist()]} rad, velocity 95 % "
            f"{[round(v, 4) for v in IIWA14.velocity_constraint.tolist()]} rad/s, ee x > "
            f"{CARTESIAN.ee_x_min}, |y| < {CARTESIAN.ee_y_abs_max}, {CARTESIAN.ee_z_min} < z < "
            f"{CARTESIAN.ee_z_max}, elbow/wrist z > {CARTESIAN.link_z_min} m"
        )
        self._last_status: tuple[int, bool, bool] | None = None
        self._status_time = -float("inf")
        self._joint_state_time = -float("inf")  # steady time of the last valid joint state
        self.rejections = RejectionLog(self.get_logger().warning)
        qos = interfaces.STATE_QOS
        self._cmd_pub = self.create_publisher(JointCommand, interfaces.joint_command(self.arm), qos)
        self._status_pub = self.create_publisher(
            SafetyStatusMsg, interfaces.safety_status(self.arm), interfaces.LATCHED_QOS
        )
        self.create_subscription(
            MalletTarget, interfaces.mallet_target(self.arm), self._on_target, qos
        )
        self.create_subscription(
            JointState, interfaces.joint_states(self.arm), self._on_joint_state, qos
        )
        self.create_service(Trigger, interfaces.ik_reset_fault(self.arm), self._on_reset_fault)
        self.create_service(Trigger, interfaces.ik_go_home(self.arm), self._on_go_home)
        self._gate: LockstepGate | None = None
        if lockstep:
            self._gate = LockstepGate(lockstep_wait)
            steady = Clock(clock_type=ClockType.STEADY_TIME)
            self.create_timer(LOCKSTEP_POLL, self._on_lockstep_poll, clock=steady)

    # -- parameters -----------------------------------------------------------------------------

    def _param(
        self, name: str, default: Any, kind: int, text: str, ranges: list | None = None
    ) -> Any:
        descriptor = ParameterDescriptor(type=kind, description=text, read_only=True)
        if ranges:
            descriptor.floating_point_range = ranges
        return self.declare_parameter(name, default, descriptor).value

    def _declare_limits(self) -> None:
        """The enforced limits as read-only parameters, so `ros2 param get` shows them."""
        array = ParameterType.PARAMETER_DOUBLE_ARRAY
        for name, values, text in (
            ("limits.joint_names", list(JOINT_NAMES), "joint order of the arrays below"),
            ("limits.position", IIWA14.position_constraint.tolist(), "rad, 95 % bound"),
            ("limits.velocity", IIWA14.velocity_constraint.tolist(), "rad/s, 95 % bound"),
            ("limits.acceleration", IIWA14.acceleration.tolist(), "rad/s^2"),
        ):
            kind = ParameterType.PARAMETER_STRING_ARRAY if name.endswith("names") else array
            self._param(name, values, kind, text)

    # -- callbacks ------------------------------------------------------------------------------

    def _on_target(self, msg: MalletTarget) -> None:
        now = time.monotonic()
        try:
            check_frame(msg.header.frame_id, self.frame)
            self.cycle.on_target((msg.position.x, msg.position.y), msg.strategy, now)
        except RejectedInput as exc:
            self._reject(exc, msg.header.stamp, "target rejected: ")
            return  # the rejection is this target's status
        released = None if self._gate is None else self._gate.target(_ns(msg.header.stamp))
        if released is not None:
            self._answer(*released)
            return  # a held joint state answered: the bridge is there
        age = now - self._joint_state_time
        if age > self.cycle.config.target_timeout:  # targets but no bridge: say so, send nothing
            text = "no joint state yet" if self._joint_state_time < 0 else f"{age:.2f} s old"
            self._publish_status(
                msg.header.stamp, SafetyStatus.NO_JOINT_STATE,
                f"joint state {text}: no command sent", self.cycle.arm.latched,
            )  # fmt: skip

    def _on_joint_state(self, msg: JointState) -> None:
        try:
            q, qd = match_joints(msg.name, msg.position, msg.velocity)
        except RejectedInput as exc:
            self._reject(exc, msg.header.stamp)
            return  # no command: the bridge keeps holding the last one
        self._joint_state_time = time.monotonic()
        if self._gate is not None:
            ns = _ns(msg.header.stamp)
            again = self._gate.repeat(ns)
            if again is not None:
                self._cmd_pub.publish(again)
                return
            held = (q, qd, msg.header.stamp)
            if self._gate.joint_state(held, ns, self._joint_state_time) is None:
                return  # answered once its target arrives, or when the wait is over
        self._answer(q, qd, msg.header.stamp)

    def _on_lockstep_poll(self) -> None:
        assert self._gate is not None
        released = self._gate.expired(time.monotonic())
        if released is not None:
            self._answer(*released)

    def _answer(self, q: Any, qd: Any, stamp: Any) -> None:
        """The one command for a joint state (and its safety status)."""
        result = self.cycle.on_joint_state(q, qd, time.monotonic())
        out = JointCommand()
        out.header.stamp = stamp
        out.header.frame_id = self.frame
        out.name = list(JOINT_NAMES)
        out.position = result.command.position.tolist()
        out.velocity = result.command.velocity.tolist()
        self._cmd_pub.publish(out)
        if self._gate is not None:
            self._gate.answered(_ns(stamp), out)
        self._publish_result(stamp, result)

    def _on_reset_fault(self, _request: Trigger.Request, response: Trigger.Response):
        was_latched = self.cycle.reset_fault()
        response.success = True
        response.message = "fault cleared" if was_latched else "no fault was latched"
        self.get_logger().info(f"reset_fault: {response.message}")
        return response

    def _on_go_home(self, _request: Trigger.Request, response: Trigger.Response):
        try:
            trajectory = self.cycle.go_home()
        except HomingError as exc:
            response.success, response.message = False, f"not going home: {exc}"
            self.get_logger().warning(f"go_home: {response.message}")
            return response
        response.success = True
        response.message = f"going home: {trajectory.duration:.2f} s, {len(trajectory)} cycles"
        self.get_logger().info(f"go_home: {response.message}")
        return response

    # -- status and logging ---------------------------------------------------------------------

    def _publish_result(self, stamp: Any, result: GuardResult) -> None:
        was = self._last_status[:2] if self._last_status is not None else None
        newly_latched = result.latched and was != (int(result.status), True)
        self._publish_status(
            stamp, result.status, result.message, result.latched, result.joint, result.value,
            result.bound,
        )  # fmt: skip
        if newly_latched:
            self.get_logger().error(result.message)

    def _publish_status(
        self,
        stamp: Any,
        status: SafetyStatus,
        message: str,
        latched: bool,
        joint: str = "",
        value: float = 0.0,
        bound: float = 0.0,
        logged: bool = False,
    ) -> None:
        """Publish when the status changes, and at least once a second while it does not.

        An OK status with a message (a target clamped to the workspace) counts as a change too.
        `logged`: a rejection the caller has just logged (at most once a second per kind):
        published as it is, without a second log line.
        """
        key = (int(status), bool(latched), bool(message))
        now = time.monotonic()
        if not logged:
            if key == self._last_status and now - self._status_time < STATUS_REPEAT:
                return
            if key != self._last_status and status != SafetyStatus.OK:
                self.get_logger().warning(f"safety status {status.name}: {message}")
        self._last_status, self._status_time = key, now
        msg = SafetyStatusMsg()
        msg.header.stamp = stamp
        msg.status = int(status)
        msg.joint = joint
        msg.value = float(value)
        msg.bound = float(bound)
        msg.latched = bool(latched)
        msg.message = message
        self._status_pub.publish(msg)

    def _reject(self, exc: RejectedInput, stamp: Any, prefix: str = "") -> None:
        """Count every rejection; log each kind (its reason's first three words) at most once a
        second and publish the reason on safety_status with it: a flood of bad messages costs
        one line and one status a second per kind, and a new kind shows at once."""
        reason = str(exc)
        if self.rejections.reject(first_words(reason, 3), f"rejected input: {reason}"):
            self._publish_status(
                stamp, _rejection_status(exc), prefix + reason, self.cycle.arm.latched, logged=True
            )


def _rejection_status(exc: RejectedInput) -> SafetyStatus:
    """The status code of a rejected message: non-finite values, or malformed otherwise."""
    return (
        SafetyStatus.NONFINITE_INPUT if "not finite" in str(exc) else SafetyStatus.MALFORMED_COMMAND
    )


def _ns(stamp: Any) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def main(args: list[str] | None = None) -> None:
    import rclpy
    from rclpy.exceptions import ParameterException
    from rclpy.executors import ExternalShutdownException

    rclpy.init(args=args)
    try:
        node = IkNode()
    except (ConfigError, ParameterException) as exc:  # one clear line, not a traceback
        print(f"ik_node: {exc}", file=sys.stderr, flush=True)
        rclpy.try_shutdown()
        sys.exit(EXIT_BAD_CONFIG)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        if rclpy.ok():
            raise
        # SIGINT shut the context down while a callback was publishing: a clean stop.
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()

"""policy_node: one arm's policy as a ROS 2 node (thin shell around a policy object).

Per control step (data-driven: one step per JointState) it assembles the arm's observation from
the latest joint state, puck and opponent-mallet messages that carry the joint state's stamp,
hands it to the inference thread (queue of depth one: the newest observation wins) and
publishes the mallet target stamped with that observation's stamp, so latency can be measured
end to end. Malformed or non-finite inputs are rejected with a logged reason and produce no
target. A policy that cannot be loaded (e.g. a missing, corrupt or mismatched checkpoint)
stops the node at start with one clear line and exit code 2. A joint state with the stamp of
the step already answered is ignored (a repeated state must not advance the policy); a stamp
earlier than the last one means a new match: the policy is reset.

Parameters (read-only, logged at start): ``policy`` (ensemble | balanced | aggressive |
defensive | <checkpoint path> | baseline | challenge_baseline | hold), ``arm`` (left | right;
default: from the node namespace), ``match_steps`` (what the ensemble calls the whole match),
``seed``, ``max_input_age`` (s of stamp difference up to which an older puck/opponent reading
is still used when the matching one never arrives), ``stats_period`` (s of wall time between
inference timing reports), ``torch_threads`` (intra-op threads of a torch policy, default 1).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from typing import Any

import numpy as np
from airhockey_description.frames import BASE_OFFSET_X
from airhockey_description.limits import N_JOINTS
from airhockey_description.rejections import RejectionLog, first_words
from airhockey_description.types import ArmObservation, MalletPolicy, MalletTargetCommand
from airhockey_description.workspaces import MALLET_Z
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PointStamped
from rcl_interfaces.msg import ParameterDescriptor, ParameterType
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import JointState

from airhockey_bringup import interfaces
from airhockey_msgs.msg import MalletTarget, PuckState
from airhockey_policy.node_io import (
    Joints,
    Opponent,
    Puck,
    Rejected,
    build_observation,
    joints_from_msg,
    opponent_from_msg,
    puck_from_msg,
    stamp_seconds,
    target_to_msg,
)
from airhockey_policy.worker import LatestOnlyWorker

EXIT_LOAD_FAILED = 2


class PolicyLoadError(RuntimeError):
    """The node cannot start: bad configuration or a policy that does not load."""


@dataclass(frozen=True)
class Step:
    """One observation handed to the inference thread, with the stamp to answer with."""

    obs: ArmObservation
    stamp: Time  # of the joint state


def load_policy(
    spec: str, match_steps: int, seed: int, backend: str = "torch", threads: int = 1
) -> MalletPolicy:
    """Resolve the `policy` parameter through the shared registry (same as evaluation)."""
    from airhockey_policy.agent.registry import make_policy
    from airhockey_policy.dreamer.inference import BACKENDS

    if backend not in BACKENDS:
        raise ValueError(f"inference_backend must be one of {list(BACKENDS)}, not {backend!r}")
    if backend == "onnx":
        import torch  # noqa: F401 (the ONNX session takes torch's thread count when built)

        limit_torch_threads(threads)
    return make_policy(spec, seed=seed, match_steps=match_steps, backend=backend)


def limit_torch_threads(threads: int) -> None:
    """Batch-1 inference gains nothing from several threads, and on a machine shared with the
    simulation and the other nodes their spin-waits cost orders of magnitude (measured: a small
    bmm at 2 threads under load took 6.5 ms instead of 0.01 ms). Only touches torch when the
    policy already imported it (baseline and hold never do)."""
    torch = sys.modules.get("torch")
    if torch is not None and threads > 0:
        torch.set_num_threads(threads)


def warm_up(policy: MalletPolicy, spec: str) -> None:
    """One step on a synthetic observation before any subscription exists.

    It catches what only shows when a policy runs (e.g. a checkpoint for another observation
    size) at start instead of at every step, and it takes the first-call cost (lazy library
    initialisation) out of the match. The node resets the policy on its first real observation.
    """
    obs = ArmObservation(
        puck_position=np.array([BASE_OFFSET_X - 0.4, 0.0]),
        puck_yaw=0.0,
        puck_velocity=np.zeros(3),
        puck_tracked=True,
        joint_positions=np.zeros(N_JOINTS),
        joint_velocities=np.zeros(N_JOINTS),
        opponent_mallet=np.array([2 * BASE_OFFSET_X - 0.65, 0.0, MALLET_Z]),
        time=0.0,
        step=0,
    )
    try:
        policy.reset(obs)
        target_to_msg(policy.act(obs), Time(), "")
    except Exception as exc:
        raise PolicyLoadError(f"policy {spec!r} failed its warm-up step: {exc}") from exc


def _descriptor(kind: int, text: str) -> ParameterDescriptor:
    return ParameterDescriptor(type=kind, description=text, read_only=True)


class PolicyNode(Node):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__("policy_node", **kwargs)
        string, integer, double = (
            ParameterType.PARAMETER_STRING,
            ParameterType.PARAMETER_INTEGER,
            ParameterType.PARAMETER_DOUBLE,
        )
        spec = self._param(
            "policy",
            "ensemble",
            string,
            "ensemble | balanced | aggressive | defensive | <checkpoint path> | baseline | "
            "challenge_baseline | hold",
        )
        arm = self._param("arm", "", string, "left | right (empty: the node namespace)")
        match_steps = self._param("match_steps", 45000, integer, "control steps in a match")
        seed = self._param("seed", 0, integer, "seed of stochastic policies")
        self._max_age = self._param(
            "max_input_age", 0.1, double, "s; oldest puck/opponent reading used as a fallback"
        )
        stats_period = self._param("stats_period", 5.0, double, "s between timing reports")
        torch_threads = self._param(
            "torch_threads", 1, integer, "intra-op threads of a torch policy (0: torch default)"
        )
        backend = self._param(
            "inference_backend",
            "torch",
            string,
            "torch | onnx: how a learned policy runs its step (same actions; onnx: ONNX Runtime)",
        )

        self.arm = arm or self.get_namespace().strip("/")
        if self.arm not in interfaces.ARMS:
            raise PolicyLoadError(
                f"cannot tell the arm: set parameter arm or use namespace /left or /right "
                f"(got arm={arm!r}, namespace={self.get_namespace()!r})"
            )
        if match_steps <= 0:
            raise PolicyLoadError(f"match_steps must be positive, got {match_steps}")
        self.frame = interfaces.base_frame(self.arm)
        try:
            self.policy = load_policy(spec, match_steps, seed, backend, torch_threads)
        except Exception as exc:  # any load failure ends the start with its reason
            raise PolicyLoadError(f"cannot load policy {spec!r}: {exc}") from exc
        limit_torch_threads(torch_threads)
        warm_up(self.policy, spec)
        self.get_logger().info(
            f"arm={self.arm} policy={spec} ({type(self.policy).__name__}) "
            f"match_steps={match_steps} seed={seed} max_input_age={self._max_age} "
            f"stats_period={stats_period} torch_threads={torch_threads} "
            f"inference_backend={backend}"
        )

        self._joints: Joints | None = None  # newest joint state not yet stepped
        self._puck: Puck | None = None
        self._opponent: Opponent | None = None
        self._last_stamp: Time | None = None  # of the last joint state handed to the worker
        self._last_time: float | None = None  # worker thread only
        self.rejections = RejectionLog(self.get_logger().warning)
        self._pub = self.create_publisher(
            MalletTarget, interfaces.mallet_target(self.arm), interfaces.STATE_QOS
        )
        qos = interfaces.STATE_QOS
        self.create_subscription(
            JointState, interfaces.joint_states(self.arm), self._on_joints, qos
        )
        self.create_subscription(PuckState, interfaces.puck(self.arm), self._on_puck, qos)
        self.create_subscription(
            PointStamped, interfaces.opponent_mallet(self.arm), self._on_opponent, qos
        )
        self._worker: LatestOnlyWorker[Step, MalletTargetCommand] = LatestOnlyWorker(
            self._infer, self._publish, self._on_step_error
        )
        self.create_timer(stats_period, self._report, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def close(self) -> None:
        """Stop the inference thread and log the last timing report (after a SIGINT the
        context is already shut down, so it goes to stdout, not to /rosout)."""
        self._worker.stop()
        line = self._stats_line()
        if line and self.context.ok():
            self.get_logger().info(line)
        elif line:
            print(f"[{self.get_logger().name}] final: {line}", flush=True)

    # -- parameters and logging ---------------------------------------------------------------

    def _param(self, name: str, default: Any, kind: int, text: str) -> Any:
        return self.declare_parameter(name, default, _descriptor(kind, text)).value

    def _reject(self, reason: str) -> None:
        """Count every rejection; log each kind (its first two words) at most once a second."""
        self.rejections.reject(first_words(reason, 2), f"rejected input: {reason}")

    def _report(self) -> None:
        line = self._stats_line()
        if line:
            self.get_logger().info(line)

    def _stats_line(self) -> str | None:
        stats = self._worker.stats()
        if stats is None:
            return None
        line = f"{stats.line()}; rejected inputs {self.rejections.count}"
        active = getattr(self.policy, "active", None)
        estimate = getattr(self.policy, "estimate", None)
        if active is not None and estimate is not None:
            played = getattr(self.policy, "steps_played", {})
            usage = ", ".join(f"{s.name.lower()} {n}" for s, n in played.items())
            line += (
                f"; active {active.name.lower()}, estimated score {estimate.score}, "
                f"expected penalty {estimate.penalty:.2f}, steps played: {usage}"
            )
        return line

    # -- executor thread: inputs ---------------------------------------------------------------

    def _on_joints(self, msg: JointState) -> None:
        try:
            joints = joints_from_msg(msg)
        except Rejected as exc:
            self._reject(str(exc))
            return
        if joints.stamp == self._last_stamp:
            self._reject(f"joint_states stamp {stamp_seconds(joints.stamp):.3f} already stepped")
            return
        if self._joints is not None:  # its puck/opponent never came: use recent ones or drop it
            self._step_with_latest(self._joints)
        self._joints = joints
        self._try_step()

    def _on_puck(self, msg: PuckState) -> None:
        try:
            self._puck = puck_from_msg(msg, self.frame)
        except Rejected as exc:
            self._reject(str(exc))
            return
        self._try_step()

    def _on_opponent(self, msg: PointStamped) -> None:
        try:
            self._opponent = opponent_from_msg(msg, self.frame)
        except Rejected as exc:
            self._reject(str(exc))
            return
        self._try_step()

    def _try_step(self) -> None:
        joints, puck, opponent = self._joints, self._puck, self._opponent
        if joints is None or puck is None or opponent is None:
            return
        if puck.stamp == joints.stamp and opponent.stamp == joints.stamp:
            self._submit(joints, puck, opponent)

    def _step_with_latest(self, joints: Joints) -> None:
        t = stamp_seconds(joints.stamp)
        puck, opponent = self._puck, self._opponent
        for name, reading in (("puck", puck), ("opponent_mallet", opponent)):
            if reading is None or abs(t - stamp_seconds(reading.stamp)) > self._max_age:
                self._joints = None
                self._reject(f"no {name} reading within {self._max_age} s of joint state {t:.3f}")
                return
        self._submit(joints, puck, opponent)

    def _submit(self, joints: Joints, puck: Puck, opponent: Opponent) -> None:
        self._joints = None
        self._last_stamp = joints.stamp
        self._worker.submit(Step(build_observation(joints, puck, opponent), joints.stamp))

    # -- inference thread -----------------------------------------------------------------------

    def _infer(self, step: Step) -> MalletTargetCommand:
        if self._last_time is None or step.obs.time < self._last_time:
            self.policy.reset(step.obs)  # first observation, or a new match (time went back)
        self._last_time = step.obs.time
        return self.policy.act(step.obs)

    def _publish(self, step: Step, command: MalletTargetCommand) -> None:
        self._pub.publish(target_to_msg(command, step.stamp, self.frame))

    def _on_step_error(self, step: Step, exc: Exception) -> None:
        self.get_logger().error(
            f"step at t={step.obs.time:.3f} gave no target: {exc!r}", throttle_duration_sec=1.0
        )


def main(args: list[str] | None = None) -> None:
    import rclpy
    from rclpy.exceptions import ParameterException
    from rclpy.executors import ExternalShutdownException

    rclpy.init(args=args)
    node: PolicyNode | None = None
    code = 0
    try:
        node = PolicyNode()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass  # SIGINT: a clean stop
    except Exception as exc:
        if not rclpy.ok():
            pass  # SIGINT while starting: the shut-down context broke the construction
        elif isinstance(exc, PolicyLoadError | ParameterException):  # e.g. a wrong type
            print(f"policy_node: {exc}", file=sys.stderr, flush=True)
            code = EXIT_LOAD_FAILED
        else:
            raise
    finally:
        if node is not None:
            node.close()
            node.destroy_node()
        rclpy.try_shutdown()
    sys.exit(code)


if __name__ == "__main__":
    main()

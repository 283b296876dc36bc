"""What the IK node does per message, without ROS: joint matching, the stale-target watchdog
and the guarded arm (`arm.GuardedArm`, the command path evaluation and training run too). The
node only converts messages and supplies steady-clock times.

Work is driven by joint states: each valid one gives exactly one command (a guarded step towards
a fresh target, or a decelerated hold when the target is missing or older than the timeout).
No joint state, no command: silence downstream means the bridge holds. On `go_home` the
following joint states are answered with the samples of the home trajectory (homing.py), each
through the guard's final hard check, targets being ignored until it has arrived.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from airhockey_description.joints import JointMismatch, match_by_name
from airhockey_description.kinematics import ArmKinematics
from airhockey_description.types import MalletTargetCommand, Strategy

from airhockey_ik.arm import GuardedArm, guard_configs
from airhockey_ik.guard import GuardConfig, GuardResult, SafetyStatus, speed_bound
from airhockey_ik.homing import HomeTrajectory, HomingError, first_violation, plan_home


class RejectedInput(ValueError):
    """An input message that cannot be used; the text says why."""


def match_joints(
    names: Sequence[str], position: Sequence[float], velocity: Sequence[float]
) -> tuple[np.ndarray, np.ndarray]:
    """(q, qd) of the arm's 7 joints matched by name (extra joints ignored; an empty velocity
    list means zeros)."""
    try:
        q, qd = match_by_name(names, position, velocity, velocity_optional=True)
    except JointMismatch as exc:
        raise RejectedInput(str(exc)) from None
    if not (np.isfinite(q).all() and np.isfinite(qd).all()):
        raise RejectedInput(f"joint state is not finite: q={q.tolist()} qd={qd.tolist()}")
    return q, qd


def check_frame(frame_id: str, expected: str) -> None:
    """Targets must be in the arm's own base frame (a world-frame point would be far off)."""
    if frame_id != expected:
        raise RejectedInput(f"target frame {frame_id!r} is not the arm's base frame {expected!r}")


@dataclass
class IkCycleConfig:
    target_timeout: float = 0.1  # s of steady time after which a target is stale
    guard: dict[Strategy, GuardConfig] = field(default_factory=guard_configs)

    def __post_init__(self) -> None:
        if not 0.0 < self.target_timeout <= 1.0:
            raise ValueError(f"target_timeout must be in (0, 1] s, got {self.target_timeout}")


@dataclass
class _Target:
    command: MalletTargetCommand
    received: float  # steady time [s]


class IkCycle:
    """One arm's command path: feed targets and joint states, get guarded commands."""

    def __init__(self, kin: ArmKinematics | None = None, config: IkCycleConfig | None = None):
        self.config = config or IkCycleConfig()
        self.arm = GuardedArm(kin, self.config.guard)
        self._target: _Target | None = None
        self._started = False
        self._measured: tuple[np.ndarray, np.ndarray] | None = None  # the last joint state
        self._home: HomeTrajectory | None = None
        self._home_sample = 0  # index of the next sample to send

    @property
    def started(self) -> bool:
        """True once a joint state has been held (the guard holds the measured position)."""
        return self._started

    def on_target(self, xy: Sequence[float], strategy: int, now: float) -> None:
        """Store the newest target; raises RejectedInput for an unknown strategy.

        Non-finite positions are stored as they are: the guard answers them with a hold and a
        NONFINITE_INPUT status, which the node then publishes.
        """
        try:
            kind = Strategy(int(strategy))
        except ValueError as exc:
            raise RejectedInput(f"unknown strategy {strategy}") from exc
        self._target = _Target(MalletTargetCommand(np.asarray(xy, dtype=float), kind), now)

    def on_joint_state(self, q: np.ndarray, qd: np.ndarray, now: float) -> GuardResult:
        """One command for one (already matched and validated) joint state."""
        arm = self.arm
        if not self._started:
            arm.reset(q)
            self._started = True
        self._measured = (q, qd)
        if self._home is not None:
            return self._homing_step()
        target = self._target
        if target is None:
            return arm.decelerate(SafetyStatus.STALE_TARGET, "no target yet: holding")
        age = now - target.received
        if not age <= self.config.target_timeout:
            msg = f"target {age:.3f} s old (> {self.config.target_timeout} s): decelerating"
            return arm.decelerate(SafetyStatus.STALE_TARGET, msg)
        return arm.step(target.command, q, qd)

    def reset_fault(self) -> bool:
        """Clear a latched fault; True if one was latched."""
        latched = self.arm.latched
        self.arm.clear_fault()
        return latched

    @property
    def homing(self) -> bool:
        """True while the arm follows the home trajectory."""
        return self._home is not None

    def go_home(self) -> HomeTrajectory:
        """Plan the return to the home posture from the last joint state; the next joint states
        get its samples. Raises HomingError (nothing moves) without a joint state, while a
        fault is latched (clear it first: homing is no way around an acknowledgement), or
        where a sample would fail the hard check."""
        if self._measured is None:
            raise HomingError("no joint state yet")
        if self.arm.guard.latched:
            raise HomingError("a fault is latched: reset_fault first")
        cfg = self.arm.guard.config
        trajectory = plan_home(*self._measured, speed_bound(cfg), cfg.acceleration, cfg.dt)
        refused = first_violation(self.arm.guard.kin, trajectory)
        if refused is not None:
            k, violation = refused
            raise HomingError(
                f"sample {k + 1} of {len(trajectory)} would break: {violation.message}"
            )
        self._home, self._home_sample = trajectory, 0
        return trajectory

    def _homing_step(self) -> GuardResult:
        trajectory, k = self._home, self._home_sample
        message = f"going home: {k + 1} of {len(trajectory)}"
        result = self.arm.guard.follow(trajectory.command(k), message)
        self._home_sample = k + 1
        if result.latched or self._home_sample == len(trajectory):
            self._home = None
        return result

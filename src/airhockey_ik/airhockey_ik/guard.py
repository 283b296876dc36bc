"""The command guard: turns a mallet target into a joint command that is safe to send.

Order every cycle (docs/control.md, Command guard): reject non-finite input; clamp the target to the
workspace; IK; soft velocity limits near the position limits; step limited around the previous
command; acceleration limited; a final hard check of the command against the constraint table
(joint position 95 %, joint velocity 95 %, end-effector box, elbow/wrist height) that REFUSES
(holds the last safe command) and latches with the reason until `clear_fault`.

The command position is integrated from the measured position clipped into the position bounds
(from the last safe command instead when the measured mallet has overshot the box), with the
soft-limit gain k * dt < 1, so joint position and velocity stay inside their bounds by
construction. The Cartesian constraints are kept by targets 3 mm inside the box, a one-step
straightening of steps that would leave it and, before a refusal, milder variants of the
command; the hard check then refuses only what none of that saved (and any bug).
Bad input or no target: a decelerated hold, run through the same stages.
The per-joint stages work on plain floats: at 7 elements that is several times faster than
numpy's per-call overhead, and training calls this for both arms every 20 ms cycle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import IntEnum
from operator import le, mul
from typing import NamedTuple

import numpy as np
from airhockey_description.kinematics import ArmKinematics, pinv_apply
from airhockey_description.limits import CARTESIAN, IIWA14, JOINT_NAMES, N_JOINTS
from airhockey_description.types import ArmCommand, Strategy
from airhockey_description.workspaces import (
    MALLET_Z,
    PAPER_WEIGHTS,
    VELOCITY_SCALE,
    WORKSPACES,
    Workspace,
)

from airhockey_ik.ik import PostureConfig, check_ik_mode, posture_velocity, task_velocity

POSITION_BOUND = IIWA14.position_constraint
VELOCITY_BOUND = IIWA14.velocity_constraint
_P = POSITION_BOUND.tolist()
_V = VELOCITY_BOUND.tolist()
_TARGET_SHAPES = ((2,), (3,))
Z_TOLERANCE = 0.005  # m off the mallet height before a step's end is corrected


class SafetyStatus(IntEnum):
    """Same values as airhockey_msgs/SafetyStatus."""

    OK = 0
    NONFINITE_INPUT = 1
    JOINT_POSITION = 2
    JOINT_VELOCITY = 3
    END_EFFECTOR_BOX = 4
    ELBOW_HEIGHT = 5
    WRIST_HEIGHT = 6
    STALE_TARGET = 7
    MALFORMED_COMMAND = 8
    NO_JOINT_STATE = 9


_CARTESIAN = frozenset(
    {SafetyStatus.END_EFFECTOR_BOX, SafetyStatus.ELBOW_HEIGHT, SafetyStatus.WRIST_HEIGHT}
)


@dataclass
class GuardConfig:
    """Tunables of one arm's guard; the hard-check bounds are NOT tunable (limits table only)."""

    strategy: Strategy = Strategy.BALANCED
    dt: float = 0.02
    velocity_scale: float | None = None  # None: VELOCITY_SCALE[strategy]
    workspace: Workspace | None = None  # None: WORKSPACES[strategy]
    weights: tuple[float, float, float] | None = PAPER_WEIGHTS  # None: singular-value weights
    soft_limit_gain: float = 20.0  # 1/s: velocity bound k * (distance to the position bound)
    # Targets are also kept this far inside the end-effector constraint box: the linear IK step
    # overshoots a target on the border by up to ~1 mm, and the hard check would then latch
    # (the aggressive box IS the constraint box in x_min and |y|).
    box_margin: float = 0.003
    acceleration: np.ndarray = field(default_factory=lambda: IIWA14.acceleration.copy())
    # The IK step (ik.py): "paper" (the paper's, the default) or "posture" (height first, the
    # null-space posture term of `posture`); every later stage is the same for both.
    ik_mode: str = "paper"
    posture: PostureConfig = field(default_factory=PostureConfig)
    target_box: Workspace = field(init=False)  # workspace within the margin: what targets clamp to

    def __post_init__(self) -> None:
        if not 0.0 < self.dt <= 0.1:
            raise ValueError(f"dt must be in (0, 0.1] s, got {self.dt}")
        if not 0.0 < self.soft_limit_gain * self.dt < 1.0:
            raise ValueError("soft_limit_gain * dt must be in (0, 1) to stay inside the bounds")
        if self.velocity_scale is None:
            default = VELOCITY_SCALE[Strategy.BALANCED]
            self.velocity_scale = VELOCITY_SCALE.get(self.strategy, default)
        if not 0.0 < self.velocity_scale <= 1.0:
            raise ValueError(f"velocity_scale must be in (0, 1], got {self.velocity_scale}")
        if self.workspace is None:
            self.workspace = WORKSPACES.get(self.strategy, WORKSPACES[Strategy.BALANCED])
        if not 0.0 <= self.box_margin < 0.05:
            raise ValueError(f"box_margin must be in [0, 0.05) m, got {self.box_margin}")
        c, w = CARTESIAN, self.workspace
        self.target_box = Workspace(
            x_min=max(w.x_min, c.ee_x_min + self.box_margin),
            x_max=w.x_max,
            y_max=min(w.y_max, c.ee_y_abs_max - self.box_margin),
        )
        self.acceleration = np.asarray(self.acceleration, dtype=float)
        if self.acceleration.shape != (N_JOINTS,) or not np.all(self.acceleration > 0):
            raise ValueError("acceleration must be 7 positive values")
        check_ik_mode(self.ik_mode)


def _also(message: str, more: str) -> str:
    """A result's message with one more reason appended."""
    return f"{message}; {more}" if message else more


def _clamp_message(workspace: Workspace, target: np.ndarray, xy: list[float]) -> str:
    """Why a target moved, if it lay outside the workspace; empty when it was inside."""
    x, y = float(target[0]), float(target[1])
    if workspace.x_min <= x <= workspace.x_max and abs(y) <= workspace.y_max:
        return ""
    return (
        f"target ({x:.4g}, {y:.4g}) m outside the workspace: clamped to ({xy[0]:.3f}, {xy[1]:.3f})"
    )


@dataclass
class GuardResult:
    command: ArmCommand  # always safe to send; a hold when refused
    status: SafetyStatus
    joint: str = ""  # offending joint, empty if not joint-specific
    value: float = 0.0  # offending value (rad, rad/s or m)
    bound: float = 0.0  # the bound it broke
    latched: bool = False
    message: str = ""


class Violation(NamedTuple):
    status: SafetyStatus
    joint: str
    value: float
    bound: float
    message: str


def _in_box(x: float, y: float, z: float) -> bool:
    c = CARTESIAN
    return x > c.ee_x_min and abs(y) < c.ee_y_abs_max and c.ee_z_min < z < c.ee_z_max


def check_command(kin: ArmKinematics, command: ArmCommand) -> Violation | None:
    """The final hard check: the first constraint the command breaks, or None (NaN breaks all)."""
    q = command.position.tolist()
    qd = command.velocity.tolist()
    for status, values, bounds, unit in (
        (SafetyStatus.JOINT_POSITION, q, _P, "rad"),
        (SafetyStatus.JOINT_VELOCITY, qd, _V, "rad/s"),
    ):
        if all(map(le, map(abs, values), bounds)):  # |v| <= b: the loop's test (NaN fails both)
            continue
        for i in range(N_JOINTS):
            value, bound = values[i], bounds[i]
            if not -bound <= value <= bound:  # NaN fails too
                name = JOINT_NAMES[i]
                what = status.name.lower().replace("_", " ")
                msg = f"{what} of {name} {value:.4f} {unit} beyond +-{bound:.4f}"
                return Violation(status, name, value, bound, msg)
    ee, elbow_z, wrist_z = kin.ee_and_heights(command.position)
    x, y, z = ee.tolist()
    c = CARTESIAN
    for ok, value, bound, what in (
        (x > c.ee_x_min, x, c.ee_x_min, "x <= min"),
        (abs(y) < c.ee_y_abs_max, y, c.ee_y_abs_max, "|y| >= max"),
        (z > c.ee_z_min, z, c.ee_z_min, "z <= min"),
        (z < c.ee_z_max, z, c.ee_z_max, "z >= max"),
    ):
        if not ok:
            msg = f"end effector {what}: {value:.5f} m vs {bound:.5f} m"
            return Violation(SafetyStatus.END_EFFECTOR_BOX, "", value, bound, msg)
    for status, value, what in (
        (SafetyStatus.ELBOW_HEIGHT, elbow_z, "elbow"),
        (SafetyStatus.WRIST_HEIGHT, wrist_z, "wrist"),
    ):
        if not value > c.link_z_min:
            msg = f"{what} height {value:.4f} m not above {c.link_z_min} m"
            return Violation(status, "", value, c.link_z_min, msg)
    return None


class CommandGuard:
    """One arm's guard; call `reset` with the measured position, then `step` every cycle.

    Not thread-safe (it owns the kinematics' data and the last command).
    """

    def __init__(self, kin: ArmKinematics, config: GuardConfig | None = None) -> None:
        self.kin = kin
        self.config = config or GuardConfig()
        self._last: ArmCommand | None = None  # last command that passed the hard check
        self._fault: Violation | None = None
        self._resync = False
        self._hold_xy: list[float] | None = None  # where a decelerated hold stops

    @property
    def config(self) -> GuardConfig:
        return self._config

    @config.setter
    def config(self, config: GuardConfig) -> None:
        """Swappable between cycles (e.g. when the strategy changes); keeps the last command."""
        self._config = config
        vmax = np.minimum(config.velocity_scale * IIWA14.velocity, VELOCITY_BOUND)
        self._inv_vmax = 1.0 / vmax
        self._inv_vmax_list = self._inv_vmax.tolist()
        self._vmax_list = vmax.tolist()
        self._posture = config.posture if config.ik_mode == "posture" else None
        self._dv = (config.acceleration * config.dt).tolist()

    @property
    def last_command(self) -> ArmCommand | None:
        """The last command that passed the hard check (what a hold holds)."""
        return self._last

    @property
    def latched(self) -> bool:
        return self._fault is not None

    def reset(self, q_measured: np.ndarray) -> None:
        """Start (or start over) by holding the measured position; clears any latched fault."""
        q = _as_array(q_measured)
        if q is None or q.shape != (N_JOINTS,) or not np.isfinite(q).all():
            raise ValueError(f"reset needs {N_JOINTS} finite joint positions, got {q_measured!r}")
        position = np.minimum(np.maximum(q, -POSITION_BOUND), POSITION_BOUND)
        self._last = ArmCommand(position=position, velocity=np.zeros(N_JOINTS))
        self._fault = None
        self._resync = False
        self._hold_xy = None

    def clear_fault(self) -> None:
        """Unlatch; the next `step` restarts from a hold at the measured position."""
        if self._fault is not None:
            self._fault = None
            self._resync = True

    def decelerate(
        self, status: SafetyStatus = SafetyStatus.STALE_TARGET, message: str = "decelerating"
    ) -> GuardResult:
        """Brake to a hold (no target, stale target or bad input); a latched guard keeps holding.

        The hold point is where the commanded mallet was when braking began; the normal
        pipeline runs towards it from the last command, so the arm slows within the
        acceleration limit and the mallet stays on the table.
        """
        prev = self._require_last()
        if self._fault is not None:
            return self._latched_result()
        if self._hold_xy is None:
            ee = self.kin.fk(prev.position)
            self._hold_xy = self.config.target_box.clamp_floats(ee[:2])
        return self._plan(self._hold_xy, prev.position, status, message)

    def step(
        self, target_xy_or_xyz: np.ndarray, q_measured: np.ndarray, qd_measured: np.ndarray
    ) -> GuardResult:
        """One control cycle: the guarded command towards `target` (robot frame; z ignored).

        Calls `reset(q_measured)` itself on the first cycle.
        """
        if self._last is None:
            self.reset(q_measured)
        if self._fault is not None:
            return self._latched_result()
        # 1. Reject malformed or non-finite input: decelerate to a hold.
        parsed = _parse_inputs(target_xy_or_xyz, q_measured, qd_measured)
        if isinstance(parsed, _InputProblem):
            return self.decelerate(parsed.status, parsed.message)
        target, q = parsed
        if self._resync:
            self.reset(q)
        self._hold_xy = None
        # 2. Clamp the target to the workspace (within the box margin); z at the mallet height.
        #    A target outside the strategy's workspace itself is reported (status stays OK):
        #    actions de-normalise inside it, so only a faulty or foreign publisher gets here.
        xy = self.config.target_box.clamp_floats(target)
        return self._plan(xy, q, SafetyStatus.OK, _clamp_message(self.config.workspace, target, xy))

    def _plan(
        self, xy: list[float], q: np.ndarray, status: SafetyStatus, message: str
    ) -> GuardResult:
        """Stages 3-7 towards the (already clamped) target xy from configuration q."""
        cfg = self.config
        prev = self._last
        dt = cfg.dt
        k = cfg.soft_limit_gain
        # 3. IK from q (the measured state: the paper's step); one common factor keeps every
        #    joint under min(strategy scale x limit, 95 % constraint), direction unchanged.
        #    The posture mode's step keeps every joint under the same bounds itself.
        goal = np.array([*xy, MALLET_Z])
        if self._posture is not None:
            ee, jac, qd_arr, xdot = posture_velocity(
                self.kin, q, goal, self._vmax_list, dt, cfg.weights, self._posture
            )
            qd = qd_arr.tolist()
        else:
            ee, jac, xdot = task_velocity(self.kin, q, goal, dt, cfg.weights)
            qd_arr = pinv_apply(jac, xdot)
            qd = qd_arr.tolist()
            if math.isfinite(sum(qd)):  # then max in floats equals numpy's, at a third the cost
                ratio = max(map(mul, map(abs, qd), self._inv_vmax_list))
            else:  # (numpy's max propagates NaN: no scaling)
                ratio = float((np.abs(qd_arr) * self._inv_vmax).max())
            if ratio > 1.0:
                qd_arr, xdot = qd_arr / ratio, xdot / ratio
                qd = qd_arr.tolist()
        # Stages 4-6 work per joint on plain floats (7 elements: far cheaper than numpy calls).
        # 4. Soft velocity limits near the position limits (from q clipped into the bounds).
        #    Joints that would pass them are held at their bound and the task is re-solved
        #    with the others, which keeps the mallet height steady.
        #    Where the measured mallet is already outside the constraint box (the arm overshot
        #    a command), commands are integrated from the last (safe) command instead, so that
        #    moving back in is not refused.
        if not _in_box(*ee.tolist()):
            q = prev.position
            message = _also(
                message, "measured mallet outside the box: integrating from the command"
            )
        q_ref, lo, hi = [], [], []
        saturated = False
        for x, p, v, d in zip(q.tolist(), _P, _V, qd, strict=True):
            x = p if x > p else (-p if x < -p else x)
            low, high = k * (-p - x), k * (p - x)
            low = -v if low < -v else low
            high = v if high > v else high
            saturated = saturated or d < low or d > high
            q_ref.append(x)
            lo.append(low)
            hi.append(high)
        if saturated:
            qd = _saturate(jac, xdot, qd_arr, np.array(lo), np.array(hi)).tolist()
        #    Then keep the step's end in the target box: a joint-space step curves off the
        #    straight line the IK planned, and the common speed factor scales the IK's
        #    cross-track and height corrections down with the rest (by ~8 on a fast move along
        #    the border), so a mallet running along a face would drift out ~0.5 mm a step.
        q_ref_arr = np.array(q_ref)
        qd = self._straighten(q_ref_arr, jac, np.array(qd), lo, hi).tolist()
        # 5. Step limited around the previous command (|q_cmd - q_prev| <= 95 % v_max * dt);
        #    where the arm lags that far behind, the safety bounds win.
        # 6. Acceleration limited by one common factor on the change (a per-joint clip would
        #    bend the Cartesian path); the position-safety bounds win a conflict.
        prev_v = prev.velocity.tolist()
        ratio = 0.0
        for i, (pp, v) in enumerate(zip(prev.position.tolist(), _V, strict=True)):
            offset = (pp - q_ref[i]) / dt
            d = qd[i]
            d = offset - v if d < offset - v else (offset + v if d > offset + v else d)
            d = lo[i] if d < lo[i] else (hi[i] if d > hi[i] else d)
            qd[i] = d
            change = abs(d - prev_v[i]) / self._dv[i]
            ratio = change if change > ratio else ratio
        free = None
        if ratio > 1.0:
            free = np.array(qd)
            qd = [
                min(max(pv + (v - pv) / ratio, lo_i), hi_i)
                for v, pv, lo_i, hi_i in zip(qd, prev_v, lo, hi, strict=True)
            ]
        qd_arr = np.array(qd)
        # 7. Final hard check: refuses (holds) and latches. Before refusing a command that
        #    only leaves the Cartesian box, milder ones are checked: the acceleration limit is
        #    a comfort limit, not a constraint, so a fast approach to the border may brake
        #    harder than it allows; then a half and a quarter step.
        command = ArmCommand(q_ref_arr + dt * qd_arr, qd_arr)
        violation = check_command(self.kin, command)
        if violation is not None and violation.status in _CARTESIAN:
            fallbacks = [] if free is None else [(free, "acceleration limit overridden")]
            fallbacks += [(0.5 * qd_arr, "step halved"), (0.25 * qd_arr, "step quartered")]
            for velocity, what in fallbacks:
                milder = ArmCommand(q_ref_arr + dt * velocity, velocity)
                if check_command(self.kin, milder) is None:
                    command, violation = milder, None
                    message = _also(message, f"{what} to stay in the box")
                    break
        return self._finish(command, violation, status, message)

    def _straighten(
        self, q_ref: np.ndarray, jac: np.ndarray, qd: np.ndarray, lo: list, hi: list
    ) -> np.ndarray:
        """Where the step's end would leave the target box (or the mallet height by more than
        Z_TOLERANCE), one Newton step moves it to the planned point (the IK's straight line;
        xy projected into the box). Its height is not pulled any further to the table: on a
        lagging arm that extra gain makes the height oscillate."""
        dt = self.config.dt
        x, y, z = self.kin.fk(q_ref + dt * qd).tolist()
        box = self.config.target_box
        if box.x_min <= x <= box.x_max and abs(y) <= box.y_max and abs(z - MALLET_Z) <= Z_TOLERANCE:
            return qd
        px, py, pz = (self.kin.fk(q_ref) + dt * (jac @ qd)).tolist()
        px, py = box.clamp_floats((px, py))
        correction = pinv_apply(jac, np.array([px - x, py - y, pz - z])) / dt
        return np.minimum(np.maximum(qd + correction, lo), hi)

    def _require_last(self) -> ArmCommand:
        if self._last is None:
            raise RuntimeError("CommandGuard.reset(q_measured) must be called first")
        return self._last

    def _finish(
        self,
        command: ArmCommand,
        violation: Violation | None,
        status: SafetyStatus,
        message: str = "",
    ) -> GuardResult:
        if violation is not None:
            self._fault = violation
            return self._latched_result()
        self._last = command
        return GuardResult(command=command, status=status, message=message)

    def _latched_result(self) -> GuardResult:
        v = self._fault
        hold = ArmCommand(self._require_last().position.copy(), np.zeros(N_JOINTS))
        return GuardResult(
            command=hold, status=v.status, joint=v.joint, value=v.value, bound=v.bound,
            latched=True, message=f"refused, holding: {v.message}",
        )  # fmt: skip


def _saturate(
    jac: np.ndarray, xdot: np.ndarray, qd: np.ndarray, lo: np.ndarray, hi: np.ndarray
) -> np.ndarray:
    """Hold joints that break [lo, hi] at the bound, re-solve the task with the free ones."""
    qd = qd.copy()
    saturated = np.zeros(N_JOINTS, dtype=bool)
    for _ in range(N_JOINTS):
        broken = (qd < lo) | (qd > hi)
        if not broken.any():
            return qd
        saturated |= broken
        qd = np.minimum(np.maximum(qd, lo), hi)
        free = ~saturated
        if not free.any():
            return qd
        qd[free] = pinv_apply(jac[:, free], xdot - jac[:, saturated] @ qd[saturated])
    return np.minimum(np.maximum(qd, lo), hi)


def _as_array(values: object) -> np.ndarray | None:
    try:
        return np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        return None


class _InputProblem(NamedTuple):
    status: SafetyStatus
    message: str


def _parse_inputs(
    target: object, q: object, qd: object
) -> tuple[np.ndarray, np.ndarray] | _InputProblem:
    """(target, q) as arrays, or why a cycle's input cannot be used (malformed first)."""
    t, qa, qda = _as_array(target), _as_array(q), _as_array(qd)
    if (
        t is not None
        and qa is not None
        and qda is not None
        and t.shape in _TARGET_SHAPES
        and qa.shape == qda.shape == (N_JOINTS,)
        and all(map(math.isfinite, t.tolist() + qa.tolist() + qda.tolist()))
    ):
        return t, qa  # the every-cycle path
    named = (("target", t, _TARGET_SHAPES), ("q_measured", qa, ((N_JOINTS,),)))
    named += (("qd_measured", qda, ((N_JOINTS,),)),)
    for name, arr, shapes in named:
        if arr is None or arr.shape not in shapes:
            got = "not numeric" if arr is None else f"shape {arr.shape}"
            return _InputProblem(
                SafetyStatus.MALFORMED_COMMAND, f"{name}: expected shape {shapes}, got {got}"
            )
    for name, arr, _ in named:
        if not np.isfinite(arr).all():
            return _InputProblem(SafetyStatus.NONFINITE_INPUT, f"{name} not finite: {arr.tolist()}")
    raise AssertionError("unreachable: inputs are well-formed and finite")

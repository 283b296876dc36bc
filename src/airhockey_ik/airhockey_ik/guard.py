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
Stages 3-7 are module-level pure functions (`speed_ratio`, `soft_velocity_bounds`, `saturate`,
`straighten`, `step_limit`, `acceleration_limit`, `first_safe_command`) composed by
`CommandGuard._plan`, so that each rule can be tested alone (tests/test_ik_guard_stages.py).
The per-joint stages work on plain floats: at 7 elements that is several times faster than
numpy's per-call overhead, and training calls this for both arms every 20 ms cycle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import IntEnum
from operator import gt, le, lt, mul
from typing import NamedTuple

import numpy as np
from airhockey_description.kinematics import ArmKinematics, pinv_apply
from airhockey_description.limits import (
    CARTESIAN,
    CONSTRAINT_FRACTION,
    IIWA14,
    JOINT_NAMES,
    N_JOINTS,
)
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
    # The fastest joint velocity commanded, as a fraction of the limit, whatever the scale: the
    # challenge's arm tracking damps a lagging filtered velocity and so overshoots a commanded
    # speed by up to ~10 %, and the constraint trips at 95 %. Random aggressive target jumps
    # (experiments/tools/posture_check.py --jumps 3000 --velocity-cap C) broke it in 481 (paper
    # IK) / 515 (posture) of 3000 steps with the cap at 0.95, 107 / 88 at 0.9, 4 / 0 at 0.85.
    velocity_cap: float = 0.85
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
        if not 0.0 < self.velocity_cap <= CONSTRAINT_FRACTION:
            raise ValueError(f"velocity_cap must be in (0, {CONSTRAINT_FRACTION}]")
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


def speed_bound(config: GuardConfig) -> np.ndarray:
    """The joint speed every command keeps to: min(strategy scale, velocity cap) x limit."""
    return min(config.velocity_scale, config.velocity_cap) * IIWA14.velocity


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
        vmax = speed_bound(config)
        self._inv_vmax_list = (1.0 / vmax).tolist()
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

    def follow(self, command: ArmCommand, message: str = "") -> GuardResult:
        """Send a command planned elsewhere (the home trajectory) through the final hard check
        alone: it already keeps the speed, acceleration and position bounds, and a refusal
        latches like any other."""
        self._require_last()
        if self._fault is not None:
            return self._latched_result()
        self._resync = False  # the plan starts from the measured state itself
        self._hold_xy = None
        return self._finish(command, check_command(self.kin, command), SafetyStatus.OK, message)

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
        # 3. IK from q (the measured state: the paper's step); one common factor keeps every
        #    joint under min(strategy scale x limit, 95 % constraint), direction unchanged.
        #    The posture mode's step keeps every joint under the same bounds itself.
        goal = np.array([*xy, MALLET_Z])
        if self._posture is not None:
            ee, jac, qd_arr, xdot = posture_velocity(
                self.kin, q, goal, self._vmax_list, dt, cfg.weights, self._posture
            )
        else:
            ee, jac, xdot = task_velocity(self.kin, q, goal, dt, cfg.weights)
            qd_arr = pinv_apply(jac, xdot)
            ratio = speed_ratio(qd_arr.tolist(), self._inv_vmax_list)
            if ratio > 1.0:
                qd_arr, xdot = qd_arr / ratio, xdot / ratio
        qd = qd_arr.tolist()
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
        q_ref, lo, hi = soft_velocity_bounds(q.tolist(), cfg.soft_limit_gain)
        if any(map(lt, qd, lo)) or any(map(gt, qd, hi)):
            qd = saturate(jac, xdot, qd_arr, np.array(lo), np.array(hi)).tolist()
        #    Then keep the step's end in the target box (see `straighten`).
        q_ref_arr = np.array(q_ref)
        qd = straighten(self.kin, cfg.target_box, dt, q_ref_arr, jac, np.array(qd), lo, hi)
        # 5. Step limited around the previous command; the safety bounds win.
        qd = step_limit(qd.tolist(), q_ref, prev.position.tolist(), dt, lo, hi)
        # 6. Acceleration limited by one common factor on the change.
        limited, overridden = acceleration_limit(qd, prev.velocity.tolist(), self._dv, lo, hi)
        qd_arr = np.array(limited)
        # 7. Final hard check, with milder commands tried before a Cartesian refusal.
        free = np.array(qd) if overridden else None
        command, violation, what = first_safe_command(self.kin, q_ref_arr, qd_arr, free, dt)
        if what:
            message = _also(message, f"{what} to stay in the box")
        return self._finish(command, violation, status, message)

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


# -- stages 3-7 of a cycle: module-level and pure (arrays or plain floats in, out), so that
# each rule can be tested alone; the per-joint ones work on plain floats for speed.


def speed_ratio(qd: list[float], inv_vmax: list[float]) -> float:
    """Stage 3: max |qd_i| / vmax_i, the one common factor that brings every joint under its
    speed bound with the direction (the Cartesian path) unchanged. NaN where qd is not finite
    (no scaling then; the hard check refuses it)."""
    if math.isfinite(sum(qd)):  # then max in floats equals numpy's, at a third the cost
        return max(map(mul, map(abs, qd), inv_vmax))
    return float((np.abs(np.array(qd)) * np.array(inv_vmax)).max())  # numpy's NaN/inf rules


def soft_velocity_bounds(
    q: list[float], gain: float, position: list[float] = _P, velocity: list[float] = _V
) -> tuple[list[float], list[float], list[float]]:
    """Stage 4: (q clipped into the position bounds, lower, upper joint velocity bounds).

    The bounds are gain x the distance to each position bound, capped at the velocity bound:
    with gain * dt < 1 a step from the clipped q can approach a position bound but never pass
    it, and a joint at its bound may only move inwards.
    """
    q_ref, lo, hi = [], [], []
    for x, p, v in zip(q, position, velocity, strict=True):
        x = p if x > p else (-p if x < -p else x)
        low, high = gain * (-p - x), gain * (p - x)
        q_ref.append(x)
        lo.append(-v if low < -v else low)
        hi.append(v if high > v else high)
    return q_ref, lo, hi


def saturate(
    jac: np.ndarray, xdot: np.ndarray, qd: np.ndarray, lo: np.ndarray, hi: np.ndarray
) -> np.ndarray:
    """Stage 4: hold joints that break [lo, hi] at the bound and re-solve the task with the free
    ones, so a joint at its limit does not drag the mallet off its path (or off the table)."""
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


def straighten(
    kin: ArmKinematics,
    box: Workspace,
    dt: float,
    q_ref: np.ndarray,
    jac: np.ndarray,
    qd: np.ndarray,
    lo: list[float],
    hi: list[float],
) -> np.ndarray:
    """Stage 4: qd, or where the step's end would leave the target box (or the mallet height by
    more than Z_TOLERANCE) qd plus one Newton step to the planned point (the IK's straight line,
    xy projected into the box), within [lo, hi].

    A joint-space step curves off the straight line the IK planned, and the common speed factor
    scales the IK's cross-track and height corrections down with the rest (by ~8 on a fast move
    along the border), so a mallet running along a face would drift out ~0.5 mm a step. The
    height is not pulled any further to the table: on a lagging arm that extra gain makes it
    oscillate.
    """
    x, y, z = kin.fk(q_ref + dt * qd).tolist()
    if box.x_min <= x <= box.x_max and abs(y) <= box.y_max and abs(z - MALLET_Z) <= Z_TOLERANCE:
        return qd
    px, py, pz = (kin.fk(q_ref) + dt * (jac @ qd)).tolist()
    px, py = box.clamp_floats((px, py))
    correction = pinv_apply(jac, np.array([px - x, py - y, pz - z])) / dt
    return np.minimum(np.maximum(qd + correction, lo), hi)


def step_limit(
    qd: list[float],
    q_ref: list[float],
    previous: list[float],
    dt: float,
    lo: list[float],
    hi: list[float],
    velocity: list[float] = _V,
) -> list[float]:
    """Stage 5: qd such that |q_ref + dt qd - previous| <= dt x the 95 % velocity bound, then
    within [lo, hi]: the command never jumps away from the last one, even when the measured
    arm lags far behind it; where both cannot hold the position-safety bounds win."""
    out = []
    for d, x, pp, v, low, high in zip(qd, q_ref, previous, velocity, lo, hi, strict=True):
        offset = (pp - x) / dt
        d = offset - v if d < offset - v else (offset + v if d > offset + v else d)
        out.append(low if d < low else (high if d > high else d))
    return out


def acceleration_limit(
    qd: list[float], previous: list[float], dv: list[float], lo: list[float], hi: list[float]
) -> tuple[list[float], bool]:
    """Stage 6: (qd, whether it was limited). The change from the previous velocity is scaled
    by one common factor until every joint changes by at most dv (acceleration x dt): a
    per-joint clip would bend the Cartesian path. [lo, hi] win a conflict (position safety)."""
    ratio = 0.0
    for d, pv, dv_i in zip(qd, previous, dv, strict=True):
        change = abs(d - pv) / dv_i
        ratio = change if change > ratio else ratio  # NaN changes are left to the hard check
    if not ratio > 1.0:
        return qd, False
    limited = [
        min(max(pv + (d - pv) / ratio, low), high)
        for d, pv, low, high in zip(qd, previous, lo, hi, strict=True)
    ]
    return limited, True


def first_safe_command(
    kin: ArmKinematics,
    q_ref: np.ndarray,
    qd: np.ndarray,
    unlimited: np.ndarray | None,
    dt: float,
) -> tuple[ArmCommand, Violation | None, str]:
    """Stage 7: (command, its violation or None, what was softened to pass, or "").

    The command q_ref + dt qd goes through the final hard check. Before one that only leaves
    the Cartesian box is refused, milder ones are checked: the acceleration limit is a comfort
    limit, not a constraint, so a fast approach to the border may brake harder than it allows
    (`unlimited`: the velocity before stage 6, None if it did not limit); then a half and a
    quarter step.
    """
    command = ArmCommand(q_ref + dt * qd, qd)
    violation = check_command(kin, command)
    if violation is None or violation.status not in _CARTESIAN:
        return command, violation, ""
    fallbacks = [] if unlimited is None else [(unlimited, "acceleration limit overridden")]
    fallbacks += [(0.5 * qd, "step halved"), (0.25 * qd, "step quartered")]
    for velocity, what in fallbacks:
        milder = ArmCommand(q_ref + dt * velocity, velocity)
        if check_command(kin, milder) is None:
            return milder, None, what
    return command, violation, ""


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

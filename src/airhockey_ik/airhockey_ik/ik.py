"""The paper's inverse-Jacobian IK step and the per-strategy workspaces (shared/SPEC.md 7).

One 20 ms cycle: dx = target - FK(q) with z held at the mallet height; dq = J+ (w * dx) with the
(x, y, z) weights (0.25, 0.25, 0.5); qdot = dq / dt, scaled by ONE common factor so that no joint
exceeds the strategy's fraction of its velocity limit (the direction of motion is kept); the
command is q + dt * qdot with qdot. Safety is not this module's job: see `guard.py`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from airhockey_description.frames import BASE_HEIGHT
from airhockey_description.geometry import TABLE
from airhockey_description.limits import IIWA14
from airhockey_description.types import ArmCommand, Strategy

from airhockey_ik.kinematics import ArmKinematics

MALLET_Z = TABLE.mallet_height - BASE_HEIGHT  # 0.1645: ee height above the base (robot frame)
PAPER_WEIGHTS = (0.25, 0.25, 0.5)
_INV_VELOCITY = 1.0 / IIWA14.velocity
_SINGULAR_DET = 1e-12  # det(J J^T) below this: near a singularity, use a truncated pseudo-inverse


@dataclass(frozen=True)
class Workspace:
    """Axis-aligned mallet target box in the robot frame [m]; symmetric in y."""

    x_min: float
    x_max: float
    y_max: float

    def clamp(self, xy: np.ndarray) -> np.ndarray:
        """Nearest point of the box (non-finite input is the caller's to reject)."""
        return np.array(self.clamp_floats(xy))

    def clamp_floats(self, xy: np.ndarray) -> list[float]:
        """`clamp` as plain floats (for the guard's float stages: no array round trip)."""
        x = min(max(xy[0], self.x_min), self.x_max)
        return [float(x), float(min(max(xy[1], -self.y_max), self.y_max))]

    def denormalise(self, action_xy: np.ndarray) -> np.ndarray:
        """Map an action in [-1, 1]^2 (clipped) linearly onto the box."""
        a = np.clip(np.asarray(action_xy, dtype=float), -1.0, 1.0)
        x = self.x_min + 0.5 * (a[0] + 1.0) * (self.x_max - self.x_min)
        return np.array([x, a[1] * self.y_max])


WORKSPACES: dict[Strategy, Workspace] = {
    Strategy.BALANCED: Workspace(x_min=0.59915, x_max=1.36, y_max=0.46585),
    Strategy.AGGRESSIVE: Workspace(x_min=0.58415, x_max=1.36, y_max=0.47085),
    Strategy.DEFENSIVE: Workspace(x_min=0.59665, x_max=1.365, y_max=0.46585),
}
# The scripted baseline plans its own Cartesian paths; it gets the widest box.
WORKSPACES[Strategy.BASELINE] = WORKSPACES[Strategy.AGGRESSIVE]

VELOCITY_SCALE: dict[Strategy, float] = {
    Strategy.BALANCED: 0.5,
    Strategy.AGGRESSIVE: 1.0,
    Strategy.DEFENSIVE: 0.45,
    # 0.85: at 1.0 the measured (filtered) joint velocities of the baseline overshot the 95 %
    # constraint ~180 steps per 3000-step self-play match; at 0.85 none (baseline_check.py).
    Strategy.BASELINE: 0.85,
}


def denormalise(action_xy: np.ndarray, strategy: Strategy) -> np.ndarray:
    """[-1, 1]^2 action -> robot-frame mallet target xy in the strategy's workspace."""
    action = np.asarray(action_xy, dtype=float)
    if action.shape != (2,) or not np.all(np.isfinite(action)):
        raise ValueError(f"action must be 2 finite values, got {action!r}")
    return WORKSPACES[strategy].denormalise(action)


def singular_value_weights(jacobian: np.ndarray, z_emphasis: float = 2.0) -> np.ndarray:
    """The paper code's alternative weighting: w ~ 1/s, first two averaged, third x z_emphasis.

    Equal singular values give exactly (0.25, 0.25, 0.5) with the default emphasis.
    """
    inv = 1.0 / np.maximum(np.linalg.svd(jacobian, compute_uv=False), 1e-9)
    xy = 0.5 * (inv[0] + inv[1])
    w = np.array([xy, xy, z_emphasis * inv[2]])
    return w / w.sum()


def pinv_apply(jacobian: np.ndarray, v: np.ndarray) -> np.ndarray:
    """J+ v for a full-row-rank 3 x 7 J via the 3 x 3 normal equations (far cheaper than SVD)."""
    a = np.dot(jacobian, jacobian.T).tolist()  # np.dot: the same BLAS call as @, less overhead
    (a00, a01, a02), (_, a11, a12), (_, _, a22) = a
    c00 = a11 * a22 - a12 * a12
    c01 = a02 * a12 - a01 * a22
    c02 = a01 * a12 - a02 * a11
    det = a00 * c00 + a01 * c01 + a02 * c02
    if not abs(det) > _SINGULAR_DET:
        return np.linalg.pinv(jacobian, rcond=1e-6) @ v
    c11 = a00 * a22 - a02 * a02
    c12 = a01 * a02 - a00 * a12
    c22 = a00 * a11 - a01 * a01
    x0, x1, x2 = v.tolist()
    y = np.array(
        [
            c00 * x0 + c01 * x1 + c02 * x2,
            c01 * x0 + c11 * x1 + c12 * x2,
            c02 * x0 + c12 * x1 + c22 * x2,
        ]
    )
    return np.dot(y / det, jacobian)


@lru_cache(maxsize=8)
def _weights_array(weights: tuple[float, float, float]) -> np.ndarray:
    """Fixed weights as a (read-only) array, built once per tuple rather than every cycle."""
    w = np.asarray(weights, dtype=float)
    w.setflags(write=False)
    return w


def task_velocity(
    kin: ArmKinematics,
    q: np.ndarray,
    target_xyz: np.ndarray,
    dt: float = 0.02,
    weights: tuple[float, float, float] | None = PAPER_WEIGHTS,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(ee, J, w * dx / dt): the mallet point and Jacobian at q, and the weighted Cartesian
    velocity the step asks for."""
    target = np.asarray(target_xyz, dtype=float)
    if target.shape == (2,):
        target = np.array([target[0], target[1], MALLET_Z])
    ee, jac = kin.ee_jacobian(q)
    w = singular_value_weights(jac) if weights is None else _weights_array(tuple(weights))
    return ee, jac, w * (target - ee) / dt


def ik_velocity(
    kin: ArmKinematics,
    q: np.ndarray,
    target_xyz: np.ndarray,
    dt: float = 0.02,
    velocity_scale: float = 1.0,
    weights: tuple[float, float, float] | None = PAPER_WEIGHTS,
) -> np.ndarray:
    """qdot of the paper's IK step; weights None selects the singular-value weighting."""
    _, jac, xdot = task_velocity(kin, q, target_xyz, dt, weights)
    qdot = pinv_apply(jac, xdot)
    ratio = float((np.abs(qdot) * (_INV_VELOCITY / velocity_scale)).max())
    return qdot / ratio if ratio > 1.0 else qdot


def ik_step(
    kin: ArmKinematics,
    q: np.ndarray,
    target_xyz: np.ndarray,
    dt: float = 0.02,
    velocity_scale: float = 1.0,
    weights: tuple[float, float, float] | None = PAPER_WEIGHTS,
) -> ArmCommand:
    """One cycle of the paper's IK: [q + dt * qdot, qdot] (target (2,) means z = MALLET_Z)."""
    qdot = ik_velocity(kin, q, target_xyz, dt, velocity_scale, weights)
    return ArmCommand(position=np.asarray(q, dtype=float) + dt * qdot, velocity=qdot)

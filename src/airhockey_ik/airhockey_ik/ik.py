"""The inverse-Jacobian IK step in two modes (docs/agent.md); the per-strategy workspaces and
velocity fractions it works to are `airhockey_description.workspaces`.

`paper` (the default), one 20 ms cycle: dx = target - FK(q) with z held at the mallet height;
dq = J+ (w * dx) with the (x, y, z) weights (0.25, 0.25, 0.5); qdot = dq / dt, scaled by ONE
common factor so that no joint exceeds the strategy's fraction of its velocity limit (the
direction of motion is kept); the command is q + dt * qdot with qdot.

`posture` (`posture_velocity`): the same task, height first, plus a posture term in the null
space of the 3 x 7 position Jacobian that steers the redundant arm to the elbow angle with the
highest forward speed ceiling (`PostureConfig`). Safety is not this module's job: see `guard.py`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from itertools import pairwise

import numpy as np
from airhockey_description.kinematics import ArmKinematics, pinv_apply, pinv_matrix
from airhockey_description.limits import IIWA14
from airhockey_description.types import ArmCommand
from airhockey_description.workspaces import MALLET_Z, PAPER_WEIGHTS

_INV_VELOCITY = 1.0 / IIWA14.velocity
IK_MODES = ("paper", "posture")


def singular_value_weights(jacobian: np.ndarray, z_emphasis: float = 2.0) -> np.ndarray:
    """The paper code's alternative weighting: w ~ 1/s, first two averaged, third x z_emphasis.

    Equal singular values give exactly (0.25, 0.25, 0.5) with the default emphasis.
    """
    inv = 1.0 / np.maximum(np.linalg.svd(jacobian, compute_uv=False), 1e-9)
    xy = 0.5 * (inv[0] + inv[1])
    w = np.array([xy, xy, z_emphasis * inv[2]])
    return w / w.sum()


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
    mode: str = "paper",
    posture: PostureConfig | None = None,
) -> np.ndarray:
    """qdot of the IK step (`mode` paper or posture); weights None selects the singular-value
    weighting."""
    if check_ik_mode(mode) == "posture":
        vmax = (velocity_scale * IIWA14.velocity).tolist()
        posture = posture or DEFAULT_POSTURE
        _, _, qdot, _ = posture_velocity(kin, q, target_xyz, vmax, dt, weights, posture)
        return qdot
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
    mode: str = "paper",
    posture: PostureConfig | None = None,
) -> ArmCommand:
    """One cycle of the IK: [q + dt * qdot, qdot] (target (2,) means z = MALLET_Z)."""
    qdot = ik_velocity(kin, q, target_xyz, dt, velocity_scale, weights, mode, posture)
    return ArmCommand(position=np.asarray(q, dtype=float) + dt * qdot, velocity=qdot)


def check_ik_mode(mode: str) -> str:
    """`mode` if it is one of IK_MODES, else ValueError naming them (one line)."""
    if mode not in IK_MODES:
        raise ValueError(f"ik_mode must be one of {', '.join(IK_MODES)}, got {mode!r}")
    return mode


# Elbow (joint 4) angle [rad] with the highest forward (+x) speed ceiling of the pseudo-inverse
# step, by the mallet's distance r [m] from the base axis: (r, q4). Measured on the planar
# postures (joints 1, 3, 5, 7 at 0; joints 2 and 6 solved for the mallet point), all joints
# within 80 % of their limits, elbow and wrist above 0.35 m: the ceiling is flat near the
# optimum (within 3 % over +-0.15 rad) and 1.5x (r 0.55 m) to 2.5x (r 1.1 m) that of the
# initial posture's family (joint 4 at -1.84); `experiments/tools/posture_check.py` measures
# it again (src/airhockey_ik/README.md).
ELBOW_TABLE: tuple[tuple[float, float], ...] = (
    (0.55, -1.25),
    (0.70, -0.925),
    (0.85, -0.65),
    (1.00, -0.65),
    (1.15, -0.40),
    (1.30, -0.20),
    (1.45, -0.025),
)


@dataclass(frozen=True)
class PostureConfig:
    """The `posture` mode's secondary objective and its gains (one source of truth).

    The objective is a quadratic pull, projected into the null space of the position
    Jacobian: joint 4 towards `ELBOW_TABLE` at the mallet's radius (the arm's forward speed
    is bound by the shoulder, joint 2, and a straighter elbow lets joints 2, 4 and 6 share a
    forward move; near the initial posture forward is the slow direction, about 1 m/s at
    full scale), joints 3, 5 and 7 towards 0 (a planar arm, the family the table was measured
    on; joint 7 only turns the mallet) and every joint back inside `limit_fraction` of its
    limit (the paper mode lets joint 4 drift onto its 95 % bound in long play). Joints 1, 2
    and 6 carry no pull: the mallet point fixes them given the others.
    """

    gain: float = 4.0  # 1/s: null-space pull towards the table posture
    joint_weights: tuple[float, ...] = (0.0, 0.0, 1.0, 1.0, 1.0, 0.0, 1.0)
    elbow_table: tuple[tuple[float, float], ...] = ELBOW_TABLE
    limit_fraction: float = 0.8  # of the position limit: beyond it a joint is pulled back
    limit_gain: float = 4.0  # 1/s: pull back inside limit_fraction

    def __post_init__(self) -> None:
        if not (0.0 <= self.gain <= 20.0 and 0.0 <= self.limit_gain <= 20.0):
            raise ValueError("posture gains must be in [0, 20] 1/s")
        if len(self.joint_weights) != IIWA14.position.size or min(self.joint_weights) < 0.0:
            raise ValueError("joint_weights must be 7 values >= 0")
        radii = [r for r, _ in self.elbow_table]
        if len(radii) < 2 or radii != sorted(radii):
            raise ValueError("elbow_table needs >= 2 (radius, angle) rows by increasing radius")
        if not 0.0 < self.limit_fraction < 0.95:
            raise ValueError("limit_fraction must be in (0, 0.95)")

    def elbow_angle(self, radius: float) -> float:
        """Joint 4's table angle at `radius` (linear between rows, constant beyond the ends)."""
        table = self.elbow_table
        if radius <= table[0][0]:
            return table[0][1]
        for (r0, a0), (r1, a1) in pairwise(table):
            if radius <= r1:
                return a0 + (a1 - a0) * (radius - r0) / (r1 - r0)
        return table[-1][1]


DEFAULT_POSTURE = PostureConfig()


def _fit(base: list[float], extra: list[float], vmax: list[float]) -> float:
    """The largest s in [0, 1] with |base + s * extra| <= vmax for every joint (base inside)."""
    s = 1.0
    for b, e, v in zip(base, extra, vmax, strict=True):
        if e > 0.0:
            room = (v - b) / e
        elif e < 0.0:
            room = (v + b) / -e
        else:
            continue
        s = room if room < s else s
    return s if s > 0.0 else 0.0


def posture_velocity(
    kin: ArmKinematics,
    q: np.ndarray,
    target_xyz: np.ndarray,
    vmax: list[float],
    dt: float = 0.02,
    weights: tuple[float, float, float] | None = PAPER_WEIGHTS,
    posture: PostureConfig = DEFAULT_POSTURE,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(ee, J, qdot, task velocity) of the `posture` mode's step, every |qdot_i| <= vmax_i.

    In priority order, each part in the joint speed the ones before it left:
    1. the whole height error this cycle (the paper's step corrects half of it and scales it
       down with a fast move, so the commanded height drifts to the band's end);
    2. the x, y move of the paper's weights, one common factor (its direction is kept);
    3. the posture term N g, N = I - J+ J: it moves no mallet point to first order
       (J N g = 0), so the task velocity returned is J qdot.
    Per-joint work is on plain floats (7 elements: numpy's per-call overhead would dominate).
    """
    target = np.asarray(target_xyz, dtype=float)
    if target.shape == (2,):
        target = np.array([target[0], target[1], MALLET_Z])
    ee, jac = kin.ee_jacobian(q)
    w = singular_value_weights(jac) if weights is None else weights
    ex, ey, ez = ((target - ee) / dt).tolist()
    pinv = pinv_matrix(jac).tolist()  # 7 rows (x, y, z)
    z = [row[2] * ez for row in pinv]
    ratio = max(abs(d) / v for d, v in zip(z, vmax, strict=True))
    if ratio > 1.0:
        z, ez = [d / ratio for d in z], ez / ratio
    vx, vy = w[0] * ex, w[1] * ey
    xy = [row[0] * vx + row[1] * vy for row in pinv]
    s = _fit(z, xy, vmax)
    task = [a + s * b for a, b in zip(z, xy, strict=True)]
    xdot = np.array([s * vx, s * vy, ez])
    x, y, _ = ee.tolist()
    g = _posture_gradient(np.asarray(q, dtype=float).tolist(), math.hypot(x, y), posture)
    j0, j1, j2 = np.dot(jac, g).tolist()
    null = [gi - r[0] * j0 - r[1] * j1 - r[2] * j2 for gi, r in zip(g, pinv, strict=True)]
    s = _fit(task, null, vmax)
    return ee, jac, np.array([a + s * b for a, b in zip(task, null, strict=True)]), xdot


_LIMIT = IIWA14.position.tolist()


def _posture_gradient(q: list[float], radius: float, posture: PostureConfig) -> list[float]:
    """Joint velocity [rad/s] up the posture objective (before the null-space projection)."""
    goal = list(q)
    goal[2] = goal[4] = goal[6] = 0.0
    goal[3] = posture.elbow_angle(radius)
    g = []
    k, kl, f = posture.gain, posture.limit_gain, posture.limit_fraction
    for x, x_goal, wi, limit in zip(q, goal, posture.joint_weights, _LIMIT, strict=True):
        band = f * limit
        outside = x - band if x > band else (x + band if x < -band else 0.0)
        g.append(k * wi * (x_goal - x) - kl * outside)
    return g

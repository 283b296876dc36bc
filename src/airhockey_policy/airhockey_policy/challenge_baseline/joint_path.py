"""The challenge baseline's joint-space execution of a planned Cartesian piece.

The challenge's agent does not send its Cartesian plan: it turns each piece into joint
positions, one control step at a time, and the arm follows those. Per planned point it takes
the least-norm joint velocity that would reach the point in one step, corrected in the
Jacobian's null space towards an anchor posture (a quadratic programme whose bounds are 90 %
of the velocity limits and 92 % of the position limits), and it advances the joints by the
mean of the previous and the new velocity (the trapezoidal rule). A piece whose programme has
no solution at some point is refused and re-planned by the tactic. The commanded velocities
are a cubic spline's through those positions (its start slope the previous command's, no
curvature at its end); the next piece starts from them.

The trapezoidal step makes the joints lag the plan while it accelerates and refuses fast
sideways plans that a plain least-speed check accepts: measured in the challenge's env, its
DEFEND mallet ran up to 10 cm behind our Cartesian plan, and that decides whether a glancing
save reaches the puck. Reproducing this execution is what makes the rebuilt agent's saves,
misses and own goals the challenge agent's (docs/opponents.md). Here the joints are an
internal model of the challenge's commanded arm; the mallet target sent to our IK is their
forward kinematics.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import quadprog
from airhockey_description.kinematics import ArmKinematics
from airhockey_description.limits import IIWA14, Q0
from airhockey_description.workspaces import MALLET_Z

from .tracker import CONTROL_DT

# The challenge's anchor posture is its initial one, Q0 (the mallet at home, (0.65, 0)); the
# weights of the pull towards it, per joint:
ANCHOR = tuple(Q0.tolist())
ANCHOR_WEIGHTS = (10.0, 1.0, 10.0, 1.0, 10.0, 10.0, 1.0)


@dataclass(frozen=True)
class JointPathConfig:
    dt: float = CONTROL_DT
    velocity_fraction: float = 0.9
    position_fraction: float = 0.92
    height: float = MALLET_Z  # m, the planned points' height in the robot frame
    anchor: tuple[float, ...] = ANCHOR
    anchor_weights: tuple[float, ...] = ANCHOR_WEIGHTS


@dataclass(frozen=True)
class JointPiece:
    """A piece as the arm runs it: per control step the commanded joints and velocities and
    the mallet xy and xy velocity they put it at."""

    joints: np.ndarray  # (n, 7)
    joint_velocities: np.ndarray  # (n, 7)
    positions: np.ndarray  # (n, 2), robot frame
    velocities: np.ndarray  # (n, 2)


class JointPath:
    """Runs planned points through the challenge's joint-space step from a commanded state."""

    def __init__(self, kinematics: ArmKinematics, config: JointPathConfig | None = None) -> None:
        self.kinematics = kinematics
        self.config = c = config or JointPathConfig()
        self._weights = np.asarray(c.anchor_weights, dtype=float)
        self._anchor = np.asarray(c.anchor, dtype=float)
        self._velocity_bound = c.velocity_fraction * IIWA14.velocity
        self._position_bound = c.position_fraction * IIWA14.position

    def run(self, points: np.ndarray, q: np.ndarray, dq: np.ndarray) -> JointPiece | None:
        """The piece through `points` ((n, 2) mallet xy, robot frame) from commanded joints `q`
        and velocities `dq`, or None where a step has no solution within the bounds (or there
        are no points)."""
        if len(points) == 0:
            return None
        dt = self.config.dt
        q, dq = np.array(q, dtype=float), np.array(dq, dtype=float)
        start_q, start_dq = q.copy(), dq.copy()
        n = len(points)
        joints, jacobians = np.empty((n, 7)), np.empty((n, 3, 7))
        positions = np.empty((n, 2))
        ee, jac = self.kinematics.ee_jacobian(q)
        for i, (x, y) in enumerate(points):
            step = self._step(np.array([x, y, self.config.height]), q, ee, jac)
            if step is None:
                return None
            q = q + 0.5 * (dq + step) * dt
            dq = step
            # this knot's mallet and Jacobian serve the piece and the next point's step
            ee, jac = self.kinematics.ee_jacobian(q)
            joints[i], jacobians[i], positions[i] = q, jac, ee[:2]
        velocities = _spline_slopes(start_q, joints, start_dq, dt)
        mallet_velocities = np.einsum("nij,nj->ni", jacobians[:, :2], velocities)
        return JointPiece(joints, velocities, positions, mallet_velocities)

    def _step(
        self, goal: np.ndarray, q: np.ndarray, ee: np.ndarray, jac: np.ndarray
    ) -> np.ndarray | None:
        """The joint velocity for one step from `q` (mallet `ee`, Jacobian `jac`) towards
        `goal`: least-norm, plus the null-space correction that pulls towards the anchor
        posture within the bounds."""
        least = np.linalg.lstsq(jac, (goal - ee) / self.config.dt, rcond=None)[0]
        null = np.linalg.svd(jac)[2][3:].T  # (7, 4): orthonormal basis of the null space
        upper = np.minimum(self._velocity_bound, (self._position_bound - q) / self.config.dt)
        lower = np.maximum(-self._velocity_bound, (-self._position_bound - q) / self.config.dt)
        weighted = null.T * self._weights  # (4, 7) = N^T W
        # The challenge's programme: min 1/2 y^T (N^T W N / 2) y + (least - pull)^T W N y.
        hessian = weighted @ null / 2.0
        linear = weighted @ (least - (self._anchor - q))
        constraints = np.hstack([null.T, -null.T])  # (4, 14): N y >= lower - least, ...
        bounds = np.concatenate([lower - least, least - upper])
        try:
            y = quadprog.solve_qp(hessian, -linear, constraints, bounds)[0]
        except ValueError:  # the bounds leave no solution
            return None
        return least + null @ y


def _spline_slopes(q0: np.ndarray, qs: np.ndarray, dq0: np.ndarray, dt: float) -> np.ndarray:
    """Slopes at the knots qs of the cubic spline through q0, qs (uniform spacing dt) with
    slope dq0 at q0 and no curvature at the last knot: the challenge's commanded velocities."""
    y = np.vstack([q0, qs])  # (n + 1, 7)
    n = len(qs)
    # Second derivatives m_0..m_n: clamped start, natural end, the usual tridiagonal rows.
    a = np.zeros((n + 1, n + 1))
    rhs = np.zeros_like(y)
    a[0, 0], a[0, 1] = 2.0, 1.0
    rhs[0] = 6.0 / dt * ((y[1] - y[0]) / dt - dq0)
    for i in range(1, n):
        a[i, i - 1], a[i, i], a[i, i + 1] = 1.0, 4.0, 1.0
        rhs[i] = 6.0 / dt**2 * (y[i + 1] - 2.0 * y[i] + y[i - 1])
    a[n, n] = 1.0
    m = np.linalg.solve(a, rhs)
    # slope at knot i from the segment [i - 1, i]
    return (y[1:] - y[:-1]) / dt + dt * (m[:-1] + 2.0 * m[1:]) / 6.0

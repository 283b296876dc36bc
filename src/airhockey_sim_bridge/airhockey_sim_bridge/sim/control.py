"""Low-level joint control over a 20 ms cycle (docs/control.md), vectorised over substeps and arms.

Per substep i (t_i = i ms, i = 1..20) the challenge computes: interpolated set point
(q_d, qd_d, qdd_d) -> k = 20 safety limiter -> tau = M qdd_d + bias + Kp e + Kd ed, clipped.
Here a whole cycle of both arms (joint vectors stacked to 14) is computed at once in numpy and
handed to the model's integrator actuators (scene.py) as activations
act_i = q_d,i + (Kd qd_d,i + tau_ff,i) / Kp, so that the actuator force Kp act - Kp q - Kd qd
equals the challenge's PD plus feed-forward, clipped by the actuator force range.

Approximation (measured against the exact per-substep controller in tests/test_sim_control.py):
M and the bias (gravity + Coriolis) are evaluated once per cycle, at its start, instead of at
every substep. The PD terms, the interpolation, the limiter and the torque clipping are exact.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from enum import Enum

import numpy as np

from .scene import PHYSICS_DT, SUBSTEPS

LIMITER_K = 20.0


class Interpolation(Enum):
    LINEAR = "linear"  # challenge order -1: q and qdot each linear (the paper's choice)
    CUBIC = "cubic"  # challenge order 3: cubic Hermite through both endpoints
    Q_LINEAR = "q_linear"  # challenge order 1: q linear, qdot constant

    @property
    def affine(self) -> bool:
        """True when the set points are affine in time (one activation slope per cycle)."""
        return self is not Interpolation.CUBIC


_LINEAR, _Q_LINEAR = Interpolation.LINEAR, Interpolation.Q_LINEAR  # (enum lookups are slow)


_T = SUBSTEPS * PHYSICS_DT
_SUBSTEPS = float(SUBSTEPS)  # (numpy would convert the int at every division)
_S_ALL = (np.arange(1, SUBSTEPS + 1) / SUBSTEPS)[:, None]  # (20, 1) fraction of the cycle


def interpolate(
    mode: Interpolation,
    q0: np.ndarray,
    qd0: np.ndarray,
    q1: np.ndarray,
    qd1: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Set points (q, qd, qdd), each (20, n), from the previous set point (q0, qd0) to the
    command (q1, qd1). For the affine modes qdd is constant and returned as one (n,) row."""
    s = _S_ALL
    dq = q1 - q0
    if mode is Interpolation.LINEAR:
        q = q0 + s * dq
        dqd = qd1 - qd0
        qd = qd0 + s * dqd
        qdd = dqd / _T  # (n,): constant, broadcasts over the rows
    elif mode is Interpolation.Q_LINEAR:
        q = q0 + s * dq
        qd = np.tile(dq / _T, (s.shape[0], 1))
        qdd = np.zeros(q.shape[1])
    else:
        # Hermite cubic q(t) = q0 + qd0 t + a2 t^2 + a3 t^3 on [0, T].
        t = s * _T
        a2 = (3 * dq - (2 * qd0 + qd1) * _T) / _T**2
        a3 = (-2 * dq + (qd0 + qd1) * _T) / _T**3
        q = q0 + qd0 * t + a2 * t**2 + a3 * t**3
        qd = qd0 + 2 * a2 * t + 3 * a3 * t**2
        qdd = 2 * a2 + 6 * a3 * t
    return q, qd, qdd


class JointLimiter:
    """The challenge's joint safety limiter (k = 20) for n stacked joints.

    Per substep, relative to the previous (limited) set point p: velocity bounds
    [max(-v, k (-q_max - p)), min(v, k (q_max - p))] (narrowed near the position limits), the
    velocity clipped to them and the position clipped to p + bound * 1 ms.
    """

    def __init__(self, position: np.ndarray, velocity: np.ndarray, k: float = LIMITER_K) -> None:
        self.position = np.asarray(position, float)  # (n,) q_max
        self.velocity = np.asarray(velocity, float)  # (n,) v_max
        self.k = k
        # Fast accept (passes_affine): start and end positions where no narrowing applies,
        # end velocities, and the constant position step as a velocity.
        safe = self.position - self.velocity / k
        v = self.velocity
        self._fast_bounds = np.concatenate((safe, safe, safe, v, v, v))
        free = np.full_like(v, np.inf)
        self._stacked_bounds = np.array([safe, free, safe, v, safe, v, v, free]).reshape(4, 2, -1)

    def passes(self, q: np.ndarray, qd: np.ndarray, prev: np.ndarray) -> bool:
        """True when no set point row (q[i], qd[i]) after prev[i] would be clipped."""
        upper = np.minimum(self.velocity, self.k * (self.position - prev))
        lower = np.maximum(-self.velocity, self.k * (-self.position - prev))
        step = (q - prev) / PHYSICS_DT
        return bool(((qd <= upper) & (qd >= lower) & (step <= upper) & (step >= lower)).all())

    def passes_fast(self, *rows: np.ndarray) -> bool:
        """Sufficient check: positions (the first three rows) clear of the narrowing zone,
        velocities (the last three) within +-v."""
        bounds = self._fast_bounds
        # count_nonzero rather than .all(): a third of the time; NaN fails either way
        return np.count_nonzero(np.abs(np.concatenate(rows)) <= bounds) == bounds.size

    def passes_fast_stacked(self, cycle: np.ndarray) -> bool:
        """passes_fast for the (4, 2, n) rows affine_cycle builds: (start, first substep, end)
        set points, (dq, dqd) / T. Rows outside the check (start and rate of qd) get an
        infinite bound, which any finite number passes."""
        bounds = self._stacked_bounds
        return np.count_nonzero(np.abs(cycle) <= bounds) == bounds.size

    def passes_affine(self, q_ends: np.ndarray, qd_ends: np.ndarray, q_start: np.ndarray) -> bool:
        """Exact check for an affine cycle from its first and last rows: every bound is affine,
        concave or convex in the substep index, so its worst case is at an end.

        Fast accept first: away from the position limits (|p| <= q_max - v / k) the bounds are
        just +-v, so the cycle passes when its velocities and position steps stay within v."""
        step = (q_ends[0] - q_start) / PHYSICS_DT
        if self.passes_fast(q_start, q_ends[0], q_ends[1], *qd_ends, step):
            return True
        dq = (q_ends[1] - q_ends[0]) / (SUBSTEPS - 1)
        prev = np.vstack((q_start, q_ends[1] - dq))
        return self.passes(q_ends, qd_ends, prev)

    def apply(
        self,
        q: np.ndarray,
        qd: np.ndarray,
        qdd: np.ndarray,
        q_start: np.ndarray,
        qd_start: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
        """Limit a full cycle (20, n); returns (q, qd, qdd, clipped)."""
        prev = np.vstack((q_start, q[:-1]))
        if self.passes(q, qd, prev):
            return q, qd, qdd, False
        q, qd = q.copy(), qd.copy()
        p = q_start
        for i in range(q.shape[0]):
            hi = np.minimum(self.velocity, self.k * (self.position - p))
            lo = np.maximum(-self.velocity, self.k * (-self.position - p))
            qd[i] = np.clip(qd[i], lo, hi)
            q[i] = np.clip(q[i], p + lo * PHYSICS_DT, p + hi * PHYSICS_DT)
            p = q[i]
        qdd = np.diff(np.vstack((qd_start, qd)), axis=0) / PHYSICS_DT
        return q, qd, qdd, True


def activations(
    q: np.ndarray,
    qd: np.ndarray,
    qdd: np.ndarray,
    mass_matrix: np.ndarray,
    bias: np.ndarray,
    kp: np.ndarray,
    kd: np.ndarray,
) -> np.ndarray:
    """Activations (rows, n) that make Kp act - Kp q - Kd qd = M qdd + bias + Kp e + Kd ed."""
    tau_ff = qdd @ mass_matrix.T + bias
    return q + (kd * qd + tau_ff) / kp


class AffineCycle:
    """Closed form of interpolate + activations for the affine modes, for n stacked joints with
    fixed gains: the activation at the first substep, its slope per second and the set point
    velocity at the cycle end, or None when the limiter may clip (then the full cycle must be
    computed). Same values as the general path with a fraction of the numpy calls (this runs
    at every control step)."""

    def __init__(self, kp: np.ndarray, kd: np.ndarray, limiter: JointLimiter) -> None:
        self.kp = np.asarray(kp, float)
        self.kd = np.asarray(kd, float)
        self.limiter = limiter
        self._kd_over_kp = self.kd / self.kp  # the quotient the slope takes, once
        n = self.kp.size
        # scalar operands as arrays (numpy converts a Python scalar at every call)
        self._substeps = np.full((2, n), _SUBSTEPS)
        self._period = np.full((2, n), _T)
        # work rows (start, first substep, end, rate (dq, dqd) / T), reused: nothing returned
        # is a view of them
        self._cycle = np.empty((4, 2, n))
        self._first, self._rate = self._cycle[1], self._cycle[3]

    def __call__(
        self,
        mode: Interpolation,
        start: np.ndarray,
        end: np.ndarray,
        mass_matrix: np.ndarray,
        bias: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """start = (q0, qd0) and end = (q1, qd1) as (2, n) rows, finite: position and velocity
        are differenced and ramped in one numpy call each (the same elementwise values)."""
        kp, kd = self.kp, self.kd
        if mode is _LINEAR:
            cycle = self._cycle
            cycle[0] = start
            cycle[2] = end
            delta = end - start  # dq, dqd
            first = np.add(start, delta / self._substeps, out=self._first)
            rate = np.divide(delta, self._period, out=self._rate)
            q_first, qd_first, qd1 = first[0], first[1], end[1]
            tau_ff = np.dot(mass_matrix, rate[1]) + bias
            slope = (delta[0] + self._kd_over_kp * delta[1]) / self._period[0]
            passes = self.limiter.passes_fast_stacked(cycle)
        elif mode is _Q_LINEAR:
            q0, q1 = start[0], end[0]
            dq = q1 - q0
            qd_first = qd1 = dq / _T
            tau_ff = bias
            slope = dq / _T
            q_first = q0 + dq / _SUBSTEPS
            passes = self.limiter.passes_fast(q0, q_first, q1, qd_first, qd1, dq / _T)
        else:
            raise ValueError(f"{mode} is not affine")
        if not passes:
            ends = np.vstack((q_first, end[0]))
            if not self.limiter.passes_affine(ends, np.vstack((qd_first, qd1)), start[0]):
                return None
        return q_first + (kd * qd_first + tau_ff) / kp, slope, qd1


def pd_torque(
    q_d: np.ndarray,
    qd_d: np.ndarray,
    qdd_d: np.ndarray,
    q: np.ndarray,
    qd: np.ndarray,
    mass_matrix: np.ndarray,
    bias: np.ndarray,
    kp: np.ndarray,
    kd: np.ndarray,
    torque_limit: np.ndarray,
) -> np.ndarray:
    """The challenge's per-substep feed-forward PD, clipped (the exact reference)."""
    tau = mass_matrix @ qdd_d + bias + kp * (q_d - q) + kd * (qd_d - qd)
    return np.clip(tau, -torque_limit, torque_limit)


def mallet_flat_angles(link7_rotations: np.ndarray) -> list[float]:
    """Universal-joint angles (a about x, then b about y) that point each mallet axis down.

    link7_rotations: (k, 9) row-major rotation matrices R7 (MuJoCo xmat). The mallet frame is
    link7's frame rotated by Rx(a) Ry(b); its z axis must equal world -z, i.e.
    Rx(a) Ry(b) e_z = R7^T (0, 0, -1) = r, so b = asin(r_x), a = atan2(-r_y, r_z).
    Returns [a0, b0, a1, b1, ...] (plain floats: k is 2, numpy would be slower).
    """
    return mallet_angles_from_rows(link7_rotations[:, 6:9].tolist())


def mallet_angles_from_rows(third_rows: Iterable[Sequence[float]]) -> list[float]:
    """mallet_flat_angles from the third rows (R7[2, 0], R7[2, 1], R7[2, 2]) alone."""
    angles = []
    for r20, r21, r22 in third_rows:
        # r = R7^T (0, 0, -1) = -(R7[2, 0], R7[2, 1], R7[2, 2])
        angles += [math.atan2(r21, -r22), math.asin(max(-1.0, min(1.0, -r20)))]
    return angles

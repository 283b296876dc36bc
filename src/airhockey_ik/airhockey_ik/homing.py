"""The return to the home posture: a jerk-limited, time-optimal joint trajectory (ruckig).

Why jerk-limited: homing runs outside the policy's cycle-by-cycle tracking (after a fault was
cleared, between matches), often from a hold, as one long move of every joint at once; a
velocity ramp that switches acceleration on and off in one cycle would shake the arm and the
mallet on the table. The trajectory starts from the measured joint state (q clipped into the
95 % position bounds, as `CommandGuard.reset` does; acceleration taken as zero) and ends at rest
at `airhockey_description.limits.Q0`; every joint arrives at the same time (ruckig's time
synchronisation), each within:

- velocity: the guard's speed bound, min(strategy scale x limit, 95 % constraint);
- acceleration: the guard's (`GuardConfig.acceleration`, the limits table's 10 x velocity);
- jerk: acceleration / HOME_JERK_TIME. The datasheet gives no jerk bound; 0.1 s (5 control
  cycles) from zero to full acceleration spreads each ramp over several commands that the
  bridge's linear interpolation and the joint PD follow, and costs about 0.1 s on a return
  of 0.3-1.5 s.

It is sampled at the control cycle: sample k is the command (state at the end of cycle k),
the last one exactly home at rest. `first_violation` runs every sample through the guard's
final hard check before the arm moves; the joint-space path lifts the mallet off the table
line by up to ~1 mm per 4 cm of distance from home, so from far out (x beyond ~1.15 m) it
would leave the end-effector box and the return is refused with the reason.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import ruckig
from airhockey_description.kinematics import ArmKinematics
from airhockey_description.limits import N_JOINTS, Q0
from airhockey_description.types import ArmCommand

from airhockey_ik.guard import POSITION_BOUND, Violation, check_command

HOME_JERK_TIME = 0.1  # s from zero to full acceleration (see the module docstring)


class HomingError(RuntimeError):
    """No home trajectory from this state; the text says why."""


@dataclass(frozen=True)
class HomeTrajectory:
    """Samples at the end of each control cycle, shape (n, 7); the last one is home at rest."""

    position: np.ndarray  # rad
    velocity: np.ndarray  # rad/s
    acceleration: np.ndarray  # rad/s^2
    duration: float  # s, of the continuous trajectory (<= n x dt)

    def __len__(self) -> int:
        return len(self.position)

    def command(self, k: int) -> ArmCommand:
        return ArmCommand(self.position[k].copy(), self.velocity[k].copy())


def plan_home(
    q: np.ndarray,
    qd: np.ndarray,
    max_velocity: np.ndarray,
    max_acceleration: np.ndarray,
    dt: float,
    home: np.ndarray = Q0,
) -> HomeTrajectory:
    """The time-optimal jerk-limited trajectory from the measured (q, qd) to home at rest."""
    q = np.asarray(q, dtype=float)
    qd = np.asarray(qd, dtype=float)
    if q.shape != (N_JOINTS,) or qd.shape != (N_JOINTS,):
        raise HomingError(f"need {N_JOINTS} joint positions and velocities")
    if not (np.isfinite(q).all() and np.isfinite(qd).all()):
        raise HomingError("measured state not finite")
    inp = ruckig.InputParameter(N_JOINTS)
    inp.current_position = np.clip(q, -POSITION_BOUND, POSITION_BOUND).tolist()
    inp.current_velocity = qd.tolist()
    inp.current_acceleration = [0.0] * N_JOINTS
    inp.target_position = np.asarray(home, dtype=float).tolist()
    inp.target_velocity = [0.0] * N_JOINTS
    inp.target_acceleration = [0.0] * N_JOINTS
    acceleration = np.asarray(max_acceleration, dtype=float)
    inp.max_velocity = np.asarray(max_velocity, dtype=float).tolist()
    inp.max_acceleration = acceleration.tolist()
    inp.max_jerk = (acceleration / HOME_JERK_TIME).tolist()
    inp.max_position = POSITION_BOUND.tolist()  # ruckig refuses a path that would pass them
    inp.min_position = (-POSITION_BOUND).tolist()
    trajectory = ruckig.Trajectory(N_JOINTS)
    result = ruckig.Ruckig(N_JOINTS).calculate(inp, trajectory)
    if result not in (ruckig.Result.Working, ruckig.Result.Finished):
        raise HomingError(f"no home trajectory: ruckig {result.name}")
    n = max(1, math.ceil(trajectory.duration / dt - 1e-9))
    samples = np.array(
        [trajectory.at_time(min(k * dt, trajectory.duration)) for k in range(1, n + 1)]
    )  # (n, 3, 7): position, velocity, acceleration
    samples[-1] = (inp.target_position, np.zeros(N_JOINTS), np.zeros(N_JOINTS))  # no rounding
    return HomeTrajectory(samples[:, 0], samples[:, 1], samples[:, 2], float(trajectory.duration))


def first_violation(kin: ArmKinematics, trajectory: HomeTrajectory) -> tuple[int, Violation] | None:
    """(sample index, what it breaks) for the first sample the guard's hard check refuses."""
    for k in range(len(trajectory)):
        violation = check_command(kin, trajectory.command(k))
        if violation is not None:
            return k, violation
    return None

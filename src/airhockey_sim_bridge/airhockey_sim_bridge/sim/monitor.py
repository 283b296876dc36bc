"""Constraint monitor and penalty points of one arm (docs/rules_and_penalties.md#constraints).

Checked on the measured state after every control step (joint velocity: the low-pass filtered
velocity the agents observe, as the challenge's observation-based check). Each violation type
costs its points at most once per 500-step episode; computation time is scored per episode from
its max and mean.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import Enum
from operator import gt

import numpy as np
from airhockey_description.limits import CARTESIAN, IIWA14


class Violation(Enum):
    JOINT_POSITION = "joint_position"
    JOINT_VELOCITY = "joint_velocity"
    END_EFFECTOR = "end_effector"
    LINK_HEIGHT = "link_height"  # elbow (link 4) or wrist (link 7) too low
    COMPUTATION_TIME = "computation_time"


POINTS = {
    Violation.JOINT_POSITION: 2.0,
    Violation.JOINT_VELOCITY: 1.0,
    Violation.END_EFFECTOR: 3.0,
    Violation.LINK_HEIGHT: 3.0,
}

EPISODE_STEPS = 500
CONTROL_BUDGET = 0.02  # s per control step


def computation_time_points(times: list[float]) -> float:
    """Penalty of one episode's computation times (docs/rules_and_penalties.md#penalty-points)."""
    if not times:
        return 0.0
    worst, mean = max(times), float(np.mean(times))
    if worst > 0.2 or mean > CONTROL_BUDGET:
        return 2.0
    if worst > 0.1:
        return 1.0
    if worst > CONTROL_BUDGET:
        return 0.5
    return 0.0


_POSITION_BOUNDS = IIWA14.position_constraint.tolist()
_VELOCITY_BOUNDS = IIWA14.velocity_constraint.tolist()


def violations(
    q: np.ndarray, qd: np.ndarray, ee: Sequence[Sequence[float]], link_z: Sequence[Sequence[float]]
) -> list[list[Violation]]:
    """State constraints broken by k arms' measurements: q, qd (k, 7) arrays; ee (k, 3) and
    link_z (k, 2) (elbow, wrist height) as arrays or nested lists; robot frames, metres.

    All in plain Python floats (for k = 2 a fraction of numpy's per-call cost); a joint breaks
    its bound when |value| > bound, so NaN breaks none, as numpy's comparison would have it.
    """
    c = CARTESIAN
    found = []
    q, qd = np.asarray(q, float).tolist(), np.asarray(qd, float).tolist()
    for i in range(len(q)):
        x, y, z = ee[i]
        row = []
        if any(map(gt, map(abs, q[i]), _POSITION_BOUNDS)):
            row.append(Violation.JOINT_POSITION)
        if any(map(gt, map(abs, qd[i]), _VELOCITY_BOUNDS)):
            row.append(Violation.JOINT_VELOCITY)
        if not (x > c.ee_x_min and abs(y) < c.ee_y_abs_max and c.ee_z_min < z < c.ee_z_max):
            row.append(Violation.END_EFFECTOR)
        if min(link_z[i]) <= c.link_z_min:
            row.append(Violation.LINK_HEIGHT)
        found.append(row)
    return found


@dataclass
class ConstraintMonitor:
    """Penalty bookkeeping for one arm over a match."""

    episode_steps: int = EPISODE_STEPS
    penalty_points: float = 0.0
    counts: dict[Violation, int] = field(default_factory=lambda: dict.fromkeys(Violation, 0))
    penalised_episodes: dict[Violation, int] = field(
        default_factory=lambda: dict.fromkeys(Violation, 0)
    )
    _episode_hits: set[Violation] = field(default_factory=set)
    _episode_times: list[float] = field(default_factory=list)
    _all_time_sum: float = 0.0
    _all_time_max: float = 0.0
    _n_times: int = 0
    _steps: int = 0

    def record(self, found: list[Violation], compute_time: float | None) -> None:
        """Account one control step's violations and computation time (s, None = unknown)."""
        for v in found:
            self.counts[v] += 1
            if v not in self._episode_hits:
                self._episode_hits.add(v)
                self.penalised_episodes[v] += 1
                self.penalty_points += POINTS[v]
        if compute_time is not None:
            self._episode_times.append(compute_time)
            self._all_time_sum += compute_time
            self._all_time_max = max(self._all_time_max, compute_time)
            self._n_times += 1
            if compute_time > CONTROL_BUDGET:
                self.counts[Violation.COMPUTATION_TIME] += 1
        self._steps += 1
        if self._steps % self.episode_steps == 0:
            self.close_episode()

    def close_episode(self) -> None:
        """Score the episode's computation time and start a new episode."""
        points = computation_time_points(self._episode_times)
        if points > 0:
            self.penalty_points += points
            self.penalised_episodes[Violation.COMPUTATION_TIME] += 1
        self._episode_hits.clear()
        self._episode_times.clear()

    @property
    def compute_time_mean(self) -> float:
        return self._all_time_sum / self._n_times if self._n_times else 0.0

    @property
    def compute_time_max(self) -> float:
        return self._all_time_max

    def summary(self) -> dict:
        return {
            "penalty_points": self.penalty_points,
            "violations": {v.value: self.counts[v] for v in Violation},
            "penalised_episodes": {v.value: self.penalised_episodes[v] for v in Violation},
            "computation_time": {
                "mean_s": self.compute_time_mean,
                "max_s": self.compute_time_max,
            },
        }

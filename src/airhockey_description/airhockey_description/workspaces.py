"""What the arm makes of a mallet target, per strategy (docs/agent.md#action).

A policy's target is a robot-frame (x, y) inside its strategy's workspace box; z is held at
`MALLET_Z`. The arm's IK (airhockey_ik) moves towards it at the strategy's fraction of the joint
velocity limits, closing `PAPER_WEIGHTS` of the (x, y, z) gap per 20 ms cycle. Policies read
these facts to shape and lead their targets; the IK and its guard enforce them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from airhockey_description.frames import BASE_HEIGHT
from airhockey_description.geometry import TABLE
from airhockey_description.types import Strategy

MALLET_Z = TABLE.mallet_height - BASE_HEIGHT  # 0.1645: ee height above the base (robot frame)
PAPER_WEIGHTS = (0.25, 0.25, 0.5)  # the IK step's (x, y, z) weights: gap fraction per cycle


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

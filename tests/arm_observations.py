"""Test helper: one arm's observation of a resting puck, for the policy tests of the baseline."""

from __future__ import annotations

import numpy as np
from airhockey_description.limits import N_JOINTS, Q0
from airhockey_description.types import ArmObservation
from airhockey_policy.baseline.predictor import CONTROL_DT


def still_puck_obs(puck_xy=(1.0, 0.0), step: int = 0, q=Q0) -> ArmObservation:
    """Puck at rest at `puck_xy` (robot frame), arm at rest at `q`; the time follows the step."""
    return ArmObservation(
        puck_position=np.asarray(puck_xy, dtype=float),
        puck_yaw=0.0,
        puck_velocity=np.zeros(3),
        puck_tracked=True,
        joint_positions=np.asarray(q, dtype=float),
        joint_velocities=np.zeros(N_JOINTS),
        opponent_mallet=np.array([2.37, 0.0, 0.1645]),
        time=step * CONTROL_DT,
        step=step,
    )

"""HoldPolicy: the trivial opponent that keeps the mallet where the match started it.

Used by tests and measurements (e.g. the baseline must score against it without conceding).
"""

from __future__ import annotations

import numpy as np
from airhockey_description.kinematics import ArmKinematics
from airhockey_description.types import ArmObservation, MalletTargetCommand, Strategy


class HoldPolicy:
    """Targets the forward-kinematics mallet position of the posture seen at reset()."""

    strategy = Strategy.HOLD

    def __init__(self, kinematics: ArmKinematics | None = None) -> None:
        self.kinematics = kinematics or ArmKinematics()
        self._target: np.ndarray | None = None

    def reset(self, obs: ArmObservation) -> None:
        q = np.asarray(obs.joint_positions, dtype=float)
        if q.shape == (7,) and np.all(np.isfinite(q)):
            self._target = self.kinematics.fk(q)[:2]

    def act(self, obs: ArmObservation) -> MalletTargetCommand:
        if self._target is None:  # act() before reset(): the first usable posture is the one held
            self.reset(obs)
        if self._target is None:
            raise ValueError("HoldPolicy needs one finite 7-joint reading to know what to hold")
        return MalletTargetCommand(self._target.copy(), self.strategy)

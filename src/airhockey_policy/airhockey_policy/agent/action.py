"""From the network's normalised action to a mallet target (docs/agent.md#action).

The EMA runs on the normalised action, before de-normalisation, during training as well as in
deployment: it is part of the dynamics the policy learns.
"""

from __future__ import annotations

import numpy as np
from airhockey_description.types import MalletTargetCommand, Strategy

from airhockey_description import workspaces

EMA_KEEP = 0.75  # a = 0.75 a_prev + 0.25 a_new


def denormalise(action: np.ndarray, strategy: Strategy) -> np.ndarray:
    """Normalised action in [-1, 1]^2 -> robot-frame target xy in the strategy's workspace."""
    return np.asarray(workspaces.denormalise(np.asarray(action, dtype=np.float64), strategy))[:2]


def normalise(xy: np.ndarray, strategy: Strategy) -> np.ndarray:
    """Inverse of `denormalise` (it is affine), clipped to [-1, 1]."""
    centre = denormalise(np.zeros(2), strategy)
    half = denormalise(np.ones(2), strategy) - centre
    return np.clip((np.asarray(xy, dtype=np.float64)[:2] - centre) / half, -1.0, 1.0)


class ActionFilter:
    """EMA smoothing + de-normalisation for one strategy.

    `reset(mallet_xy)` seeds the filter with the current mallet position, so an episode starts
    from where the mallet is instead of pulling it towards the workspace centre. Non-finite
    actions are ignored (the previous smoothed action is held).
    """

    def __init__(self, strategy: Strategy, keep: float = EMA_KEEP) -> None:
        if not 0.0 <= keep < 1.0:
            raise ValueError(f"EMA keep factor must be in [0, 1), got {keep}")
        self.strategy = Strategy(strategy)
        self.keep = keep
        self._prev: np.ndarray | None = None

    @property
    def smoothed(self) -> np.ndarray | None:
        return None if self._prev is None else self._prev.copy()

    def reset(self, mallet_xy: np.ndarray | None = None) -> None:
        if mallet_xy is None or not np.all(np.isfinite(np.asarray(mallet_xy)[:2])):
            self._prev = None
        else:
            self._prev = normalise(mallet_xy, self.strategy)

    def smooth(self, action: np.ndarray) -> np.ndarray:
        """Normalised action -> smoothed normalised action."""
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.size != 2:
            raise ValueError(f"action must have 2 values, got {a.size}")
        if not np.all(np.isfinite(a)):
            a = self._prev if self._prev is not None else np.zeros(2)
        a = np.clip(a, -1.0, 1.0)
        self._prev = a if self._prev is None else self.keep * self._prev + (1 - self.keep) * a
        return self._prev.copy()

    def invert(self, target_xy: np.ndarray) -> np.ndarray:
        """The raw action whose smoothing moves the filter closest to `target_xy` (robot
        frame), clipped to [-1, 1]: lets a scripted player (the baseline demonstrator) act
        through the very pipeline a learned policy drives. Does not change the filter."""
        goal = normalise(target_xy, self.strategy)
        if self._prev is None:
            return goal
        return np.clip((goal - self.keep * self._prev) / (1.0 - self.keep), -1.0, 1.0)

    def __call__(self, action: np.ndarray) -> MalletTargetCommand:
        return MalletTargetCommand(
            position=denormalise(self.smooth(action), self.strategy), strategy=self.strategy
        )

"""The learner's share of the training noise (docs/rules_and_penalties.md#stochasticity).

The simulation adds the puck/opponent observation noise and the loss of tracking per arm
(`MatchConfig.noise`, from `NoiseConfig.sim` on the learner's arm only); this module adds the two
parts that live on the agent side: noise on the own mallet position (after the forward
kinematics of the observation) and on the de-normalised action target.
"""

from __future__ import annotations

import numpy as np
from airhockey_sim_bridge.sim.noise import NoiseConfig as SimNoiseConfig

from airhockey_training.config import NoiseConfig


def sim_noise(config: NoiseConfig) -> SimNoiseConfig:
    """The simulation's noise on the learner's arm: its own settings, none while noise is off."""
    return config.sim if config.enabled else SimNoiseConfig()


class AgentNoise:
    """Own-mallet and action noise of the learner."""

    def __init__(self, config: NoiseConfig, rng: np.random.Generator) -> None:
        self.config = config
        self.rng = rng

    def own_mallet_offset(self) -> np.ndarray | None:
        """Noise (m) on the learner's own mallet xy, applied after forward kinematics."""
        if not self.config.enabled:
            return None
        return self.rng.normal(0.0, self.config.own_mallet_std, 2)

    def action(self, target_xy: np.ndarray) -> np.ndarray:
        if not self.config.enabled:
            return target_xy
        return np.asarray(target_xy, dtype=float) + self.rng.normal(0.0, self.config.action_std, 2)

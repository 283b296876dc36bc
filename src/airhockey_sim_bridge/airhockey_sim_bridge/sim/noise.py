"""Stochasticity: per-arm observation noise, loss of puck tracking and latency, and table-wide
disturbances of the puck (docs/rules_and_penalties.md#stochasticity). Everything is off by
default and driven by seeded generators.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class NoiseConfig:
    """What one arm's observations suffer. Standard deviations in m / rad."""

    puck_position_std: float = 0.0
    puck_yaw_std: float = 0.0
    opponent_mallet_std: float = 0.0
    tracking_loss_hazard: float = 0.0  # hazard growth per step since the last loss event
    tracking_loss_steps: tuple[int, int] = (2, 4)  # hold the last reading this many steps
    latency_steps: tuple[int, int] = (0, 0)  # puck delay, drawn at every puck placement

    @classmethod
    def paper(cls) -> NoiseConfig:
        """The paper's training noise for the learner (puck 2 mm / 2 mrad, opponent 10 mm)."""
        return cls(
            puck_position_std=0.002,
            puck_yaw_std=0.002,
            opponent_mallet_std=0.01,
            tracking_loss_hazard=5e-6,
        )

    @property
    def enabled(self) -> bool:
        return (
            self.puck_position_std > 0
            or self.puck_yaw_std > 0
            or self.opponent_mallet_std > 0
            or self.tracking_loss_hazard > 0
            or self.latency_steps[1] > 0
        )


@dataclass(frozen=True)
class DisturbanceConfig:
    """Table-wide disturbances (they act on the shared physics, so they are not per arm)."""

    impulse_probability: float = 0.0  # chance per control step of a random puck impulse
    impulse_std: float = 0.0  # std of the velocity change per axis [m/s]
    damping_scale: tuple[float, float] = (1.0, 1.0)  # puck damping x U[lo, hi] per placement
    rim_damping_scale: tuple[float, float] = (1.0, 1.0)  # rim contact damping (bounce) x U[lo, hi]

    @property
    def enabled(self) -> bool:
        return (
            self.impulse_probability > 0
            or self.damping_scale != (1.0, 1.0)
            or self.rim_damping_scale != (1.0, 1.0)
        )


@dataclass
class PuckReading:
    position: np.ndarray  # (2,) robot frame
    yaw: float
    velocity: np.ndarray  # (3,)


class ObservationNoise:
    """One arm's view of the puck and the opponent: latency, then tracking loss, then noise."""

    def __init__(self, config: NoiseConfig, rng: np.random.Generator) -> None:
        self.config = config
        self.enabled = config.enabled
        self.rng = rng
        self._buffer: deque[PuckReading] = deque()
        self._delay = 0
        self._steps_since_loss = 0
        self._hold_left = 0
        self._held: PuckReading | None = None

    def puck_placed(self) -> None:
        """A new puck: clear the latency buffer and any held reading, draw a new delay."""
        lo, hi = self.config.latency_steps
        self._delay = int(self.rng.integers(lo, hi + 1)) if hi > 0 else 0
        self._buffer.clear()
        self._hold_left = 0
        self._held = None

    def puck(self, true: PuckReading) -> tuple[PuckReading, bool]:
        """The reading this arm sees now and whether it is tracked (not a held value)."""
        if not self.enabled:
            return true, True
        cfg = self.config
        self._buffer.append(true)
        while len(self._buffer) > self._delay + 1:
            self._buffer.popleft()
        reading = self._buffer[0]
        if self._hold_left > 0 and self._held is not None:
            self._hold_left -= 1
            return self._held, False
        self._steps_since_loss += 1
        if cfg.tracking_loss_hazard > 0 and self._held is not None:
            hazard = cfg.tracking_loss_hazard * self._steps_since_loss
            if self.rng.random() < hazard:
                lo, hi = cfg.tracking_loss_steps
                self._hold_left = int(self.rng.integers(lo, hi + 1)) - 1
                self._steps_since_loss = 0
                return self._held, False
        noisy = PuckReading(
            position=reading.position + self.rng.normal(0.0, cfg.puck_position_std, 2)
            if cfg.puck_position_std > 0
            else reading.position,
            yaw=_wrap(reading.yaw + self.rng.normal(0.0, cfg.puck_yaw_std))
            if cfg.puck_yaw_std > 0
            else reading.yaw,
            velocity=reading.velocity,
        )
        self._held = noisy
        return noisy, True

    def opponent(self, position: np.ndarray) -> np.ndarray:
        """The opponent's mallet point with noise on x and y (its height is known)."""
        std = self.config.opponent_mallet_std
        if std <= 0:
            return position
        noisy = position.copy()
        noisy[:2] += self.rng.normal(0.0, std, 2)
        return noisy


def _wrap(angle: float) -> float:
    return math.atan2(math.sin(angle), math.cos(angle))

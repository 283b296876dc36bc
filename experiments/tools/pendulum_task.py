"""Batched pendulum swing-up with the classic Pendulum-v1 dynamics (g = 10, m = l = 1,
dt = 0.05, |thdot| <= 8, |u| <= 2, 200-step episodes); a standard continuous-control check
whose solved score is about -200 average return. Observations are scaled into [-1, 1]."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

OBS_DIM = 3
ACT_DIM = 1
SOLVED_RETURN = -200.0


@dataclass(frozen=True)
class PendulumParams:
    g: float = 10.0
    m: float = 1.0
    length: float = 1.0
    dt: float = 0.05
    max_speed: float = 8.0
    max_torque: float = 2.0
    episode_steps: int = 200


def angle_normalize(x: np.ndarray) -> np.ndarray:
    return ((x + np.pi) % (2 * np.pi)) - np.pi


class PendulumBatch:
    """`n` independent pendulums; step() auto-resets finished ones and reports is_first."""

    def __init__(self, n: int, seed: int = 0, params: PendulumParams | None = None) -> None:
        self.n = n
        self.p = params or PendulumParams()
        self.rng = np.random.default_rng(seed)
        self.theta = np.zeros(n)
        self.thdot = np.zeros(n)
        self.t = np.zeros(n, np.int64)
        self.returns = np.zeros(n)
        self.pending_reset = np.zeros(n, bool)

    def _reset(self, mask: np.ndarray) -> None:
        k = int(mask.sum())
        self.theta[mask] = self.rng.uniform(-np.pi, np.pi, k)
        self.thdot[mask] = self.rng.uniform(-1.0, 1.0, k)
        self.t[mask] = 0
        self.returns[mask] = 0.0

    def obs(self) -> np.ndarray:
        scaled = self.thdot / self.p.max_speed
        return np.stack([np.cos(self.theta), np.sin(self.theta), scaled], -1).astype(np.float32)

    def reset(self) -> np.ndarray:
        """Start every episode; the returned observation is each env's is_first step."""
        self._reset(np.ones(self.n, bool))
        self.pending_reset = np.zeros(self.n, bool)
        return self.obs()

    def step(
        self, action: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, list[float]]:
        """Apply actions in [-1, 1] (scaled to torque). An env whose previous step was its
        last ignores the action and starts a new episode (reward 0, is_first), the Dreamer
        convention. Returns (obs, reward, is_first, is_last, returns of finished episodes)."""
        p = self.p
        first = self.pending_reset.copy()
        u = np.clip(np.asarray(action, np.float64).reshape(self.n), -1.0, 1.0) * p.max_torque
        cost = angle_normalize(self.theta) ** 2 + 0.1 * self.thdot**2 + 0.001 * u**2
        acc = 3 * p.g / (2 * p.length) * np.sin(self.theta) + 3.0 / (p.m * p.length**2) * u
        self.thdot = np.clip(self.thdot + acc * p.dt, -p.max_speed, p.max_speed)
        self.theta = self.theta + self.thdot * p.dt
        reward = np.where(first, 0.0, -cost)
        self.returns += reward
        self.t += 1
        if first.any():
            self._reset(first)
        last = ~first & (self.t >= p.episode_steps)
        finished = [float(r) for r in self.returns[last]]
        self.pending_reset = last
        return self.obs(), reward.astype(np.float32), first, last, finished

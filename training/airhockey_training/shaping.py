"""Potential-based reward shaping: an option of the cpu preset, off by default and in `paper`.

The paper's rewards are sparse (a goal, a conceded goal, an own foul: docs/agent.md#rewards),
and its agents saw 100 M env steps. A 2-core machine affords a few hundred thousand, too few
for that signal to reach an actor that starts out not even touching the puck. Shaping with a
potential, F = discount * phi(s') - phi(s) with phi = 0 at terminal states, leaves the optimal
policy unchanged (Ng, Harada and Russell, 1999: the shaping terms of an episode telescope to
-phi(s0)), while it pays at once for what leads to the sparse rewards: the puck moving
towards the opponent's goal, and it leaving one's own half before the 15-s foul timer runs out.

phi(obs) = scale * (puck x + fault timer) / 2, both read from the 40-value observation itself
(docs/agent.md#observation, normalised to [-1, 1]): puck x = +1 at the opponent's end, the fault
timer is negative and falling while the puck sits on one's own half. Only the replayed reward
is shaped; episode rewards in logs and curves stay the sparse ones.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from airhockey_policy.agent.observation import SLICES
from airhockey_policy.dreamer.config import DreamerConfig

PUCK_X = SLICES["puck_xy"].stop - 2  # the newest puck x of the stack (oldest first)
FAULT_TIMER = SLICES["fault_timer"].start


@dataclass(frozen=True)
class Shaping:
    scale: float = 0.0  # 0 = off (the paper's sparse rewards only)
    discount: float = DreamerConfig().discount  # the learner's (workers pass the run's own)

    def __post_init__(self) -> None:
        if not (np.isfinite(self.scale) and self.scale >= 0.0):
            raise ValueError(f"reward shaping scale must be finite and >= 0, got {self.scale}")
        if not 0.0 < self.discount <= 1.0:
            raise ValueError(f"discount must be in (0, 1], got {self.discount}")

    def potential(self, obs: np.ndarray) -> float:
        return 0.5 * self.scale * (float(obs[PUCK_X]) + float(obs[FAULT_TIMER]))

    def reward(self, obs: np.ndarray, next_obs: np.ndarray, terminal: bool) -> float:
        """The shaping term of the step obs -> next_obs (0 when shaping is off)."""
        if self.scale == 0.0:
            return 0.0
        after = 0.0 if terminal else self.potential(next_obs)
        return self.discount * after - self.potential(obs)

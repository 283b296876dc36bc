"""Curriculum starts: pucks placed at rest anywhere on the learner's half (training only).

The rules place every new puck 0.2-0.7 m from the centre line and within |y| <= 0.39 m, so a
learner never starts from the spots where its clones foul: a puck that drifted into a deep
corner beside its own goal, or against a side rim (docs/results.md#recipe-experiments). With
`probability` p, an episode that starts at a rules placement starts instead with the puck at
rest on a uniform spot of the learner's whole half (clear of the rims by a margin), so that the
demonstrator's labels and the rewards cover those states. p = 0 (the paper) leaves the rules'
placements alone.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from airhockey_description.frames import BASE_OFFSET_X, Side
from airhockey_description.geometry import TABLE
from airhockey_sim_bridge.sim.rules import RulesConfig

RIM_MARGIN = 0.005  # m between the puck's edge and a rim
FAR = TABLE.half_length - TABLE.puck_radius - RIM_MARGIN  # farthest spot from the centre line
Y_MAX = TABLE.half_width - TABLE.puck_radius - RIM_MARGIN


@dataclass(frozen=True)
class CurriculumStarts:
    probability: float = 0.0  # share of rules placements replaced by a spot on the own half
    # m: the rules' own nearest start (clear of the stuck zone)
    min_centre_distance: float = RulesConfig().start_x[0]

    def __post_init__(self) -> None:
        if not 0.0 <= self.probability <= 1.0:
            raise ValueError(f"curriculum start share must be in [0, 1], got {self.probability}")
        if not TABLE.centre_zone <= self.min_centre_distance < FAR:
            raise ValueError(
                f"min_centre_distance must be in [{TABLE.centre_zone}, {FAR:.3f}) m, got "
                f"{self.min_centre_distance}"
            )

    @property
    def enabled(self) -> bool:
        return self.probability > 0.0

    def spot(self, side: Side, rng: np.random.Generator) -> np.ndarray:
        """A uniform rest spot (world x, y) on `side`'s half."""
        distance = rng.uniform(self.min_centre_distance, FAR)
        return np.array([side.sign * distance, rng.uniform(-Y_MAX, Y_MAX)])

    def draw(self, side: Side, rng: np.random.Generator) -> np.ndarray | None:
        """The spot replacing this placement, or None (keep the rules' placement)."""
        if not self.enabled or rng.random() >= self.probability:
            return None
        return self.spot(side, rng)


def serve_spot(rng: np.random.Generator) -> np.ndarray:
    """A spot of the rules' start area (RulesConfig) on the learner's half, in its robot frame
    (x, y): the serve a measurement replays with `TrainingEnv.reset(puck_spot=...)`. Drawn in
    the robot frame directly; the serve figures of docs/results.md use exactly these draws, and
    contact-rich play turns even a 1e-17 m change of the spot into different outcomes."""
    rules = RulesConfig()
    return np.array(
        [BASE_OFFSET_X - rng.uniform(*rules.start_x), rng.uniform(-1.0, 1.0) * rules.start_y]
    )

"""Game rules of the tournament: start placement, goals, fouls, resets, score, winner.

See docs/rules_and_penalties.md.

Pure Python on the world-frame puck state after each 20 ms control step; no MuJoCo here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np
from airhockey_description.frames import Side
from airhockey_description.geometry import TABLE

from .monitor import EPISODE_STEPS

_HALF_LENGTH = TABLE.half_length  # goal line: inner face of the end rims
_HALF_WIDTH = TABLE.half_width
_GOAL_HALF_WIDTH = TABLE.goal_half_width


class ResetReason(IntEnum):
    """Values equal airhockey_msgs/GameState RESET_* constants."""

    NONE = 0
    MATCH_START = 1
    GOAL_LEFT = 2  # left arm scored
    GOAL_RIGHT = 3
    FOUL_LEFT = 4  # left arm fouled
    FOUL_RIGHT = 5
    STUCK = 6
    OUT_OF_BOUNDS = 7
    REQUESTED = 8


GOAL_REASON = {Side.LEFT: ResetReason.GOAL_LEFT, Side.RIGHT: ResetReason.GOAL_RIGHT}
FOUL_REASON = {Side.LEFT: ResetReason.FOUL_LEFT, Side.RIGHT: ResetReason.FOUL_RIGHT}


@dataclass(frozen=True)
class RulesConfig:
    foul_time: float = 15.0  # s on one half (since the last centre crossing) before a foul
    centre_zone: float = TABLE.centre_zone  # fouls need |x| >= this, stuck needs |x| < this
    fouls_per_point: int = 3
    stuck_speed: float = 0.025  # |vx| below which a puck in the centre zone is stuck [m/s]
    max_speed: float = 100.0  # faster than this is a reset [m/s]
    start_x: tuple[float, float] = (0.2, 0.7)  # distance from the centre on the start side
    start_y: float = 0.39105  # |y| bound of the start placement
    # A winner may hold at most this many own penalty points per 500-step penalty episode of
    # the match: the challenge allows 135 in a 45,000-step (15-min) game, i.e. 90 episodes. A
    # fixed 135 would never bind in a 3000-step match, which allows 9.
    penalty_per_episode: float = 1.5


def half_of(x: float) -> Side | None:
    """The arm whose home half the puck is on (None exactly on the centre line)."""
    if x < 0:
        return Side.LEFT
    if x > 0:
        return Side.RIGHT
    return None


@dataclass(frozen=True)
class RuleEvent:
    goal_by: Side | None = None
    foul_by: Side | None = None
    reset_reason: ResetReason | None = None
    next_start: Side | None = None  # where the next puck starts (None: drawn at random)


_NOTHING = RuleEvent()  # the every-step answer (frozen, so it can be shared)


@dataclass
class Rules:
    """Score keeping and terminal events. `update` is called once per control step."""

    config: RulesConfig = field(default_factory=RulesConfig)
    score: dict[Side, int] = field(default_factory=lambda: dict.fromkeys(Side, 0))
    goals: dict[Side, int] = field(default_factory=lambda: dict.fromkeys(Side, 0))
    faults: dict[Side, int] = field(default_factory=lambda: dict.fromkeys(Side, 0))
    fault_timer: float = 0.0
    fault_side: Side | None = None

    def new_match(self) -> None:
        for d in (self.score, self.goals, self.faults):
            for side in Side:
                d[side] = 0
        self.fault_timer = 0.0
        self.fault_side = None

    def start_position(self, side: Side, rng: np.random.Generator) -> np.ndarray:
        """Random start placement (world x, y) on `side`'s half, at rest."""
        lo, hi = self.config.start_x
        x = side.sign * rng.uniform(lo, hi)
        y = rng.uniform(-self.config.start_y, self.config.start_y)
        return np.array([x, y])

    def puck_placed(self, x: float) -> None:
        self.fault_timer = 0.0
        self.fault_side = half_of(x)

    def update(self, position: np.ndarray, velocity: np.ndarray, dt: float) -> RuleEvent:
        """Apply the rules to the puck state (world x, y and vx, vy) after one control step."""
        x, y = float(position[0]), float(position[1])
        vx, vy = float(velocity[0]), float(velocity[1])
        cfg = self.config
        finite = math.isfinite(x + y + vx + vy)
        if finite and abs(x) > _HALF_LENGTH and abs(y) <= _GOAL_HALF_WIDTH:
            scorer = Side.LEFT if x > 0 else Side.RIGHT
            self.score[scorer] += 1
            self.goals[scorer] += 1
            return RuleEvent(
                goal_by=scorer, reset_reason=GOAL_REASON[scorer], next_start=scorer.other
            )
        if (
            not finite
            or abs(x) > _HALF_LENGTH
            or abs(y) > _HALF_WIDTH
            or math.hypot(vx, vy) > cfg.max_speed
        ):
            return RuleEvent(reset_reason=ResetReason.OUT_OF_BOUNDS)
        half = half_of(x)
        if half is not None and half is not self.fault_side:
            self.fault_side = half
            self.fault_timer = 0.0
        else:
            self.fault_timer += dt
        if (
            self.fault_side is not None
            and self.fault_timer > cfg.foul_time
            and abs(x) >= cfg.centre_zone
        ):
            fouler = self.fault_side
            self.faults[fouler] += 1
            if self.faults[fouler] % cfg.fouls_per_point == 0:
                self.score[fouler.other] += 1
            return RuleEvent(
                foul_by=fouler, reset_reason=FOUL_REASON[fouler], next_start=fouler.other
            )
        if abs(x) < cfg.centre_zone and abs(vx) < cfg.stuck_speed:
            return RuleEvent(reset_reason=ResetReason.STUCK)
        return _NOTHING

    def penalty_limit(self, match_steps: int) -> float:
        """Own penalty points a winner of a `match_steps`-step match may hold (a started
        penalty episode counts whole, as the monitor scores it)."""
        return self.config.penalty_per_episode * max(1, math.ceil(match_steps / EPISODE_STEPS))

    def winner(self, penalty_points: dict[Side, float], match_steps: int) -> Side | None:
        """Higher score and own penalty points within the limit wins; otherwise a draw (None)."""
        left, right = self.score[Side.LEFT], self.score[Side.RIGHT]
        if left == right:
            return None
        leader = Side.LEFT if left > right else Side.RIGHT
        return leader if penalty_points[leader] <= self.penalty_limit(match_steps) else None

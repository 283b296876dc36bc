"""Score and expected-penalty estimate from one arm's observations alone.

See docs/agent.md#score-estimate.

The deployed agent is never told the score: like the paper's ensemble it infers every goal and
foul from the last puck reading before a puck reset, and it tracks its own expected penalty
points from the strategies it has used. Everything here is in that arm's robot frame, where the
centre line is at x = 1.51, the own goal mouth at x = 1.51 - 0.974 and the opponent's at
x = 1.51 + 0.974.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

import numpy as np
from airhockey_description.frames import BASE_OFFSET_X
from airhockey_description.geometry import TABLE
from airhockey_description.types import ArmObservation, Strategy

STEPS_PER_PENALTY_EPISODE = 500  # the challenge counts penalties per 500-step episode


@dataclass(frozen=True)
class EstimatorConfig:
    """Thresholds of the estimate; defaults: docs/agent.md#score-estimate."""

    goal_tolerance: float = 0.075  # m from the goal mouth for the last reading before a reset
    foul_time: float = 14.25  # s on one half (the rule says 15 s: margin for the held timer)
    foul_min_abs_x: float = 0.125  # m from the centre line (the rule says 0.15)
    # Expected penalty points per 500 steps played with each strategy.
    penalty_rate: dict[Strategy, float] = field(
        default_factory=lambda: {
            Strategy.BALANCED: 0.3,
            Strategy.AGGRESSIVE: 5.0,
            Strategy.DEFENSIVE: 0.25,
        }
    )


class ResetCause(Enum):
    """What a puck reset is taken to mean, judged from the reading just before it."""

    GOAL_FOR = "goal_for"
    GOAL_AGAINST = "goal_against"
    OWN_FOUL = "own_foul"
    OPPONENT_FOUL = "opponent_foul"
    OTHER = "other"  # stuck puck, out of bounds, requested: no score change


@dataclass
class ScoreEstimate:
    """Running counts; the score follows the challenge rule: goals + opponent fouls // 3."""

    goals_for: int = 0
    goals_against: int = 0
    own_fouls: int = 0
    opponent_fouls: int = 0
    penalty: float = 0.0  # expected own penalty points so far

    @property
    def score(self) -> tuple[int, int]:
        """(own, opponent)."""
        return (
            self.goals_for + self.opponent_fouls // 3,
            self.goals_against + self.own_fouls // 3,
        )

    @property
    def lead(self) -> int:
        own, opponent = self.score
        return own - opponent


def _distance_to_goal_mouth(xy: np.ndarray, mouth_x: float) -> float:
    """Distance from a point to the goal-mouth segment x = mouth_x, |y| <= goal half width."""
    dy = max(abs(float(xy[1])) - TABLE.goal_half_width, 0.0)
    return float(np.hypot(float(xy[0]) - mouth_x, dy))


def classify_reset(
    last: ArmObservation, side_time: float, config: EstimatorConfig | None = None
) -> ResetCause:
    """Why the puck was reset, from the last reading before the reset.

    `side_time` is how long the puck had been on its current half at that reading. Goals are
    tested before fouls: a goal can end an exchange whose timer is already high.
    """
    config = config or EstimatorConfig()
    xy = np.asarray(last.puck_position, dtype=np.float64)[:2]
    vx = float(np.asarray(last.puck_velocity, dtype=np.float64)[0])
    if not (np.all(np.isfinite(xy)) and np.isfinite(vx)):
        return ResetCause.OTHER
    opponent_mouth = BASE_OFFSET_X + TABLE.half_length
    own_mouth = BASE_OFFSET_X - TABLE.half_length
    if _distance_to_goal_mouth(xy, opponent_mouth) <= config.goal_tolerance and vx >= 0.0:
        return ResetCause.GOAL_FOR
    if _distance_to_goal_mouth(xy, own_mouth) <= config.goal_tolerance and vx <= 0.0:
        return ResetCause.GOAL_AGAINST
    from_centre = float(xy[0]) - BASE_OFFSET_X
    if side_time > config.foul_time and abs(from_centre) >= config.foul_min_abs_x:
        return ResetCause.OWN_FOUL if from_centre < 0.0 else ResetCause.OPPONENT_FOUL
    return ResetCause.OTHER


class ScoreEstimator:
    """Tracks the score, the half timer and the expected penalty, one observation at a time.

    Call `start(obs)` at the match start, `observe(obs, active)` on every other step and
    `puck_reset(last, new, active)` instead of `observe` on the step that shows a new puck
    (`last` is the reading before it).
    """

    def __init__(self, config: EstimatorConfig | None = None) -> None:
        self.config = config or EstimatorConfig()
        self.estimate = ScoreEstimate()
        self._own_half = True
        self._side_since = 0.0
        self._last_time = 0.0
        self.puck_started_own_half = True  # side of the puck's placement, at the last reset

    @property
    def side_time(self) -> float:
        """Seconds the puck has stayed on its current half (as of the last observation)."""
        return self._last_time - self._side_since

    def start(self, obs: ArmObservation) -> None:
        self.estimate = ScoreEstimate()
        self._new_puck(obs)

    def observe(self, obs: ArmObservation, active: Strategy) -> None:
        self._accumulate_penalty(active)
        t = float(obs.time)
        x = float(np.asarray(obs.puck_position, dtype=np.float64)[0])
        if not (np.isfinite(t) and np.isfinite(x)):
            return  # a bad reading changes nothing; the node logs and rejects it upstream
        own_half = x < BASE_OFFSET_X
        if own_half != self._own_half:
            self._own_half = own_half
            self._side_since = t
        self._last_time = t

    def puck_reset(self, last: ArmObservation, new: ArmObservation, active: Strategy) -> ResetCause:
        """Book the event that ended the last puck and start timing the new one."""
        self._accumulate_penalty(active)
        cause = classify_reset(last, self.side_time, self.config)
        est = self.estimate
        if cause is ResetCause.GOAL_FOR:
            est.goals_for += 1
        elif cause is ResetCause.GOAL_AGAINST:
            est.goals_against += 1
        elif cause is ResetCause.OWN_FOUL:
            est.own_fouls += 1
        elif cause is ResetCause.OPPONENT_FOUL:
            est.opponent_fouls += 1
        self._new_puck(new)
        return cause

    def _new_puck(self, obs: ArmObservation) -> None:
        t = float(obs.time)
        x = float(np.asarray(obs.puck_position, dtype=np.float64)[0])
        self._last_time = t if np.isfinite(t) else self._last_time
        self._side_since = self._last_time
        self._own_half = not np.isfinite(x) or x < BASE_OFFSET_X
        self.puck_started_own_half = self._own_half

    def _accumulate_penalty(self, active: Strategy) -> None:
        rate = self.config.penalty_rate.get(Strategy(active), 0.0)
        self.estimate.penalty += rate / STEPS_PER_PENALTY_EPISODE

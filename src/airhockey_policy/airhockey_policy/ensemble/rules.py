"""Which strategy the ensemble should play, and when it may change it.

See docs/agent.md#strategy-rules and #switching.

Pure functions of the estimate and the latest puck reading (robot frame), so every rule is
tested on its own. The paper's idea: play balanced by default, gamble (aggressive) when behind
or when a tie is about to end the match, protect a lead of two (defensive), and never let the
risky strategy spend the penalty budget.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from airhockey_description.frames import BASE_OFFSET_X
from airhockey_description.geometry import TABLE
from airhockey_description.types import Strategy


@dataclass(frozen=True)
class RuleConfig:
    defensive_lead: int = 2  # lead that makes defensive worth it (with the puck on the own half)
    late_game_fraction: float = 0.8  # a tie turns aggressive in the last 20 % of the match
    aggressive_penalty_limit: float = 75.0  # expected penalty points that disable aggressive
    # Defensive plays only near its own goal: with the puck at or beyond this distance from the
    # centre line (world x >= -0.1 for the left arm, robot-frame x >= 1.41) use balanced.
    defensive_reach_from_centre: float = -0.1
    centre_zone: float = TABLE.centre_zone  # "near the centre" for a safe mid-play switch
    slow_speed: float = 0.5  # m/s; a slower puck beyond the centre zone is "far and slow"


def select_strategy(
    lead: int,
    puck_starts_own_half: bool,
    progress: float,
    penalty: float,
    config: RuleConfig | None = None,
) -> Strategy:
    """The strategy the score asks for (progress = fraction of the match played, 0..1)."""
    config = config or RuleConfig()
    if lead >= config.defensive_lead and puck_starts_own_half:
        choice = Strategy.DEFENSIVE
    elif lead >= 1:
        choice = Strategy.BALANCED
    elif lead == 0:
        late = progress >= config.late_game_fraction
        choice = Strategy.AGGRESSIVE if late else Strategy.BALANCED
    else:
        choice = Strategy.AGGRESSIVE
    if choice is Strategy.AGGRESSIVE and penalty > config.aggressive_penalty_limit:
        return Strategy.BALANCED
    return choice


def within_defensive_reach(puck_xy: np.ndarray, config: RuleConfig | None = None) -> bool:
    config = config or RuleConfig()
    x = float(puck_xy[0])
    return bool(np.isfinite(x) and x < BASE_OFFSET_X + config.defensive_reach_from_centre)


def apply_reach(
    strategy: Strategy, puck_xy: np.ndarray, config: RuleConfig | None = None
) -> Strategy:
    """Defensive cannot play a puck it cannot reach; balanced takes over there."""
    if strategy is Strategy.DEFENSIVE and not within_defensive_reach(puck_xy, config):
        return Strategy.BALANCED
    return strategy


def is_safe_to_switch(
    puck_xy: np.ndarray, puck_velocity: np.ndarray, config: RuleConfig | None = None
) -> bool:
    """A mid-play change is safe when the puck cannot threaten the own goal soon.

    Either it is near the centre line moving away (towards the opponent), or it is on the
    opponent's half beyond the centre zone and slow. Non-finite readings are never safe.
    """
    config = config or RuleConfig()
    xy = np.asarray(puck_xy, dtype=np.float64)[:2]
    v = np.asarray(puck_velocity, dtype=np.float64)[:2]
    if not (np.all(np.isfinite(xy)) and np.all(np.isfinite(v))):
        return False
    from_centre = float(xy[0]) - BASE_OFFSET_X
    near_centre_leaving = abs(from_centre) < config.centre_zone and v[0] > 0.0
    far_and_slow = from_centre >= config.centre_zone and float(np.hypot(*v)) < config.slow_speed
    return bool(near_centre_leaving or far_and_slow)

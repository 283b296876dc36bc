"""The baseline's tactic state machine: READY, SMASH, DEFEND, PREPARE (docs/opponents.md).

`choose_tactic` says which tactic the situation calls for (pure); `TacticMachine` adds the
minimum dwell between switches so the mallet does not dither between plans.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

from airhockey_description.frames import BASE_OFFSET_X

from .predictor import CONTROL_DT, Crossing, PuckPredictor, PuckState


class Tactic(Enum):
    READY = "ready"  # return to the home point in front of the own goal
    SMASH = "smash"  # hit a slow puck towards the opponent goal
    DEFEND = "defend"  # intercept an approaching puck
    PREPARE = "prepare"  # push a slow puck out of a corner or off the wall


@dataclass(frozen=True)
class TacticConfig:
    """Conditions of docs/opponents.md, robot frame (own goal x ~ 0.536, centre line x = 1.51)."""

    slow_speed: float = 0.4  # m/s
    slow_steps: int = 3  # the puck must be slow for more than this many steps
    # The challenge says x in [0.8, 1.3]; 1.32 takes in every puck start (up to 1.31 m).
    smash_x: tuple[float, float] = (0.8, 1.32)
    smash_y_abs: float = 0.39
    smash_lookahead: float = 0.3  # s, where the puck will be when the mallet gets there
    defend_puck_x_min: float = 0.8
    defend_x: tuple[float, float] = (0.8, 1.0)
    defend_line_x: float = 0.9  # the line on which the crossing is predicted
    defend_y_abs: float = 0.45
    defend_min_steps: int = 5
    reach_x_max: float = BASE_OFFSET_X  # PREPARE only on the own half
    min_dwell_steps: int = 15


@dataclass(frozen=True)
class Situation:
    """What the tactic decision needs, all from the agent's own observation."""

    puck: PuckState
    slow_steps: int  # consecutive steps with speed below the slow threshold
    crossing: Crossing | None  # predicted crossing of the defend line
    lookahead: PuckState  # predicted puck state after the smash lookahead


def assess(
    puck: PuckState, slow_steps: int, predictor: PuckPredictor, config: TacticConfig
) -> Situation:
    """Predict what the tactic rules look at."""
    crossing = None
    if puck.velocity[0] < 0.0:
        crossing = predictor.crossing(puck, config.defend_line_x)
    lookahead = predictor.propagate(puck, config.smash_lookahead)
    return Situation(puck, slow_steps, crossing, lookahead)


def _defend_applies(s: Situation, c: TacticConfig) -> bool:
    if s.puck.velocity[0] >= 0.0 or s.puck.position[0] <= c.defend_puck_x_min:
        return False
    if s.crossing is None:
        return False
    x, y = s.crossing.position
    return (
        c.defend_x[0] <= x <= c.defend_x[1]
        and abs(y) <= c.defend_y_abs
        and s.crossing.time >= c.defend_min_steps * CONTROL_DT
    )


def _smash_applies(s: Situation, c: TacticConfig) -> bool:
    if s.slow_steps <= c.slow_steps:
        return False
    x, y = s.lookahead.position
    return c.smash_x[0] <= x <= c.smash_x[1] and abs(y) < c.smash_y_abs


def _prepare_applies(s: Situation, c: TacticConfig) -> bool:
    return s.slow_steps > c.slow_steps and s.puck.position[0] < c.reach_x_max


def choose_tactic(s: Situation, config: TacticConfig) -> Tactic:
    """The tactic the situation calls for, ignoring the dwell."""
    if _defend_applies(s, config):
        return Tactic.DEFEND
    if _smash_applies(s, config):
        return Tactic.SMASH
    if _prepare_applies(s, config):
        return Tactic.PREPARE
    return Tactic.READY


class TacticMachine:
    """Holds the current tactic; switches only after the minimum dwell."""

    def __init__(self, config: TacticConfig | None = None) -> None:
        self.config = config or TacticConfig()
        self.reset()

    def reset(self) -> None:
        """READY, free to switch at once (a new puck must not wait for the dwell)."""
        self.tactic = Tactic.READY
        self.steps_in_tactic = self.config.min_dwell_steps
        self.switched = False

    def step(self, situation: Situation, locked: bool = False) -> Tactic:
        """Advance one control step and return the tactic to execute; `locked` (a hit or block
        under way) keeps the current tactic whatever the situation."""
        wanted = choose_tactic(situation, self.config)
        self.steps_in_tactic += 1
        self.switched = False
        if locked:
            return self.tactic
        if wanted is not self.tactic and self.steps_in_tactic >= self.config.min_dwell_steps:
            self.tactic = wanted
            self.steps_in_tactic = 0
            self.switched = True
        return self.tactic


def slow_counter(previous: int, puck: PuckState, config: TacticConfig) -> int:
    """Consecutive steps the puck has been slower than the SMASH threshold."""
    return previous + 1 if puck.speed < config.slow_speed else 0

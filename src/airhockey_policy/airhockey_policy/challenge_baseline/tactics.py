"""When the challenge baseline switches tactic: READY, SMASH, DEFEND, PREPARE.

A tactic is reviewed only once it has run `switch_min_steps` steps or has planned its last
piece; until then the step counter runs and nothing else is decided. From READY a review picks,
in this order, SMASH (a slow puck in the hitting area), DEFEND (a puck coming at the defend
line) or PREPARE (a slow puck out of reach of a smash); the other tactics return to READY
after more than `leave_reviews` reviews in a row that no longer call for them (or once
finished), when their planned piece has run out. Puck states (slow, approaching, moving across)
count only after more than `confirm_steps` consecutive steps. All in the robot frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

import numpy as np
from airhockey_description.geometry import TABLE

from .tracker import CONTROL_DT, Prediction, PuckTracker


class Tactic(Enum):
    READY = "ready"  # back to the home point in front of the goal
    SMASH = "smash"  # hit a slow puck at the opponent's goal
    DEFEND = "defend"  # meet an approaching puck at the defend line, from the side
    PREPARE = "prepare"  # push a slow puck out of a corner or off the side rim


@dataclass(frozen=True)
class TacticConfig:
    """The challenge's agent parameters that decide tactics (its `agent_params`)."""

    dt: float = CONTROL_DT
    switch_min_steps: int = 15
    max_prediction_time: float = 1.0  # s
    plan_steps: int = 5  # control steps per planned piece
    static_speed: float = 0.4  # m/s
    confirm_steps: int = 3
    across_cos: float = 0.15  # |cos| of the puck's heading to the x axis: moving across
    leave_reviews: int = 4
    hit_range: tuple[float, float] = (0.8, 1.3)  # m, x
    # m, x; the defend line is its near end: the challenge's. DEFEND meets the puck a mallet
    # radius to its inner side, so the save is a glancing push that relies on the mallet-puck
    # friction of the challenge's model (docs/table_and_robot.md). Measured in a frictionless
    # world this range conceded 13-19 of the 60 goalkeeping shots, and (0.65, 0.85) was used;
    # with the friction, (0.8, 1.0) concedes 10 (`posture`) and (0.65, 0.85) 15.
    defend_range: tuple[float, float] = (0.8, 1.0)
    defend_width: float = 0.45  # m, |y|
    # |y| of a puck a smash can reach: the table less a puck and two mallet radii.
    hit_y_abs: float = TABLE.half_width - TABLE.puck_radius - 2 * TABLE.mallet_radius


@dataclass
class PuckCounts:
    """Consecutive steps the tracked puck has been slow, approaching, moving across."""

    static: int = 0
    approaching: int = 0
    across: int = 0

    def update(self, state: np.ndarray, config: TacticConfig) -> None:
        """As the challenge counts: a fast puck moving away keeps the approach count."""
        speed = float(np.hypot(state[2], state[3]))
        if speed < config.static_speed:
            self.static += 1
            self.approaching = self.across = 0
            return
        self.static = 0
        if abs(state[2]) / speed < config.across_cos:
            self.across += 1
            self.approaching = 0
        elif state[2] < 0.0 and state[0] > config.defend_range[0]:
            self.approaching += 1


@dataclass
class TacticState:
    """What the switching rule and the tactics' planning share."""

    tactic: Tactic = Tactic.READY
    fresh: bool = True  # switched: the next plan starts from scratch
    finished: bool = True  # the tactic planned its last piece, or gave up
    steps: int = 0  # steps since the last switch (counting stops once reviews are due)
    leave: int = 0  # reviews in a row that no longer called for the tactic
    horizon: float = 0.0  # s ahead the puck is predicted (the challenge's predicted_time)
    prediction: Prediction = field(default_factory=lambda: Prediction(np.zeros(6), 0.0))
    counts: PuckCounts = field(default_factory=PuckCounts)


class TacticMachine:
    """The switching rule over a `TacticState`, predicting with the tracker."""

    def __init__(self, tracker: PuckTracker, config: TacticConfig | None = None) -> None:
        self.tracker = tracker
        self.config = config or TacticConfig()
        self.state = TacticState(steps=self.config.switch_min_steps)

    def reset(self) -> None:
        """New puck: READY, to be planned afresh and reviewed at once."""
        self.state = TacticState(steps=self.config.switch_min_steps)

    def observe(self) -> None:
        """Count this step's puck state (once per control step, after the filter update)."""
        self.state.counts.update(self.tracker.state, self.config)

    def update(self, piece_done: bool) -> None:
        """One pass of the rule: refresh the prediction, then review the tactic if due
        (`piece_done`: the planned piece has run out), else count the step."""
        s, c = self.state, self.config
        self._predict(None if self.tracker.state[0] < c.defend_range[0] else c.defend_range[0])
        if s.steps > c.switch_min_steps or s.finished:
            self._review(piece_done)
        else:
            s.steps += 1

    # conditions -------------------------------------------------------------------------------
    def can_smash(self) -> bool:
        s, c = self.state, self.config
        x, y = s.prediction.position
        return self._static() and c.hit_range[0] < x < c.hit_range[1] and abs(y) < c.hit_y_abs

    def is_stuck(self) -> bool:
        """Slow and where a smash cannot take it: behind the hitting area or at a side rim."""
        s, c = self.state, self.config
        x, y = s.prediction.position
        if not self._static():
            return False
        return x < c.hit_range[0] or (x < c.hit_range[1] and abs(y) > c.hit_y_abs)

    def should_defend(self) -> bool:
        """An approaching puck predicted inside the defend area at least a planned piece ahead.
        Otherwise, while the prediction falls short of the area, the horizon is stretched
        towards the time the puck gets there (up to `max_prediction_time`)."""
        s, c = self.state, self.config
        if s.counts.approaching <= c.confirm_steps:
            return False
        x, y = s.prediction.position
        if (
            c.defend_range[0] <= x <= c.defend_range[1]
            and abs(y) <= c.defend_width
            and s.horizon >= c.plan_steps * c.dt
        ):
            return True
        if s.horizon < c.max_prediction_time and x > c.defend_range[1]:
            vx = s.prediction.velocity[0]
            s.horizon = float(
                np.clip(s.horizon + (c.defend_range[1] - x) / vx, 0.0, c.max_prediction_time)
            )
        return False

    # internals --------------------------------------------------------------------------------
    def _static(self) -> bool:
        return self.state.counts.static > self.config.confirm_steps

    def _predict(self, stop_x: float | None) -> None:
        s = self.state
        s.prediction = self.tracker.predict(s.horizon, stop_x)
        s.horizon = s.prediction.time

    def _switch(self, tactic: Tactic) -> None:
        s = self.state
        if tactic is not s.tactic:
            s.tactic, s.fresh, s.steps = tactic, True, 0

    def _review(self, piece_done: bool) -> None:
        s, c = self.state, self.config
        if s.tactic is Tactic.READY:
            if self.can_smash():
                self._switch(Tactic.SMASH)
            elif self.should_defend():
                self._switch(Tactic.DEFEND)
            elif self.is_stuck():
                self._switch(Tactic.PREPARE)
            return
        if s.tactic is Tactic.SMASH:
            wanted = self.can_smash() and not s.finished
            done = False
        elif s.tactic is Tactic.DEFEND:
            self._predict(c.defend_range[0])
            wanted, done = self.should_defend(), s.finished
        else:
            wanted, done = self.is_stuck(), s.finished
        s.leave = 0 if wanted else s.leave + 1
        if (s.leave > c.leave_reviews or done) and piece_done:
            self._switch(Tactic.READY)

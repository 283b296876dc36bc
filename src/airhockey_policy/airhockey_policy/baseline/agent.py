"""BaselinePolicy: the scripted opponent (docs/opponents.md) behind every agent's interface.

Per control step: track the puck (Kalman filter on the observed position), pick a tactic, rebuild
the tactic's path every `replan_every` steps and return the path's next point as the mallet
target. It sees only the agent's observation; the IK and command guard do the rest.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

import numpy as np
from airhockey_description.kinematics import ArmKinematics
from airhockey_description.types import ArmObservation, MalletTargetCommand, Strategy

from .planner import Path, Planner, PlannerConfig, ShotPlan
from .predictor import CONTROL_DT, PuckModel, PuckPredictor, PuckState, PuckTracker, TrackerConfig
from .tactics import Situation, Tactic, TacticConfig, TacticMachine, assess, slow_counter


@dataclass(frozen=True)
class BaselineConfig:
    model: PuckModel = field(default_factory=PuckModel)
    tracker: TrackerConfig = field(default_factory=TrackerConfig)
    tactics: TacticConfig = field(default_factory=TacticConfig)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    replan_every: int = 5  # control steps
    reaim_iterations: int = 2  # fixed-point steps for the contact point of a moving puck


class _Phase(Enum):
    FREE = "free"  # path may be rebuilt at the next replan
    LINE_UP = "line_up"  # going to the run-up point of a hit or push
    STRIKE = "strike"  # committed to the hit or block swing; no replan, no switch until it ends


class BaselinePolicy:
    """Scripted baseline. One instance per arm; call reset() at the start of every match."""

    strategy = Strategy.BASELINE

    def __init__(
        self, kinematics: ArmKinematics | None = None, config: BaselineConfig | None = None
    ) -> None:
        self.config = config or BaselineConfig()
        self.kinematics = kinematics or ArmKinematics()
        predictor = PuckPredictor(self.config.model)
        self.predictor = predictor
        self.tracker = PuckTracker(self.config.tracker, predictor)
        self.machine = TacticMachine(self.config.tactics)
        self.planner = Planner(self.config.planner, self.config.model)
        self._target = np.array(self.config.planner.ready_position, dtype=float)
        self._path = Path.hold(self._target)
        self._path_time = 0.0
        self._since_plan = 0
        self._phase = _Phase.FREE
        self._shot: ShotPlan | None = None
        self._swing_at: float | None = None  # path time at which a DEFEND swing starts
        self._slow_steps = 0
        self._last_mallet: np.ndarray | None = None
        # The mallet xy read at the last act() (FK of its joint reading), None if unusable.
        self.measured_mallet: np.ndarray | None = None
        self._mallet_speed = 0.0

    @property
    def tactic(self) -> Tactic:
        return self.machine.tactic

    def reset(self, obs: ArmObservation) -> None:
        """New match or new puck: forget the puck track and the plan; start from the measured
        mallet (an unusable joint reading keeps the last target)."""
        self.tracker = PuckTracker(self.config.tracker, self.predictor)
        self.machine.reset()
        self._slow_steps = 0
        mallet = self._mallet(obs)
        if mallet is not None:
            self._target = mallet
        self._path = Path.hold(self._target)
        self._path_time = 0.0
        self._since_plan = self.config.replan_every  # plan at the first act()
        self._phase = _Phase.FREE
        self._shot = None
        self._swing_at = None
        self._last_mallet = None
        self.measured_mallet = None
        self._mallet_speed = 0.0

    def act(self, obs: ArmObservation) -> MalletTargetCommand:
        mallet = self.measured_mallet = self._mallet(obs)
        if mallet is None:  # unusable joint reading: keep the last target (the guard holds)
            return MalletTargetCommand(self._target.copy(), self.strategy)
        if self._last_mallet is not None:
            self._mallet_speed = float(np.hypot(*(mallet - self._last_mallet))) / CONTROL_DT
        self._last_mallet = mallet
        puck = self.tracker.update(obs.puck_position, obs.puck_tracked)
        if not self.tracker.initialised:
            return MalletTargetCommand(self._target.copy(), self.strategy)
        self._slow_steps = slow_counter(self._slow_steps, puck, self.config.tactics)
        situation = assess(puck, self._slow_steps, self.predictor, self.config.tactics)
        tactic = self.machine.step(situation, locked=self._phase is _Phase.STRIKE)
        if self.machine.switched:
            self._phase = _Phase.FREE
            self._swing_at = None
            self._since_plan = self.config.replan_every
        self._since_plan += 1
        opponent = _opponent_xy(obs.opponent_mallet)
        self._advance_phase(mallet, puck)
        if self._phase is not _Phase.STRIKE and self._since_plan >= self.config.replan_every:
            self._replan(tactic, mallet, situation, opponent)
        self._path_time += CONTROL_DT
        target = self.planner.clip(self._path.sample(self._path_time))
        if np.all(np.isfinite(target)):
            self._target = target
        return MalletTargetCommand(self._target.copy(), self.strategy)

    def _mallet(self, obs: ArmObservation) -> np.ndarray | None:
        q = np.asarray(obs.joint_positions, dtype=float)
        if q.shape != (7,) or not np.all(np.isfinite(q)):
            return None
        return self.kinematics.fk(q)[:2]

    def _advance_phase(self, mallet: np.ndarray, puck: PuckState) -> None:
        """LINE_UP -> STRIKE once the mallet sits at the run-up point; STRIKE -> FREE at its end."""
        if self._phase is _Phase.LINE_UP and self._shot is not None:
            c = self.config.planner
            near = np.hypot(*(mallet - self._shot.run_up)) < c.line_up_tolerance
            if near and self._mallet_speed < c.line_up_speed:
                self._phase = _Phase.STRIKE
                self._shot = self._reaim(self._shot, mallet, puck)
                self._path = self.planner.strike(self._shot, mallet)
                self._path_time = 0.0
        elif self._phase is _Phase.STRIKE and self._path_time >= self._path.duration:
            self._phase = _Phase.FREE
            self._swing_at = None
            self._since_plan = self.config.replan_every
        elif self._swing_at is not None and self._path_time + CONTROL_DT >= self._swing_at:
            # The puck is about to arrive: the block swing is no longer replanned or dropped
            # (DEFEND's "at least 5 steps away" is a condition to start defending, not to stop).
            self._phase = _Phase.STRIKE

    def _replan(
        self, tactic: Tactic, mallet: np.ndarray, situation: Situation, opponent: np.ndarray
    ) -> None:
        self._since_plan = 0
        self._path_time = 0.0
        puck = situation.puck
        start = self._target  # continue from the last commanded point: no jump in the target
        crossing = situation.crossing
        self._swing_at = None
        if tactic is Tactic.DEFEND and crossing is not None:
            aim = self.planner.return_aim(crossing.position, opponent)
            self._path = self.planner.defend(
                start, crossing.position, crossing.velocity, crossing.time, aim
            )
            self._phase = _Phase.FREE
            self._swing_at = float(self._path.times[-3])
            return
        shot = None
        if tactic is Tactic.SMASH:
            hit_at = self.predictor.propagate(puck, self._time_to_reach(mallet, puck.position))
            shot = self.planner.best_shot(hit_at.position, opponent)
        elif tactic is Tactic.PREPARE:
            push_at = self.predictor.propagate(puck, self._time_to_reach(mallet, puck.position))
            shot = self.planner.prepare(push_at.position)
        if shot is None:
            self._path = self.planner.ready(start, puck)
            self._phase = _Phase.FREE
            return
        self._shot = shot
        self._path = self.planner.approach(start, shot, puck.position)
        self._phase = _Phase.LINE_UP

    def _reaim(self, shot: ShotPlan, mallet: np.ndarray, puck: PuckState) -> ShotPlan:
        """The same aim, with the contact point moved to where the puck will be when the strike
        gets there (the line-up took a while and a slow puck drifts); the plan as it was when
        the moved contact point is out of reach."""
        c = self.config.planner
        for _ in range(self.config.reaim_iterations):
            arrival = float(np.hypot(*(shot.contact - mallet))) / shot.speed + c.tracking_lag
            at = self.predictor.propagate(puck, arrival).position
            moved = self.planner.shot(at, shot.aim, shot.speed, shot.follow)
            if moved is None:
                break
            shot = moved
        return shot

    def _time_to_reach(self, mallet: np.ndarray, point: np.ndarray) -> float:
        c = self.config.planner
        return float(np.hypot(*(point - mallet))) / c.travel_speed + c.run_up / c.hit_speed


def _opponent_xy(reading: object) -> np.ndarray:
    """Opponent mallet xy, or NaN (ignored when aiming) if the reading is unusable."""
    try:
        xy = np.asarray(reading, dtype=float).reshape(-1)[:2]
    except (TypeError, ValueError):
        xy = np.empty(0)
    return xy if xy.shape == (2,) else np.full(2, np.nan)

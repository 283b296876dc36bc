"""The challenge baseline's planning: each tactic's goal state and the pieces of path it runs.

A tactic plans a Bezier path (`bezier.py`) to its goal: READY to the home point at rest,
SMASH through the puck at the hit speed towards the goal centre, DEFEND beside the predicted
puck at the defend line moving slowly outwards, PREPARE against the puck at push speed. Only
the next `plan_steps` steps of it are handed out; once they have run, the path is re-targeted
at the newest prediction, and its last short stretch goes out whole (the tactic is then
finished). The arm runs a piece as the challenge's agent does, through its joint-space step
(`joint_path.py`: least-norm joint velocity pulled towards an anchor posture within 90 % of
the velocity and 92 % of the position limits, trapezoidal integration), from the commanded
joint state the last piece left; a piece that step refuses is re-planned slower (longer, or
at a lower hit speed), up to `attempts` times.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from airhockey_description.frames import BASE_OFFSET_X
from airhockey_description.geometry import TABLE
from airhockey_description.kinematics import ArmKinematics

from .bezier import BezierPath, Boundary
from .joint_path import JointPath, JointPiece
from .tactics import Tactic, TacticConfig, TacticState

GOAL_X = BASE_OFFSET_X + TABLE.half_length  # the opponent's goal line, robot frame
Commanded = tuple[np.ndarray, np.ndarray]  # the commanded joints and joint velocities


@dataclass(frozen=True)
class PlannerConfig:
    """The challenge's planning parameters (its `agent_params` and tactics)."""

    home: tuple[float, float] = (0.65, 0.0)  # m, robot frame
    default_speed: float = 0.6  # m/s: how long READY and PREPARE take over their distance
    min_duration: float = 1.0  # s, READY's and PREPARE's shortest plan
    hit_speed: float = 1.2  # m/s, SMASH's mallet speed at the puck
    hit_speed_decay: float = 0.9  # per refused SMASH piece
    defend_speed: float = 0.05  # m/s, DEFEND's sideways mallet speed at the puck
    push_speed: float = 0.2  # m/s, PREPARE's
    prepare_range: tuple[float, float] = (0.8, 1.3)  # m, x: how PREPARE pushes
    ready_stretch: float = 1.5  # READY's duration factor per refused piece
    attempts: int = 10


class TacticPlanner:
    """Plans the active tactic's pieces; `wants_plan` and `plan` act on the shared state."""

    def __init__(
        self,
        kinematics: ArmKinematics,
        tactics: TacticConfig | None = None,
        config: PlannerConfig | None = None,
    ) -> None:
        self.kinematics = kinematics
        self.tactics = tactics or TacticConfig()
        self.config = config or PlannerConfig()
        self.path = BezierPath(Boundary(), self.tactics.dt)
        self.joint_path = JointPath(kinematics)
        self._new_path = True
        self._elapsed = 0.0  # s of the path run since it was last (re)planned
        self._ready_duration = self.config.min_duration
        self._hit_speed = self.config.hit_speed

    def wants_plan(
        self, s: TacticState, mallet: np.ndarray, piece_done: bool, can_smash: Callable[[], bool]
    ) -> bool:
        """Whether the tactic plans now: at once after a switch (which also starts its timing
        afresh), else when its piece has run out (SMASH: and the puck is still hittable)."""
        c = self.config
        if s.fresh:
            s.finished, s.leave = False, 0
            s.horizon = self.tactics.max_prediction_time
            self._new_path, self._elapsed = True, 0.0
            self._hit_speed = c.hit_speed
        elif not piece_done or (s.tactic is Tactic.SMASH and not can_smash()):
            return False
        if s.tactic is Tactic.READY:
            distance = float(np.hypot(*(np.array(c.home) - mallet)))
            self._ready_duration = max(distance / c.default_speed, c.min_duration)
        return True

    def plan(
        self, s: TacticState, mallet: np.ndarray, velocity: np.ndarray, commanded: Commanded
    ) -> JointPiece | None:
        """The tactic's next piece from the last commanded mallet state and the commanded
        joints and joint velocities behind it, or None (no piece left, or none feasible)."""
        s.fresh = False
        if s.tactic is Tactic.READY:
            return self._ready(s, mallet, velocity, commanded)
        if s.tactic is Tactic.SMASH:
            return self._smash(s, mallet, velocity, commanded)
        if s.tactic is Tactic.DEFEND:
            return self._defend(s, mallet, velocity, commanded)
        return self._prepare(s, mallet, velocity, commanded)

    # the tactics ------------------------------------------------------------------------------
    def _ready(
        self, s: TacticState, mallet: np.ndarray, velocity: np.ndarray, commanded: Commanded
    ) -> JointPiece | None:
        home = np.array(self.config.home)

        def refused() -> None:
            self._ready_duration *= self.config.ready_stretch

        return self._attempts(
            s,
            (mallet, velocity, commanded),
            lambda: (home, np.zeros(2), self._ready_duration),
            None,
            refused,
        )

    def _smash(
        self, s: TacticState, mallet: np.ndarray, velocity: np.ndarray, commanded: Commanded
    ) -> JointPiece | None:
        puck = s.prediction.position
        direction = np.array([GOAL_X, 0.0]) - puck
        direction /= float(np.hypot(*direction))
        contact = puck - direction * TABLE.mallet_radius

        def refused() -> None:
            s.horizon += 2 * self.tactics.dt
            self._hit_speed *= self.config.hit_speed_decay

        piece = self._attempts(
            s,
            (mallet, velocity, commanded),
            lambda: (contact, direction * self._hit_speed, s.horizon),
            None,
            refused,
        )
        if piece is not None:
            s.horizon = max(0.0, self._remaining(piece))
        return piece

    def _defend(
        self, s: TacticState, mallet: np.ndarray, velocity: np.ndarray, commanded: Commanded
    ) -> JointPiece | None:
        puck = s.prediction.position
        outwards = np.array([0.0, np.sign(puck[1] + 1e-6)])
        block = puck - outwards * TABLE.mallet_radius
        piece = self._attempts(
            s,
            (mallet, velocity, commanded),
            lambda: (block, outwards * self.config.defend_speed, s.horizon),
            2 * self.tactics.dt,
            self._later(s),
        )
        if piece is not None:
            s.horizon = float(
                np.clip(self._remaining(piece), 0.0, self.tactics.max_prediction_time)
            )
        return piece

    def _prepare(
        self, s: TacticState, mallet: np.ndarray, velocity: np.ndarray, commanded: Commanded
    ) -> JointPiece | None:
        c = self.config
        puck = s.prediction.position
        side = np.sign(puck[1] + 1e-6)
        if puck[0] < c.prepare_range[0]:  # behind the hitting area: towards the own end, outwards
            direction = np.array([-1.0, 0.2 * side])
        elif abs(puck[0]) > np.mean(c.prepare_range):  # far in the area: outwards, a bit back
            direction = np.array([-0.5, side])
        else:
            direction = np.array([0.0, side])
        direction /= float(np.hypot(*direction))
        contact = puck - direction * (TABLE.mallet_radius + TABLE.puck_radius)

        def goal() -> tuple[np.ndarray, np.ndarray, float]:
            if self._new_path:
                distance = float(np.hypot(*(mallet - puck)))
                s.horizon = max(distance / c.default_speed, c.min_duration)
            return contact, direction * c.push_speed, s.horizon

        piece = self._attempts(
            s, (mallet, velocity, commanded), goal, 2 * self.tactics.dt, self._later(s)
        )
        if piece is not None:
            s.horizon = self._remaining(piece)
        return piece

    # shared -----------------------------------------------------------------------------------
    def _later(self, s: TacticState) -> Callable[[], None]:
        """A refused DEFEND or PREPARE piece: plan to arrive a piece later."""

        def refused() -> None:
            s.horizon += self.tactics.plan_steps * self.tactics.dt

        return refused

    def _remaining(self, piece: JointPiece) -> float:
        return self.path.duration - len(piece.positions) * self.tactics.dt

    def _attempts(
        self,
        s: TacticState,
        start: tuple[np.ndarray, np.ndarray, Commanded],
        goal: Callable[[], tuple[np.ndarray, np.ndarray, float]],
        shortest_tail: float | None,
        refused: Callable[[], None],
    ) -> JointPiece | None:
        """Plan (or re-target) the path and cut the next piece, until one is feasible.

        A path with less than two pieces left goes out whole and finishes the tactic; one
        shorter than `shortest_tail` (None: than the part already run) gives no piece at all.
        """
        dt, steps = self.tactics.dt, self.tactics.plan_steps
        mallet, velocity, (q, dq) = start
        for _ in range(self.config.attempts):
            position, goal_velocity, duration = goal()
            if self._new_path:
                self.path.plan(mallet, velocity, position, goal_velocity, duration)
            elif self.path.duration > self._elapsed:
                self.path.retarget(self._elapsed, position, goal_velocity, duration)
            total = self.path.duration
            if total >= 2 * steps * dt - 1e-9:
                horizon = steps * dt
            elif total >= (self._elapsed if shortest_tail is None else shortest_tail) - 1e-9:
                s.finished = True
                horizon = total
            else:
                s.finished = True
                return None
            times = np.arange(dt, horizon + 1e-6, dt)
            positions, _ = self.path.sample(times)
            piece = self.joint_path.run(positions, q, dq)
            if piece is not None:
                self._elapsed, self._new_path = steps * dt, False
                return piece
            refused()
            self._elapsed, s.finished = 0.0, False
        s.finished = True
        return None

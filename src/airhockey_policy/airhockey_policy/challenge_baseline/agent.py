"""ChallengeBaselinePolicy: the Robot Air Hockey Challenge 2023's own baseline agent, rebuilt.

The paper's agents were measured against this agent (6.1 : 0.2 goals per 15-min match), a
much weaker goalkeeper than our scripted `baseline`. Per control step, as the challenge's agent
does: update the puck filter and its counters, then run the switching rule and the active
tactic's planning until a planned piece is at hand (a step may pass through several tactics),
and take the piece's next point. The challenge sends that point's joint state; here it is a
Cartesian mallet target for our IK and guard, led ahead of the plan by the lag our IK step
adds (it closes `ik_gain` of the gap per cycle), so the mallet runs on the planned path.
Everything is restarted at each new puck, as the challenge restarts its agent every episode.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from airhockey_description.kinematics import ArmKinematics
from airhockey_description.types import ArmObservation, MalletTargetCommand, Strategy
from airhockey_description.workspaces import PAPER_WEIGHTS

from airhockey_policy.agent.observation import detect_puck_reset

from .planner import Piece, PlannerConfig, TacticPlanner
from .tactics import Tactic, TacticConfig, TacticMachine
from .tracker import PuckTracker, TrackerConfig


@dataclass(frozen=True)
class ChallengeBaselineConfig:
    tracker: TrackerConfig = field(default_factory=TrackerConfig)
    tactics: TacticConfig = field(default_factory=TacticConfig)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    ik_gain: float = PAPER_WEIGHTS[0]
    # The challenge loops until it has a piece: every pass of the rule advances a counter, so
    # a few dozen passes always suffice, but a tactic whose every attempt is refused would
    # loop for ever. A step makes at most `max_plans` plans; then the arm holds for a step.
    max_passes: int = 64
    max_plans: int = 3


class ChallengeBaselinePolicy:
    """One instance per arm; `reset` at the start of every match (new pucks restart it too)."""

    strategy = Strategy.BASELINE

    def __init__(
        self,
        kinematics: ArmKinematics | None = None,
        config: ChallengeBaselineConfig | None = None,
    ) -> None:
        self.config = c = config or ChallengeBaselineConfig()
        self.kinematics = kinematics or ArmKinematics()
        self.tracker = PuckTracker(c.tracker)
        self.machine = TacticMachine(self.tracker, c.tactics)
        self.planner = TacticPlanner(self.kinematics, c.tactics, c.planner)
        self._lead = (1.0 - c.ik_gain) / c.ik_gain
        self._restart_due = True
        self._prev_obs: ArmObservation | None = None
        self._piece: Piece | None = None
        self._next = 0  # index of the piece's next point
        self._mallet = np.zeros(2)  # last planned mallet xy and velocity
        self._velocity = np.zeros(2)
        self._target = np.zeros(2)

    @property
    def tactic(self) -> Tactic:
        return self.machine.state.tactic

    def reset(self, obs: ArmObservation) -> None:
        self._restart_due = True
        self._prev_obs = None

    def act(self, obs: ArmObservation) -> MalletTargetCommand:
        q = np.asarray(obs.joint_positions, dtype=float)
        puck = np.asarray(obs.puck_position, dtype=float)
        usable = bool(obs.puck_tracked) and puck.shape == (2,) and bool(np.all(np.isfinite(puck)))
        if q.shape != (7,) or not np.all(np.isfinite(q)):
            return self._command(self._target)  # unusable joint reading: the guard holds
        new_puck = detect_puck_reset(self._prev_obs, obs)
        self._prev_obs = obs
        if self._restart_due or new_puck:
            if not usable:
                return self._command(self.kinematics.fk(q)[:2])
            self._restart(obs, q, puck)
        self.tracker.step(puck, float(obs.puck_yaw), usable)
        self.machine.observe()
        previous = self._mallet
        if self._plan_until_piece(q):
            assert self._piece is not None
            self._mallet = self._piece.positions[self._next]
            self._velocity = self._piece.velocities[self._next]
            self._next += 1
        else:
            self._velocity = np.zeros(2)
        # Our IK closes a fraction g of the gap per cycle: a target (1 - g) / g steps of the
        # plan's motion ahead of its point makes the mallet arrive there.
        return self._command(self._mallet + self._lead * (self._mallet - previous))

    def _restart(self, obs: ArmObservation, q: np.ndarray, puck: np.ndarray) -> None:
        """New match or puck: the filter, the tactics and the plan start again from the
        measured arm state."""
        self._restart_due = False
        self.tracker.reset(puck, float(obs.puck_yaw))
        self.machine.reset()
        ee, jac = self.kinematics.ee_jacobian(q)
        self._mallet = ee[:2]
        qd = np.asarray(obs.joint_velocities, dtype=float)
        self._velocity = (jac @ qd)[:2] if np.all(np.isfinite(qd)) else np.zeros(2)
        self._piece = None

    def _has_piece(self) -> bool:
        return self._piece is not None and self._next < len(self._piece.positions)

    def _plan_until_piece(self, q: np.ndarray) -> bool:
        """The challenge's per-step loop: switching rule, then (if the tactic wants one) a
        plan, until there is a piece to run (at least one pass every step)."""
        machine, planner = self.machine, self.planner
        plans = 0
        for _ in range(self.config.max_passes):
            machine.update(piece_done=not self._has_piece())
            state = machine.state
            if planner.wants_plan(state, self._mallet, not self._has_piece(), machine.can_smash):
                self._piece = planner.plan(state, self._mallet, self._velocity, q)
                self._next = 0
                plans += 1
            if self._has_piece():
                return True
            if plans >= self.config.max_plans:
                return False
        return False

    def _command(self, target: np.ndarray) -> MalletTargetCommand:
        self._target = np.asarray(target, dtype=float)
        return MalletTargetCommand(self._target.copy(), self.strategy)

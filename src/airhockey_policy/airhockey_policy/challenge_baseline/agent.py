"""ChallengeBaselinePolicy: the Robot Air Hockey Challenge 2023's own baseline agent, rebuilt.

The paper's agents were measured against this agent (6.1 : 0.2 goals per 15-min match), a
much weaker goalkeeper than our scripted `baseline`. Per control step, as the challenge's agent
does: update the puck filter and its counters, then run the switching rule and the active
tactic's planning until a planned piece is at hand (a step may pass through several tactics),
and take the piece's next point. The challenge sends that point's joint state (its agent's
own joint-space execution of the plan, `joint_path.py`); here the mallet point of that joint
state is a Cartesian target for our IK and guard, set so that our IK step (it closes
`ik_gain` of the gap from the measured mallet per cycle) commands exactly that point, and the
mallet runs where the challenge's arm would.
Everything is restarted at each new puck, as the challenge restarts its agent every episode.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from airhockey_description.kinematics import ArmKinematics
from airhockey_description.types import ArmObservation, MalletTargetCommand, Strategy
from airhockey_description.workspaces import PAPER_WEIGHTS

from airhockey_policy.agent.observation import detect_puck_reset

from .joint_path import JointPiece
from .planner import PlannerConfig, TacticPlanner
from .tactics import Tactic, TacticConfig, TacticMachine
from .tracker import PuckTracker, TrackerConfig


@dataclass(frozen=True)
class ChallengeBaselineConfig:
    tracker: TrackerConfig = field(default_factory=TrackerConfig)
    tactics: TacticConfig = field(default_factory=TacticConfig)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    ik_gain: float = PAPER_WEIGHTS[0]
    catch_up: float = 0.01  # m, the most of the mallet's lag a target makes up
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
        self._restart_due = True
        self._prev_obs: ArmObservation | None = None
        self._piece: JointPiece | None = None
        self._next = 0  # index of the piece's next point
        self._mallet = np.zeros(2)  # last commanded mallet xy and velocity
        self._velocity = np.zeros(2)
        self._q = np.zeros(7)  # last commanded joints and joint velocities
        self._dq = np.zeros(7)
        self._target = np.zeros(2)

    @property
    def tactic(self) -> Tactic:
        return self.machine.state.tactic

    @property
    def commanded_mallet(self) -> np.ndarray:
        """(2,) the mallet point of this step's commanded joints, robot frame."""
        return self._mallet.copy()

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
        if self._plan_until_piece():
            assert self._piece is not None
            piece, i = self._piece, self._next
            self._mallet, self._velocity = piece.positions[i], piece.velocities[i]
            self._q, self._dq = piece.joints[i], piece.joint_velocities[i]
            self._next += 1
        else:
            self._velocity, self._dq = np.zeros(2), np.zeros(7)
        # Our IK closes a fraction g of the gap from the measured mallet per cycle: a target
        # (1 - g) / g times the commanded step ahead of the commanded point lands the arm's
        # command on it, plus as much again of the mallet's lag behind the last point (up to
        # `catch_up`: a larger lag, after a fast strike, would saturate the IK and let the
        # mallet sag).
        lag = previous - self.kinematics.fk(q)[:2]
        lag *= min(1.0, self.config.catch_up / max(float(np.hypot(*lag)), 1e-9))
        lead = (1.0 - self.config.ik_gain) / self.config.ik_gain
        return self._command(self._mallet + lead * (self._mallet - previous + lag))

    def _restart(self, obs: ArmObservation, q: np.ndarray, puck: np.ndarray) -> None:
        """New match or puck: the filter, the tactics and the plan start again, the commanded
        arm state from the measured one."""
        self._restart_due = False
        self.tracker.reset(puck, float(obs.puck_yaw))
        self.machine.reset()
        ee, jac = self.kinematics.ee_jacobian(q)
        qd = np.asarray(obs.joint_velocities, dtype=float)
        usable = qd.shape == (7,) and bool(np.all(np.isfinite(qd)))
        self._q, self._dq = q.copy(), qd.copy() if usable else np.zeros(7)
        self._mallet, self._velocity = ee[:2], (jac @ self._dq)[:2]
        self._piece = None

    def _has_piece(self) -> bool:
        return self._piece is not None and self._next < len(self._piece.positions)

    def _plan_until_piece(self) -> bool:
        """The challenge's per-step loop: switching rule, then (if the tactic wants one) a
        plan, until there is a piece to run (at least one pass every step)."""
        machine, planner = self.machine, self.planner
        plans = 0
        for _ in range(self.config.max_passes):
            machine.update(piece_done=not self._has_piece())
            state = machine.state
            if planner.wants_plan(state, self._mallet, not self._has_piece(), machine.can_smash):
                self._piece = planner.plan(state, self._mallet, self._velocity, (self._q, self._dq))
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

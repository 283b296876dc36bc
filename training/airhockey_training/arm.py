"""A mallet policy behind its own CommandGuard: what one arm runs each 20 ms cycle.

The guard's workspace and velocity scale follow the strategy of each command (the ensemble
switches strategies; the baseline and `hold` use the widest box at full speed), as the IK node
does in deployment.
"""

from __future__ import annotations

import time

import numpy as np
from airhockey_description.kinematics import ArmKinematics
from airhockey_description.types import ArmCommand, ArmObservation, MalletPolicy, Strategy
from airhockey_ik.guard import CommandGuard, GuardConfig

# Computation time is this thread's CPU time: torch runs one thread per process here, so it is
# the agent's whole cost, and unlike wall time it does not charge the agent for preemption by
# other processes on a shared machine (matches stay reproducible under load).
_clock = time.thread_time


def _ik_strategy(strategy: Strategy) -> Strategy:
    return Strategy.BASELINE if strategy is Strategy.HOLD else strategy


class GuardedPolicy:
    """`policy` behind a guard whose IK step is `ik_mode` (ik.IK_MODES) for every strategy."""

    def __init__(
        self,
        policy: MalletPolicy,
        kinematics: ArmKinematics | None = None,
        ik_mode: str = "paper",
    ) -> None:
        self.policy = policy
        self.ik_mode = ik_mode
        self.guard = CommandGuard(kinematics or ArmKinematics(), GuardConfig(ik_mode=ik_mode))
        self._configs: dict[Strategy, GuardConfig] = {}

    def _use(self, strategy: Strategy) -> None:
        strategy = _ik_strategy(Strategy(strategy))
        if strategy not in self._configs:
            self._configs[strategy] = GuardConfig(strategy=strategy, ik_mode=self.ik_mode)
        self.guard.config = self._configs[strategy]

    def reset(self, obs: ArmObservation, policy: MalletPolicy | None = None) -> None:
        """Start (or switch to `policy`): the policy resets, the guard holds the measured q."""
        if policy is not None:
            self.policy = policy
        self.policy.reset(obs)
        self.guard.reset(np.asarray(obs.joint_positions, dtype=float))
        self._use(getattr(self.policy, "strategy", Strategy.BASELINE))

    def begin_episode(self, obs: ArmObservation, policy: MalletPolicy) -> None:
        """A new opponent mid-match (training): keep the guard's last command, unlatch it."""
        self.policy = policy
        policy.reset(obs)
        if self.guard.latched:
            self.guard.clear_fault()

    def command(self, obs: ArmObservation) -> tuple[ArmCommand, float]:
        """The guarded command and the seconds the policy + guard took."""
        start = _clock()
        try:
            target = self.policy.act(obs)
        except (ValueError, FloatingPointError):
            cmd = self.guard.decelerate().command  # a confused policy brakes to a hold
            return cmd, _clock() - start
        self._use(target.strategy)
        cmd = self.guard.step(target.position, obs.joint_positions, obs.joint_velocities).command
        return cmd, _clock() - start

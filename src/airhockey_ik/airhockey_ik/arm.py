"""One arm's command path: a policy's mallet target -> a guarded joint command.

The IK node's cycle (deployment), evaluation and training all run it, so an arm is guarded the
same everywhere: the guard's workspace and velocity scale follow the strategy each target was
made for (the ensemble switches strategies mid-match), and a `hold` policy's target, its own
mallet position, is tracked like a balanced one (`GUARD_STRATEGY`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from airhockey_description.kinematics import ArmKinematics
from airhockey_description.types import ArmObservation, MalletPolicy, MalletTargetCommand, Strategy

from airhockey_ik.guard import CommandGuard, GuardConfig, GuardResult, SafetyStatus

GUARD_STRATEGY = {
    Strategy.BALANCED: Strategy.BALANCED,
    Strategy.AGGRESSIVE: Strategy.AGGRESSIVE,
    Strategy.DEFENSIVE: Strategy.DEFENSIVE,
    Strategy.BASELINE: Strategy.BASELINE,
    Strategy.HOLD: Strategy.BALANCED,
}


def guard_configs(**options: Any) -> dict[Strategy, GuardConfig]:
    """One GuardConfig per guarded strategy, all with `options` (ik_mode, weights, ...)."""
    return {s: GuardConfig(strategy=s, **options) for s in sorted(set(GUARD_STRATEGY.values()))}


class GuardedArm:
    """A CommandGuard whose configuration follows the strategy of each target."""

    def __init__(
        self,
        kinematics: ArmKinematics | None = None,
        configs: dict[Strategy, GuardConfig] | None = None,
    ) -> None:
        self.configs = configs or guard_configs()
        missing = set(GUARD_STRATEGY.values()) - set(self.configs)
        if missing:
            raise ValueError(f"guard configs missing for {sorted(s.name for s in missing)}")
        self.guard = CommandGuard(kinematics or ArmKinematics(), self.configs[Strategy.BALANCED])

    @property
    def latched(self) -> bool:
        return self.guard.latched

    def use(self, strategy: Strategy) -> None:
        """Guard what follows as a target made for `strategy` (a decelerated hold included)."""
        config = self.configs[GUARD_STRATEGY[Strategy(strategy)]]
        if self.guard.config is not config:
            self.guard.config = config

    def reset(self, q: np.ndarray, strategy: Strategy | None = None) -> None:
        """Hold the measured position q (guarded for `strategy`; None: as before); clears a
        latched fault."""
        self.guard.reset(np.asarray(q, dtype=float))
        if strategy is not None:
            self.use(strategy)

    def clear_fault(self) -> None:
        self.guard.clear_fault()

    def step(self, target: MalletTargetCommand, q: np.ndarray, qd: np.ndarray) -> GuardResult:
        """The guarded command towards `target` from the measured joint state."""
        self.use(target.strategy)
        return self.guard.step(target.position, q, qd)

    def decelerate(
        self, status: SafetyStatus = SafetyStatus.STALE_TARGET, message: str = "decelerating"
    ) -> GuardResult:
        """Brake to a hold (no target, a stale one or a policy that failed)."""
        return self.guard.decelerate(status, message)

    def start(self, policy: MalletPolicy, obs: ArmObservation) -> None:
        """A match starts: `policy` resets on the first observation, the guard holds its q
        (guarded for the policy's `strategy`; one that names none, like the ensemble whose
        strategy changes, gets the widest box until its first target)."""
        policy.reset(obs)
        self.reset(obs.joint_positions, getattr(policy, "strategy", Strategy.BASELINE))

    def follow(self, policy: MalletPolicy, obs: ArmObservation) -> GuardResult:
        """One cycle driven by `policy`; a policy that fails this cycle brakes the arm to a hold."""
        try:
            target = policy.act(obs)
        except (ValueError, FloatingPointError) as exc:
            return self.decelerate(SafetyStatus.STALE_TARGET, f"policy failed: {exc}")
        return self.step(target, obs.joint_positions, obs.joint_velocities)

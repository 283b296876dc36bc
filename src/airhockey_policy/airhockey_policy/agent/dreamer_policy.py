"""A trained DreamerV3 agent as a mallet policy: observation -> network -> EMA -> target.

The same object plays in training (as a frozen pool opponent), in evaluation and in the policy
node, so all three run the identical pipeline of docs/agent.md. The recurrent state and the frame
stacks restart at every puck reset: `reset(obs)` is called at episode starts by the caller,
and a reset seen in the observations (`detect_puck_reset`) restarts them as well.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from airhockey_description.types import ArmObservation, MalletTargetCommand, Strategy

from airhockey_policy.agent.action import ActionFilter
from airhockey_policy.agent.observation import ForwardKinematics, ObservationBuilder
from airhockey_policy.agent.observation import detect_puck_reset as _detect_reset
from airhockey_policy.agent.policy_files import PolicyFiles, read_policy_dir


class DreamerPolicy:
    """`reset(obs)` / `act(obs) -> MalletTargetCommand` around `dreamer.inference.Policy`.

    `source` is a policy directory (agent.json + agent.pt, see `policy_files`) or a loaded
    `DreamerAgent`; `deterministic` picks the action mode instead of a sample (evaluation).
    """

    def __init__(
        self,
        source: str | Path | Any,
        strategy: Strategy | None = None,
        kinematics: ForwardKinematics | None = None,
        seed: int = 0,
        deterministic: bool = True,
        detect_resets: bool = True,
        device: str = "cpu",
        backend: str = "torch",
    ) -> None:
        from airhockey_policy.dreamer.inference import Policy

        if isinstance(source, str | Path):
            files: PolicyFiles = read_policy_dir(Path(source))
            self.strategy = Strategy(strategy if strategy is not None else files.strategy)
            agent_or_ckpt: Any = files.weights
            self.name = files.directory.name
        else:
            if strategy is None:
                raise ValueError("DreamerPolicy from an agent object needs its strategy")
            self.strategy = Strategy(strategy)
            agent_or_ckpt = source
            self.name = "agent"
        if self.strategy not in (Strategy.BALANCED, Strategy.AGGRESSIVE, Strategy.DEFENSIVE):
            raise ValueError(f"a DreamerPolicy plays a learned strategy, not {self.strategy!r}")
        if kinematics is None:
            from airhockey_description.kinematics import ArmKinematics

            kinematics = ArmKinematics()
        self.kinematics = kinematics
        self.network = Policy(
            agent_or_ckpt,
            n_envs=1,
            seed=seed,
            deterministic=deterministic,
            device=device,
            backend=backend,
        )
        self.builder = ObservationBuilder(kinematics)
        self.filter = ActionFilter(self.strategy)
        self.detect_resets = detect_resets
        self._prev: ArmObservation | None = None
        self._first = True

    def reset(self, obs: ArmObservation) -> None:
        """New episode (a new puck): refill the stacks, restart the recurrent state and seed
        the EMA with the measured mallet position."""
        self.builder.reset(obs)
        q = np.asarray(obs.joint_positions, dtype=float).reshape(-1)
        mallet = self.kinematics.fk(q)[:2] if q.size == 7 and np.all(np.isfinite(q)) else None
        self.filter.reset(mallet)
        self._prev = obs
        self._first = True

    def continue_smoothing_from(self, target_xy: np.ndarray) -> None:
        """Seed the EMA with a target commanded by another strategy (ensemble switches)."""
        self.filter.reset(target_xy)

    def act(self, obs: ArmObservation) -> MalletTargetCommand:
        if self._prev is None or (self.detect_resets and _detect_reset(self._prev, obs)):
            self.reset(obs)
        vector = self.builder.build(obs)
        action = self.network.act(vector[None], np.array([self._first]))
        self._first = False
        self._prev = obs
        return self.filter(np.asarray(action, dtype=np.float64).reshape(-1)[:2])

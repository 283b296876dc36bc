"""The cloning term's teacher: the scripted baseline playing the learner's arm."""

from __future__ import annotations

from typing import Any

import numpy as np


class BaselineDemonstrator:
    """The scripted baseline on the learner's arm, acting through the learner's own pipeline
    (EMA filter, de-normalisation, guard), so demonstration steps obey the learned dynamics.
    Its mallet target becomes either the normalised target itself (`mode="target"`) or the raw
    action that moves the filter onto it at once (`"inverse"`, `ActionFilter.invert`).
    `planner`: PlannerConfig overrides for this baseline only (`TrainConfig.demo_planner`).
    `push` > 0: where the baseline would SMASH or PREPARE a slow puck, the memoryless push rule
    (`pusher.push_target`, driving `push` m past the puck) gives the target instead;
    `push_rule`: that rule's other PushConfig fields (`TrainConfig.demo_push_rule`)."""

    def __init__(
        self,
        env: Any,
        mode: str = "inverse",
        planner: dict[str, Any] | None = None,
        push: float = 0.0,
        push_rule: dict[str, Any] | None = None,
    ) -> None:
        from airhockey_policy.agent.action import normalise
        from airhockey_policy.baseline.agent import BaselineConfig, BaselinePolicy
        from airhockey_policy.baseline.planner import PlannerConfig
        from airhockey_policy.baseline.tactics import Tactic

        from airhockey_training.pusher import push_config, push_target

        self.env = env
        config = BaselineConfig(planner=PlannerConfig(**(planner or {})))
        self.policy = BaselinePolicy(env.kin, config)
        self._normalise = normalise
        self.mode = mode
        self._push = push_config(push, push_rule) if push > 0.0 else None
        self._push_target = push_target
        self._push_tactics = (Tactic.SMASH, Tactic.PREPARE)

    def act(self, obs: np.ndarray, is_first: np.ndarray) -> np.ndarray:
        view = self.env.learner_view
        if bool(is_first[0]):
            self.policy.reset(view)
        target = np.asarray(self.policy.act(view).position)[:2]  # steps its tracker and tactic
        if self._push is not None and self.policy.tactic in self._push_tactics:
            target = self._pushing(view, target)
        if self.mode == "target":
            action = self._normalise(target, self.env.strategy)  # clipped to [-1, 1]
        else:
            action = self.env.filter.invert(target)
        return action.astype(np.float32)[None]

    def _pushing(self, view: Any, fallback: np.ndarray) -> np.ndarray:
        """The push rule's target from what the learner observes (its noisy readings: the
        mallet the baseline just measured from them); the baseline's own target when a reading
        is unusable."""
        mallet = self.policy.measured_mallet
        puck = np.asarray(view.puck_position, dtype=float)[:2]
        if mallet is None or not np.all(np.isfinite(puck)):
            return fallback
        return self._push_target(mallet, puck, self._push)

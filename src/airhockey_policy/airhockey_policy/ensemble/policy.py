"""The multi-strategy ensemble: three strategy models, one plays at a time.

See docs/agent.md#multi-strategy-ensemble.

Every member is stepped on every control cycle, the inactive ones included, so that each
recurrent state has seen the whole episode when its strategy takes over; this costs three
inferences per step (the issue's ensemble target, p99 <= 5 ms, is for these three). Each
inactive model's recurrent state is fed its own action, exactly as if it were playing: the
states stay those of a policy that has been running, which is what every model was trained on.

All members are reset at every puck reset (a new episode in training). The active strategy
changes at a puck reset, or mid-play only when `rules.is_safe_to_switch` holds. On a change the
new member's EMA is seeded with the last commanded target, so the smoothing continues across
the switch instead of jumping to that member's own smoothed output.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from airhockey_description.types import (
    ArmObservation,
    MalletPolicy,
    MalletTargetCommand,
    Strategy,
)

from airhockey_policy.agent.observation import detect_puck_reset
from airhockey_policy.ensemble.estimator import EstimatorConfig, ScoreEstimate, ScoreEstimator
from airhockey_policy.ensemble.rules import (
    RuleConfig,
    apply_reach,
    is_safe_to_switch,
    select_strategy,
)

STRATEGIES = (Strategy.BALANCED, Strategy.AGGRESSIVE, Strategy.DEFENSIVE)


class StrategyMember(MalletPolicy, Protocol):
    """What the ensemble needs from each strategy model (DreamerPolicy implements it)."""

    def continue_smoothing_from(self, target_xy: np.ndarray) -> None:
        """Seed the EMA with a target (robot-frame xy) commanded by another strategy."""
        ...


@dataclass(frozen=True)
class EnsembleConfig:
    rules: RuleConfig = field(default_factory=RuleConfig)
    estimator: EstimatorConfig = field(default_factory=EstimatorConfig)


class EnsemblePolicy:
    """Picks balanced, aggressive or defensive from the estimated score and the match time."""

    def __init__(
        self,
        balanced: StrategyMember,
        aggressive: StrategyMember,
        defensive: StrategyMember,
        match_steps: int = 45000,
        config: EnsembleConfig | None = None,
    ) -> None:
        if match_steps <= 0:
            raise ValueError(f"match_steps must be positive, got {match_steps}")
        self.members: dict[Strategy, StrategyMember] = {
            Strategy.BALANCED: balanced,
            Strategy.AGGRESSIVE: aggressive,
            Strategy.DEFENSIVE: defensive,
        }
        for strategy, member in self.members.items():
            if not callable(getattr(member, "continue_smoothing_from", None)):
                raise TypeError(f"{strategy.name.lower()} member lacks continue_smoothing_from()")
        self.match_steps = int(match_steps)
        self.config = config or EnsembleConfig()
        self._estimator = ScoreEstimator(self.config.estimator)
        self.active = Strategy.BALANCED
        self._prev_obs: ArmObservation | None = None
        self._last_target: np.ndarray | None = None
        self._fresh = True  # the next act() is the first of an episode
        self.steps_played: dict[Strategy, int] = dict.fromkeys(STRATEGIES, 0)  # this match
        self.switches = 0  # changes of the active strategy this match

    @property
    def estimate(self) -> ScoreEstimate:
        """Estimated goals, fouls, score (own, opponent) and expected penalty points."""
        return self._estimator.estimate

    def reset(self, obs: ArmObservation) -> None:
        """A new match: forget the estimate, reset every member, choose from a 0 : 0 score."""
        self._estimator.start(obs)
        for member in self.members.values():
            member.reset(obs)
        self.active = self._wanted(obs)
        self._prev_obs = obs
        self._last_target = None
        self._fresh = True
        self.steps_played = dict.fromkeys(STRATEGIES, 0)
        self.switches = 0

    def act(self, obs: ArmObservation) -> MalletTargetCommand:
        if self._prev_obs is None:
            self.reset(obs)
        if self._fresh:  # the match start: reset() has set everything up
            at_reset = True
        elif detect_puck_reset(self._prev_obs, obs):
            self._estimator.puck_reset(self._prev_obs, obs, self.active)
            for member in self.members.values():
                member.reset(obs)
            at_reset = True
        else:
            self._estimator.observe(obs, self.active)
            at_reset = False
        self._fresh = False
        wanted = self._wanted(obs)
        if wanted is not self.active and (
            at_reset or is_safe_to_switch(obs.puck_position, obs.puck_velocity, self.config.rules)
        ):
            self._switch(wanted)
        commands = {strategy: member.act(obs) for strategy, member in self.members.items()}
        target = np.asarray(commands[self.active].position, dtype=np.float64)[:2].copy()
        self._last_target = target
        self._prev_obs = obs
        self.steps_played[self.active] += 1
        return MalletTargetCommand(position=target, strategy=self.active)

    def _wanted(self, obs: ArmObservation) -> Strategy:
        est = self._estimator.estimate
        strategy = select_strategy(
            lead=est.lead,
            puck_starts_own_half=self._estimator.puck_started_own_half,
            progress=min(max(obs.step / self.match_steps, 0.0), 1.0),
            penalty=est.penalty,
            config=self.config.rules,
        )
        return apply_reach(strategy, np.asarray(obs.puck_position), self.config.rules)

    def _switch(self, strategy: Strategy) -> None:
        if self._last_target is not None:
            self.members[strategy].continue_smoothing_from(self._last_target)
        self.active = strategy
        self.switches += 1

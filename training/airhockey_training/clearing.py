"""Clearing trials: can an agent get a puck resting on its own half out before the foul?

Its fouls decide most lost matches of the learned agents (a puck resting in a corner beside its
own goal for 15 s; docs/results.md#shipped-agents). One trial: a fresh match, the agent on
the left arm against `opponent` on the right, the puck at rest at a curriculum spot
(`starts.CurriculumStarts.spot`) of the left half; it ends when the puck crosses the centre line
(cleared), at the agent's foul, at a goal either way, at a stuck-puck reset (pushed into the
centre zone and left there: no foul, but no clear either), or after `limit_steps` (other).

A serve trial (`serve=True`) asks whether the agent scores from a serve instead: the puck rests
at a spot of the rules' start area, and play goes on past the centre line until a goal either
way, a foul of either side (`own_foul`, `opp_foul`), a stuck puck, or `limit_steps`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from airhockey_sim_bridge.sim.rules import Rules, RulesConfig

from airhockey_training.evaluation import guarded_arms, map_in_processes

OUTCOMES = ("cleared", "own_foul", "opp_foul", "conceded", "scored", "stuck", "other")


@dataclass(frozen=True)
class TrialSpec:
    agent: str
    opponent: str
    seed: int
    limit_steps: int = 800  # past the 750-step (15 s) foul
    sample: bool = False
    serve: bool = False  # a start-area spot; play on past the centre line


def run_trial(spec: TrialSpec) -> dict:
    """One trial; returns the spot (world x, y), the outcome and the steps it took."""
    from airhockey_description.frames import Side
    from airhockey_sim_bridge.sim.match import MatchConfig, MatchEnv
    from airhockey_sim_bridge.sim.rules import ResetReason

    from airhockey_training.starts import CurriculumStarts

    rng = np.random.default_rng([spec.seed, 11])
    if spec.serve:
        spot = Rules().start_position(Side.LEFT, rng)
    else:
        spot = CurriculumStarts(1.0).spot(Side.LEFT, rng)
    env = MatchEnv(MatchConfig(steps=spec.limit_steps), seed=spec.seed)
    obs = env.reset(seed=spec.seed, puck_position=spot)
    arms = guarded_arms(
        obs, spec.agent, spec.opponent, seed=spec.seed, deterministic=not spec.sample
    )
    outcome, steps = "other", spec.limit_steps
    for step in range(1, spec.limit_steps + 1):
        result = env.step({side: player.command(obs[side])[0] for side, player in arms.items()})
        obs, events = result.observations, result.events
        if events.goal_by is not None:
            outcome = "scored" if events.goal_by is Side.LEFT else "conceded"
        elif events.foul_by is Side.LEFT:
            outcome = "own_foul"
        elif events.foul_by is Side.RIGHT:
            outcome = "opp_foul"
        elif events.reset_reason is ResetReason.STUCK:
            outcome = "stuck"
        elif events.reset_reason is None and result.puck_world.position[0] > 0.0 and not spec.serve:
            outcome = "cleared"
        elif events.reset_reason is None and not events.match_over:
            continue
        steps = step
        break
    return {"seed": spec.seed, "spot": spot.tolist(), "outcome": outcome, "steps": steps}


def in_start_area(spot: list[float], rules: RulesConfig | None = None) -> bool:
    """Whether a spot (world x, y) lies where the rules place new pucks."""
    rules = rules or RulesConfig()
    lo, hi = rules.start_x
    return lo <= abs(spot[0]) <= hi and abs(spot[1]) <= rules.start_y


def summarise(trials: list[dict]) -> dict:
    """Outcome counts overall, inside the rules' start area and beyond it (corners, rims)."""

    def counts(group: list[dict]) -> dict:
        out = {k: sum(t["outcome"] == k for t in group) for k in OUTCOMES}
        out["trials"] = len(group)
        cleared = [t["steps"] for t in group if t["outcome"] == "cleared"]
        out["clear_s_mean"] = round(0.02 * float(np.mean(cleared)), 2) if cleared else None
        return out

    inside = [t for t in trials if in_start_area(t["spot"])]
    beyond = [t for t in trials if not in_start_area(t["spot"])]
    return {"all": counts(trials), "start_area": counts(inside), "beyond": counts(beyond)}


def clearing_trials(
    agent: str,
    opponent: str,
    trials: int,
    seed: int = 0,
    workers: int = 1,
    sample: bool = False,
    serve: bool = False,
    limit_steps: int = 800,
) -> list[dict]:
    specs = [
        TrialSpec(agent, opponent, seed + i, limit_steps, sample, serve) for i in range(trials)
    ]
    return map_in_processes(run_trial, specs, workers)

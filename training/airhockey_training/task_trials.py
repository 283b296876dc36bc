"""Task trials: how often an agent succeeds at a task (tasks.py), on seeds of its own.

A trial is one task episode in a fresh `TrainingEnv` seeded with the trial's seed, so trial i
plays the same puck start whatever the number of processes. The agent plays the learner's arm
through the learner's own pipeline (EMA filter, noise, guard), as in training: a policy
directory (its strategy from agent.json), or a scripted reference through the same pipeline:
`hold` (the arm keeps its initial mallet position), `baseline` (the scripted baseline, the
filter moved onto its targets at once: its own play) and `demonstrator` (the baseline's targets
as the action, which the filter then follows a few steps late: the cloning teacher's setting).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
from airhockey_description.types import Strategy

from airhockey_training.aim import CLEARANCE
from airhockey_training.config import NoiseConfig
from airhockey_training.evaluation import map_in_processes

SCRIPTED = ("hold", "baseline", "demonstrator")
OUTCOMES = ("success", "conceded", "own_foul", "reset", "timeout")
# Mallet-puck centre distance (m) that counts as a touch: contact and 5 mm of slack.
CONTACT = CLEARANCE + 0.005
EXPLORE_STREAM = 7  # the exploration noise's own random stream per trial seed


@dataclass(frozen=True)
class TrialSpec:
    task: str
    agent: str  # one of SCRIPTED or a policy directory
    seed: int
    strategy: str = "aggressive"  # the pipeline of a scripted agent
    rules: tuple[tuple[str, Any], ...] = ()  # task rule overrides as (field, value) pairs
    sample: bool = False  # a policy samples its actions instead of taking the mode
    noise: bool = True  # the learner's observation and action noise
    ik_mode: str = "paper"  # the IK step of the learner's pipeline
    # std of Gaussian noise added to the agent's normalised action before the EMA filter
    # (clipped to [-1, 1]): how much exploration noise of a given size costs a scripted agent
    explore_std: float = 0.0


@dataclass(frozen=True)
class Trial:
    seed: int
    outcome: str  # one of OUTCOMES (success first: a hit's goal is a success)
    success: bool
    goals: int  # the learner's goals in the episode
    own_fouls: int
    steps: int
    start: list[float] = field(default_factory=list)  # the puck's start, robot frame (x, y)
    touched: bool = False  # the learner's mallet met the puck (true positions)
    puck_peak: float = 0.0  # m/s, the puck's top speed from the first touch on


class ScriptedLearner:
    """A registry policy (hold, baseline) on the learner's arm: its mallet target becomes the
    action through the env's own filter, like `demonstrator.BaselineDemonstrator` with mode
    "inverse"."""

    def __init__(self, env: Any, policy: Any) -> None:
        self.env = env
        self.policy = policy

    def act(self, obs: np.ndarray, is_first: np.ndarray) -> np.ndarray:
        view = self.env.learner_view
        if bool(is_first[0]):
            self.policy.reset(view)
        target = np.asarray(self.policy.act(view).position)[:2]
        return self.env.filter.invert(target).astype(np.float32)[None]


@cache
def _policy(path: str, sample: bool) -> tuple[Any, Strategy]:
    """A policy directory's network (loaded once per process) and its strategy."""
    from airhockey_policy.agent.policy_files import read_policy_dir
    from airhockey_policy.dreamer.inference import Policy

    files = read_policy_dir(Path(path))
    policy = Policy(files.weights, n_envs=1, seed=0, deterministic=not sample, device="cpu")
    return policy, files.strategy


def strategy_of(agent: str, default: str) -> Strategy:
    """The pipeline an agent plays through: a policy's own, else `default`."""
    if agent in SCRIPTED:
        return Strategy[default.upper()]
    from airhockey_policy.agent.policy_files import read_policy_dir

    return read_policy_dir(Path(agent)).strategy


def run_trial(spec: TrialSpec) -> Trial:
    """One task episode of `spec.agent`; how it ended."""
    import torch
    from airhockey_policy.agent.registry import make_policy
    from airhockey_policy.dreamer.config import DreamerConfig

    from airhockey_training.demonstrator import BaselineDemonstrator
    from airhockey_training.env import EnvConfig, TrainingEnv
    from airhockey_training.tasks import make_task

    torch.set_num_threads(1)
    task = make_task(spec.task, dict(spec.rules), DreamerConfig().discount)
    if task is None:
        raise ValueError("task trials need a task, not the tournament")
    config = EnvConfig(
        strategy=strategy_of(spec.agent, spec.strategy),
        noise=dataclasses.replace(NoiseConfig(), enabled=spec.noise),
        task=task,
        ik_mode=spec.ik_mode,
    )
    rival = make_policy("hold")
    env = TrainingEnv(config, lambda: ("hold", rival), seed=spec.seed)
    if spec.agent == "demonstrator":
        actor: Any = BaselineDemonstrator(env, "target")
    elif spec.agent == "baseline":
        actor = BaselineDemonstrator(env, "inverse")
    elif spec.agent == "hold":
        actor = ScriptedLearner(env, make_policy("hold", kinematics=env.kin))
    else:
        actor = _policy(spec.agent, spec.sample)[0]
    obs, first = env.reset(), True
    start = env.learner_view.puck_position[:2].round(4).tolist()
    touched, peak = False, 0.0
    explore = np.random.default_rng([spec.seed, EXPLORE_STREAM])
    while True:
        action = np.asarray(actor.act(obs[None], np.array([first])), np.float32).reshape(-1)
        if spec.explore_std > 0.0:
            noisy = action[:2] + spec.explore_std * explore.standard_normal(2)
            action[:2] = np.clip(noisy, -1.0, 1.0)
        out = env.step(action[:2])
        obs, first = out.obs, False
        if out.is_last:
            break
        puck, speed = env.puck_position_and_speed()
        touched |= bool(np.hypot(*(env.mallet_position() - puck)) <= CONTACT)
        if touched:
            peak = max(peak, speed)
    arms = env.report()["arms"]
    me, them = arms[env.side.value], arms[env.side.other.value]
    if out.success:
        outcome = "success"
    elif them["goals"]:
        outcome = "conceded"
    elif me["faults"]:
        outcome = "own_foul"
    else:
        outcome = "reset" if out.is_terminal else "timeout"
    return Trial(
        spec.seed,
        outcome,
        out.success,
        me["goals"],
        me["faults"],
        out.episode_length,
        start,
        touched,
        round(peak, 3),
    )


def task_trials(
    task: str,
    agent: str,
    episodes: int,
    seed: int = 0,
    workers: int = 1,
    strategy: str = "aggressive",
    rules: dict[str, Any] | None = None,
    sample: bool = False,
    noise: bool = True,
    ik_mode: str = "paper",
    explore_std: float = 0.0,
) -> list[Trial]:
    """`episodes` trials on seeds seed .. seed + episodes - 1."""
    if not (np.isfinite(explore_std) and explore_std >= 0.0):
        raise ValueError(f"explore_std must be finite and >= 0, got {explore_std}")
    items = tuple(sorted((rules or {}).items()))
    specs = [
        TrialSpec(task, agent, seed + i, strategy, items, sample, noise, ik_mode, explore_std)
        for i in range(episodes)
    ]
    return map_in_processes(run_trial, specs, workers)


def summarise(trials: list[Trial]) -> dict[str, Any]:
    """Success rate, outcome counts, the learner's goals and own fouls, mean episode length,
    how many pucks the learner touched and their median top speed after the touch."""
    n = len(trials)
    peaks = [t.puck_peak for t in trials if t.touched]
    return {
        "episodes": n,
        "success_rate": round(sum(t.success for t in trials) / max(n, 1), 4),
        "outcomes": {k: sum(t.outcome == k for t in trials) for k in OUTCOMES},
        "goals": sum(t.goals for t in trials),
        "own_fouls": sum(t.own_fouls for t in trials),
        "mean_steps": round(float(np.mean([t.steps for t in trials])) if n else 0.0, 1),
        "touched": len(peaks),
        "touched_puck_peak_median": round(float(np.median(peaks)), 3) if peaks else 0.0,
    }

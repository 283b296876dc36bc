"""Head-to-head evaluation: N tournament matches between two agents, in parallel processes.

Each arm runs its policy through its own guarded arm (`airhockey_ik.arm.GuardedArm`, the IK
node's command path); the time the policy and the guard take is
measured per step and handed to the simulation as the computation time (late answers are
held and penalised, as in the tournament). The per-match report is the simulation's
(`MatchEnv.report()`) plus the measured inference times.
"""

from __future__ import annotations

import multiprocessing as mp
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np

from airhockey_training.curves import save_png

if TYPE_CHECKING:  # the IK (pinocchio) loads only in the processes that play
    from airhockey_description.types import ArmCommand, ArmObservation, MalletPolicy
    from airhockey_ik.arm import GuardedArm

SIDES = ("left", "right")
T = TypeVar("T")
R = TypeVar("R")
# Computation time is this thread's CPU time: torch runs one thread per process here, so it is
# the agent's whole cost, and unlike wall time it does not charge the agent for preemption by
# other processes on a shared machine (matches stay reproducible under load).
_clock = time.thread_time


@dataclass
class Player:
    """One arm in a match: its policy driving its guarded arm."""

    policy: MalletPolicy
    arm: GuardedArm

    def command(self, obs: ArmObservation) -> tuple[ArmCommand, float]:
        """The guarded command and the seconds the policy + guard took."""
        start = _clock()
        command = self.arm.follow(self.policy, obs).command
        return command, _clock() - start


@dataclass(frozen=True)
class MatchSpec:
    left: str
    right: str
    steps: int
    seed: int
    index: int
    enforce_compute_time: bool = True  # late answers are held (tournament rule)
    sample: bool = False  # learned agents sample their actions (as in training), not the mode
    ik_mode: str = "paper"  # both arms' IK step (airhockey_ik.ik.IK_MODES)


def argument_error(agents: tuple[str, ...], **counts: int) -> str | None:
    """Why a CLI's arguments are unusable (counts below 1, then the first agent spec that
    cannot be built), or None: checked before any worker process starts."""
    if any(value < 1 for value in counts.values()):
        names = [f"--{name}" for name in counts]
        listed = ", ".join(names[:-1]) + f" and {names[-1]}" if len(names) > 1 else names[0]
        return f"{listed} must be >= 1"
    from airhockey_policy.agent.registry import make_policy

    for spec in agents:
        try:
            make_policy(spec)
        except (ValueError, FileNotFoundError) as exc:
            return str(exc)
    return None


def guarded_arms(
    obs: dict, left: str, right: str, ik_mode: str = "paper", **policy_options: Any
) -> dict:
    """Both arms' players: registry policies through their own guarded arms (IK step
    `ik_mode`), started on the match's first observations; `policy_options` go to
    `make_policy` (seed, match_steps, ...). Sets torch to one thread: each match process is one
    agent pair on one core."""
    import torch
    from airhockey_description.frames import Side
    from airhockey_description.kinematics import ArmKinematics
    from airhockey_ik.arm import GuardedArm, guard_configs
    from airhockey_policy.agent.registry import make_policy

    torch.set_num_threads(1)
    players = {}
    for side, name in ((Side.LEFT, left), (Side.RIGHT, right)):
        kin = ArmKinematics()
        players[side] = Player(
            make_policy(name, kinematics=kin, **policy_options),
            GuardedArm(kin, guard_configs(ik_mode=ik_mode)),
        )
        players[side].arm.start(players[side].policy, obs[side])
    return players


def map_in_processes(fn: Callable[[T], R], specs: list[T], workers: int) -> list[R]:
    """`fn` over the specs, in order, in up to `workers` spawned processes (in this one for a
    single worker or spec)."""
    if workers <= 1 or len(specs) == 1:
        return [fn(s) for s in specs]
    with mp.get_context("spawn").Pool(min(workers, len(specs))) as pool:
        return pool.map(fn, specs, chunksize=1)


def play_match(spec: MatchSpec) -> dict:
    """One match; returns the simulation's report plus per-arm inference times."""
    from airhockey_description.frames import Side
    from airhockey_sim_bridge.sim.match import MatchConfig, MatchEnv

    env = MatchEnv(MatchConfig(steps=spec.steps), seed=spec.seed)
    obs = env.reset(seed=spec.seed)
    arms = guarded_arms(
        obs,
        spec.left,
        spec.right,
        spec.ik_mode,
        seed=spec.seed,
        match_steps=spec.steps,
        deterministic=not spec.sample,
    )
    times: dict[Side, list[float]] = {side: [] for side in Side}
    while True:
        commands, compute = {}, {}
        for side, player in arms.items():
            commands[side], compute[side] = player.command(obs[side])
            times[side].append(compute[side])
        result = env.step(commands, compute_time=compute if spec.enforce_compute_time else None)
        obs = result.observations
        if result.events.match_over:
            break
    report = env.report()
    report["index"], report["seed"] = spec.index, spec.seed
    report["agents"] = {"left": spec.left, "right": spec.right}
    report["ik_mode"] = spec.ik_mode
    for side in Side:
        ms = 1000.0 * np.asarray(times[side])
        report["arms"][side.value]["inference_ms"] = {
            "mean": float(ms.mean()),
            "p99": float(np.percentile(ms, 99)),
            "max": float(ms.max()),
        }
    return report


def evaluate(
    left: str,
    right: str,
    matches: int,
    steps: int,
    seed: int = 0,
    workers: int = 1,
    enforce_compute_time: bool = True,
    sample: bool = False,
    ik_mode: str = "paper",
) -> tuple[dict, list[dict]]:
    """Play the matches (in `workers` processes) and summarise them: (summary with
    steps/seed/compute_limit/sampled/ik_mode, the per-match reports)."""
    specs = [
        MatchSpec(left, right, steps, seed + i, i, enforce_compute_time, sample, ik_mode)
        for i in range(matches)
    ]
    reports = map_in_processes(play_match, specs, workers)
    summary = summarise(left, right, reports)
    summary["steps"], summary["seed"] = steps, seed
    summary["compute_limit"] = enforce_compute_time
    summary["sampled"] = sample
    summary["ik_mode"] = ik_mode
    return summary, reports


def summarise(left: str, right: str, reports: list[dict]) -> dict:
    """The issue's JSON: matches, draws and per-side means over the matches."""
    if not reports:
        raise ValueError("no match reports to summarise")
    summary: dict = {"matches": len(reports), "draws": sum(r["winner"] == "draw" for r in reports)}
    for side, agent in zip(SIDES, (left, right), strict=True):
        arms = [r["arms"][side] for r in reports]

        def mean(key: str, arms: list[dict] = arms) -> float:
            return float(np.mean([a[key] for a in arms]))

        summary[side] = {
            "agent": agent,
            "wins": sum(r["winner"] == side for r in reports),
            "score_per_match": mean("score"),
            "goals_per_match": mean("goals"),
            "faults_per_match": mean("faults"),
            "penalty_points_mean": mean("penalty_points"),
            "penalty_points_max": float(max(a["penalty_points"] for a in arms)),
            "inference_ms_mean": float(np.mean([a["inference_ms"]["mean"] for a in arms])),
            "inference_ms_p99": float(max(a["inference_ms"]["p99"] for a in arms)),
        }
    return summary


def plot_scores(reports: list[dict], summary: dict, path: Path) -> None:
    """Bar chart of each side's score per match."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    idx = np.arange(len(reports))
    fig, ax = plt.subplots(figsize=(max(5, 0.5 * len(reports) + 3), 3.5), dpi=100)
    for k, side in enumerate(SIDES):
        scores = [r["arms"][side]["score"] for r in reports]
        label = f"{side}: {summary[side]['agent']} ({summary[side]['score_per_match']:.2f}/match)"
        ax.bar(idx + (k - 0.5) * 0.4, scores, width=0.4, label=label)
    ax.set_xlabel("match")
    ax.set_ylabel("score")
    ax.set_xticks(idx)
    ax.legend(fontsize=8)
    ax.set_title(f"{summary['matches']} matches, {summary['draws']} draws")
    fig.tight_layout()
    save_png(fig, path)

"""Test helpers for the ensemble tests: observations, a fake strategy member, untrained models.

`FakeMember` fakes only the *interface* of a strategy model (reset / act /
continue_smoothing_from): a fixed raw target per strategy, smoothed with the docs/agent.md EMA in
metres, recording every call. It stands in for DreamerPolicy so the ensemble rules are tested
without trained checkpoints. `write_untrained_policies` writes random-weight DreamerV3 models in
the shipped checkpoint layout: stand-ins to test the wiring (loading, stepping), not the play.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from airhockey_description.frames import BASE_OFFSET_X
from airhockey_description.limits import N_JOINTS
from airhockey_description.types import ArmObservation, MalletTargetCommand, Strategy

DT = 0.02
CENTRE_X = BASE_OFFSET_X  # robot-frame x of the centre line


def make_obs(
    x_from_centre: float,
    y: float = 0.0,
    vx: float = 0.0,
    vy: float = 0.0,
    step: int = 0,
) -> ArmObservation:
    """An observation with the puck `x_from_centre` metres from the centre line (robot frame:
    negative = own half); the time follows the step."""
    return ArmObservation(
        puck_position=np.array([CENTRE_X + x_from_centre, y]),
        puck_yaw=0.0,
        puck_velocity=np.array([vx, vy, 0.0]),
        puck_tracked=True,
        joint_positions=np.zeros(N_JOINTS),
        joint_velocities=np.zeros(N_JOINTS),
        opponent_mallet=np.array([2.2, 0.0, 0.1645]),
        time=step * DT,
        step=step,
    )


class FakeMember:
    """Interface fake of one strategy model (see module docstring)."""

    def __init__(self, strategy: Strategy, raw_target: tuple[float, float]) -> None:
        self.strategy = strategy
        self.raw_target = np.asarray(raw_target, dtype=np.float64)
        self.smoothed: np.ndarray | None = None
        self.resets: list[int] = []  # step of every reset
        self.acts: list[int] = []  # step of every act
        self.seeds: list[np.ndarray] = []

    def reset(self, obs: ArmObservation) -> None:
        self.resets.append(obs.step)
        self.smoothed = None

    def act(self, obs: ArmObservation) -> MalletTargetCommand:
        self.acts.append(obs.step)
        if self.smoothed is None:
            self.smoothed = self.raw_target.copy()
        else:
            self.smoothed = 0.75 * self.smoothed + 0.25 * self.raw_target
        return MalletTargetCommand(position=self.smoothed.copy(), strategy=self.strategy)

    def continue_smoothing_from(self, target_xy: np.ndarray) -> None:
        self.seeds.append(np.asarray(target_xy, dtype=np.float64).copy())
        self.smoothed = np.asarray(target_xy, dtype=np.float64).copy()


def fake_members() -> dict[Strategy, FakeMember]:
    return {
        Strategy.BALANCED: FakeMember(Strategy.BALANCED, (0.80, 0.0)),
        Strategy.AGGRESSIVE: FakeMember(Strategy.AGGRESSIVE, (1.20, 0.2)),
        Strategy.DEFENSIVE: FakeMember(Strategy.DEFENSIVE, (0.65, -0.1)),
    }


def write_untrained_policies(root: Path, obs_dim: int = 40) -> Path:
    """root/<strategy>/ for the three learned strategies: one size1m model with random weights
    saved three times (building a model is the slow part)."""
    from airhockey_policy.agent.policy_files import LEARNED, write_policy_dir
    from airhockey_policy.dreamer.agent import DreamerAgent
    from airhockey_policy.dreamer.checkpoint import save_checkpoint
    from airhockey_policy.dreamer.config import preset

    agent = DreamerAgent(preset("size1m"), obs_dim=obs_dim, act_dim=2, seed=0)
    for name in LEARNED:
        write_policy_dir(root / name, name, lambda path: save_checkpoint(path, agent))
    return root

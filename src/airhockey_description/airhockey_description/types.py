"""Plain data types exchanged between the simulation, the policies and the IK, and the protocol
every policy follows.

They mirror the ROS messages (airhockey_msgs) so that training, evaluation and the deployed nodes
run the same code: nodes only convert messages to and from these types.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum
from typing import Protocol

import numpy as np


class Strategy(IntEnum):
    """Values equal airhockey_msgs/MalletTarget STRATEGY_* constants."""

    BALANCED = 0
    AGGRESSIVE = 1
    DEFENSIVE = 2
    BASELINE = 3
    HOLD = 4


@dataclass
class ArmObservation:
    """What one agent observes after a control step, in its own robot frame (docs/agent.md).

    Values carry that arm's observation noise, latency and loss of tracking, if enabled.
    """

    puck_position: np.ndarray  # (2,) x, y [m]
    puck_yaw: float  # [rad]
    puck_velocity: np.ndarray  # (3,) vx, vy [m/s], yaw rate [rad/s]
    puck_tracked: bool  # False while the last reading is held (loss of tracking)
    joint_positions: np.ndarray  # (7,) [rad]
    joint_velocities: np.ndarray  # (7,) low-pass filtered [rad/s]
    opponent_mallet: np.ndarray  # (3,) opponent end-effector point [m]
    time: float  # simulation time of the measurement [s]
    step: int  # control steps since the match started


@dataclass
class ArmCommand:
    """Desired joint state at the end of the 20 ms control cycle."""

    position: np.ndarray  # (7,) [rad]
    velocity: np.ndarray  # (7,) [rad/s]


@dataclass
class MalletTargetCommand:
    """A policy's output: where the mallet should go, robot frame."""

    position: np.ndarray  # (2,) x, y [m]; z is held at the mallet height by the IK
    strategy: Strategy


class MalletPolicy(Protocol):
    """What drives one arm: `reset` at the start of a match or episode, then `act` once per 20 ms
    cycle. The policy node, evaluation and training call every policy through it alike."""

    def reset(self, obs: ArmObservation) -> None: ...

    def act(self, obs: ArmObservation) -> MalletTargetCommand: ...

"""What an environment worker sends the learner: a chunk of steps and the episodes it ended."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

OBS_DIM, ACT_DIM = 40, 2


class EpisodeEnd(NamedTuple):
    """How one episode ended, for the episode log."""

    reward: float  # the sparse episode reward (no shaping)
    length: int
    opponent: str
    success: bool  # the task's success (the tournament: the learner scored)


@dataclass
class Chunk:
    """Steps of one worker in time order, in the replay's convention (obs_t, action at obs_t,
    reward that arrived with obs_t, flags of obs_t)."""

    worker: int
    obs: np.ndarray  # (n, 40) float32
    action: np.ndarray  # (n, 2)
    reward: np.ndarray  # (n,)
    is_first: np.ndarray  # (n,) bool
    is_last: np.ndarray
    is_terminal: np.ndarray
    demo: np.ndarray  # (n,) bool: the demonstrator labelled the step
    demo_action: np.ndarray  # (n, 2): its label (the action it chose or would have chosen)
    env_steps: int  # simulation steps played (records minus the extra terminal records)
    episodes: list[EpisodeEnd] = field(default_factory=list)
    wall_s: float = 0.0


class ChunkBuilder:
    def __init__(self) -> None:
        self.rows: list[tuple] = []
        self.episodes: list[EpisodeEnd] = []

    def add(self, obs, action, reward, first, last, terminal, label=None) -> None:
        """`label`: the demonstrator's action for this step, if it labelled it."""
        row = (obs, action, float(reward), bool(first), bool(last), bool(terminal))
        demo = label is not None
        self.rows.append((*row, demo, label if demo else np.zeros(ACT_DIM, np.float32)))

    def build(self, worker: int, env_steps: int, wall_s: float) -> Chunk:
        obs, action, reward, first, last, term, demo, label = zip(*self.rows, strict=True)
        return Chunk(
            worker=worker,
            obs=np.asarray(obs, np.float32),
            action=np.asarray(action, np.float32),
            reward=np.asarray(reward, np.float32),
            is_first=np.asarray(first),
            is_last=np.asarray(last),
            is_terminal=np.asarray(term),
            demo=np.asarray(demo),
            demo_action=np.asarray(label, np.float32),
            env_steps=env_steps,
            episodes=list(self.episodes),
            wall_s=wall_s,
        )

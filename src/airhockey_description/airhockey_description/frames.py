"""Arm base frames and world <-> robot frame conversions (docs/table_and_robot.md#frames).

Left arm base at world (-1.51, 0, -0.1), identity; right arm base at (1.51, 0, -0.1), yawed 180 deg.
Each agent sees the game in its own robot frame, so one policy serves both sides.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np


class Side(Enum):
    LEFT = "left"
    RIGHT = "right"

    # Identity hash (members are singletons and compare by identity): C-level, unlike Enum's
    # hash of the name, and Side keys every per-arm dict, looked up several times per step.
    __hash__ = object.__hash__

    @property
    def sign(self) -> int:
        """-1 for the left arm (home half x < 0), +1 for the right arm."""
        return -1 if self is Side.LEFT else 1

    @property
    def other(self) -> Side:
        return Side.RIGHT if self is Side.LEFT else Side.LEFT


BASE_OFFSET_X = 1.51
BASE_HEIGHT = -0.1  # base below the table surface


@dataclass(frozen=True)
class BaseFrame:
    """Planar pose of an arm base in the world: p_world = R @ p_robot + t."""

    translation: np.ndarray  # (3,)
    rotation: np.ndarray  # (3, 3)

    def to_world(self, p_robot: np.ndarray) -> np.ndarray:
        return np.asarray(p_robot) @ self.rotation.T + self.translation

    def to_robot(self, p_world: np.ndarray) -> np.ndarray:
        return (np.asarray(p_world) - self.translation) @ self.rotation

    def vec_to_robot(self, v_world: np.ndarray) -> np.ndarray:
        return np.asarray(v_world) @ self.rotation

    def vec_to_world(self, v_robot: np.ndarray) -> np.ndarray:
        return np.asarray(v_robot) @ self.rotation.T

    def yaw_to_robot(self, yaw_world: float) -> float:
        yaw = yaw_world - self.yaw
        return float(np.arctan2(np.sin(yaw), np.cos(yaw)))

    @property
    def yaw(self) -> float:
        return float(np.arctan2(self.rotation[1, 0], self.rotation[0, 0]))

    @property
    def quat_wxyz(self) -> np.ndarray:
        half = self.yaw / 2
        return np.array([np.cos(half), 0.0, 0.0, np.sin(half)])


def base_frame(side: Side) -> BaseFrame:
    yaw = 0.0 if side is Side.LEFT else np.pi
    c, s = np.cos(yaw), np.sin(yaw)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    rot[np.abs(rot) < 1e-12] = 0.0
    return BaseFrame(
        translation=np.array([side.sign * BASE_OFFSET_X, 0.0, BASE_HEIGHT]), rotation=rot
    )


BASE_FRAMES = {side: base_frame(side) for side in Side}

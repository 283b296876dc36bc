"""Table, puck and mallet geometry (docs/table_and_robot.md#table), world frame, metres.

World origin at the table centre, z up, table surface at z = 0.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class TableGeometry:
    length: float = 1.948  # playing field along x (inner rim faces at +-length/2)
    width: float = 1.038  # playing field along y (inner rim faces at +-width/2)
    goal_width: float = 0.25
    puck_radius: float = 0.03165
    puck_half_height: float = 0.003
    puck_mass: float = 0.01
    mallet_radius: float = 0.04815
    mallet_half_height: float = 0.03
    centre_zone: float = 0.15  # fouls need |x| >= this; stuck puck needs |x| < this
    mallet_height: float = 0.0645  # end-effector point above the table surface

    @property
    def half_length(self) -> float:
        return self.length / 2

    @property
    def half_width(self) -> float:
        return self.width / 2

    @property
    def goal_half_width(self) -> float:
        return self.goal_width / 2


TABLE = TableGeometry()

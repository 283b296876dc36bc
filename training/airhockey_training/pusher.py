"""A memoryless teacher for slow pucks on the learner's own half: push them at the opponent goal.

Why it exists: the baseline lines a shot up and then strikes along a timed path (LINE_UP, then
STRIKE), so its label at one observation depends on a phase and a path clock the observation
does not show. A clone of it averages those labels and shadows the resting puck instead of
hitting it, which is where its own fouls come from (training/runs/README.md, sessions 4 and 6).
This rule's target is a function of the mallet and puck positions alone, so a clone can match it
from what it observes. The demonstrator uses it only where the baseline would SMASH or PREPARE.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from airhockey_policy.baseline.planner import CONTACT_DISTANCE, GOAL_X


@dataclass(frozen=True)
class PushConfig:
    """Distances of the push rule (m)."""

    through: float = 0.15  # how far past the puck centre the target goes once lined up
    line_width: float = 0.025  # off the push line by at most this much counts as on it
    behind: float = 0.03  # gap between mallet and puck at the line-up point
    around: float = 0.03  # gap kept beside the puck while going round it


def push_target(
    mallet: np.ndarray, puck: np.ndarray, config: PushConfig | None = None
) -> np.ndarray:
    """Mallet target (robot frame) that pushes `puck` towards the opponent goal centre.

    By where the mallet is relative to the line from the goal centre through the puck: level with or
    ahead of the puck, go round it on the side the mallet is already on (first out beside it,
    then back past it, so the way round never crosses the puck); behind it but off the line,
    the line-up point just behind it; on the line behind it, drive through, `through` past the
    puck centre.
    """
    c = config or PushConfig()
    mallet, puck = np.asarray(mallet, dtype=float), np.asarray(puck, dtype=float)
    u = np.array([GOAL_X, 0.0]) - puck
    u /= max(float(np.hypot(*u)), 1e-9)
    normal = np.array([-u[1], u[0]])
    rel = mallet - puck
    along, across = float(rel @ u), float(rel @ normal)
    behind = puck - u * (CONTACT_DISTANCE + c.behind)
    if along > -0.6 * CONTACT_DISTANCE:  # not behind the puck: a push now would go astray
        side = 1.0 if across >= 0.0 else -1.0
        beside = side * normal * (CONTACT_DISTANCE + c.around)
        if abs(across) < CONTACT_DISTANCE + 0.5 * c.around:
            return puck + beside
        return behind + beside
    if abs(across) > c.line_width:
        return behind
    return puck + u * c.through

"""A memoryless teacher for slow pucks on the learner's own half: push them at the opponent goal.

Why it exists: the baseline lines a shot up and then strikes along a timed path (LINE_UP, then
STRIKE), so its label at one observation depends on a phase and a path clock the observation
does not show. A clone of it averages those labels and shadows the resting puck instead of
hitting it, which is where its own fouls come from (docs/results.md#cloning-diagnostics).
This rule's target is a function of the mallet and puck positions alone, so a clone can match it
from what it observes. The demonstrator uses it only where the baseline would SMASH or PREPARE.

`bank_image` aims the push at the goal seen in the side rims instead: a double bank. Against the
baseline, straight and single-bank shots never score (`baseline_check.py --fast-saves`), but a
double bank whose second bounce lands about its defend line is not defended (the predicted
crossing lies at the rim, outside the DEFEND window) and slides in behind its READY mallet
(`baseline_check.py --bank-goals`, `strike_search.py`; docs/results.md#scripted-baselines).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from airhockey_description.geometry import TABLE
from airhockey_policy.baseline.planner import CONTACT_DISTANCE, GOAL_X

RIM_Y = TABLE.half_width - TABLE.puck_radius  # puck centre against a side rim, robot frame


@dataclass(frozen=True)
class PushConfig:
    """Distances of the push rule (m)."""

    through: float = 0.15  # how far past the puck centre the target goes once lined up
    line_width: float = 0.025  # off the push line by at most this much counts as on it
    behind: float = 0.03  # gap between mallet and puck at the line-up point
    around: float = 0.03  # gap kept beside the puck while going round it
    # 0: aim at the goal centre. > 0: at the goal's image `bank_image` x RIM_Y off the table's
    # axis, on the side away from the puck: 4 is the geometric image of a double bank; the
    # rims' restitution flattens each bounce, so a larger value aims steeper to compensate.
    bank_image: float = 0.0

    def aim(self, puck: np.ndarray) -> np.ndarray:
        """Where the push is aimed at (robot frame) for a puck at `puck`."""
        if self.bank_image <= 0.0:
            return np.array([GOAL_X, 0.0])
        away = -1.0 if puck[1] > 0.0 else 1.0
        return np.array([GOAL_X, away * self.bank_image * RIM_Y])


def push_config(through: float, overrides: dict[str, Any] | None = None) -> PushConfig:
    """The rule of `TrainConfig.demo_push` (`through`) and `demo_push_rule` (other fields)."""
    overrides = dict(overrides or {})
    unknown = sorted(set(overrides) - ({f.name for f in fields(PushConfig)} - {"through"}))
    if unknown:
        raise ValueError(f"demo_push_rule: unknown or misplaced PushConfig fields {unknown}")
    config = PushConfig(through=through, **overrides)
    values = [getattr(config, f.name) for f in fields(PushConfig)]
    if not all(isinstance(v, (int, float)) and math.isfinite(v) and v >= 0.0 for v in values):
        raise ValueError(
            f"demo_push_rule: every PushConfig field must be finite and >= 0: {config}"
        )
    return config


def push_target(
    mallet: np.ndarray, puck: np.ndarray, config: PushConfig | None = None
) -> np.ndarray:
    """Mallet target (robot frame) that pushes `puck` towards the aim (`PushConfig.aim`).

    By where the mallet is relative to the line from the aim through the puck: level with or
    ahead of the puck, go round it on the side the mallet is already on (first out beside it,
    then back past it, so the way round never crosses the puck); behind it but off the line,
    the line-up point just behind it; on the line behind it, drive through, `through` past the
    puck centre.
    """
    c = config or PushConfig()
    mallet, puck = np.asarray(mallet, dtype=float), np.asarray(puck, dtype=float)
    u = c.aim(puck) - puck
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

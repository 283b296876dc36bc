"""Where a struck puck is heading: its predicted path against the opponent's goal mouth and
mallet.

The hit task pays a strike at contact for its aim, long before the rare goal tells a good shot
from a bad one. Against `hold` the opponent's mallet rests ~0.1 m in front of its goal's centre,
so the straight shot at the centre is exactly the one that never scores: what scores is a shot
into the uncovered part of the mouth or a bank off a side rim that comes in past the mallet.
`shot_margin` measures both in metres from what the learner observes (puck, its velocity, the
opponent's mallet), in the learner's robot frame, with the baseline's free-puck model (speed
decay and rim bounces measured in this simulation, `PuckPredictor`):

    margin = min(mouth margin, mallet clearance)

- mouth margin: how far inside the goal mouth (|y| <= `MOUTH_Y`) the path crosses the goal
  line; negative outside it;
- mallet clearance: where the path crosses the opponent mallet's x, the distance from the
  mallet's centre to the path's line there, minus the mallet and puck radii; negative where the
  path runs into the mallet (only a mallet between the puck and the goal line counts).

A path that does not reach the goal line within `HORIZON` (too slow, backwards) or needs more
than `MAX_BANKS` side-rim bounces is a miss (each bounce costs speed and scatters the angle).
"""

from __future__ import annotations

import math

import numpy as np
from airhockey_description.geometry import TABLE
from airhockey_policy.baseline.predictor import PuckPredictor, PuckState

MOUTH_Y = TABLE.goal_half_width  # |y| of a puck centre the referee counts in the goal
CLEARANCE = TABLE.mallet_radius + TABLE.puck_radius  # centre distance at contact
MAX_BANKS = 2
HORIZON = 2.0  # s
MISS = -1.0  # m: the margin of a path that does not reach the goal line
_PREDICTOR = PuckPredictor(max_bounces=MAX_BANKS)
_GOAL_LINE_X = _PREDICTOR.model.x_max  # the puck centre's reach at the opponent's end


def shot_margin(puck: np.ndarray, velocity: np.ndarray, opponent: np.ndarray) -> float:
    """The margin (m, > 0: a goal by the model) of a puck at `puck` moving with `velocity`
    against a mallet at `opponent`, all in the learner's robot frame; MISS when the path does
    not reach the opponent's goal line."""
    state = PuckState(np.asarray(puck, dtype=float), np.asarray(velocity, dtype=float))
    if not state.velocity[0] > 0.0:
        return MISS
    goal = _PREDICTOR.crossing(state, _GOAL_LINE_X, HORIZON)
    if goal is None:
        return MISS
    margin = MOUTH_Y - abs(float(goal.position[1]))
    if state.position[0] < opponent[0] < _GOAL_LINE_X:
        there = _PREDICTOR.crossing(state, float(opponent[0]), HORIZON)
        if there is not None:
            v = there.velocity
            offset = np.asarray(opponent, dtype=float) - there.position
            distance = abs(float(offset[0] * v[1] - offset[1] * v[0])) / math.hypot(*v)
            margin = min(margin, distance - CLEARANCE)
    return margin

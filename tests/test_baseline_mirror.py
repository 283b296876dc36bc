"""No systematic left/right asymmetry in the baseline's game: a first puck at world p with the
baseline on the left plays out as the 180-degree-turned copy of a first puck at -p with the sides
swapped (frames, arm models, reset rule and policy all turn with the table)."""

from __future__ import annotations

import numpy as np
import pytest
from airhockey_description.frames import Side
from airhockey_sim_bridge.sim.match import MatchConfig, MatchEnv
from baseline_players import commands, make_players

pytestmark = pytest.mark.slow
MIRRORED = {"GOAL_LEFT": "GOAL_RIGHT", "GOAL_RIGHT": "GOAL_LEFT"}


def _first_reset(kinds: dict[Side, str], puck_world, steps: int):
    """Puck trajectory (world xy per step) up to the first reset, and that reset's name."""
    env = MatchEnv(MatchConfig(steps=steps), seed=0)
    obs = env.reset(seed=0, puck_position=np.asarray(puck_world, dtype=float))
    players = make_players(kinds, obs)
    track = []
    for _ in range(steps):
        result = env.step(commands(players, obs))
        obs = result.observations
        if result.events.reset_reason is not None and int(result.events.reset_reason) != 0:
            return np.array(track), result.events.reset_reason.name
        track.append(result.puck_world.position[:2].copy())
    return np.array(track), None


# Starts whose shot clears the holding mallet cleanly: a shot that grazes it turns the arms'
# round-off (~1e-14 m) into a visible difference at the contact, in either direction.
@pytest.mark.parametrize("puck", [(-0.456, 0.351), (-0.45, 0.15), (-0.3, -0.2)])
def test_when_sides_are_swapped_and_start_turned_expect_the_turned_game(puck):
    p = np.array(puck)
    left_track, left_event = _first_reset({Side.LEFT: "baseline", Side.RIGHT: "hold"}, p, 400)
    right_track, right_event = _first_reset({Side.LEFT: "hold", Side.RIGHT: "baseline"}, -p, 400)
    assert left_event == "GOAL_LEFT" and right_event == MIRRORED[left_event]
    assert len(left_track) == len(right_track)
    np.testing.assert_allclose(left_track, -right_track, atol=1e-9)


def test_when_baseline_plays_itself_from_turned_starts_expect_turned_rallies():
    """Both arms run the baseline; over the first 200 steps (hits and returns included) the two
    games stay each other's turned copy to round-off (later, contacts amplify round-off)."""
    p = np.array([-0.272, 0.35])
    kinds = {Side.LEFT: "baseline", Side.RIGHT: "baseline"}
    a, _ = _first_reset(kinds, p, 200)
    b, _ = _first_reset(kinds, -p, 200)
    assert len(a) == len(b) == 200
    assert np.ptp(a[:, 0]) > 0.5  # the puck really went back and forth
    np.testing.assert_allclose(a, -b, atol=1e-9)

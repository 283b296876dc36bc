"""The scripted baseline in the tournament simulation, through the same command guard as every
agent: it scores past a holding opponent and saves a shot at its goal."""

from __future__ import annotations

import numpy as np
import pytest
from airhockey_description.frames import BASE_FRAMES, Side
from airhockey_sim_bridge.sim.match import MatchConfig, MatchEnv
from baseline_players import commands, make_players

pytestmark = pytest.mark.slow


def _play(kinds, steps, puck_world, puck_velocity=None):
    """Run until the first puck reset or `steps`; return (events of the reset or None, env)."""
    env = MatchEnv(MatchConfig(steps=steps), seed=3)
    obs = env.reset(puck_position=np.asarray(puck_world), puck_velocity=puck_velocity)
    players = make_players(kinds, obs)
    for _ in range(steps):
        result = env.step(commands(players, obs))
        obs = result.observations
        if result.events.reset_reason is not None and int(result.events.reset_reason) != 0:
            return result.events, env
    return None, env


def _world(side: Side, robot_xy) -> np.ndarray:
    return BASE_FRAMES[side].to_world(np.array([*robot_xy, 0.0]))[:2]


@pytest.mark.parametrize("puck", [(1.05, -0.25), (0.95, 0.3), (1.3, 0.05)])
def test_when_puck_rests_on_own_half_expect_goal_past_holding_opponent(puck):
    kinds = {Side.LEFT: "baseline", Side.RIGHT: "hold"}
    events, env = _play(kinds, 400, _world(Side.LEFT, puck))
    assert events is not None and events.goal_by is Side.LEFT
    report = env.report()["arms"]["left"]
    assert report["violations"]["joint_velocity"] == 0
    assert report["violations"]["end_effector"] == 0


def test_when_shot_heads_for_the_goal_expect_baseline_saves_it():
    start, goal = np.array([0.4, 0.3]), np.array([-0.974, 0.085])  # past a holding mallet
    shot = (start, 1.6 * (goal - start) / np.hypot(*(goal - start)))
    unguarded, _ = _play({Side.LEFT: "hold", Side.RIGHT: "hold"}, 150, *shot)
    assert unguarded is not None and unguarded.goal_by is Side.RIGHT  # the shot is on target
    guarded, _ = _play({Side.LEFT: "baseline", Side.RIGHT: "hold"}, 150, *shot)
    assert guarded is None or guarded.goal_by is not Side.RIGHT


@pytest.mark.parametrize("speed, goal_y", [(1.0, 0.087), (1.6, -0.086), (2.0, 0.09)])
def test_when_shot_heads_for_the_goal_expect_it_returned_over_the_centre(speed, goal_y):
    """DEFEND hits the puck back rather than only blocking it: within 3 s of the shot the puck
    crosses the centre line towards the shooter, and no goal is conceded."""
    start, goal = np.array([0.45, -0.2]), np.array([-0.974, goal_y])
    velocity = speed * (goal - start) / np.hypot(*(goal - start))
    env = MatchEnv(MatchConfig(steps=150), seed=3)
    obs = env.reset(puck_position=start, puck_velocity=velocity)
    players = make_players({Side.LEFT: "baseline", Side.RIGHT: "hold"}, obs)
    returned = False
    for _ in range(150):
        result = env.step(commands(players, obs))
        obs = result.observations
        puck = result.puck_world
        returned |= bool(puck.position[0] > 0.0 and puck.velocity[0] > 0.0)
        assert result.events.goal_by is not Side.RIGHT
        if returned:
            break
    assert returned

"""The challenge baseline plays tournament matches through the same guard as every agent."""

from __future__ import annotations

import numpy as np
import pytest
from airhockey_description.frames import BASE_FRAMES, Side
from airhockey_description.kinematics import ArmKinematics
from airhockey_ik.arm import GuardedArm
from airhockey_policy.agent.registry import make_policy
from airhockey_policy.challenge_baseline.tactics import Tactic
from airhockey_sim_bridge.sim.match import MatchConfig, MatchEnv
from airhockey_training.evaluation import Player

pytestmark = pytest.mark.slow


def _arms(obs, left: str, right: str) -> dict[Side, Player]:
    arms = {}
    for side, spec in ((Side.LEFT, left), (Side.RIGHT, right)):
        kin = ArmKinematics()
        arms[side] = Player(make_policy(spec, kinematics=kin), GuardedArm(kin))
        arms[side].arm.start(arms[side].policy, obs[side])
    return arms


def test_when_it_plays_itself_expect_a_match_without_faults_and_with_its_tactics():
    env = MatchEnv(MatchConfig(steps=600), seed=2)
    obs = env.reset(seed=2)
    arms = _arms(obs, "challenge_baseline", "challenge_baseline")
    seen: set[Tactic] = set()
    crossings, x = 0, None
    while True:
        commands = {}
        for side, player in arms.items():
            commands[side], seconds = player.command(obs[side])
            assert seconds < 0.02  # the tournament's compute budget per step
            assert not player.arm.latched
            seen.add(player.policy.tactic)
        result = env.step(commands)
        obs = result.observations
        px = result.puck_world.position[0]
        crossings += int(x is not None and (x < 0.0) != (px < 0.0))
        x = px
        if result.events.match_over:
            break
    report = env.report()
    for side in ("left", "right"):
        assert sum(report["arms"][side]["violations"].values()) == 0
    assert {Tactic.READY, Tactic.SMASH} <= seen
    assert crossings >= 1


def test_when_a_puck_rests_in_its_hitting_area_expect_a_strike_towards_the_opponent():
    frame = BASE_FRAMES[Side.LEFT]
    env = MatchEnv(MatchConfig(steps=200), seed=0)
    obs = env.reset(puck_position=frame.to_world(np.array([1.0, 0.1, 0.0]))[:2])
    arms = _arms(obs, "challenge_baseline", "hold")
    for _ in range(150):
        result = env.step({side: p.command(obs[side])[0] for side, p in arms.items()})
        obs = result.observations
        velocity = frame.vec_to_robot(np.array([*result.puck_world.velocity[:2], 0.0]))
        if velocity[0] > 0.7:
            break
    assert velocity[0] > 0.7  # hit forwards at the speed our arm allows (~1 m/s)
    assert abs(velocity[1]) < 0.3 * velocity[0]  # at the goal centre


def test_when_a_slow_shot_comes_at_its_goal_expect_defend_to_turn_it_away_from_the_goal():
    # From the far half at 1.5 m/s, 30 mm off the goal centre (`baseline_check.py
    # --goalkeeping`'s third direct 1.5 m/s shot). DEFEND meets it a mallet radius to its inner
    # side at x 0.8 m; the challenge's mallet-puck friction turns it sideways and away from the
    # goal (the challenge's agent in its own sim: +0.18 m/s along x after the contact).
    # Frictionless, it kept moving homewards and went in.
    env = MatchEnv(MatchConfig(steps=200), seed=2)
    obs = env.reset(puck_position=np.array([0.465, 0.031]), puck_velocity=np.array([-1.5, 0.045]))
    arms = _arms(obs, "challenge_baseline", "hold")
    defended = turned = False
    for _ in range(200):
        result = env.step({side: p.command(obs[side])[0] for side, p in arms.items()})
        obs = result.observations
        defended |= arms[Side.LEFT].policy.tactic is Tactic.DEFEND
        turned |= bool(result.puck_world.velocity[0] > 0.05)  # away from the left goal
        assert result.events.goal_by is not Side.RIGHT
    assert defended and turned


# The challenge's agent on one shot in its own env (tournament table, shot from the world
# point (0.05, -0.023) at (-1.407, -0.792) m/s towards the left goal, its agent on both arms):
# the mallet point of its commanded joints at these steps, world frame, recorded once with
# the challenge's code. Its joint-space step runs the fast sideways DEFEND plan slower than
# the Cartesian plan (which is at y = -0.221 at step 24).
CHALLENGE_DEFEND_PATH = {
    16: (-0.824, -0.008),
    20: (-0.763, -0.047),
    24: (-0.720, -0.117),
    28: (-0.708, -0.193),
    32: (-0.705, -0.367),
}


def test_when_a_shot_comes_in_expect_the_mallet_commanded_on_the_challenge_agents_path():
    env = MatchEnv(MatchConfig(steps=100), seed=107)
    obs = env.reset(
        puck_position=np.array([0.05, -0.02304876]),
        puck_velocity=np.array([-1.40734795, -0.79215774]),
    )
    arms = _arms(obs, "challenge_baseline", "challenge_baseline")
    left = arms[Side.LEFT].policy
    frame = BASE_FRAMES[Side.LEFT]
    for step in range(max(CHALLENGE_DEFEND_PATH) + 1):
        commands = {side: p.command(obs[side])[0] for side, p in arms.items()}
        if step in CHALLENGE_DEFEND_PATH:
            assert left.tactic is Tactic.DEFEND
            point = frame.to_world(np.array([*left.commanded_mallet, 0.0]))[:2]
            assert np.abs(point - CHALLENGE_DEFEND_PATH[step]).max() < 0.004, step
        obs = env.step(commands).observations

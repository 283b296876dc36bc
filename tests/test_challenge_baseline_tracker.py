"""The challenge baseline's tracker keeps the challenge's own puck constants, which do not match
our simulation: it predicts a free glide too far (its velocity decay ~0.21-0.26 1/s, the
simulation's 0.5 1/s)."""

from __future__ import annotations

import numpy as np
import pytest
from airhockey_description.frames import BASE_FRAMES, Side
from airhockey_policy.challenge_baseline.tracker import PuckTracker, TrackerConfig
from airhockey_sim_bridge.sim.match import MatchConfig, MatchEnv


def test_when_constants_are_the_challenges_expect_its_damping_and_restitution():
    c = TrackerConfig()
    assert c.damping == (0.2125, 0.2562)
    assert c.normal_restitution == 0.79


def test_when_a_puck_glides_freely_expect_the_prediction_ahead_of_the_simulation():
    frame = BASE_FRAMES[Side.LEFT]
    start = frame.to_world(np.array([1.2, 0.05, 0.0]))[:2]
    velocity = frame.vec_to_world(np.array([1.0, 0.0, 0.0]))[:2]  # along the table, no rim
    env = MatchEnv(MatchConfig(steps=100), seed=4)
    obs = env.reset(puck_position=start, puck_velocity=velocity)
    tracker = PuckTracker()
    tracker.reset(obs[Side.LEFT].puck_position, obs[Side.LEFT].puck_yaw)
    for _ in range(10):  # let the filter learn the velocity
        obs = env.step({}).observations
        tracker.step(obs[Side.LEFT].puck_position, obs[Side.LEFT].puck_yaw)
    horizon = 0.5
    predicted = tracker.predict(horizon)
    x_now = obs[Side.LEFT].puck_position[0]
    for _ in range(round(horizon / 0.02)):
        result = env.step({})
    obs = result.observations
    travelled = obs[Side.LEFT].puck_position[0] - x_now
    predicted_travel = predicted.position[0] - x_now
    assert predicted.time == pytest.approx(horizon)
    assert travelled > 0.3  # a free glide, not stopped by a mallet or rim
    # Decay ~0.21 1/s along x instead of 0.5: over 0.5 s the prediction runs ~9 % (3-4 cm) long.
    assert 0.02 < predicted_travel - travelled < 0.05
    assert predicted.velocity[0] > np.hypot(*result.puck_world.velocity[:2])

"""Puck predictor and Kalman tracker of the scripted baseline, on synthetic puck tracks."""

from __future__ import annotations

import math

import numpy as np
import pytest
from airhockey_policy.baseline.predictor import (
    CONTROL_DT,
    PuckModel,
    PuckPredictor,
    PuckState,
    PuckTracker,
)

MODEL = PuckModel()


def _stepwise(state: PuckState, t: float, dt: float = 1e-4) -> PuckState:
    """Brute-force reference: explicit small steps with reflection at the side rims."""
    p, v = state.position.astype(float).copy(), state.velocity.astype(float).copy()
    for _ in range(round(t / dt)):
        v = v * math.exp(-MODEL.damping * dt)
        p = p + v * dt
        if abs(p[1]) > MODEL.half_width:
            p[1] = math.copysign(2 * MODEL.half_width, p[1]) - p[1]
            v = np.array([v[0] * MODEL.restitution_tangent, -v[1] * MODEL.restitution_normal])
    return PuckState(p, v)


def test_when_no_rim_is_reached_expect_exponential_decay_on_a_straight_line():
    state = PuckState(np.array([1.2, 0.0]), np.array([1.0, 0.2]))
    out = PuckPredictor().propagate(state, 1.0)
    gain = (1 - math.exp(-MODEL.damping)) / MODEL.damping
    np.testing.assert_allclose(out.position, [1.2 + gain, 0.2 * gain], atol=1e-12)
    np.testing.assert_allclose(out.velocity, np.array([1.0, 0.2]) * math.exp(-MODEL.damping))


def test_when_puck_bounces_off_side_rim_expect_match_with_stepwise_reference():
    state = PuckState(np.array([2.2, 0.1]), np.array([-1.2, 1.0]))
    analytic = PuckPredictor().propagate(state, 0.8)
    reference = _stepwise(state, 0.8)
    np.testing.assert_allclose(analytic.position, reference.position, atol=2e-3)
    assert analytic.velocity[1] < 0.0  # it came back off the +y rim


def test_when_puck_crosses_line_after_one_bounce_expect_consistent_time_and_place():
    predictor = PuckPredictor()
    state = PuckState(np.array([2.2, 0.1]), np.array([-1.5, 1.0]))
    crossing = predictor.crossing(state, 0.9)
    assert crossing is not None and crossing.bounces == 1
    at_time = predictor.propagate(state, crossing.time)
    np.testing.assert_allclose(at_time.position, crossing.position, atol=1e-9)
    assert crossing.position[0] == pytest.approx(0.9)


def test_when_puck_is_too_slow_to_reach_line_expect_no_crossing():
    state = PuckState(np.array([2.0, 0.0]), np.array([-0.2, 0.0]))  # stops 0.4 m further
    assert PuckPredictor().crossing(state, 0.9) is None


def test_when_puck_enters_goal_expect_it_stops_at_goal_line():
    state = PuckState(np.array([1.0, 0.0]), np.array([-2.0, 0.0]))
    out = PuckPredictor().propagate(state, 1.0)
    assert out.position[0] == pytest.approx(MODEL.x_min)
    np.testing.assert_array_equal(out.velocity, [0.0, 0.0])


def test_when_tracking_noisy_moving_puck_expect_velocity_within_5cm_per_s():
    rng = np.random.default_rng(1)
    tracker = PuckTracker()
    predictor = PuckPredictor()
    state = PuckState(np.array([2.2, -0.2]), np.array([-1.2, 0.3]))
    for _ in range(20):
        est = tracker.update(state.position + rng.normal(0.0, 0.002, 2))
        truth = state
        state = predictor.propagate(state, CONTROL_DT)
    np.testing.assert_allclose(est.position, truth.position, atol=0.003)
    np.testing.assert_allclose(est.velocity, truth.velocity, atol=0.05)


def test_when_resting_puck_is_read_with_2mm_noise_expect_speed_below_2cm_per_s():
    """The learner's observation noise (docs/rules_and_penalties.md#stochasticity) must not make a
    resting puck look like it
    drifts: a 5 cm/s phantom drift moves the predicted contact point ~1 cm and spoils the aim
    (measured: the demonstrator's shots from rest scored 2 of 29 with the old tuning)."""
    rng = np.random.default_rng(3)
    tracker = PuckTracker()
    speeds = []
    for step in range(300):
        est = tracker.update(np.array([1.0, 0.1]) + rng.normal(0.0, 0.002, 2))
        if step >= 50:
            speeds.append(math.hypot(*est.velocity))
    assert max(speeds) < 0.02


def test_when_puck_is_hit_expect_tracker_relearns_velocity_within_5_steps():
    tracker = PuckTracker()
    predictor = PuckPredictor()
    state = PuckState(np.array([1.0, 0.0]), np.zeros(2))
    for _ in range(10):
        tracker.update(state.position)
    state = PuckState(state.position, np.array([1.5, 0.5]))  # the mallet hits it
    for _ in range(5):
        state = predictor.propagate(state, CONTROL_DT)
        est = tracker.update(state.position)
    np.testing.assert_allclose(est.velocity, state.velocity, atol=0.1)


def test_when_reading_is_nan_or_untracked_expect_prediction_only():
    tracker = PuckTracker()
    tracker.update(np.array([1.0, 0.0]))
    tracker.update(np.array([1.02, 0.0]))
    before = tracker.state
    after_nan = tracker.update(np.array([np.nan, 0.0]))
    assert np.all(np.isfinite(after_nan.position))
    assert after_nan.position[0] > before.position[0]  # kept moving on the prediction
    held = tracker.update(np.array([5.0, 5.0]), tracked=False)
    assert abs(held.position[0] - 5.0) > 1.0


def test_when_puck_jumps_to_reset_position_expect_tracker_restarts_at_rest():
    tracker = PuckTracker()
    for x in (2.0, 1.98, 1.96, 1.94):
        tracker.update(np.array([x, 0.0]))
    est = tracker.update(np.array([1.0, 0.3]))
    np.testing.assert_allclose(est.position, [1.0, 0.3])
    np.testing.assert_array_equal(est.velocity, [0.0, 0.0])

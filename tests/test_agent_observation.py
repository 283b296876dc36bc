"""The 40-value observation layout (docs/agent.md#observation), pinned against hand-made numbers."""

from __future__ import annotations

import numpy as np
import pytest
from airhockey_description.limits import Q0
from airhockey_description.types import ArmObservation
from airhockey_policy.agent.observation import (
    OBS_DIM,
    SLICES,
    ObservationBuilder,
    detect_puck_reset,
)

LIMITS = np.array([2.96706, 2.0944, 2.96706, 2.0944, 2.96706, 2.0944, 3.05433])


class FixedFk:
    """Forward kinematics stand-in: the mallet sits where the test says."""

    def __init__(self, xy: tuple[float, float]) -> None:
        self.point = np.array([xy[0], xy[1], 0.1645])

    def fk(self, q: np.ndarray) -> np.ndarray:
        return self.point.copy()


def make_obs(puck=(1.0, 0.2), yaw=0.5, opp=(2.0, -0.1), t=0.0, step=0, q=None, v=(0.0, 0.0)):
    return ArmObservation(
        puck_position=np.array(puck, dtype=float),
        puck_yaw=yaw,
        puck_velocity=np.array([v[0], v[1], 0.0]),
        puck_tracked=True,
        joint_positions=np.array(q if q is not None else [0.5, -1.0, 0, 1.0, 0, 0, 1.5]),
        joint_velocities=np.zeros(7),
        opponent_mallet=np.array([opp[0], opp[1], 0.1645]),
        time=t,
        step=step,
    )


def test_when_episode_starts_expect_hand_computed_layout_with_stacks_filled_by_first_frame():
    builder = ObservationBuilder(FixedFk((0.8, 0.1)))
    obs = make_obs()
    builder.reset(obs)
    out = builder.build(obs)

    assert out.shape == (OBS_DIM,) and out.dtype == np.float32
    # x normalised over [0.56765, 2.45235]: (x - 1.51) / 0.94235; y over +-0.48735.
    puck = [(1.0 - 1.51) / 0.94235, 0.2 / 0.48735]  # -0.541200, 0.410382
    own = [(0.8 - 1.51) / 0.94235, 0.1 / 0.48735]  # -0.753436, 0.205191
    opp = [(2.0 - 1.51) / 0.94235, -0.1 / 0.48735]  # 0.519977, -0.205191
    q = np.array([0.5, -1.0, 0, 1.0, 0, 0, 1.5])
    expected = np.concatenate(
        [
            [0.0],  # t = 0 at the episode start: -1 * 0 / 15
            q / LIMITS,
            np.tile(puck, 10),
            np.tile([np.sin(0.5), np.cos(0.5)], 2),
            np.tile(own, 2),
            np.tile(opp, 2),
        ]
    )
    np.testing.assert_allclose(out, expected, atol=1e-6)
    np.testing.assert_allclose(out[8:10], [-0.541200, 0.410382], atol=1e-6)
    assert [SLICES[k].stop - SLICES[k].start for k in SLICES] == [1, 7, 20, 4, 4, 4]


def test_when_puck_moves_expect_stacks_ordered_oldest_first():
    builder = ObservationBuilder(FixedFk((0.8, 0.0)))
    first = make_obs(puck=(1.0, 0.0))
    builder.reset(first)
    builder.build(first)
    out = builder.build(make_obs(puck=(1.1, 0.1), yaw=1.0, opp=(2.1, 0.0), t=0.02, step=1))

    puck = out[SLICES["puck_xy"]].reshape(10, 2)
    np.testing.assert_allclose(puck[:9], np.tile([(1.0 - 1.51) / 0.94235, 0.0], (9, 1)), atol=1e-6)
    np.testing.assert_allclose(puck[9], [(1.1 - 1.51) / 0.94235, 0.1 / 0.48735], atol=1e-6)
    yaw = out[SLICES["puck_yaw"]].reshape(2, 2)
    np.testing.assert_allclose(yaw[1], [np.sin(1.0), np.cos(1.0)], atol=1e-6)
    np.testing.assert_allclose(yaw[0], [np.sin(0.5), np.cos(0.5)], atol=1e-6)
    opp = out[SLICES["opponent_mallet_xy"]].reshape(2, 2)
    np.testing.assert_allclose(opp[1, 0], (2.1 - 1.51) / 0.94235, atol=1e-6)


def test_when_puck_stays_on_own_half_expect_negative_fault_timer_growing_to_minus_one():
    builder = ObservationBuilder(FixedFk((0.8, 0.0)))
    first = make_obs(puck=(1.0, 0.0))
    builder.reset(first)
    builder.build(first)
    out = None
    for k in range(1, 376):  # 7.5 s at 50 Hz
        out = builder.build(make_obs(puck=(1.0, 0.0), t=0.02 * k, step=k))
    assert out[0] == pytest.approx(-7.5 / 15, abs=1e-5)
    for k in range(376, 1000):  # 20 s: clipped
        out = builder.build(make_obs(puck=(1.0, 0.0), t=0.02 * k, step=k))
    assert out[0] == pytest.approx(-1.0)


def test_when_puck_crosses_centre_expect_timer_restarts_with_positive_sign():
    builder = ObservationBuilder(FixedFk((0.8, 0.0)))
    first = make_obs(puck=(1.4, 0.0))
    builder.reset(first)
    builder.build(first)
    for k in range(1, 51):
        builder.build(make_obs(puck=(1.4, 0.0), t=0.02 * k, step=k))
    out = builder.build(make_obs(puck=(1.6, 0.0), t=1.02, step=51))
    assert out[0] == pytest.approx(0.0)
    for k in range(52, 52 + 150):
        out = builder.build(make_obs(puck=(1.6, 0.0), t=0.02 * k, step=k))
    assert out[0] == pytest.approx(3.0 / 15, abs=1e-5)


def test_when_reading_is_nan_expect_last_finite_value_held_and_output_finite():
    builder = ObservationBuilder(FixedFk((0.8, 0.0)))
    first = make_obs(puck=(1.0, 0.2))
    builder.reset(first)
    builder.build(first)
    out = builder.build(make_obs(puck=(np.nan, 0.2), yaw=np.nan, opp=(np.inf, 0.0), t=0.02))
    assert np.all(np.isfinite(out))
    np.testing.assert_allclose(out[26:28], [(1.0 - 1.51) / 0.94235, 0.2 / 0.48735], atol=1e-6)
    assert np.all(np.abs(out) <= 1.0)


def test_when_joint_array_is_short_expect_clear_error():
    builder = ObservationBuilder(FixedFk((0.8, 0.0)))
    with pytest.raises(ValueError, match="joint_positions"):
        builder.reset(make_obs(q=[0.0, 0.0]))


def test_when_new_puck_is_placed_at_rest_expect_reset_detected():
    before = make_obs(puck=(0.6, 0.05), v=(-2.0, 0.0))  # in the own goal
    after = make_obs(puck=(1.0, -0.2), v=(0.0, 0.0))  # 0.51 m from the centre, at rest
    assert detect_puck_reset(before, after)


def test_when_puck_moves_normally_or_tracking_resumes_expect_no_reset():
    assert not detect_puck_reset(make_obs(puck=(1.0, 0.0)), make_obs(puck=(1.03, 0.0)))
    held = make_obs(puck=(1.0, 0.0), v=(2.0, 0.0))  # reading held during a loss of tracking
    resumed = make_obs(puck=(1.3, 0.0), v=(2.0, 0.0))  # true position, fast: not a new puck
    assert not detect_puck_reset(held, resumed)
    assert not detect_puck_reset(None, resumed)


def test_when_arm_is_at_q0_expect_own_mallet_from_real_forward_kinematics():
    from airhockey_description.kinematics import ArmKinematics

    q0 = Q0.tolist()
    builder = ObservationBuilder(ArmKinematics())
    obs = make_obs(q=q0)
    builder.reset(obs)
    out = builder.build(obs)
    np.testing.assert_allclose(out[32:34], [(0.650 - 1.51) / 0.94235, 0.0], atol=2e-3)


def test_when_reset_keeps_fault_timer_expect_timer_to_continue():
    builder = ObservationBuilder(FixedFk((0.8, 0.0)))
    first = make_obs(puck=(1.0, 0.0))
    builder.reset(first)
    builder.build(first)
    for k in range(1, 151):  # 3 s on the own half
        builder.build(make_obs(puck=(1.0, 0.0), t=0.02 * k, step=k))
    later = make_obs(puck=(1.0, 0.0), t=3.02, step=151)
    builder.reset(later, keep_fault_timer=True)
    assert builder.build(later)[0] == pytest.approx(-3.02 / 15, abs=1e-5)
    builder.reset(later)
    assert builder.build(later)[0] == pytest.approx(0.0)

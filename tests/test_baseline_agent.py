"""BaselinePolicy under bad input: it always answers with a finite target inside its workspace."""

from __future__ import annotations

import numpy as np
import pytest
from airhockey_description.limits import N_JOINTS, Q0
from airhockey_description.types import ArmObservation
from airhockey_description.workspaces import WORKSPACES
from airhockey_policy.baseline.agent import BaselinePolicy

BOX = WORKSPACES[BaselinePolicy.strategy]


def _obs(step: int, puck=(1.05, -0.1), opponent=(2.37, 0.0, 0.1645), tracked=True):
    return ArmObservation(
        puck_position=np.asarray(puck, dtype=float),
        puck_yaw=0.0,
        puck_velocity=np.zeros(3),
        puck_tracked=tracked,
        joint_positions=Q0.copy(),
        joint_velocities=np.zeros(N_JOINTS),
        opponent_mallet=np.asarray(opponent, dtype=float),
        time=0.02 * step,
        step=step,
    )


def _assert_safe(position):
    assert position.shape == (2,) and np.all(np.isfinite(position))
    assert BOX.x_min <= position[0] <= BOX.x_max and abs(position[1]) <= BOX.y_max


@pytest.fixture(scope="module")
def policy() -> BaselinePolicy:
    return BaselinePolicy()


@pytest.mark.parametrize(
    "bad",
    [
        {"puck": (np.nan, 0.0)},
        {"puck": (np.inf, -np.inf)},
        {"puck": (5.0, 5.0), "tracked": False},
        {"opponent": (np.nan, np.nan, np.nan)},
        {"opponent": ()},
    ],
)
def test_when_readings_are_unusable_expect_finite_target_in_workspace(policy, bad):
    policy.reset(_obs(0))
    for k in range(1, 40):
        _assert_safe(policy.act(_obs(k, **bad) if k % 3 == 0 else _obs(k)).position)


def test_when_act_comes_before_any_reset_expect_safe_target():
    fresh = BaselinePolicy()
    for k in range(10):
        _assert_safe(fresh.act(_obs(k)).position)


def test_when_puck_is_never_seen_expect_target_stays_at_the_mallet(policy):
    policy.reset(_obs(0))
    first = policy.act(_obs(1, puck=(np.nan, np.nan))).position
    for k in range(2, 20):
        np.testing.assert_allclose(policy.act(_obs(k, puck=(np.nan, np.nan))).position, first)
    np.testing.assert_allclose(first, [0.65, 0.0], atol=3e-3)

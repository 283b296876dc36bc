"""The paper's IK step (airhockey_ik.ik) and the per-strategy workspaces it works to
(airhockey_description.workspaces, docs/agent.md)."""

from __future__ import annotations

import numpy as np
import pytest
from airhockey_description.kinematics import ArmKinematics, pinv_apply
from airhockey_description.limits import IIWA14, Q0
from airhockey_description.types import Strategy
from airhockey_description.workspaces import MALLET_Z, VELOCITY_SCALE, WORKSPACES, denormalise
from airhockey_ik.ik import ik_step, ik_velocity, singular_value_weights


@pytest.fixture(scope="module")
def kin() -> ArmKinematics:
    return ArmKinematics()


def test_when_reading_workspaces_expect_spec_boxes_and_speed_fractions() -> None:
    boxes = {s: (w.x_min, w.x_max, w.y_max) for s, w in WORKSPACES.items()}
    assert boxes[Strategy.BALANCED] == (0.59915, 1.36, 0.46585)
    assert boxes[Strategy.AGGRESSIVE] == (0.58415, 1.36, 0.47085)
    assert boxes[Strategy.DEFENSIVE] == (0.59665, 1.365, 0.46585)
    three = (Strategy.BALANCED, Strategy.AGGRESSIVE, Strategy.DEFENSIVE)
    assert [VELOCITY_SCALE[s] for s in three] == [0.5, 1.0, 0.45]
    assert pytest.approx(0.1645) == MALLET_Z


@pytest.mark.parametrize("strategy", [Strategy.BALANCED, Strategy.AGGRESSIVE, Strategy.DEFENSIVE])
def test_when_denormalising_corners_and_centre_expect_box_corners_and_middle(strategy) -> None:
    w = WORKSPACES[strategy]
    np.testing.assert_allclose(denormalise(np.array([-1.0, -1.0]), strategy), [w.x_min, -w.y_max])
    np.testing.assert_allclose(denormalise(np.array([1.0, 1.0]), strategy), [w.x_max, w.y_max])
    np.testing.assert_allclose(denormalise(np.zeros(2), strategy), [(w.x_min + w.x_max) / 2, 0])
    np.testing.assert_allclose(denormalise(np.array([7.0, -3.0]), strategy), [w.x_max, -w.y_max])


@pytest.mark.parametrize("bad", [np.array([np.nan, 0.0]), np.array([0.0, np.inf]), np.zeros(3)])
def test_when_denormalising_bad_action_expect_value_error(bad) -> None:
    with pytest.raises(ValueError, match="2 finite values"):
        denormalise(bad, Strategy.BALANCED)


def test_when_jacobian_is_regular_expect_fast_pinv_equals_numpy_pinv(kin) -> None:
    rng = np.random.default_rng(2)
    for _ in range(50):
        jac = kin.jacobian(rng.uniform(-IIWA14.position_constraint, IIWA14.position_constraint))
        v = rng.normal(size=3)
        np.testing.assert_allclose(pinv_apply(jac, v), np.linalg.pinv(jac) @ v, atol=1e-9)


def test_when_jacobian_is_rank_deficient_expect_finite_least_squares_answer() -> None:
    jac = np.zeros((3, 7))
    jac[0, 0] = 1.0
    out = pinv_apply(jac, np.array([0.5, 1.0, 1.0]))
    np.testing.assert_allclose(out, [0.5, 0, 0, 0, 0, 0, 0], atol=1e-12)


def test_when_target_is_near_expect_step_applies_weights_to_the_displacement(kin) -> None:
    target = kin.fk(Q0) + np.array([0.004, -0.002, 0.001])
    cmd = ik_step(kin, Q0, target)
    np.testing.assert_allclose(cmd.position, Q0 + 0.02 * cmd.velocity)
    moved = kin.fk(cmd.position) - kin.fk(Q0)
    np.testing.assert_allclose(moved, [0.001, -0.0005, 0.0005], atol=2e-5)


def test_when_target_is_far_expect_one_common_factor_at_the_strategy_velocity_limit(kin) -> None:
    far = np.array([1.3, 0.4, MALLET_Z])
    free = ik_velocity(kin, Q0, far, velocity_scale=1e9)  # effectively unscaled
    for scale in (0.45, 0.5, 1.0):
        qd = ik_velocity(kin, Q0, far, velocity_scale=scale)
        assert np.max(np.abs(qd) / (scale * IIWA14.velocity)) == pytest.approx(1.0)
        np.testing.assert_allclose(qd / np.linalg.norm(qd), free / np.linalg.norm(free), atol=1e-12)


def test_when_target_is_2d_expect_z_held_at_mallet_height(kin) -> None:
    a = ik_step(kin, Q0, np.array([0.9, 0.1]))
    b = ik_step(kin, Q0, np.array([0.9, 0.1, MALLET_Z]))
    np.testing.assert_array_equal(a.position, b.position)


def test_when_repeating_steps_with_perfect_tracking_expect_convergence_to_target(kin) -> None:
    q = Q0.copy()
    target = np.array([1.1, -0.3, MALLET_Z])
    for _ in range(80):
        q = ik_step(kin, q, target, velocity_scale=0.5).position
    np.testing.assert_allclose(kin.fk(q), target, atol=1e-4)


def test_when_singular_values_are_equal_expect_paper_weights() -> None:
    np.testing.assert_allclose(singular_value_weights(np.eye(3, 7)), [0.25, 0.25, 0.5])


def test_when_using_singular_value_weights_expect_convergence_too(kin) -> None:
    q = Q0.copy()
    target = np.array([0.8, 0.2, MALLET_Z])
    for _ in range(80):
        q = ik_step(kin, q, target, velocity_scale=0.5, weights=None).position
    np.testing.assert_allclose(kin.fk(q), target, atol=1e-4)

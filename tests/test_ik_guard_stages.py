"""The guard's stages 3-7 alone (airhockey_ik.guard): one test per rule, plain values in and out."""

from __future__ import annotations

import numpy as np
import pytest
from airhockey_description.kinematics import ArmKinematics
from airhockey_description.limits import CARTESIAN, IIWA14, Q0
from airhockey_description.types import ArmCommand
from airhockey_description.workspaces import MALLET_Z
from airhockey_ik.guard import (
    POSITION_BOUND,
    VELOCITY_BOUND,
    GuardConfig,
    SafetyStatus,
    acceleration_limit,
    check_command,
    first_safe_command,
    saturate,
    soft_velocity_bounds,
    speed_ratio,
    step_limit,
    straighten,
)

DT = 0.02
GAIN = 20.0
P = POSITION_BOUND.tolist()
V = VELOCITY_BOUND.tolist()


@pytest.fixture(scope="module")
def kin() -> ArmKinematics:
    return ArmKinematics()


def _newton(kin: ArmKinematics, point: list[float]) -> np.ndarray:
    """A configuration near Q0 with the mallet at point (robot frame)."""
    q = Q0.copy()
    for _ in range(50):
        q = q + np.linalg.pinv(kin.jacobian(q)) @ (np.array(point) - kin.fk(q))
    return q


def test_when_a_joint_asks_twice_its_speed_bound_expect_speed_ratio_two() -> None:
    inv_vmax = [1.0 / v for v in V]
    qd = [0.1 * v for v in V]
    qd[4] = -2.0 * V[4]
    assert speed_ratio(qd, inv_vmax) == pytest.approx(2.0)
    scaled = np.array(qd) / speed_ratio(qd, inv_vmax)
    assert np.max(np.abs(scaled) / VELOCITY_BOUND) == pytest.approx(1.0)  # direction kept


def test_when_ik_velocity_is_not_finite_expect_nan_ratio_so_nothing_is_scaled() -> None:
    ratio = speed_ratio([np.nan] + [0.0] * 6, [1.0] * 7)
    assert not ratio > 1.0


def test_when_joint_is_at_its_position_bound_expect_only_inward_velocity_allowed() -> None:
    q = [0.0] * 7
    q[2] = P[2] + 0.05  # beyond: clipped onto the bound first
    q_ref, lo, hi = soft_velocity_bounds(q, GAIN)
    assert q_ref[2] == P[2]
    assert hi[2] == 0.0 and lo[2] == -V[2]
    assert lo[0] == -V[0] and hi[0] == V[0]  # far from its bounds: the velocity bound


@pytest.mark.parametrize("seed", range(5))
def test_when_stepping_at_the_soft_bounds_expect_position_stays_inside(seed) -> None:
    rng = np.random.default_rng(seed)
    q = rng.uniform(-1.0, 1.0, 7) * POSITION_BOUND
    for _ in range(200):
        q_ref, lo, hi = soft_velocity_bounds(q.tolist(), GAIN)
        qd = np.where(rng.random(7) < 0.5, lo, hi)  # always pushing to one bound
        q = np.array(q_ref) + DT * qd
        assert np.all(np.abs(q) <= POSITION_BOUND)


def test_when_one_joint_is_held_at_its_bound_expect_the_others_still_make_the_move(kin) -> None:
    jac = kin.jacobian(Q0)
    xdot = np.array([0.3, 0.2, 0.0])
    qd = np.linalg.pinv(jac) @ xdot
    lo, hi = -VELOCITY_BOUND.copy(), VELOCITY_BOUND.copy()
    lo[1] = hi[1] = 0.0  # joint 2 may not move
    out = saturate(jac, xdot, qd, lo, hi)
    assert out[1] == 0.0
    np.testing.assert_allclose(jac @ out, xdot, atol=1e-9)  # the task is still met


def test_when_step_end_is_inside_the_target_box_expect_velocity_unchanged(kin) -> None:
    box = GuardConfig().target_box
    jac = kin.jacobian(Q0)
    qd = np.linalg.pinv(jac) @ np.array([0.2, 0.0, 0.0])
    lo, hi = (-VELOCITY_BOUND).tolist(), V
    assert straighten(kin, box, DT, Q0.copy(), jac, qd, lo, hi) is qd


def test_when_step_end_would_leave_the_target_box_expect_it_pulled_back_inside(kin) -> None:
    box = GuardConfig().target_box
    y_border = box.y_max - 1e-4
    q = _newton(kin, [0.9, y_border, MALLET_Z])
    jac = kin.jacobian(q)
    qd = np.linalg.pinv(jac) @ np.array([0.0, 1.0, 0.0])  # straight out through the side
    lo, hi = (-VELOCITY_BOUND).tolist(), V
    before = kin.fk(q + DT * qd)
    out = straighten(kin, box, DT, q, jac, qd, lo, hi)
    after = kin.fk(q + DT * out)
    assert before[1] > box.y_max + 0.01
    assert abs(after[1]) <= box.y_max + 1e-4  # one Newton step: back to the border
    assert abs(after[2] - MALLET_Z) < 1e-3


def test_when_arm_lags_behind_the_last_command_expect_step_kept_around_the_command() -> None:
    previous = [0.5] * 7
    q_ref = [0.0] * 7  # the measured arm lags 0.5 rad behind
    lo, hi = (-VELOCITY_BOUND).tolist(), V
    qd = step_limit([0.0] * 7, q_ref, previous, DT, lo, hi)
    step_end = np.array(q_ref) + DT * np.array(qd)
    # as close to the last command as the velocity bound allows
    np.testing.assert_allclose(step_end, np.minimum(0.5, DT * VELOCITY_BOUND), atol=1e-12)


def test_when_step_limit_conflicts_with_position_safety_expect_safety_bound_wins() -> None:
    lo, hi = [-1.0] * 7, [0.0] * 7  # at a position bound: no outward motion
    qd = step_limit([0.0] * 7, [0.0] * 7, [0.5] * 7, DT, lo, hi)
    assert qd == [0.0] * 7


def test_when_velocity_change_is_within_acceleration_expect_unchanged() -> None:
    dv = (IIWA14.acceleration * DT).tolist()
    qd = [0.5 * d for d in dv]
    out, limited = acceleration_limit(qd, [0.0] * 7, dv, (-VELOCITY_BOUND).tolist(), V)
    assert out is qd and not limited


@pytest.mark.parametrize("seed", range(3))
def test_when_velocity_jumps_expect_one_common_factor_to_the_acceleration_limit(seed) -> None:
    rng = np.random.default_rng(seed)
    dv = IIWA14.acceleration * DT
    previous = rng.uniform(-0.3, 0.3, 7)
    wanted = rng.uniform(-1.0, 1.0, 7) * VELOCITY_BOUND
    lo, hi = (-VELOCITY_BOUND).tolist(), V
    out, limited = acceleration_limit(wanted.tolist(), previous.tolist(), dv.tolist(), lo, hi)
    change = np.array(out) - previous
    assert limited
    assert np.max(np.abs(change) / dv) == pytest.approx(1.0)
    factor = change / (wanted - previous)
    np.testing.assert_allclose(factor, factor[0])  # same direction of change for all joints


def test_when_command_passes_the_hard_check_expect_it_sent_as_is(kin) -> None:
    qd = np.full(7, 0.1)
    command, violation, what = first_safe_command(kin, Q0.copy(), qd, None, DT)
    assert violation is None and what == ""
    np.testing.assert_array_equal(command.position, Q0 + DT * qd)


def test_when_only_a_milder_step_stays_in_the_box_expect_the_milder_step(kin) -> None:
    # 1 mm under the top of the height band, a velocity whose full step lifts the mallet
    # 1.5 mm (out of the band); half of it stays inside.
    q = _newton(kin, [0.9, 0.0, CARTESIAN.ee_z_max - 0.001])
    qd = np.linalg.pinv(kin.jacobian(q)) @ np.array([0.0, 0.0, 0.0015 / DT])
    assert check_command(kin, ArmCommand(q + DT * qd, qd)).status == SafetyStatus.END_EFFECTOR_BOX
    command, violation, what = first_safe_command(kin, q, qd, None, DT)
    assert violation is None and what == "step halved"
    np.testing.assert_allclose(command.velocity, 0.5 * qd)


def test_when_joint_velocity_breaks_its_bound_expect_refused_without_milder_variants(kin) -> None:
    qd = np.zeros(7)
    qd[0] = 1.01 * VELOCITY_BOUND[0]
    _, violation, what = first_safe_command(kin, Q0.copy(), qd, None, DT)
    assert violation.status == SafetyStatus.JOINT_VELOCITY and what == ""

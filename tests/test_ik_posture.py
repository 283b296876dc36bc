"""The posture IK mode (airhockey_ik.ik.posture_velocity) and the one switch that selects it."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from airhockey_description.kinematics import ArmKinematics
from airhockey_description.limits import IIWA14, Q0
from airhockey_description.types import Strategy
from airhockey_description.workspaces import MALLET_Z
from airhockey_ik.guard import POSITION_BOUND, CommandGuard, GuardConfig
from airhockey_ik.ik import ELBOW_TABLE, IK_MODES, PostureConfig, ik_velocity, posture_velocity

VMAX = IIWA14.velocity_constraint.tolist()
NO_PULL = PostureConfig(gain=0.0, limit_gain=0.0)
ELBOW = 3  # joint 4's index


@pytest.fixture(scope="module")
def kin() -> ArmKinematics:
    return ArmKinematics()


def _arm_postures(kin: ArmKinematics, count: int, seed: int) -> list[np.ndarray]:
    """Seeded postures with the mallet near the table, spread over the self-motion."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < count:
        q = Q0 + rng.normal(0.0, 0.4, 7)
        if np.all(np.abs(q) < POSITION_BOUND):
            out.append(q)
    return out


def test_when_the_posture_term_is_added_expect_the_task_velocity_unchanged(kin) -> None:
    moved = 0
    for q in _arm_postures(kin, 40, seed=3):
        ee = kin.fk(q)
        target = ee + np.array([0.05, -0.03, 0.0])
        _, jac, qd, xdot = posture_velocity(kin, q, target, VMAX)
        _, _, qd_bare, xdot_bare = posture_velocity(kin, q, target, VMAX, posture=NO_PULL)
        np.testing.assert_allclose(jac @ qd, xdot, atol=1e-9)
        np.testing.assert_allclose(jac @ qd, jac @ qd_bare, atol=1e-9)
        np.testing.assert_array_equal(xdot, xdot_bare)
        assert np.all(np.abs(qd) <= np.asarray(VMAX) + 1e-12)
        moved += np.linalg.norm(qd - qd_bare) > 1e-3
    assert moved >= 30  # the posture term is really there


def test_when_the_mallet_is_off_height_expect_the_whole_error_corrected_in_posture_mode(
    kin,
) -> None:
    q = Q0.copy()
    ee = kin.fk(q)
    target = np.array([ee[0] + 0.4, ee[1], MALLET_Z])  # a fast move, 3 mm too high
    high = q.copy()
    for _ in range(30):  # lift the mallet 3 mm along the pseudo-inverse
        e, jac = kin.ee_jacobian(high)
        high = high + np.linalg.pinv(jac) @ np.array([0.0, 0.0, MALLET_Z + 0.003 - e[2]])
    _, _, _, xdot = posture_velocity(kin, high, target, VMAX)
    np.testing.assert_allclose(xdot[2] * 0.02, -0.003, atol=1e-6)
    paper = ik_velocity(kin, high, target)
    assert abs((kin.jacobian(high) @ paper)[2] * 0.02) < 0.0015  # the paper: half, scaled down


def test_when_arm_plays_long_expect_joint4_off_its_bound_in_posture_mode_where_paper_drifts(
    kin,
) -> None:
    worst = {}
    for mode in IK_MODES:
        guard = CommandGuard(kin, GuardConfig(strategy=Strategy.AGGRESSIVE, ik_mode=mode))
        q, qd = Q0.copy(), np.zeros(7)
        guard.reset(q)
        rng = np.random.default_rng(0)
        late = 0.0
        for i in range(16_000):
            if i % 25 == 0:
                target = np.array([rng.uniform(0.6, 1.35), rng.uniform(-0.47, 0.47)])
            result = guard.step(target, q, qd)
            assert not result.latched
            q, qd = result.command.position, result.command.velocity
            if i >= 1000:
                late = max(late, abs(q[ELBOW]) / POSITION_BOUND[ELBOW])
        worst[mode] = late
    assert worst["paper"] > 0.99
    assert worst["posture"] < 0.8


def test_when_the_mallet_moves_forward_expect_posture_mode_faster_within_the_limits(
    kin,
) -> None:
    peaks = {}
    for mode in IK_MODES:
        guard = CommandGuard(kin, GuardConfig(strategy=Strategy.AGGRESSIVE, ik_mode=mode))
        q, qd = Q0.copy(), np.zeros(7)
        guard.reset(q)
        peak = 0.0
        for i in range(200):
            target = np.array([0.7, 0.0]) if i < 140 else np.array([1.36, 0.0])
            result = guard.step(target, q, qd)
            assert not result.latched
            before = kin.fk(q)
            q, qd = result.command.position, result.command.velocity
            assert np.all(np.abs(qd) <= IIWA14.velocity_constraint)
            peak = max(peak, float(np.hypot(*(kin.fk(q) - before)[:2])) / 0.02)
        peaks[mode] = peak
    assert peaks["paper"] < 1.1
    assert peaks["posture"] > 1.5


def test_when_the_elbow_table_is_read_expect_linear_between_rows_and_flat_beyond() -> None:
    posture = PostureConfig()
    (r0, a0), (r1, a1) = ELBOW_TABLE[:2]
    assert posture.elbow_angle(r0 - 1.0) == a0
    assert posture.elbow_angle(ELBOW_TABLE[-1][0] + 1.0) == ELBOW_TABLE[-1][1]
    assert posture.elbow_angle(0.5 * (r0 + r1)) == pytest.approx(0.5 * (a0 + a1))


@pytest.mark.parametrize(
    "bad",
    [
        {"gain": -1.0},
        {"joint_weights": (1.0,) * 6},
        {"elbow_table": ((1.0, 0.0), (0.5, 0.0))},
        {"limit_fraction": 0.96},
    ],
)
def test_when_posture_config_is_bad_expect_value_error(bad) -> None:
    with pytest.raises(ValueError):
        PostureConfig(**bad)


@pytest.mark.parametrize("mode", ["", "Paper", "null_space"])
def test_when_ik_mode_is_unknown_expect_value_error_naming_the_modes(mode) -> None:
    with pytest.raises(ValueError, match="ik_mode must be one of paper, posture"):
        GuardConfig(ik_mode=mode)


def test_when_paper_mode_is_chosen_expect_the_default_guard_bit_for_bit(kin) -> None:
    runs = []
    for config in (GuardConfig(), GuardConfig(ik_mode="paper")):
        guard = CommandGuard(kin, config)
        q, qd = Q0.copy(), np.zeros(7)
        guard.reset(q)
        for i in range(100):
            result = guard.step(np.array([0.7 + 0.005 * i, 0.1]), q, qd)
            q, qd = result.command.position, result.command.velocity
        runs.append(q)
    np.testing.assert_array_equal(*runs)
    assert dataclasses.replace(GuardConfig(), ik_mode="posture").ik_mode == "posture"

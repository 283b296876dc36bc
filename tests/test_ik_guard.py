"""The command guard (airhockey_ik.guard): one test per rule, in the order it applies them."""

from __future__ import annotations

import numpy as np
import pytest
from airhockey_description.kinematics import ArmKinematics, pinv_apply
from airhockey_description.limits import CARTESIAN, IIWA14, Q0
from airhockey_description.types import ArmCommand, Strategy
from airhockey_description.workspaces import MALLET_Z, WORKSPACES
from airhockey_ik.guard import (
    POSITION_BOUND,
    VELOCITY_BOUND,
    CommandGuard,
    GuardConfig,
    SafetyStatus,
    check_command,
)
from airhockey_ik.ik import ik_step, ik_velocity

DT = 0.02
STRATEGIES = [Strategy.BALANCED, Strategy.AGGRESSIVE, Strategy.DEFENSIVE]


@pytest.fixture(scope="module")
def kin() -> ArmKinematics:
    return ArmKinematics()


def _track(guard: CommandGuard, target, q: np.ndarray, cycles: int):
    """Run the guard with a perfect tracker (measured = commanded); returns the results."""
    results = []
    qd = np.zeros(7)
    for _ in range(cycles):
        r = guard.step(np.asarray(target, dtype=float), q, qd)
        q, qd = r.command.position, r.command.velocity
        results.append(r)
    return results


def _moving_guard(kin, strategy=Strategy.BALANCED) -> tuple[CommandGuard, ArmCommand]:
    guard = CommandGuard(kin, GuardConfig(strategy=strategy))
    guard.reset(Q0)
    results = _track(guard, [1.3, 0.4], Q0, 6)
    assert np.max(np.abs(results[-1].command.velocity)) > 0.3  # it is really moving
    return guard, results[-1].command


# 1. Non-finite / malformed input ---------------------------------------------------------------


@pytest.mark.parametrize("bad", [[np.nan, 0.0], [0.9, np.inf], [-np.inf, 0.1], [np.nan] * 3])
def test_when_target_is_nan_or_inf_expect_decelerated_hold(kin, bad) -> None:
    guard, last = _moving_guard(kin)
    q, qd = last.position, last.velocity
    dv = IIWA14.acceleration * DT
    for _ in range(40):
        r = guard.step(np.array(bad), q, qd)
        assert r.status == SafetyStatus.NONFINITE_INPUT and not r.latched
        assert np.all(np.isfinite(r.command.position))
        assert np.all(np.abs(r.command.velocity - qd) <= dv + 1e-12)  # braking, not a jolt
        q, qd = r.command.position, r.command.velocity
    assert np.max(np.abs(qd)) < 1e-3  # came to rest: a hold
    assert kin.fk(q)[2] == pytest.approx(MALLET_Z, abs=1e-3)
    still = guard.step(np.array(bad), q, qd).command.position
    np.testing.assert_allclose(still, q, atol=1e-4)


def test_when_measured_state_is_nan_expect_hold_with_nonfinite_status(kin) -> None:
    guard = CommandGuard(kin)
    guard.reset(Q0)
    q = Q0.copy()
    q[3] = np.nan
    r = guard.step(np.array([0.9, 0.0]), q, np.zeros(7))
    assert r.status == SafetyStatus.NONFINITE_INPUT
    np.testing.assert_allclose(r.command.position, Q0, atol=1e-4)
    assert np.max(np.abs(r.command.velocity)) < 0.01


@pytest.mark.parametrize(
    ("target", "q", "qd"),
    [
        (np.zeros(4), Q0, np.zeros(7)),
        (np.zeros(2), Q0[:6], np.zeros(7)),
        (np.zeros(2), Q0, np.zeros(9)),
        ("far away", Q0, np.zeros(7)),
        (np.zeros(2), [[0.0, 1.0], [2.0]], np.zeros(7)),
    ],
)
def test_when_input_is_malformed_expect_hold_with_malformed_status(kin, target, q, qd) -> None:
    guard = CommandGuard(kin)
    guard.reset(Q0)
    r = guard.step(target, q, qd)
    assert r.status == SafetyStatus.MALFORMED_COMMAND and not r.latched
    assert "expected shape" in r.message
    np.testing.assert_allclose(r.command.position, Q0, atol=1e-4)


def test_when_reset_with_invalid_position_expect_clear_value_error(kin) -> None:
    with pytest.raises(ValueError, match="7 finite joint positions"):
        CommandGuard(kin).reset(np.full(7, np.nan))


def test_when_first_step_without_reset_expect_start_from_measured_hold(kin) -> None:
    guard = CommandGuard(kin)
    r = guard.step(kin.fk(Q0)[:2], Q0, np.zeros(7))
    assert r.status == SafetyStatus.OK
    np.testing.assert_allclose(r.command.position, Q0, atol=1e-4)


# 2. Workspace clamp --------------------------------------------------------------------------


@pytest.mark.parametrize("strategy", STRATEGIES)
@pytest.mark.parametrize("target", [[1e9, 0.0], [0.0, -1e9], [-5.0, 5.0], [3.0, 0.2]])
def test_when_target_is_outside_workspace_expect_mallet_ends_on_border(kin, strategy, target):
    guard = CommandGuard(kin, GuardConfig(strategy=strategy))
    guard.reset(Q0)
    results = _track(guard, target, Q0, 150)
    assert all(r.status == SafetyStatus.OK for r in results)
    border = WORKSPACES[strategy].clamp(np.array(target))
    ee = kin.fk(results[-1].command.position)
    np.testing.assert_allclose(ee[:2], guard.config.target_box.clamp(border), atol=1e-3)
    np.testing.assert_allclose(ee[:2], border, atol=guard.config.box_margin + 1e-3)
    assert ee[2] == pytest.approx(MALLET_Z, abs=1e-3)


def test_when_target_is_outside_workspace_expect_ok_status_saying_it_was_clamped(kin):
    guard = CommandGuard(kin, GuardConfig(strategy=Strategy.BALANCED))
    guard.reset(Q0)
    r = guard.step(np.array([1e9, 0.0]), Q0, np.zeros(7))
    assert r.status == SafetyStatus.OK
    assert "outside the workspace: clamped to (1.360, 0.000)" in r.message


def test_when_target_is_on_the_workspace_edge_expect_no_clamp_message(kin):
    """A de-normalised action reaches the workspace's edges: the margin strip is not news."""
    w = WORKSPACES[Strategy.AGGRESSIVE]
    guard = CommandGuard(kin, GuardConfig(strategy=Strategy.AGGRESSIVE))
    guard.reset(Q0)
    for corner in ([w.x_min, w.y_max], [w.x_max, -w.y_max]):
        r = guard.step(np.array(corner), Q0, np.zeros(7))
        assert r.status == SafetyStatus.OK and r.message == ""


# 3. IK within the velocity bound -------------------------------------------------------------


def test_when_ik_asks_more_than_the_constraint_expect_one_common_factor_to_the_cap(kin):
    fast = GuardConfig(strategy=Strategy.AGGRESSIVE, acceleration=np.full(7, 1e6))
    guard = CommandGuard(kin, fast)
    guard.reset(Q0)
    target = np.array([1.3, 0.4, MALLET_Z])
    r = guard.step(target[:2], Q0, np.zeros(7))
    raw = ik_velocity(kin, Q0, target, velocity_scale=1.0)
    assert np.max(np.abs(raw) / VELOCITY_BOUND) > 1.0  # the paper's scale 1.0 would break 95 %
    qd = r.command.velocity
    assert np.max(np.abs(qd) / IIWA14.velocity) == pytest.approx(fast.velocity_cap)
    np.testing.assert_allclose(qd / np.linalg.norm(qd), raw / np.linalg.norm(raw), atol=1e-12)


# 4. Soft limits near the position limits -----------------------------------------------------


@pytest.fixture(scope="module")
def q_joint3_at_limit(kin) -> np.ndarray:
    """A posture with joint 3 at its 95 % bound and the mallet at (0.9, 0) on the table."""
    q = Q0.copy()
    q[0], q[2] = -POSITION_BOUND[2], POSITION_BOUND[2]
    free = np.arange(7) != 2
    for _ in range(200):
        ee, jac = kin.ee_jacobian(q)
        q[free] += pinv_apply(jac[:, free], 0.3 * (np.array([0.9, 0.0, MALLET_Z]) - ee))
    assert check_command(kin, ArmCommand(q, np.zeros(7))) is None
    return q


@pytest.mark.parametrize("beyond", [0.0, 0.03])
def test_when_joint_is_at_position_limit_expect_only_inward_motion(kin, q_joint3_at_limit, beyond):
    q = q_joint3_at_limit.copy()
    q[2] += beyond
    rng = np.random.default_rng(7)
    outward = 0
    for _ in range(20):
        target = np.array([rng.uniform(0.65, 1.3), rng.uniform(-0.4, 0.4)])
        outward += ik_velocity(kin, q, np.append(target, MALLET_Z))[2] > 0
        guard = CommandGuard(kin, GuardConfig(acceleration=np.full(7, 1e6)))
        guard.reset(q)
        r = guard.step(target, q, np.zeros(7))
        assert r.status == SafetyStatus.OK
        assert r.command.velocity[2] <= 0.0
        assert r.command.position[2] <= POSITION_BOUND[2]
    assert outward >= 5  # the raw IK did ask to go further out for several targets


def test_when_joint_saturates_expect_other_joints_keep_mallet_on_the_table(kin, q_joint3_at_limit):
    guard = CommandGuard(kin)
    guard.reset(q_joint3_at_limit)
    results = _track(guard, [1.2, -0.35], q_joint3_at_limit, 120)
    assert all(r.status == SafetyStatus.OK for r in results)
    heights = [kin.fk(r.command.position)[2] for r in results]
    assert max(abs(h - MALLET_Z) for h in heights) < 0.005


# 5. Step limit around the previous command ---------------------------------------------------


def test_when_arm_lags_behind_previous_command_expect_step_limited_around_it(kin) -> None:
    guard = CommandGuard(kin, GuardConfig(acceleration=np.full(7, 1e6)))
    guard.reset(Q0)
    lagging = Q0 - 0.04  # measured 40 mrad behind the held command on every joint
    r = guard.step(kin.fk(lagging)[:2], lagging, np.zeros(7))  # the IK alone would stay put
    assert r.status == SafetyStatus.OK
    assert np.all(np.abs(r.command.position - Q0) <= VELOCITY_BOUND * DT + 1e-12)
    assert np.all(np.abs(r.command.velocity) <= VELOCITY_BOUND + 1e-12)


# 6. Acceleration limit -----------------------------------------------------------------------


@pytest.mark.parametrize("strategy", STRATEGIES)
def test_when_target_jumps_expect_velocity_change_within_acceleration_limit(kin, strategy):
    guard = CommandGuard(kin, GuardConfig(strategy=strategy))
    guard.reset(Q0)
    rng = np.random.default_rng(11)
    w = WORKSPACES[strategy]
    q, qd = Q0.copy(), np.zeros(7)
    for i in range(400):
        if i % 15 == 0:  # a sudden jump across the workspace
            target = np.array([rng.uniform(w.x_min, w.x_max), rng.uniform(-w.y_max, w.y_max)])
        r = guard.step(target, q, qd)
        assert r.status == SafetyStatus.OK
        assert np.all(np.abs(r.command.velocity - qd) <= IIWA14.acceleration * DT + 1e-9)
        q, qd = r.command.position, r.command.velocity


def test_when_acceleration_limit_would_carry_mallet_out_of_box_expect_override_not_latch(kin):
    slow = GuardConfig(strategy=Strategy.AGGRESSIVE, acceleration=0.3 * IIWA14.acceleration)
    guard = CommandGuard(kin, slow)
    guard.reset(Q0)
    q = _track(guard, [0.9, 0.0], Q0, 100)[-1].command.position
    moving = _track(guard, [1.3, -0.4], q, 8)[-1].command
    qd = moving.velocity
    q = moving.position
    results = []
    for _ in range(100):  # rush back to the x_min border; braking that slowly would overshoot
        r = guard.step(np.array([0.0, 0.0]), q, qd)
        results.append(r)
        q, qd = r.command.position, r.command.velocity
    assert not any(r.latched for r in results)
    assert any("acceleration limit overridden" in r.message for r in results)
    assert all(check_command(kin, r.command) is None for r in results)
    assert kin.fk(q)[0] == pytest.approx(CARTESIAN.ee_x_min + guard.config.box_margin, abs=1e-3)


def test_when_mallet_runs_fast_along_the_border_expect_it_stays_in_the_target_box(kin) -> None:
    guard = CommandGuard(kin, GuardConfig(strategy=Strategy.AGGRESSIVE))
    guard.reset(Q0)
    box = guard.config.target_box
    q = Q0.copy()
    for corner in ([0.0, -0.6], [0.0, 0.6], [0.0, -0.6], [2.0, 0.6], [2.0, -0.6]):
        results = _track(guard, corner, q, 50)
        q = results[-1].command.position
        for r in results:
            assert r.status == SafetyStatus.OK and not r.latched
            x, y, z = kin.fk(r.command.position)
            assert box.x_min - 5e-4 <= x <= box.x_max + 5e-4 and abs(y) <= box.y_max + 5e-4
            assert z == pytest.approx(MALLET_Z, abs=0.005)


# 7. Final hard check -------------------------------------------------------------------------


@pytest.fixture(scope="module")
def q_mallet_lifted(kin) -> np.ndarray:
    """A posture with the mallet 8.5 cm too high (outside the end-effector box)."""
    q = Q0.copy()
    for _ in range(80):
        q = ik_step(kin, q, np.array([0.8, 0.0, 0.25])).position
    return q


def test_when_command_leaves_ee_box_expect_refused_hold_and_latched_reason(kin, q_mallet_lifted):
    guard = CommandGuard(kin)
    guard.reset(q_mallet_lifted)
    r = guard.step(np.array([0.8, 0.0]), q_mallet_lifted, np.zeros(7))
    assert r.status == SafetyStatus.END_EFFECTOR_BOX and r.latched
    assert r.bound == CARTESIAN.ee_z_max and r.value > r.bound
    assert "refused" in r.message
    np.testing.assert_array_equal(r.command.position, q_mallet_lifted)  # the last safe command
    np.testing.assert_array_equal(r.command.velocity, np.zeros(7))


def test_when_latched_expect_hold_until_clear_fault_then_resume_from_measured(kin, q_mallet_lifted):
    guard = CommandGuard(kin)
    guard.reset(q_mallet_lifted)
    guard.step(np.array([0.8, 0.0]), q_mallet_lifted, np.zeros(7))
    for target in ([0.9, 0.1], [np.nan, 0.0]):  # valid input does not unlatch; nothing moves
        r = guard.step(np.array(target), Q0, np.zeros(7))
        assert r.latched and r.status == SafetyStatus.END_EFFECTOR_BOX
        np.testing.assert_array_equal(r.command.position, q_mallet_lifted)
    assert guard.decelerate().latched
    guard.clear_fault()
    r = guard.step(kin.fk(Q0)[:2], Q0, np.zeros(7))
    assert r.status == SafetyStatus.OK and not r.latched
    np.testing.assert_allclose(r.command.position, Q0, atol=1e-4)  # restarted at the measured q


def test_when_measured_mallet_overshot_the_box_expect_command_from_last_safe_one(
    kin, q_mallet_lifted
):
    guard = CommandGuard(kin)
    guard.reset(Q0)
    r = guard.step(np.array([0.8, 0.0]), q_mallet_lifted, np.zeros(7))
    assert r.status == SafetyStatus.OK and not r.latched
    assert "integrating from the command" in r.message
    assert np.max(np.abs(r.command.position - Q0)) < 0.05  # not from the lifted posture
    assert check_command(kin, r.command) is None


class _ReportedHeights(ArmKinematics):
    """Real kinematics except the elbow/wrist heights, which a test dictates."""

    def __init__(self, elbow_z: float, wrist_z: float) -> None:
        super().__init__()
        self.heights = (elbow_z, wrist_z)

    def ee_and_heights(self, q):
        return super().ee_and_heights(q)[0], *self.heights


@pytest.mark.parametrize(
    ("heights", "status"),
    [((0.249, 0.6), SafetyStatus.ELBOW_HEIGHT), ((0.7, 0.25), SafetyStatus.WRIST_HEIGHT)],
)
def test_when_elbow_or_wrist_would_be_too_low_expect_refused_with_that_reason(heights, status):
    guard = CommandGuard(_ReportedHeights(*heights))
    guard.reset(Q0)
    r = guard.step(np.array([0.9, 0.0]), Q0, np.zeros(7))
    assert r.status == status and r.latched
    assert r.bound == CARTESIAN.link_z_min


@pytest.mark.parametrize(
    ("index", "kind", "status"),
    [(1, "position", SafetyStatus.JOINT_POSITION), (4, "velocity", SafetyStatus.JOINT_VELOCITY)],
)
def test_when_checking_a_joint_beyond_95_percent_expect_violation_names_the_joint(
    kin, index, kind, status
):
    q, qd = Q0.copy(), np.zeros(7)
    if kind == "position":
        q[index] = 0.951 * IIWA14.position[index]
    else:
        qd[index] = -0.951 * IIWA14.velocity[index]
    v = check_command(kin, ArmCommand(q, qd))
    assert v.status == status and v.joint == f"joint{index + 1}"
    assert abs(v.value) > v.bound
    qd[:] = np.nan
    assert check_command(kin, ArmCommand(Q0, qd)).status == SafetyStatus.JOINT_VELOCITY


def test_when_command_is_inside_every_constraint_expect_check_passes(kin) -> None:
    assert check_command(kin, ArmCommand(Q0, 0.9 * VELOCITY_BOUND)) is None


# Configuration -------------------------------------------------------------------------------


def test_when_config_is_swapped_expect_new_strategy_speed_applies(kin) -> None:
    fast = np.full(7, 1e6)
    guard = CommandGuard(kin, GuardConfig(strategy=Strategy.DEFENSIVE, acceleration=fast))
    guard.reset(Q0)
    slow = guard.step(np.array([1.3, 0.4]), Q0, np.zeros(7)).command.velocity
    guard.reset(Q0)
    guard.config = GuardConfig(strategy=Strategy.AGGRESSIVE, acceleration=fast)
    quick = guard.step(np.array([1.3, 0.4]), Q0, np.zeros(7)).command.velocity
    assert np.max(np.abs(slow) / IIWA14.velocity) == pytest.approx(0.45)
    assert np.max(np.abs(quick) / IIWA14.velocity) == pytest.approx(0.85)  # the velocity cap


@pytest.mark.parametrize(
    "bad",
    [{"dt": 0.0}, {"velocity_scale": 1.5}, {"soft_limit_gain": 60.0}, {"velocity_cap": 0.96}],
)
def test_when_config_is_invalid_expect_value_error(bad) -> None:
    with pytest.raises(ValueError):
        GuardConfig(**bad)

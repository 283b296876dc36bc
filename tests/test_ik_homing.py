"""The return to the home posture (airhockey_ik.homing) and its use in the IK cycle."""

from __future__ import annotations

import numpy as np
import pytest
from airhockey_description.kinematics import ArmKinematics
from airhockey_description.limits import IIWA14, Q0
from airhockey_description.types import Strategy
from airhockey_ik.guard import GuardConfig, SafetyStatus, check_command, speed_bound
from airhockey_ik.homing import HOME_JERK_TIME, HomingError, plan_home
from airhockey_ik.ik_cycle import IkCycle

DT = 0.02
VMAX = speed_bound(GuardConfig(strategy=Strategy.BALANCED))
AMAX = IIWA14.acceleration
JMAX = AMAX / HOME_JERK_TIME
TOL = 1e-9


@pytest.fixture(scope="module")
def kin() -> ArmKinematics:
    return ArmKinematics()


def _random_state(seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    bound = 0.9 * IIWA14.position_constraint
    q = np.clip(Q0 + rng.uniform(-0.6, 0.6, 7), -bound, bound)
    qd = rng.uniform(-0.5, 0.5, 7) * VMAX
    return q, qd


@pytest.mark.parametrize("seed", range(6))
def test_when_planned_expect_home_at_rest_within_its_duration(seed) -> None:
    trajectory = plan_home(*_random_state(seed), VMAX, AMAX, DT)
    assert (len(trajectory) - 1) * DT < trajectory.duration <= len(trajectory) * DT
    np.testing.assert_array_equal(trajectory.position[-1], Q0)
    np.testing.assert_array_equal(trajectory.velocity[-1], 0.0)
    np.testing.assert_allclose(trajectory.position[-2], Q0, atol=0.05)  # arrives, no jump


@pytest.mark.parametrize("seed", range(6))
def test_when_planned_expect_velocity_and_acceleration_within_the_bounds(seed) -> None:
    q, qd = _random_state(seed)
    trajectory = plan_home(q, qd, VMAX, AMAX, DT)
    velocity = np.vstack([qd, trajectory.velocity])
    assert np.all(np.abs(trajectory.velocity) <= VMAX + TOL)
    assert np.all(np.abs(trajectory.acceleration) <= AMAX + TOL)
    assert np.all(np.abs(np.diff(velocity, axis=0)) <= AMAX * DT + TOL)  # cycle to cycle
    assert np.all(np.abs(trajectory.position) <= IIWA14.position_constraint)


@pytest.mark.parametrize("seed", range(4))
def test_when_planned_from_a_moving_state_expect_first_sample_to_continue_it(seed) -> None:
    # From zero acceleration the jerk bound allows |a| <= j dt within the first cycle, so the
    # first sample is within j dt^2 / 2 of the measured velocity and j dt^3 / 6 of its line.
    q, qd = _random_state(seed)
    trajectory = plan_home(q, qd, VMAX, AMAX, DT)
    assert np.all(np.abs(trajectory.velocity[0] - qd) <= JMAX * DT**2 / 2 + TOL)
    assert np.all(np.abs(trajectory.position[0] - (q + DT * qd)) <= JMAX * DT**3 / 6 + TOL)


def test_when_measured_state_is_not_finite_expect_homing_error() -> None:
    with pytest.raises(HomingError, match="not finite"):
        plan_home(np.full(7, np.nan), np.zeros(7), VMAX, AMAX, DT)


def _tracked_cycle(kin, target, cycles: int) -> tuple[IkCycle, np.ndarray, np.ndarray]:
    """An IK cycle run with a perfect tracker towards target; (cycle, q, qd) at the end."""
    cycle = IkCycle(kin)
    q, qd = Q0.copy(), np.zeros(7)
    for i in range(cycles):
        cycle.on_target(target, Strategy.BALANCED, now=i * DT)
        r = cycle.on_joint_state(q, qd, now=i * DT)
        q, qd = r.command.position, r.command.velocity
    return cycle, q, qd


def test_when_going_home_expect_each_sample_checked_sent_then_tracking_resumes(kin) -> None:
    cycle, q, qd = _tracked_cycle(kin, [0.95, 0.3], 40)
    trajectory = cycle.go_home()
    for k in range(len(trajectory)):
        cycle.on_target([0.95, 0.3], Strategy.BALANCED, now=1.0)  # ignored while homing
        r = cycle.on_joint_state(q, qd, now=1.0)
        assert r.status == SafetyStatus.OK and r.message.startswith("going home")
        assert check_command(kin, r.command) is None
        np.testing.assert_array_equal(r.command.position, trajectory.position[k])
        q, qd = r.command.position, r.command.velocity
    np.testing.assert_array_equal(q, Q0)
    assert not cycle.homing
    r = cycle.on_joint_state(q, qd, now=1.0)  # the target again: tracking from home
    assert r.message == "" and np.linalg.norm(r.command.velocity) > 0.0


def test_when_a_fault_is_latched_expect_go_home_refused_until_reset(kin) -> None:
    cycle = IkCycle(kin)
    lifted = Q0.copy()
    lifted[3] += 0.3  # mallet well above the table: the first command is refused
    cycle.on_target([0.8, 0.0], Strategy.BALANCED, now=0.0)
    assert cycle.on_joint_state(lifted, np.zeros(7), now=0.0).latched
    with pytest.raises(HomingError, match="latched"):
        cycle.go_home()
    cycle.reset_fault()
    cycle.on_joint_state(Q0, np.zeros(7), now=0.0)
    assert len(cycle.go_home()) >= 1


def test_when_mallet_is_far_out_expect_go_home_refused_with_the_reason(kin) -> None:
    # The joint-space path from x ~ 1.3 m lifts the mallet above the end-effector box.
    cycle, q, _ = _tracked_cycle(kin, [1.3, 0.0], 120)
    assert kin.fk(q)[0] > 1.2
    with pytest.raises(HomingError, match="end effector z"):
        cycle.go_home()
    assert not cycle.homing


def test_when_no_joint_state_arrived_expect_go_home_refused() -> None:
    with pytest.raises(HomingError, match="no joint state"):
        IkCycle().go_home()

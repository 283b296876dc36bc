"""HoldPolicy: keeps the mallet where the match started it, whatever it observes."""

from __future__ import annotations

import numpy as np
import pytest
from airhockey_description.limits import N_JOINTS, Q0
from airhockey_description.types import ArmObservation, Strategy
from airhockey_ik.kinematics import ArmKinematics
from airhockey_policy.hold import HoldPolicy


def _obs(q, puck=(1.0, 0.0)) -> ArmObservation:
    return ArmObservation(
        puck_position=np.asarray(puck, dtype=float),
        puck_yaw=0.0,
        puck_velocity=np.zeros(3),
        puck_tracked=True,
        joint_positions=np.asarray(q, dtype=float),
        joint_velocities=np.zeros(N_JOINTS),
        opponent_mallet=np.array([2.37, 0.0, 0.1645]),
        time=0.0,
        step=0,
    )


@pytest.fixture(scope="module")
def kin() -> ArmKinematics:
    return ArmKinematics()


def test_when_puck_and_arm_move_expect_the_initial_mallet_position(kin):
    policy = HoldPolicy(kin)
    policy.reset(_obs(Q0))
    home = kin.fk(Q0)[:2]
    moved = Q0 + 0.1
    for obs in (_obs(Q0, (1.2, 0.3)), _obs(moved, (0.7, -0.2)), _obs(moved)):
        cmd = policy.act(obs)
        assert cmd.strategy is Strategy.HOLD
        np.testing.assert_allclose(cmd.position, home)
    np.testing.assert_allclose(home, [0.65, 0.0], atol=2e-3)


def test_when_reading_turns_nan_after_reset_expect_same_target(kin):
    policy = HoldPolicy(kin)
    policy.reset(_obs(Q0))
    cmd = policy.act(_obs(np.full(N_JOINTS, np.nan)))
    np.testing.assert_allclose(cmd.position, kin.fk(Q0)[:2])


def test_when_act_comes_before_reset_expect_first_posture_held(kin):
    policy = HoldPolicy(kin)
    np.testing.assert_allclose(policy.act(_obs(Q0 + 0.05)).position, kin.fk(Q0 + 0.05)[:2])


def test_when_no_finite_posture_was_ever_seen_expect_clear_error(kin):
    with pytest.raises(ValueError, match="finite 7-joint"):
        HoldPolicy(kin).act(_obs(np.full(N_JOINTS, np.nan)))

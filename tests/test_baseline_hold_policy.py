"""HoldPolicy: keeps the mallet where the match started it, whatever it observes."""

from __future__ import annotations

import numpy as np
import pytest
from airhockey_description.kinematics import ArmKinematics
from airhockey_description.limits import N_JOINTS, Q0
from airhockey_description.types import Strategy
from airhockey_policy.hold import HoldPolicy
from arm_observations import still_puck_obs


@pytest.fixture(scope="module")
def kin() -> ArmKinematics:
    return ArmKinematics()


def test_when_puck_and_arm_move_expect_the_initial_mallet_position(kin):
    policy = HoldPolicy(kin)
    policy.reset(still_puck_obs(q=Q0))
    home = kin.fk(Q0)[:2]
    moved = Q0 + 0.1
    for obs in (
        still_puck_obs((1.2, 0.3), q=Q0),
        still_puck_obs((0.7, -0.2), q=moved),
        still_puck_obs(q=moved),
    ):
        cmd = policy.act(obs)
        assert cmd.strategy is Strategy.HOLD
        np.testing.assert_allclose(cmd.position, home)
    np.testing.assert_allclose(home, [0.65, 0.0], atol=2e-3)


def test_when_reading_turns_nan_after_reset_expect_same_target(kin):
    policy = HoldPolicy(kin)
    policy.reset(still_puck_obs(q=Q0))
    cmd = policy.act(still_puck_obs(q=np.full(N_JOINTS, np.nan)))
    np.testing.assert_allclose(cmd.position, kin.fk(Q0)[:2])


def test_when_act_comes_before_reset_expect_first_posture_held(kin):
    policy = HoldPolicy(kin)
    np.testing.assert_allclose(
        policy.act(still_puck_obs(q=Q0 + 0.05)).position, kin.fk(Q0 + 0.05)[:2]
    )


def test_when_no_finite_posture_was_ever_seen_expect_clear_error(kin):
    with pytest.raises(ValueError, match="finite 7-joint"):
        HoldPolicy(kin).act(still_puck_obs(q=np.full(N_JOINTS, np.nan)))

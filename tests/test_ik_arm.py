"""The guarded arm (airhockey_ik.arm): one command path for the IK node, evaluation and training."""

from __future__ import annotations

import numpy as np
import pytest
from airhockey_description.kinematics import ArmKinematics
from airhockey_description.limits import Q0
from airhockey_description.types import ArmObservation, MalletTargetCommand, Strategy
from airhockey_ik.arm import GUARD_STRATEGY, GuardedArm, guard_configs
from airhockey_ik.guard import SafetyStatus
from airhockey_policy.hold import HoldPolicy


@pytest.fixture(scope="module")
def kin() -> ArmKinematics:
    return ArmKinematics()


def _obs(q: np.ndarray) -> ArmObservation:
    return ArmObservation(
        puck_position=np.array([1.0, 0.0]),
        puck_yaw=0.0,
        puck_velocity=np.zeros(3),
        puck_tracked=True,
        joint_positions=q,
        joint_velocities=np.zeros(7),
        opponent_mallet=np.array([2.0, 0.0, 0.1645]),
        time=0.0,
        step=0,
    )


class _Failing:
    strategy = Strategy.AGGRESSIVE

    def reset(self, obs: ArmObservation) -> None:
        pass

    def act(self, obs: ArmObservation) -> MalletTargetCommand:
        raise ValueError("confused")


def test_when_a_hold_target_is_guarded_expect_the_balanced_box_and_speed(kin) -> None:
    arm = GuardedArm(kin)
    arm.reset(Q0, Strategy.AGGRESSIVE)
    arm.step(MalletTargetCommand(np.array([0.9, 0.0]), Strategy.HOLD), Q0, np.zeros(7))
    assert arm.guard.config is arm.configs[Strategy.BALANCED]


def test_when_targets_change_strategy_expect_the_guard_config_to_follow(kin) -> None:
    arm = GuardedArm(kin)
    for strategy in Strategy:
        arm.step(MalletTargetCommand(np.array([0.9, 0.0]), strategy), Q0, np.zeros(7))
        assert arm.guard.config.strategy == GUARD_STRATEGY[strategy]


def test_when_configs_miss_a_guarded_strategy_expect_value_error(kin) -> None:
    configs = guard_configs()
    del configs[Strategy.BASELINE]
    with pytest.raises(ValueError, match="BASELINE"):
        GuardedArm(kin, configs)


def test_when_options_are_given_expect_every_config_to_carry_them() -> None:
    configs = guard_configs(ik_mode="posture", box_margin=0.004)
    assert {c.ik_mode for c in configs.values()} == {"posture"}
    assert {c.box_margin for c in configs.values()} == {0.004}


def test_when_started_by_a_policy_expect_its_strategy_guarded(kin) -> None:
    arm = GuardedArm(kin)
    arm.start(HoldPolicy(kin), _obs(Q0))
    assert arm.guard.config.strategy == Strategy.BALANCED
    arm.start(_Failing(), _obs(Q0))
    assert arm.guard.config.strategy == Strategy.AGGRESSIVE


def test_when_the_policy_fails_expect_a_decelerated_hold_saying_why(kin) -> None:
    arm = GuardedArm(kin)
    policy = _Failing()
    arm.start(policy, _obs(Q0))
    result = arm.follow(policy, _obs(Q0))
    assert result.status == SafetyStatus.STALE_TARGET
    assert "confused" in result.message
    np.testing.assert_allclose(result.command.position, Q0, atol=1e-3)  # braking from rest


def test_when_a_hold_policy_drives_the_arm_expect_it_to_stay_put(kin) -> None:
    arm = GuardedArm(kin)
    policy = HoldPolicy(kin)
    arm.start(policy, _obs(Q0))
    q = Q0.copy()
    for _ in range(20):
        result = arm.follow(policy, _obs(q))
        assert result.status == SafetyStatus.OK
        q = result.command.position
    np.testing.assert_allclose(kin.fk(q)[:2], kin.fk(Q0)[:2], atol=1e-3)

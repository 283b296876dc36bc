"""The guard driving the MuJoCo match simulation (MatchEnv): reaching, borders, constraints."""

from __future__ import annotations

import numpy as np
import pytest
from airhockey_description.frames import Side
from airhockey_description.kinematics import ArmKinematics
from airhockey_description.limits import CARTESIAN, IIWA14
from airhockey_description.types import Strategy
from airhockey_description.workspaces import MALLET_Z, WORKSPACES
from airhockey_ik.guard import CommandGuard, GuardConfig, SafetyStatus
from airhockey_sim_bridge.sim.match import MatchConfig, MatchEnv

MAX_CYCLES = 150  # 3 s of simulated time per target (balanced crosses 0.76 m in ~2 s)
TOLERANCE = 0.01  # m, measured mallet position vs target


@pytest.fixture(scope="module")
def kin() -> ArmKinematics:
    return ArmKinematics()


def _env() -> MatchEnv:
    return MatchEnv(MatchConfig(rules_enabled=False, steps=10**6), seed=3)


def _drive(env, guards, obs, targets):
    """One cycle: each arm's guard towards its target from its measured state."""
    commands, results = {}, {}
    for side, guard in guards.items():
        o = obs[side]
        results[side] = guard.step(targets[side], o.joint_positions, o.joint_velocities)
        commands[side] = results[side].command
    return env.step(commands).observations, results


@pytest.mark.slow
@pytest.mark.parametrize("strategy", [Strategy.BALANCED, Strategy.AGGRESSIVE, Strategy.DEFENSIVE])
def test_when_targets_are_random_in_workspace_expect_reached_within_bounded_cycles(kin, strategy):
    env = _env()
    obs = env.reset(puck_position=np.array([0.0, 0.45]))
    guards = {side: CommandGuard(kin, GuardConfig(strategy=strategy)) for side in Side}
    for side, guard in guards.items():
        guard.reset(obs[side].joint_positions)
    rng = np.random.default_rng(21)
    w = WORKSPACES[strategy]
    worst = 0
    for _ in range(8):
        targets = {
            side: np.array([rng.uniform(w.x_min, w.x_max), rng.uniform(-w.y_max, w.y_max)])
            for side in Side
        }
        reached = {side: None for side in Side}
        for cycle in range(1, MAX_CYCLES + 1):
            obs, results = _drive(env, guards, obs, targets)
            for side in Side:
                assert results[side].status == SafetyStatus.OK, results[side].message
                ee = kin.fk(obs[side].joint_positions)
                expected = guards[side].config.target_box.clamp(targets[side])
                if reached[side] is None and np.linalg.norm(ee[:2] - expected) < TOLERANCE:
                    reached[side] = cycle
            if all(c is not None for c in reached.values()):
                break
        assert all(c is not None for c in reached.values()), (targets, reached)
        worst = max(worst, *reached.values())
    assert worst <= MAX_CYCLES


@pytest.mark.slow
@pytest.mark.parametrize("ik_mode, dip", [("posture", 0.0), ("paper", 0.006)])
def test_when_targets_are_far_outside_expect_measured_mallet_on_border_within_constraints(
    kin, ik_mode, dip
):
    """`dip`: how far below the height band the measured mallet may go. Under the challenge's
    arm tracking (the PD alone carries the mallet, damping a lagging velocity) the paper's IK lets
    the mallet sag 4.6 mm below the band when it swings away from full reach (the challenge's env
    does the same: experiments/tools/tracking_check.py); the posture mode corrects height first
    and stays 14 mm inside it."""
    env = _env()
    obs = env.reset(puck_position=np.array([0.0, 0.45]))
    config = GuardConfig(strategy=Strategy.BALANCED, ik_mode=ik_mode)
    guards = {side: CommandGuard(kin, config) for side in Side}
    for side, guard in guards.items():
        guard.reset(obs[side].joint_positions)
    box = guards[Side.LEFT].config.target_box
    for far in ([1e9, 0.0], [0.0, -1e9], [-3.0, 3.0]):
        targets = {side: np.array(far) for side in Side}
        for _ in range(MAX_CYCLES):
            obs, results = _drive(env, guards, obs, targets)
            for side in Side:
                assert results[side].status == SafetyStatus.OK, results[side].message
                q = obs[side].joint_positions
                assert np.all(np.abs(q) <= IIWA14.position_constraint)
                x, y, z = kin.fk(q)
                assert x > CARTESIAN.ee_x_min and abs(y) < CARTESIAN.ee_y_abs_max
                assert CARTESIAN.ee_z_min - dip < z < CARTESIAN.ee_z_max
        for side in Side:
            ee = kin.fk(obs[side].joint_positions)
            np.testing.assert_allclose(ee[:2], box.clamp(np.array(far)), atol=TOLERANCE)
            assert ee[2] == pytest.approx(MALLET_Z, abs=TOLERANCE)

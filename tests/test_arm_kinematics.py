"""Pinocchio kinematics (airhockey_description.kinematics) against MuJoCo's on one MJCF file."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from airhockey_description.frames import BASE_FRAMES, Side
from airhockey_description.kinematics import ArmKinematics
from airhockey_description.limits import IIWA14, Q0
from airhockey_description.paths import ARM_MJCF


@pytest.fixture(scope="module")
def mj() -> tuple[mujoco.MjModel, mujoco.MjData]:
    model = mujoco.MjModel.from_xml_path(str(ARM_MJCF))
    return model, mujoco.MjData(model)


def _mujoco_kinematics(model, data, q, mallet=(0.0, 0.0)):
    data.qpos[:7] = q
    data.qpos[7:9] = mallet
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    jac = np.zeros((3, model.nv))
    mujoco.mj_jacSite(model, data, jac, None, model.site("ee").id)
    heights = (data.body("link4").xpos[2], data.body("link7").xpos[2])
    return data.site("ee").xpos.copy(), jac[:, :7], heights


def test_when_random_configurations_expect_fk_jacobian_heights_match_mujoco(mj) -> None:
    kin = ArmKinematics()
    rng = np.random.default_rng(4)
    for _ in range(200):
        q = rng.uniform(-IIWA14.position, IIWA14.position)
        mallet = rng.uniform(-1.5, 1.5, size=2)  # passive joints must not move the ee point
        ee, jac, heights = _mujoco_kinematics(*mj, q, mallet)
        assert np.max(np.abs(kin.fk(q) - ee)) < 1e-6
        assert np.max(np.abs(kin.jacobian(q) - jac)) < 1e-6
        assert np.max(np.abs(np.subtract(kin.elbow_wrist_z(q), heights))) < 1e-6
        state = kin.state(q)
        assert np.max(np.abs(state.ee - ee)) < 1e-6
        assert np.max(np.abs(state.jacobian - jac)) < 1e-6


def test_when_initial_posture_expect_mallet_at_spec_home_point() -> None:
    np.testing.assert_allclose(ArmKinematics().fk(Q0), [0.650, 0.0, 0.1646], atol=1e-3)


def test_when_fk_called_twice_expect_first_result_not_overwritten() -> None:
    kin = ArmKinematics()
    first = kin.fk(Q0)
    kept = first.copy()
    kin.fk(np.zeros(7))
    np.testing.assert_array_equal(first, kept)


def test_when_converting_to_world_expect_both_arms_mirror_through_the_table_centre() -> None:
    kin = ArmKinematics()
    left, right = kin.ee_world(Q0, Side.LEFT), kin.ee_world(Q0, Side.RIGHT)
    np.testing.assert_allclose(left, [-1.51 + 0.65, 0.0, 0.0646], atol=1e-3)
    np.testing.assert_allclose(right, left * [-1, 1, 1], atol=1e-12)
    np.testing.assert_allclose(BASE_FRAMES[Side.RIGHT].to_robot(right), kin.fk(Q0), atol=1e-12)


def test_when_configuration_has_wrong_length_expect_value_error() -> None:
    with pytest.raises(ValueError, match="7 joint positions"):
        ArmKinematics().fk(np.zeros(9))

"""Puck, rim and mallet physics (docs/table_and_robot.md), seeded and deterministic."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from airhockey_description.frames import Side
from airhockey_description.geometry import TABLE
from airhockey_description.limits import IIWA14
from airhockey_description.types import ArmCommand
from airhockey_sim_bridge.sim.match import MatchConfig, MatchEnv
from airhockey_sim_bridge.sim.scene import SUBSTEPS, SceneOptions, build_model, puck_indices

HOLD = dict.fromkeys(Side)


@pytest.fixture(scope="module")
def free_env() -> MatchEnv:
    """Rules off, so a puck can be watched without resets."""
    return MatchEnv(MatchConfig(rules_enabled=False), seed=0)


def test_when_puck_slides_freely_expect_speed_to_decay_as_the_damping_says(free_env):
    free_env.reset(puck_position=[-0.3, -0.2], puck_velocity=[0.25, 0.2])
    v0 = np.linalg.norm(free_env.puck_state().velocity[:2])
    for _ in range(50):  # 1 s
        result = free_env.step(HOLD)
    v1 = np.linalg.norm(result.puck_world.velocity[:2])
    # slide damping 0.005 N s/m on 0.01 kg: v(t) = v0 exp(-0.5 t)
    assert v1 / v0 == pytest.approx(np.exp(-0.5), rel=5e-3)


# Puck positions after 100 control steps (2 s) from the given start, recorded once with MuJoCo's
# implicit joint damping (the challenge's integrator setting; `SceneOptions()` defaults):
#   env.reset(puck_position=p0, puck_velocity=v0); 100 x env.step(HOLD); puck_world.position
# With explicit damping the glide ends 66 um away. The double bank ends where it ends in the
# challenge's tournament model (its double.xml, 2000 mj_steps from the same state, MuJoCo 4.0 and
# 4.2); with the qualifying stage's rims (solref -2e6/-250) it ended 181 mm away.
GLIDE = ((-0.3, -0.2), (0.25, 0.2), (0.016014304, 0.052811443))
DOUBLE_BANK = ((-0.2, -0.3), (0.2, 2.5), (0.007504081, 0.112501544))  # off y = +0.52, then -0.52
PIN_TOLERANCE = 1e-6  # m


def _puck_path(start: tuple, steps: int = 100) -> tuple[np.ndarray, np.ndarray]:
    """Puck positions and velocities (x, y) after each control step, from a fresh env."""
    env = MatchEnv(MatchConfig(rules_enabled=False), seed=0)
    env.reset(puck_position=start[0], puck_velocity=start[1])
    states = [env.step(HOLD).puck_world for _ in range(steps)]
    return (
        np.array([s.position[:2] for s in states]),
        np.array([s.velocity[:2] for s in states]),
    )


def test_when_puck_glides_freely_expect_each_substep_to_divide_speed_by_1_plus_h_b_over_m():
    # Implicit Euler on a damped slide joint: (m + h b) v' = m v, so v' = v / (1 + h b / m),
    # with b the joint's damping and m its diagonal of the mass matrix (puck mass + armature).
    model = build_model()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    slide = puck_indices(model).dof[:2]
    mass = np.diag(full)[slide]
    assert np.count_nonzero(full[slide]) == 2  # decoupled from every other dof: scalar equations
    ratio = 1.0 / (1.0 + model.opt.timestep * model.dof_damping[slide] / mass)
    positions, velocities = _puck_path(GLIDE)
    velocities = np.vstack([GLIDE[1], velocities])
    per_step = velocities[1:] / velocities[:-1]  # one control step: SUBSTEPS physics steps
    np.testing.assert_allclose(per_step, np.tile(ratio**SUBSTEPS, (100, 1)), rtol=1e-12)
    np.testing.assert_allclose(positions[-1], GLIDE[2], rtol=0, atol=PIN_TOLERANCE)


def test_when_puck_banks_off_both_side_rims_expect_the_implicitly_damped_end_position():
    positions, velocities = _puck_path(DOUBLE_BANK)
    bounces = np.flatnonzero(np.diff(np.sign(velocities[:, 1])))
    assert len(bounces) == 2  # vy flips twice: one bounce off each side rim
    assert np.abs(positions[:, 0]).max() < 0.5  # far from both mallets and end rims
    np.testing.assert_allclose(positions[-1], DOUBLE_BANK[2], rtol=0, atol=PIN_TOLERANCE)


def _free_bounce(start: tuple, velocity: tuple, steps: int) -> np.ndarray:
    """Puck (vx, vy, yaw rate) after `steps` physics steps of the bare scene (no gravity, so the
    unactuated arms stay upright, far above the table): the set-up the challenge's figures below
    were taken in, with its double.xml."""
    model = build_model()
    model.opt.gravity[:] = 0.0
    data = mujoco.MjData(model)
    puck = puck_indices(model)
    data.qpos[puck.qpos] = (*start, 0.0)
    data.qvel[puck.dof] = velocity
    for _ in range(steps):
        mujoco.mj_step(model, data)
    return data.qvel[puck.dof].copy()


def test_when_a_fast_puck_hits_a_side_rim_expect_the_challenges_rebound():
    # 3 m/s at 70 deg to the rim, 15 rad/s: [C]'s tournament rims (solref 0.0075 / 0.1) send it
    # back at (0.887, -2.019) m/s, 19.56 rad/s; the qualifying stage's (-2e6 / -250) at -2.314.
    angle = np.radians(70.0)
    start = (-0.2, TABLE.width / 2 - TABLE.puck_radius - 0.08 * np.sin(angle))
    velocity = (3.0 * np.cos(angle), 3.0 * np.sin(angle), 15.0)
    np.testing.assert_allclose(
        _free_bounce(start, velocity, 113), [0.887, -2.019, 19.56], rtol=0, atol=0.005
    )


def test_when_the_puck_meets_the_end_rim_next_to_the_goal_expect_it_straight_back():
    # Square on at 2 m/s, 10 mm beside the goal mouth (contact at y = 0.135): [C]'s mesh rim is
    # flat there and returns the puck along its path at 1.307 m/s without spin (a separate post
    # cylinder, tangent to the face, threw it sideways at 1.2 m/s and 41 rad/s).
    start = (TABLE.length / 2 - TABLE.puck_radius - 0.15, 0.135)
    np.testing.assert_allclose(
        _free_bounce(start, (2.0, 0.0, 0.0), 200), [-1.307, 0.0, 0.0], rtol=0, atol=0.005
    )


def _rebound_ratio(env: MatchEnv, y0: float, speed: float) -> float:
    env.reset(puck_position=[0.0, y0], puck_velocity=[0.0, speed])
    m, d = env.model, env.data
    vy = []
    for _ in range(int(0.6 / speed * 1000) + 100):
        mujoco.mj_step(m, d)
        vy.append(d.qvel[1])
    vy = np.array(vy)
    return -vy.min() / vy.max()


def test_when_puck_hits_a_side_rim_expect_restitution_between_0_6_and_0_9(free_env):
    # The stiff rim contact (solref 0.0075 s / 0.1 at 1 ms) makes single bounces depend on where in
    # a physics step the contact starts, so sweep speeds and start offsets and use the mean.
    ratios = [
        _rebound_ratio(free_env, y0, speed)
        for speed in (0.75, 1.5, 2.5, 3.5)
        for y0 in np.linspace(0.2, 0.21, 4)
    ]
    assert all(r > 0.3 for r in ratios)  # every shot comes back off the rim
    assert 0.6 <= float(np.mean(ratios)) <= 0.9


@pytest.mark.parametrize(
    "shot",
    [
        ((-0.3, 0.05), (-2.0, 0.8, 3.0)),  # off a side rim and an end rim
        ((-0.4, 0.05), (-1.5, 0.0)),  # glances off the left mallet
    ],
)
def test_when_explicit_pairs_replace_collision_masks_expect_identical_trajectory(shot):
    trajectories = []
    for explicit in (True, False):
        env = MatchEnv(
            MatchConfig(rules_enabled=False, scene=SceneOptions(explicit_pairs=explicit)), seed=0
        )
        env.reset(puck_position=shot[0], puck_velocity=shot[1])
        trajectories.append(np.array([env.step(HOLD) and env.data.qpos.copy() for _ in range(100)]))
    assert np.array_equal(trajectories[0], trajectories[1])


def test_when_the_mallet_touches_the_puck_expect_the_challenges_contact_friction():
    # The challenge's mallet geom ("ee" in its iiwa1.xml / iiwa2.xml) has friction 0 and the
    # priority of its puck (0): MuJoCo takes the larger friction, the puck's default.
    model = build_model()
    puck = model.geom("puck").id
    for side in Side:
        mallet = model.geom(f"{side.value}/mallet").id
        pair = next(
            i
            for i in range(model.npair)
            if {model.pair_geom1[i], model.pair_geom2[i]} == {puck, mallet}
        )
        assert model.pair_dim[pair] == 4
        np.testing.assert_allclose(model.pair_friction[pair], [1.0, 1.0, 0.005, 1e-4, 1e-4])
        np.testing.assert_allclose(model.pair_solref[pair], [0.02, 0.3])


def test_when_a_puck_glances_off_a_holding_mallet_expect_it_dragged_along_and_spinning(free_env):
    # 50 mm off the mallet's centre line at 1.5 m/s: in the challenge's sim the puck leaves at
    # (-0.13, 0.70) m/s, 14.4 rad/s. A frictionless mallet would leave it without spin.
    free_env.reset(puck_position=[-0.4, 0.05], puck_velocity=[-1.5, 0.0])
    for _ in range(25):
        puck = free_env.step(HOLD).puck_world
    assert 10.0 < puck.velocity[2] < 20.0  # rad/s, counter-clockwise: dragged past the mallet
    assert puck.velocity[1] > 0.5  # deflected sideways, away from the mallet


def test_when_puck_is_shot_at_a_holding_mallet_expect_it_to_bounce_off(free_env):
    free_env.reset(puck_position=[-0.4, 0.0], puck_velocity=[-1.5, 0.0])
    xs = [free_env.step(HOLD).puck_world.position[0] for _ in range(40)]
    mallet_x = free_env.data.site_xpos[free_env.arm[Side.LEFT].ee_site][0]
    assert min(xs) > mallet_x  # never passes through the mallet
    assert xs[-1] > min(xs) + 0.1  # and comes back


def test_when_scene_is_built_expect_only_puck_pairs_to_collide():
    model = build_model()
    colliding = [
        g for g in range(model.ngeom) if model.geom_contype[g] or model.geom_conaffinity[g]
    ]
    assert colliding == []  # everything goes through the explicit pairs
    puck = model.geom("puck").id
    partners = {
        model.geom(int(a if b == puck else b)).name
        for a, b in zip(model.pair_geom1, model.pair_geom2, strict=True)
    }
    assert {"left/mallet", "right/mallet"} <= partners
    assert all(n in {"left/mallet", "right/mallet"} or n.startswith("rim_") for n in partners)
    assert all(puck in (a, b) for a, b in zip(model.pair_geom1, model.pair_geom2, strict=True))


def test_when_arm_moves_expect_mallet_axis_to_stay_vertical():
    env = MatchEnv(MatchConfig(rules_enabled=False), seed=0)
    q = env.initial_q.copy()
    worst = 0.0
    for k in range(100):
        q = env.initial_q + np.array([0.3, 0.15, 0.0, -0.2, 0.0, 0.2, 0.0]) * np.sin(0.05 * k)
        env.step({s: ArmCommand(q, np.zeros(7)) for s in Side})
        for side in Side:
            mallet = env.model.body(f"{side.value}/mallet").id
            axis = env.data.xmat[mallet].reshape(3, 3)[:, 2]
            worst = max(worst, np.degrees(np.arccos(min(1.0, -axis[2]))))
    assert worst < 1.0


def test_when_command_is_far_away_expect_torques_within_limits():
    env = MatchEnv(MatchConfig(rules_enabled=False, interpolation="cubic"), seed=0)
    far = env.initial_q + np.array([1.0, 0.6, -1.0, 0.8, 1.0, -0.8, 1.5])
    for _ in range(30):
        env.step({s: ArmCommand(far, IIWA14.velocity.copy()) for s in Side})
        dofs = np.concatenate([env.arm[s].dof for s in Side])
        force = env.data.qfrc_actuator[dofs].reshape(2, 7)  # the total on each joint
        assert np.all(np.abs(force) <= IIWA14.torque + 1e-9)


def test_when_the_table_is_built_expect_goal_mouth_open_between_the_rounded_rim_ends():
    # The end rims are [C]'s tournament mesh: flat faces, goal-side corners rounded.
    model = build_model()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    for name, sign in (("rim_right_pos", 1.0), ("rim_right_neg", -1.0)):
        geom = model.geom(name).id
        mesh = int(model.geom_dataid[geom])
        start, count = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
        local = model.mesh_vert[start : start + count].astype(float)
        world = local @ data.geom_xmat[geom].reshape(3, 3).T + data.geom_xpos[geom]
        y = sign * world[:, 1]
        assert y.min() == pytest.approx(TABLE.goal_half_width, abs=1e-6)
        assert y.max() == pytest.approx(TABLE.width / 2, abs=1e-6)
        assert world[:, 0].min() == pytest.approx(TABLE.length / 2, abs=1e-6)
        # the face towards the play is flat from |y| = 0.13 on; below, a 5 mm rounded corner
        face = y[np.abs(world[:, 0] - TABLE.length / 2) < 1e-6]
        assert face.min() == pytest.approx(TABLE.goal_half_width + 0.005, abs=1e-6)


def test_when_a_moving_mallet_strikes_the_puck_expect_it_to_leave_faster_than_the_mallet():
    env = MatchEnv(MatchConfig(rules_enabled=False), seed=0)
    env.reset(puck_position=[-0.62, 0.0])  # 0.24 m in front of the left mallet
    m, d, arm = env.model, env.data, env.arm[Side.LEFT]
    jac = np.zeros((3, m.nv))
    speeds, heights = [], []
    for k in range(1, 30):
        # Cartesian sweep along +x at 0.75 m/s (15 mm per cycle), table height
        target = np.array([min(0.65 + 0.015 * k, 1.1), 0.0, 0.1645])
        mujoco.mj_jacSite(m, d, jac, None, arm.ee_site)
        j = jac[:, arm.dof]
        dq = j.T @ np.linalg.solve(j @ j.T + 1e-6 * np.eye(3), target - env.ee_position(Side.LEFT))
        q = d.qpos[arm.qpos] + dq
        result = env.step({Side.LEFT: ArmCommand(q, dq / 0.02), Side.RIGHT: None})
        speeds.append(result.puck_world.velocity[0])
        heights.append(env.ee_position(Side.LEFT)[2])
    assert 0.75 < max(speeds) < 1.5  # (1 + e) x mallet speed with a soft mallet contact
    assert np.abs(np.array(heights) - 0.1645).max() < 0.005

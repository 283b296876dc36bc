"""Low-level control of the sim (docs/control.md): interpolation, limiter, PD, holds, filter."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from airhockey_description.frames import Side
from airhockey_description.limits import IIWA14
from airhockey_description.types import ArmCommand
from airhockey_sim_bridge.sim.control import (
    AffineCycle,
    Interpolation,
    JointLimiter,
    activations,
    interpolate,
)
from airhockey_sim_bridge.sim.match import VELOCITY_FILTER, MatchConfig, MatchEnv
from airhockey_sim_bridge.sim.scene import MALLET_BODY, build_feedforward_model, build_model

RNG_SEED = 7


@pytest.mark.parametrize("mode", list(Interpolation))
def test_when_interpolating_expect_the_cycle_to_end_at_the_command(mode):
    rng = np.random.default_rng(RNG_SEED)
    q0, qd0, q1 = rng.normal(size=(3, 7)) * 0.1
    qd1 = (q1 - q0) / 0.02 if mode is Interpolation.Q_LINEAR else rng.normal(size=7) * 0.1
    q, qd, _ = interpolate(mode, q0, qd0, q1, qd1)
    assert q.shape == (20, 7)
    np.testing.assert_allclose(q[-1], q1, atol=1e-12)
    np.testing.assert_allclose(qd[-1], qd1, atol=1e-9)


def test_when_interpolating_cubic_expect_one_cubic_through_both_endpoints():
    rng = np.random.default_rng(RNG_SEED)
    q0, qd0, q1, qd1 = rng.normal(size=(4, 7))
    q, qd, qdd = interpolate(Interpolation.CUBIC, q0, qd0, q1, qd1)
    t = np.arange(21) * 0.001
    for j in range(7):
        poly = np.polynomial.Polynomial.fit(t, np.r_[q0[j], q[:, j]], 3).convert()
        assert np.abs(poly(t) - np.r_[q0[j], q[:, j]]).max() < 1e-9  # really one cubic
        np.testing.assert_allclose(poly.deriv()(t), np.r_[qd0[j], qd[:, j]], atol=1e-6)
        np.testing.assert_allclose(poly.deriv(2)(t[1:]), qdd[:, j], rtol=1e-6, atol=1e-3)


def test_when_target_is_beyond_the_position_limit_expect_limiter_to_stop_short():
    limiter = JointLimiter(IIWA14.position, IIWA14.velocity)
    start = IIWA14.position - 0.01
    q, qd, qdd = interpolate(Interpolation.LINEAR, start, np.zeros(7), start + 0.5, np.ones(7) * 5)
    q, qd, _, clipped = limiter.apply(q, qd, qdd, start, np.zeros(7))
    assert clipped
    assert np.all(q <= IIWA14.position + 1e-12)
    assert np.all(qd <= IIWA14.velocity + 1e-12)
    assert np.all(np.diff(np.vstack((start, q)), axis=0) <= IIWA14.velocity * 0.001 + 1e-12)


def test_when_checking_affine_cycles_from_their_ends_expect_same_answer_as_full_check():
    limiter = JointLimiter(IIWA14.position, IIWA14.velocity)
    rng = np.random.default_rng(RNG_SEED)
    verdicts = set()
    for _ in range(400):
        start = rng.uniform(-1, 1, 7) * IIWA14.position
        q1 = start + rng.normal(size=7) * 0.03
        qd0, qd1 = rng.normal(size=(2, 7)) * 1.2
        q, qd, _ = interpolate(Interpolation.LINEAR, start, qd0, q1, qd1)
        ends, ends_d = q[[0, -1]], qd[[0, -1]]
        full = limiter.passes(q, qd, np.vstack((start, q[:-1])))
        assert limiter.passes_affine(ends, ends_d, start) == full
        verdicts.add(full)
    assert verdicts == {True, False}  # both outcomes were exercised


def _track(config: MatchConfig) -> tuple[np.ndarray, np.ndarray]:
    """Both arms follow a joint-space sine at 70 % of the velocity limits for 2 s."""
    env = MatchEnv(config, seed=0)
    amp = 0.7 * IIWA14.velocity / (2 * np.pi)
    ee, err = [], []
    for k in range(1, 101):
        t = 0.02 * k
        q = env.initial_q + amp * np.sin(2 * np.pi * t)
        qd = amp * 2 * np.pi * np.cos(2 * np.pi * t)
        result = env.step({s: ArmCommand(q, qd) for s in Side})
        ee.append(env.ee_position(Side.LEFT))
        err.append(np.abs(result.observations[Side.LEFT].joint_positions - q).max())
    return np.array(ee), np.array(err)


@pytest.mark.parametrize("interpolation", ["linear", "cubic"])
def test_when_tracking_a_moving_target_expect_fast_control_to_match_the_exact_reference(
    interpolation,
):
    fast, fast_err = _track(MatchConfig(rules_enabled=False, interpolation=interpolation))
    exact, _ = _track(
        MatchConfig(rules_enabled=False, interpolation=interpolation, control="exact")
    )
    assert np.abs(fast - exact).max() < 1e-3  # m: per-cycle M and bias vs per-substep
    assert fast_err[10:].max() < 0.03  # rad: it does follow the target


def test_when_no_command_arrives_expect_the_arm_to_hold_its_position():
    env = MatchEnv(MatchConfig(rules_enabled=False), seed=0)
    start = {s: env.ee_position(s) for s in Side}
    for _ in range(50):
        env.step({})
    settled = {s: env.ee_position(s) for s in Side}
    for _ in range(50):
        result = env.step({})
    for side in Side:
        assert result.events.held[side]
        assert np.linalg.norm(env.ee_position(side) - settled[side]) < 1e-4  # no drift
        assert np.linalg.norm(env.ee_position(side) - start[side]) < 4e-3  # the mallet's sag


@pytest.mark.parametrize("tracking, sag_mm", [("challenge", 2.32), ("ideal", 0.0)])
def test_when_an_arm_holds_at_home_expect_the_mallet_to_sag_by_the_pinned_amount(tracking, sag_mm):
    # The challenge's feed-forward leaves the mallet out: the PD carries its weight with a
    # static error of Kp^-1 J^T m g: settled (4 s), 2.32 mm down at home, 1.8 mm short in x.
    env = MatchEnv(MatchConfig(rules_enabled=False, tracking=tracking), seed=0)
    for _ in range(200):
        env.step({s: ArmCommand(env.initial_q, np.zeros(7)) for s in Side})
    for side in Side:
        sag = 1e3 * (0.1645 - env.ee_position(side)[2])
        assert sag == pytest.approx(sag_mm, abs=0.01)


def test_when_the_feedforward_model_is_built_expect_the_arms_without_their_mallets():
    scene, ff = build_model(), build_feedforward_model()
    mallets = [b for b in range(scene.nbody) if scene.body(b).name.endswith("/" + MALLET_BODY)]
    mallet_mass = float(scene.body_mass[mallets].sum())
    assert len(mallets) == 2 and mallet_mass == pytest.approx(2 * 0.283)
    puck = scene.body_mass[scene.body("puck").id]
    arms = scene.body_mass.sum() - puck - scene.body_mass[0]
    table = sum(scene.body_mass[b] for b in range(1, scene.nbody) if "/" not in scene.body(b).name)
    assert ff.body_mass.sum() == pytest.approx(arms - (table - puck) - mallet_mass)
    # same gravity torques as the scene's arms less exactly the mallets' J^T m g
    env = MatchEnv(MatchConfig(rules_enabled=False), seed=0)
    m, d = env.model, env.data
    mujoco.mj_forward(m, d)
    q, qd = env._q_view.copy(), np.zeros((2, 7))
    _, bias = env._feedforward_terms(q, qd)
    jac = np.zeros((3, m.nv))
    mallet_gravity = np.zeros(m.nv)
    for b in mallets:
        mujoco.mj_jacBodyCom(m, d, jac, None, b)
        mallet_gravity += jac.T @ (m.body_mass[b] * -m.opt.gravity)
    dofs = np.concatenate([env.arm[s].dof for s in Side])
    np.testing.assert_allclose(bias, (d.qfrc_bias - mallet_gravity)[dofs], atol=1e-3)


def test_when_command_is_late_expect_previous_position_with_zero_velocity():
    env = MatchEnv(MatchConfig(rules_enabled=False), seed=0)
    moved = env.initial_q + 0.05
    env.step({s: ArmCommand(moved, np.zeros(7)) for s in Side})
    far = env.initial_q - 0.3
    result = env.step(
        {s: ArmCommand(far, np.zeros(7)) for s in Side}, compute_time={Side.LEFT: 0.025}
    )
    assert result.events.held == {Side.LEFT: True, Side.RIGHT: False}
    for _ in range(30):
        env.step({Side.LEFT: ArmCommand(far, np.zeros(7)), Side.RIGHT: None})
    # the late cycle held the previous set point, later cycles track again
    assert env.report()["arms"]["left"]["held_commands"] == 1


@pytest.mark.parametrize(
    "bad",
    [
        ArmCommand(np.full(7, np.nan), np.zeros(7)),
        ArmCommand(np.zeros(6), np.zeros(6)),
        ArmCommand(np.zeros(7), np.array([0, 0, 0, np.inf, 0, 0, 0])),
    ],
)
def test_when_command_is_malformed_expect_hold_and_count(bad):
    env = MatchEnv(MatchConfig(rules_enabled=False), seed=0)
    q_before = env.data.qpos.copy()
    result = env.step({Side.LEFT: bad, Side.RIGHT: None})
    assert result.events.held[Side.LEFT]
    assert env.report()["arms"]["left"]["invalid_commands"] == 1
    assert np.abs(env.data.qpos - q_before).max() < 1e-3
    assert np.all(np.isfinite(env.data.qpos))


def test_when_tracking_ideal_expect_reported_velocity_filtered_once_per_control_step():
    env = MatchEnv(MatchConfig(rules_enabled=False, tracking="ideal"), seed=0)
    dofs = env.arm[Side.RIGHT].dof
    filtered = np.zeros(7)
    for k in range(20):
        q = env.initial_q + 0.2 * np.sin(0.2 * k)
        result = env.step({s: ArmCommand(q, np.zeros(7)) for s in Side})
        filtered = VELOCITY_FILTER * env.data.qvel[dofs] + (1 - VELOCITY_FILTER) * filtered
        np.testing.assert_allclose(result.observations[Side.RIGHT].joint_velocities, filtered)
    assert np.abs(filtered).max() > 0.1


@pytest.mark.parametrize("control", ["fast", "exact"])
def test_when_joints_accelerate_expect_reported_velocity_to_be_the_per_substep_filter_lagging(
    control, monkeypatch
):
    env = MatchEnv(MatchConfig(rules_enabled=False, control=control), seed=0)
    dofs = env.arm[Side.LEFT].dof
    true = []
    step, step2 = mujoco.mj_step, mujoco.mj_step2

    def record(step_function):
        def wrapped(m, d, *args):
            step_function(m, d, *args)
            true.append(d.qvel[dofs].copy())

        return wrapped

    monkeypatch.setattr(mujoco, "mj_step", record(step))
    monkeypatch.setattr(mujoco, "mj_step2", record(step2))
    filtered = np.zeros(7)
    q = env.initial_q.copy()
    for k in range(1, 6):
        q = q + 0.004 * k  # accelerating
        result = env.step({Side.LEFT: ArmCommand(q, np.full(7, 0.2 * k)), Side.RIGHT: None})
        assert len(true) == 20 * k
        for qd in true[-20:]:
            filtered = VELOCITY_FILTER * qd + (1 - VELOCITY_FILTER) * filtered
        reported = result.observations[Side.LEFT].joint_velocities
        np.testing.assert_allclose(reported, filtered, rtol=1e-9, atol=1e-12)
    assert np.all(reported[:4] < true[-1][:4])  # it lags the accelerating joints


def test_when_a_joint_starts_from_rest_expect_the_filtered_damping_to_overshoot_its_velocity():
    # The PD damps a velocity that lags by 2.65 ms: starting from rest, joint 2 overshoots
    # the commanded speed; with the true velocity damped it stays near the command.
    peaks = {}
    for tracking in ("challenge", "ideal"):
        env = MatchEnv(MatchConfig(rules_enabled=False, tracking=tracking), seed=0)
        q, speed, true = env.initial_q.copy(), 0.0, []
        for _ in range(15):
            speed = min(speed + 0.02 * IIWA14.acceleration[1], 0.6 * IIWA14.velocity[1])
            q = q.copy()
            q[1] += speed * 0.02
            qd = np.zeros(7)
            qd[1] = speed
            env.step({Side.LEFT: ArmCommand(q, qd), Side.RIGHT: None})
            true.append(env.data.qvel[env.arm[Side.LEFT].dof[1]] - speed)
        peaks[tracking] = max(true)
    assert peaks["challenge"] > peaks["ideal"] + 0.01
    assert peaks["challenge"] > 0.1


@pytest.mark.parametrize("mode", [Interpolation.LINEAR, Interpolation.Q_LINEAR])
def test_when_using_the_closed_form_affine_cycle_expect_the_general_path_values(mode):
    limiter = JointLimiter(IIWA14.position, IIWA14.velocity)
    rng = np.random.default_rng(RNG_SEED)
    kp, kd = rng.uniform(100, 1000, 7), rng.uniform(1, 50, 7)
    cycle = AffineCycle(kp, kd, limiter)
    for _ in range(50):
        q0 = rng.uniform(-0.5, 0.5, 7)
        q1 = q0 + rng.normal(size=7) * 0.005
        qd0, qd1 = rng.normal(size=(2, 7)) * 0.3
        a = rng.normal(size=(7, 7))
        mass, bias = a @ a.T + np.eye(7), rng.normal(size=7)
        start, end = np.stack((q0, qd0)), np.stack((q1, qd1))
        result = cycle(mode, start, end, mass, bias)
        q, qd, qdd = interpolate(mode, q0, qd0, q1, qd1)
        act = activations(q, qd, np.broadcast_to(qdd, q.shape), mass, bias, kp, kd)
        assert result is not None
        first, slope, qd_end = result
        np.testing.assert_allclose(first, act[0], rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(first + slope * 0.019, act[-1], rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(qd_end, qd[-1], atol=1e-12)
    near_limit = IIWA14.position - 0.01
    start, end = np.stack((near_limit, np.zeros(7))), np.stack((near_limit + 0.02, np.ones(7)))
    assert cycle(mode, start, end, mass, bias) is None


def test_when_commanded_beyond_a_joint_limit_expect_the_arm_to_stop_inside_it():
    env = MatchEnv(MatchConfig(rules_enabled=False), seed=0)
    beyond = env.initial_q.copy()
    beyond[6] = IIWA14.position[6] + 0.5  # joint 7: nothing else moves, the ee stays put
    start = env.initial_q[6]
    for k in range(1, 151):
        q = env.initial_q.copy()
        q[6] = start + (beyond[6] - start) * min(1.0, k / 100)
        result = env.step({Side.LEFT: ArmCommand(q, np.zeros(7)), Side.RIGHT: None})
        assert abs(result.observations[Side.LEFT].joint_positions[6]) < IIWA14.position[6]
    assert env.report()["arms"]["left"]["limiter_cycles"] > 0
    final = result.observations[Side.LEFT].joint_positions[6]
    assert final > IIWA14.position[6] - 0.1  # it did go as far as the limiter allows

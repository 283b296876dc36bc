"""The two-agent MatchEnv API and its stochasticity (docs/rules_and_penalties.md)."""

from __future__ import annotations

import numpy as np
import pytest
from airhockey_description.frames import BASE_FRAMES, Side
from airhockey_description.types import ArmCommand
from airhockey_sim_bridge.sim.match import MatchConfig, MatchEnv, direct_solref
from airhockey_sim_bridge.sim.noise import DisturbanceConfig, NoiseConfig
from airhockey_sim_bridge.sim.rules import ResetReason

HOLD = dict.fromkeys(Side)


def _noisy_config(steps: int = 45000) -> MatchConfig:
    return MatchConfig(
        steps=steps,
        noise={Side.LEFT: NoiseConfig.paper(), Side.RIGHT: NoiseConfig(latency_steps=(1, 3))},
        disturbance=DisturbanceConfig(
            impulse_probability=0.05,
            impulse_std=0.3,
            damping_scale=(0.5, 2.0),
            rim_damping_scale=(0.8, 1.2),
        ),
    )


def _run(seed: int, steps: int = 300) -> tuple[np.ndarray, list]:
    env = MatchEnv(_noisy_config(), seed=seed)
    rng = np.random.default_rng(0)  # the same commands for every run
    states, observed = [], []
    for k in range(steps):
        wiggle = 0.1 * np.sin(0.1 * k + rng.uniform(0, 0.01))
        result = env.step({s: ArmCommand(env.initial_q + wiggle, np.zeros(7)) for s in Side})
        states.append(env.data.qpos.copy())
        observed.append(result.observations[Side.LEFT].puck_position.copy())
    return np.array(states), observed


def test_when_the_seed_is_the_same_expect_a_bit_identical_match():
    a_states, a_obs = _run(seed=5)
    b_states, b_obs = _run(seed=5)
    assert np.array_equal(a_states, b_states)
    assert np.array_equal(np.array(a_obs), np.array(b_obs))
    c_states, _ = _run(seed=6)
    assert not np.array_equal(a_states, c_states)


def test_when_reset_with_a_puck_state_expect_it_placed_in_world_frame():
    env = MatchEnv(seed=0)
    obs = env.reset(puck_position=[0.3, 0.1], puck_velocity=[-0.5, 0.2, 1.0])
    state = env.puck_state()
    np.testing.assert_allclose(state.position[:2], [0.3, 0.1])
    np.testing.assert_allclose(state.velocity, [-0.5, 0.2, 1.0])
    # each arm sees it in its own robot frame (right arm yawed 180 deg)
    np.testing.assert_allclose(obs[Side.LEFT].puck_position, [1.81, 0.1])
    np.testing.assert_allclose(obs[Side.RIGHT].puck_position, [1.21, -0.1])
    np.testing.assert_allclose(obs[Side.LEFT].puck_velocity, [-0.5, 0.2, 1.0])
    np.testing.assert_allclose(obs[Side.RIGHT].puck_velocity, [0.5, -0.2, 1.0])


def test_when_puck_is_placed_mid_match_expect_score_kept_and_the_foul_timer_restarted():
    env = MatchEnv(MatchConfig(steps=2000), seed=0)
    env.reset(puck_position=[-0.5, 0.0])
    for _ in range(100):
        env.step(HOLD)
    env.rules.score[Side.RIGHT] = 1  # a score the placement must not touch
    assert env.status().fault_timer == pytest.approx(2.0, abs=0.05)
    obs = env.place_puck(np.array([-0.85, 0.42]))
    np.testing.assert_allclose(env.puck_state().position[:2], [-0.85, 0.42])
    np.testing.assert_allclose(env.puck_state().velocity, 0.0)
    np.testing.assert_allclose(obs[Side.LEFT].puck_position, [0.66, 0.42])
    status = env.status()
    assert status.fault_timer == 0.0 and status.fault_side is Side.LEFT
    assert status.score[Side.RIGHT] == 1 and status.step == 100


def test_when_reset_expect_initial_posture_with_the_mallet_at_home():
    env = MatchEnv(seed=0)
    obs = env.reset(seed=1)
    for side in Side:
        np.testing.assert_allclose(env.ee_position(side), [0.65, 0.0, 0.1645], atol=1e-9)
        np.testing.assert_allclose(obs[side].opponent_mallet, [2.37, 0.0, 0.1645], atol=1e-9)
        np.testing.assert_array_equal(obs[side].joint_positions, env.initial_q)


@pytest.mark.parametrize("side", list(Side))
def test_when_reset_with_a_start_side_expect_the_puck_on_that_half(side):
    env = MatchEnv(seed=0)
    for seed in range(10):
        env.reset(seed=seed, start_side=side)
        assert np.sign(env.puck_state().position[0]) == side.sign


def test_when_a_start_is_drawn_onto_a_mallet_expect_it_drawn_again():
    """The arms keep their place across pucks: a serve drawn onto a mallet (which would shoot
    the puck off) is drawn again."""
    env = MatchEnv(MatchConfig(steps=10), seed=0)
    env.reset(seed=0)
    mallet = BASE_FRAMES[Side.LEFT].to_world(env.ee_position(Side.LEFT))[:2]
    draws = iter([mallet + np.array([0.03, 0.0]), np.array([-0.4, 0.1])])
    env.rules.start_position = lambda side, rng: next(draws)
    env.reset(start_side=Side.LEFT)
    assert env.puck_state().position[:2] == pytest.approx([-0.4, 0.1])


def test_when_reset_with_arm_configurations_expect_them_used():
    env = MatchEnv(seed=0)
    q = env.initial_q + 0.05
    obs = env.reset(arm_q={Side.RIGHT: q})
    np.testing.assert_array_equal(obs[Side.RIGHT].joint_positions, q)
    np.testing.assert_array_equal(obs[Side.LEFT].joint_positions, env.initial_q)
    with pytest.raises(ValueError, match="7 finite"):
        env.reset(arm_q={Side.LEFT: np.full(7, np.nan)})


def test_when_tracking_is_lost_expect_held_readings_flagged_untracked():
    config = MatchConfig(
        rules_enabled=False, noise={Side.LEFT: NoiseConfig(tracking_loss_hazard=1e-3)}
    )
    config.noise[Side.RIGHT] = NoiseConfig()
    env = MatchEnv(config, seed=3)
    env.reset(puck_position=[-0.5, 0.0], puck_velocity=[0.0, 0.3])
    lost, readings = [], []
    for _ in range(400):
        obs = env.step(HOLD).observations[Side.LEFT]
        lost.append(not obs.puck_tracked)
        readings.append(obs.puck_position.copy())
    lost = np.array(lost)
    assert 0 < lost.sum() < 100
    for k in np.flatnonzero(lost):
        np.testing.assert_array_equal(readings[k], readings[k - 1])  # the last reading, held
    runs = np.diff(np.flatnonzero(np.diff(np.r_[0, lost.astype(int), 0])))[::2]
    assert set(runs) <= {2, 3, 4}


def test_when_latency_is_set_expect_the_puck_reading_delayed_by_that_many_steps():
    config = MatchConfig(rules_enabled=False)
    config.noise[Side.RIGHT] = NoiseConfig(latency_steps=(3, 3))
    env = MatchEnv(config, seed=0)
    env.reset(puck_position=[0.0, -0.3], puck_velocity=[0.0, 0.5])
    left, right = [], []
    for _ in range(30):
        obs = env.step(HOLD).observations
        left.append(obs[Side.LEFT].puck_position[1])
        right.append(-obs[Side.RIGHT].puck_position[1])  # right frame has y flipped
    np.testing.assert_allclose(right[3:], left[:-3])


def test_when_observation_noise_is_on_expect_its_standard_deviation():
    config = MatchConfig(rules_enabled=False)
    config.noise[Side.LEFT] = NoiseConfig(puck_position_std=0.002, opponent_mallet_std=0.01)
    env = MatchEnv(config, seed=0)
    env.reset(puck_position=[-0.5, 0.0])
    noisy, clean, opp = [], [], []
    for _ in range(400):
        obs = env.step(HOLD).observations
        noisy.append(obs[Side.LEFT].puck_position)
        clean.append(obs[Side.RIGHT].puck_position * [-1, -1] + [3.02, 0.0])
        opp.append(obs[Side.LEFT].opponent_mallet)
    error = np.array(noisy) - np.array(clean)
    assert np.std(error) == pytest.approx(0.002, rel=0.15)
    assert np.std(np.array(opp)[:, 0]) == pytest.approx(0.01, rel=0.15)


def test_when_impulses_are_enabled_expect_the_puck_to_be_kicked():
    quiet = MatchEnv(MatchConfig(rules_enabled=False), seed=0)
    kicked = MatchEnv(
        MatchConfig(
            rules_enabled=False,
            disturbance=DisturbanceConfig(impulse_probability=0.2, impulse_std=0.2),
        ),
        seed=0,
    )
    for env in (quiet, kicked):
        env.reset(puck_position=[-0.5, 0.0])
        for _ in range(50):
            env.step(HOLD)
    assert np.all(quiet.puck_state().velocity == 0)
    assert np.linalg.norm(kicked.puck_state().velocity[:2]) > 0.01


def test_when_damping_is_perturbed_expect_a_different_decay():
    env = MatchEnv(
        MatchConfig(rules_enabled=False, disturbance=DisturbanceConfig(damping_scale=(2.0, 2.0))),
        seed=0,
    )
    env.reset(puck_position=[-0.5, -0.2], puck_velocity=[0.0, 0.2])
    for _ in range(50):
        result = env.step(HOLD)
    assert result.puck_world.velocity[1] / 0.2 == pytest.approx(np.exp(-1.0), rel=1e-2)


def test_when_commands_reach_the_sim_expect_time_and_step_to_advance():
    env = MatchEnv(seed=0)
    for k in range(1, 4):
        result = env.step(HOLD)
        assert result.game.step == k
        assert result.observations[Side.LEFT].step == k
        assert result.observations[Side.LEFT].time == pytest.approx(0.02 * k)


def test_when_reset_without_a_seed_expect_a_new_placement_and_a_reproducible_sequence():
    def placements(env: MatchEnv) -> list[np.ndarray]:
        env.reset(seed=11)
        out = [env.puck_state().position.copy()]
        for _ in range(3):
            env.reset()
            out.append(env.puck_state().position.copy())
        return out

    first = placements(MatchEnv(seed=0))
    assert len({tuple(p) for p in first}) == 4  # each match starts differently
    np.testing.assert_array_equal(first, placements(MatchEnv(seed=99)))


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"puck_position": [1.2, 0.0]}, "off the table"),
        ({"puck_position": [0.0, np.inf]}, "finite"),
        ({"puck_position": [0.0, 0.0], "puck_velocity": [1.0]}, "2 or 3"),
        ({"arm_q": {Side.LEFT: np.zeros(5)}}, "7 finite"),
    ],
)
def test_when_reset_gets_bad_values_expect_a_clear_error_and_the_match_untouched(kwargs, message):
    env = MatchEnv(seed=0)
    env.step(HOLD)
    before = env.data.qpos.copy()
    with pytest.raises(ValueError, match=message):
        env.reset(**kwargs)
    np.testing.assert_array_equal(env.data.qpos, before)
    assert env.status().step == 1


def test_when_commands_are_not_numbers_or_times_are_nonsense_expect_hold_not_crash():
    env = MatchEnv(seed=0)
    result = env.step(
        {Side.LEFT: "go", Side.RIGHT: ArmCommand([[1, 2], [3]], np.zeros(7))},
        compute_time={Side.LEFT: float("nan"), Side.RIGHT: -1.0},
    )
    assert result.events.held == {Side.LEFT: True, Side.RIGHT: True}
    report = env.report()["arms"]
    assert report["left"]["invalid_commands"] == 1 and report["right"]["invalid_commands"] == 1
    assert report["left"]["computation_time"]["mean_s"] == 0.0


def test_when_rim_damping_is_perturbed_expect_a_livelier_bounce():
    def rebound(scale: float) -> float:
        env = MatchEnv(
            MatchConfig(
                rules_enabled=False,
                disturbance=DisturbanceConfig(rim_damping_scale=(scale, scale)),
            ),
            seed=0,
        )
        env.reset(puck_position=[0.0, 0.3], puck_velocity=[0.0, 1.0])
        vy = [env.step(HOLD).puck_world.velocity[1] for _ in range(30)]
        return -min(vy) / max(vy)

    assert rebound(0.2) > rebound(1.0) + 0.1


def test_when_rim_solref_is_written_in_direct_form_expect_the_same_bounce():
    # The disturbance scales the damping of the rims' direct-form solref; unscaled, that form
    # must be the standard (0.0075 s, 0.1) contact itself.
    def rebound(direct: bool) -> np.ndarray:
        env = MatchEnv(MatchConfig(rules_enabled=False), seed=0)
        m = env.model
        rims = [i for i in range(m.npair) if m.geom_priority[m.pair_geom2[i]] == 1]
        if direct:
            m.pair_solref[rims] = direct_solref(m.pair_solref[rims], m.opt.timestep)
        env.reset(puck_position=[0.0, 0.3], puck_velocity=[0.5, 2.0])
        return np.array([env.step(HOLD).puck_world.velocity for _ in range(20)])

    np.testing.assert_allclose(rebound(True), rebound(False), rtol=0, atol=1e-6)


def test_when_the_puck_is_absurdly_fast_in_the_sim_expect_an_out_of_bounds_reset():
    env = MatchEnv(seed=0)
    env.reset(puck_position=[0.0, 0.0], puck_velocity=[0.0, 150.0])
    result = env.step(HOLD)
    assert result.events.reset_reason is ResetReason.OUT_OF_BOUNDS
    assert result.game.score == {Side.LEFT: 0, Side.RIGHT: 0}
    assert abs(result.puck_world.position[1]) < 0.4  # a new puck, back on the table


def test_when_observations_are_modified_by_the_caller_expect_the_sim_unaffected():
    config = MatchConfig(rules_enabled=False)
    config.noise[Side.RIGHT] = NoiseConfig(latency_steps=(2, 2), tracking_loss_hazard=1e-3)
    reference, scribbled = MatchEnv(config, seed=4), MatchEnv(config, seed=4)
    for env in (reference, scribbled):
        env.reset(puck_position=[0.2, 0.1], puck_velocity=[0.3, -0.2])
    for k in range(60):
        command = {
            s: ArmCommand(reference.initial_q + 0.02 * np.sin(0.2 * k), np.zeros(7)) for s in Side
        }
        expected = reference.step(command).observations
        got = scribbled.step(command).observations
        for side in Side:
            for name in ("puck_position", "puck_velocity", "joint_positions", "joint_velocities"):
                np.testing.assert_array_equal(
                    getattr(got[side], name), getattr(expected[side], name)
                )
                getattr(got[side], name)[:] = 99.0  # a careless consumer

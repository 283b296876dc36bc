"""Bridge messages: robot frames, stamps, game state and report mapping, parameters, reset input."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from airhockey_description.frames import BASE_FRAMES, Side
from airhockey_sim_bridge.sim.match import MatchConfig, MatchEnv
from geometry_msgs.msg import Point, Vector3

from airhockey_msgs.msg import GameState, MatchReport
from airhockey_msgs.srv import ResetMatch
from airhockey_sim_bridge import conversions as conv
from airhockey_sim_bridge.config import PARAMETERS, ConfigError, bridge_config

YAML = Path(__file__).resolve().parent.parent / "src/airhockey_sim_bridge/config/sim_bridge.yaml"


@pytest.fixture(scope="module")
def env() -> MatchEnv:
    env = MatchEnv(MatchConfig(steps=100), seed=4)
    env.reset(puck_position=np.array([-0.4, 0.2]), puck_velocity=np.array([0.5, -0.3]))
    return env


def test_when_time_is_a_float_sum_of_steps_expect_exact_nanosecond_stamp():
    t = sum([0.001] * 30_000)  # 30 s accumulated the way the physics does
    ns = conv.stamp_ns(t)
    assert ns == 30_000_000_000
    stamp = conv.to_time(ns)
    assert (stamp.sec, stamp.nanosec) == (30, 0)
    assert conv.from_time(conv.to_time(1_020_000_000)) == 1_020_000_000


def test_when_puck_is_published_expect_each_arms_robot_frame(env):
    obs = env._observe()
    world = env.puck_state().position
    for side in Side:
        msg = conv.puck_msg(obs[side], side, conv.to_time(0))
        expected = BASE_FRAMES[side].to_robot(np.array([world[0], world[1], 0.0]))
        assert msg.header.frame_id == f"{side.value}/base"
        np.testing.assert_allclose([msg.position.x, msg.position.y, msg.position.z], expected)
        vx, vy = BASE_FRAMES[side].vec_to_robot(np.array([0.5, -0.3, 0.0]))[:2]
        assert (msg.velocity.x, msg.velocity.y) == pytest.approx((vx, vy))
        assert msg.tracked


def test_when_joint_state_is_published_expect_named_joints_and_filtered_velocities(env):
    obs = env._observe()[Side.RIGHT]
    msg = conv.joint_state_msg(obs, conv.to_time(20_000_000))
    assert list(msg.name) == [f"joint{i}" for i in range(1, 8)]
    np.testing.assert_array_equal(msg.position, obs.joint_positions)
    np.testing.assert_array_equal(msg.velocity, obs.joint_velocities)
    assert msg.header.stamp.nanosec == 20_000_000


def test_when_game_state_is_converted_expect_sides_and_reasons_as_constants(env):
    status = env.status()
    status.fault_side = Side.LEFT
    status.score[Side.RIGHT] = 2
    msg = conv.game_state_msg(status, conv.to_time(0))
    assert msg.fault_side == GameState.SIDE_LEFT
    assert msg.score_right == 2
    assert msg.last_reset_reason == GameState.RESET_MATCH_START


def test_when_report_is_converted_expect_winner_scores_and_full_json(env):
    report = env.report()
    report["winner"] = "right"
    msg = conv.match_report_msg(report, conv.to_time(0))
    assert msg.winner == MatchReport.WINNER_RIGHT
    assert msg.steps == report["steps"]
    assert json.loads(msg.report_json) == report


def reset_request(**fields) -> ResetMatch.Request:
    request = ResetMatch.Request(place_puck=True, start_side=0)
    request.puck_position = Point(x=fields.get("x", -0.3), y=fields.get("y", 0.1))
    request.puck_velocity = Vector3(x=fields.get("vx", 1.0), y=0.5)
    return request


def test_when_reset_request_is_valid_expect_world_puck_placement():
    kwargs = conv.reset_arguments(reset_request())
    np.testing.assert_array_equal(kwargs["puck_position"], [-0.3, 0.1])
    np.testing.assert_array_equal(kwargs["puck_velocity"], [1.0, 0.5])


@pytest.mark.parametrize(
    ("fields", "words"),
    [({"x": math.nan}, "finite"), ({"vx": math.inf}, "finite"), ({"x": 1.2}, "off the table")],
)
def test_when_reset_request_is_bad_expect_clear_refusal(fields, words):
    with pytest.raises(ValueError, match=words):
        conv.reset_arguments(reset_request(**fields))
    with pytest.raises(ValueError, match="start_side"):
        conv.reset_arguments(ResetMatch.Request(start_side=5))


def test_when_default_yaml_is_read_expect_exactly_the_parameter_table():
    params = yaml.safe_load(YAML.read_text())["/**"]["ros__parameters"]

    def flat(tree: dict, prefix: str = "") -> dict:
        out = {}
        for key, value in tree.items():
            if isinstance(value, dict):
                out.update(flat(value, f"{prefix}{key}."))
            else:
                out[prefix + key] = value
        return out

    assert flat(params) == {p.name: p.default for p in PARAMETERS}
    assert bridge_config(flat(params)) == bridge_config()


def test_when_noise_parameters_are_set_expect_them_in_that_arms_match_config():
    cfg = bridge_config(
        {"noise.right.puck_position_std": 0.002, "noise.right.latency_steps": [1, 3]}
    )
    assert cfg.match.noise[Side.RIGHT].puck_position_std == 0.002
    assert cfg.match.noise[Side.RIGHT].latency_steps == (1, 3)
    assert not cfg.match.noise[Side.LEFT].enabled


@pytest.mark.parametrize(
    ("overrides", "words"),
    [
        ({"mode": "fast"}, "mode"),
        ({"real_time_factor": 0.0}, "real_time_factor"),
        ({"lockstep_timeout": math.nan}, "lockstep_timeout"),
        ({"match_steps": 0}, "match_steps"),
        ({"controlled_arms": ["left", "middle"]}, "controlled_arms"),
        ({"noise.left.latency_steps": [3, 1]}, "latency_steps"),
        ({"disturbance.impulse_probability": 2.0}, "impulse_probability"),
        ({"interpolation": "quintic"}, "interpolation"),
        ({"sead": 1}, "unknown"),
    ],
)
def test_when_parameter_is_bad_expect_one_line_config_error(overrides, words):
    with pytest.raises(ConfigError, match=words) as info:
        bridge_config(overrides)
    assert "\n" not in str(info.value)


def test_when_a_message_is_reused_expect_every_field_rewritten_and_the_frame_kept():
    env = MatchEnv(MatchConfig(steps=100), seed=4)
    first = env.reset(puck_position=np.array([-0.4, 0.2]), puck_velocity=np.array([0.5, -0.3]))
    second = env.reset(puck_position=np.array([0.3, -0.1]), puck_velocity=np.array([0.0, 0.0]))
    for side in Side:
        out = conv.puck_msg(first[side], side, conv.to_time(0))
        again = conv.puck_msg(second[side], side, conv.to_time(20_000_000), out)
        fresh = conv.puck_msg(second[side], side, conv.to_time(20_000_000))
        assert again is out and again == fresh
        joints = conv.joint_state_msg(first[side], conv.to_time(0))
        assert conv.joint_state_msg(second[side], conv.to_time(5), joints) == (
            conv.joint_state_msg(second[side], conv.to_time(5))
        )
        opp = conv.opponent_msg(first[side], side, conv.to_time(0))
        assert conv.opponent_msg(second[side], side, conv.to_time(5), opp) == (
            conv.opponent_msg(second[side], side, conv.to_time(5))
        )

"""Constraint monitor, penalty points and the per-arm report (docs/rules_and_penalties.md)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from airhockey_description.frames import Side
from airhockey_description.limits import IIWA14
from airhockey_description.types import ArmCommand
from airhockey_sim_bridge.sim.match import MatchConfig, MatchEnv
from airhockey_sim_bridge.sim.monitor import (
    POINTS,
    ConstraintMonitor,
    Violation,
    computation_time_points,
    violations,
)

GOOD_Q = np.array([0.0, -0.2, 0.0, -1.84, 0.0, 0.97, 0.0])
GOOD_EE = np.array([0.65, 0.0, 0.1645])
GOOD_LINKS = np.array([0.6, 0.4])
REST = np.zeros(7)


def _check(q=GOOD_Q, qd=REST, ee=GOOD_EE, links=GOOD_LINKS) -> list[Violation]:
    return violations(q[None], np.asarray(qd)[None], ee[None], links[None])[0]


def test_when_state_is_inside_all_bounds_expect_no_violation():
    assert _check() == []


@pytest.mark.parametrize(
    ("kwargs", "expected"),
    [
        ({"q": GOOD_Q + np.r_[0, 0, 0, 0, 0, 0, 0.96 * 3.05433]}, Violation.JOINT_POSITION),
        ({"qd": np.r_[0, 0.96 * IIWA14.velocity[1], 0, 0, 0, 0, 0]}, Violation.JOINT_VELOCITY),
        ({"ee": np.array([0.58, 0.0, 0.1645])}, Violation.END_EFFECTOR),
        ({"ee": np.array([0.8, -0.48, 0.1645])}, Violation.END_EFFECTOR),
        ({"ee": np.array([0.8, 0.0, 0.19])}, Violation.END_EFFECTOR),
        ({"ee": np.array([0.8, 0.0, 0.14])}, Violation.END_EFFECTOR),
        ({"links": np.array([0.24, 0.4])}, Violation.LINK_HEIGHT),  # elbow
        ({"links": np.array([0.6, 0.25])}, Violation.LINK_HEIGHT),  # wrist
    ],
)
def test_when_one_bound_is_broken_expect_exactly_that_violation(kwargs, expected):
    assert _check(**kwargs) == [expected]


def test_when_joint_is_just_inside_95_percent_expect_no_violation():
    q = GOOD_Q.copy()
    q[1] = -0.949 * IIWA14.position[1]
    assert _check(q=q) == []


def test_when_a_violation_repeats_within_an_episode_expect_points_once_per_episode():
    monitor = ConstraintMonitor()
    for _ in range(500):
        monitor.record([Violation.END_EFFECTOR, Violation.JOINT_VELOCITY], 0.001)
    assert (
        monitor.penalty_points == POINTS[Violation.END_EFFECTOR] + POINTS[Violation.JOINT_VELOCITY]
    )
    for _ in range(250):
        monitor.record([Violation.END_EFFECTOR], 0.001)
    assert monitor.penalty_points == 2 * POINTS[Violation.END_EFFECTOR] + 1.0
    summary = monitor.summary()
    assert summary["violations"]["end_effector"] == 750
    assert summary["penalised_episodes"]["end_effector"] == 2


@pytest.mark.parametrize(
    ("times", "points"),
    [
        ([0.005] * 10, 0.0),
        ([0.005] * 9 + [0.021], 0.5),
        ([0.005] * 9 + [0.15], 1.0),
        ([0.005] * 9 + [0.25], 2.0),
        ([0.021] * 10, 2.0),  # mean above 20 ms
    ],
)
def test_when_scoring_computation_time_expect_the_spec_table(times, points):
    assert computation_time_points(times) == points


def test_when_an_episode_has_a_slow_step_expect_its_points_at_the_episode_end():
    monitor = ConstraintMonitor()
    for k in range(1000):
        monitor.record([], 0.15 if k == 10 else 0.002)
    assert monitor.penalty_points == 1.0
    assert monitor.compute_time_max == pytest.approx(0.15)
    assert monitor.summary()["violations"]["computation_time"] == 1


def test_when_an_arm_is_driven_near_its_joint_limit_in_the_sim_expect_it_penalised():
    env = MatchEnv(MatchConfig(rules_enabled=False), seed=0)
    q = env.initial_q.copy()
    q[0] = 0.97 * IIWA14.position[0]
    target = {Side.RIGHT: ArmCommand(q, np.zeros(7)), Side.LEFT: None}
    q_path = np.linspace(env.initial_q, q, 150)
    for qi in q_path:
        env.step({Side.RIGHT: ArmCommand(qi, np.zeros(7)), Side.LEFT: None})
    for _ in range(20):
        env.step(target)
    report = env.report()
    right, left = report["arms"]["right"], report["arms"]["left"]
    assert right["violations"]["joint_position"] > 0
    assert right["penalty_points"] >= 2.0
    assert left["penalty_points"] == 0.0


def test_when_a_match_is_reported_expect_json_with_the_spec_fields():
    env = MatchEnv(MatchConfig(steps=10), seed=0)
    for _ in range(10):
        env.step({}, compute_time={Side.LEFT: 0.004, Side.RIGHT: 0.006})
    report = json.loads(json.dumps(env.report()))
    assert report["winner"] == "draw" and report["match_over"] is True
    for side in ("left", "right"):
        arm = report["arms"][side]
        assert set(arm) >= {"score", "goals", "faults", "penalty_points", "violations"}
        assert set(arm["violations"]) == {v.value for v in Violation}
    assert report["arms"]["left"]["computation_time"]["mean_s"] == pytest.approx(0.004)
    assert report["arms"]["right"]["computation_time"]["max_s"] == pytest.approx(0.006)

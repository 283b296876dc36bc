"""Tactic selection of the scripted baseline: each tactic is entered in its situation."""

from __future__ import annotations

import numpy as np
import pytest
from airhockey_description.frames import BASE_OFFSET_X
from airhockey_description.limits import N_JOINTS
from airhockey_description.types import Strategy
from airhockey_policy.baseline.agent import BaselinePolicy
from airhockey_policy.baseline.predictor import CONTROL_DT, PuckPredictor, PuckState
from airhockey_policy.baseline.tactics import (
    Tactic,
    TacticConfig,
    TacticMachine,
    assess,
    choose_tactic,
)
from arm_observations import still_puck_obs

CONFIG = TacticConfig()
PREDICTOR = PuckPredictor()


def _situation(x: float, y: float, vx: float = 0.0, vy: float = 0.0, slow_steps: int = 10):
    puck = PuckState(np.array([x, y]), np.array([vx, vy]))
    return assess(puck, slow_steps, PREDICTOR, CONFIG)


def test_when_puck_is_static_in_range_expect_smash():
    assert choose_tactic(_situation(1.0, 0.1), CONFIG) is Tactic.SMASH


def test_when_static_puck_has_not_been_slow_long_enough_expect_no_smash():
    assert choose_tactic(_situation(1.0, 0.1, slow_steps=3), CONFIG) is Tactic.READY


def test_when_puck_approaches_expect_defend():
    assert (
        choose_tactic(_situation(2.0, 0.1, vx=-1.5, vy=0.2, slow_steps=0), CONFIG) is Tactic.DEFEND
    )


def test_when_puck_arrives_in_under_5_steps_expect_no_defend():
    s = _situation(1.0, 0.0, vx=-2.0)  # reaches the defend line in ~0.05 s
    assert choose_tactic(s, CONFIG) is not Tactic.DEFEND


@pytest.mark.parametrize("xy", [(1.0, 0.48), (0.62, 0.45), (1.2, -0.47)])
def test_when_puck_is_stuck_at_wall_or_corner_expect_prepare(xy):
    assert choose_tactic(_situation(*xy), CONFIG) is Tactic.PREPARE


def test_when_puck_is_on_opponent_half_expect_ready():
    assert choose_tactic(_situation(BASE_OFFSET_X + 0.4, 0.0), CONFIG) is Tactic.READY


def test_when_puck_moves_away_fast_expect_ready():
    assert choose_tactic(_situation(1.2, 0.0, vx=1.5, slow_steps=0), CONFIG) is Tactic.READY


def test_when_situation_changes_expect_switch_only_after_min_dwell():
    machine = TacticMachine(CONFIG)
    smash, defend = _situation(1.0, 0.1), _situation(2.0, 0.1, vx=-1.5, slow_steps=0)
    assert machine.step(smash) is Tactic.SMASH  # no dwell after a reset
    steps = 0
    while machine.step(defend) is Tactic.SMASH:
        steps += 1
        assert steps < 100
    assert steps + 1 == CONFIG.min_dwell_steps


def _run(policy: BaselinePolicy, track) -> list[Tactic]:
    policy.reset(still_puck_obs(track[0], 0))
    out = []
    for k, xy in enumerate(track):
        cmd = policy.act(still_puck_obs(xy, k))
        assert cmd.strategy is Strategy.BASELINE and np.all(np.isfinite(cmd.position))
        out.append(policy.tactic)
    return out


@pytest.fixture(scope="module")
def policy() -> BaselinePolicy:
    return BaselinePolicy()


def test_when_observing_static_puck_in_range_expect_policy_enters_smash(policy):
    tactics = _run(policy, [(1.05, -0.1)] * 30)
    assert Tactic.SMASH in tactics


def _shot(position, velocity, steps: int) -> list[np.ndarray]:
    """Puck positions per control step of a free shot, as the predictor's model moves it."""
    state = PuckState(np.array(position), np.array(velocity))
    track = []
    for _ in range(steps):
        track.append(state.position)
        state = PREDICTOR.propagate(state, CONTROL_DT)
    return track


def test_when_observing_approaching_puck_expect_policy_enters_defend(policy):
    tactics = _run(policy, _shot([2.3, 0.05], [-1.4, 0.1], 40))
    assert Tactic.DEFEND in tactics[:30]


def test_when_observing_puck_at_wall_expect_policy_enters_prepare(policy):
    tactics = _run(policy, [(0.9, 0.487)] * 30)
    assert Tactic.PREPARE in tactics and Tactic.SMASH not in tactics


def test_when_joint_reading_is_nan_expect_last_target_is_kept(policy):
    policy.reset(still_puck_obs((1.05, 0.0), 0))
    first = policy.act(still_puck_obs((1.05, 0.0), 1)).position
    held = policy.act(still_puck_obs((1.05, 0.0), 2, q=np.full(N_JOINTS, np.nan))).position
    np.testing.assert_array_equal(first, held)


def test_when_locked_expect_no_switch_whatever_the_situation():
    machine = TacticMachine(CONFIG)
    defend, ready = _situation(2.0, 0.1, vx=-1.5, slow_steps=0), _situation(2.3, 0.0, vx=1.0)
    assert machine.step(defend) is Tactic.DEFEND
    for _ in range(3 * CONFIG.min_dwell_steps):
        assert machine.step(ready, locked=True) is Tactic.DEFEND
    assert machine.step(ready) is Tactic.READY


def test_when_puck_is_about_to_arrive_expect_the_block_swing_carried_through(policy):
    """DEFEND's 'at least 5 steps away' starts a defence; it must not abort the swing."""
    track = _shot([2.0, 0.05], [-1.5, 0.0], 100)
    tactics = _run(policy, track)
    first = tactics.index(Tactic.DEFEND)
    arrival = next(k for k, xy in enumerate(track) if xy[0] <= CONFIG.defend_line_x)
    # Plain rules would drop DEFEND once the crossing is under 5 steps away; the swing holds it.
    assert all(t is Tactic.DEFEND for t in tactics[first : arrival + 1])

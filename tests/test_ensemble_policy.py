"""EnsemblePolicy behaviour over short scripted puck tracks, with interface fakes of the three
strategy models (tests/ensemble_fakes.py) instead of trained DreamerV3 checkpoints."""

import numpy as np
import pytest
from airhockey_description.types import Strategy
from airhockey_policy.ensemble.policy import EnsembleConfig, EnsemblePolicy
from airhockey_policy.ensemble.rules import RuleConfig
from ensemble_fakes import FakeMember, fake_members, make_obs

MOUTH = 0.974


def _ensemble(match_steps: int = 3000, config: EnsembleConfig | None = None):
    members = fake_members()
    policy = EnsemblePolicy(
        members[Strategy.BALANCED],
        members[Strategy.AGGRESSIVE],
        members[Strategy.DEFENSIVE],
        match_steps=match_steps,
        config=config,
    )
    return policy, members


def _concede(policy: EnsemblePolicy, step: int, next_puck: float = -0.4) -> int:
    """Puck shot into the own goal, then a new puck placed; returns the next step index."""
    policy.act(make_obs(-0.5, vx=-2.0, step=step))
    policy.act(make_obs(-MOUTH + 0.03, vx=-2.0, step=step + 1))
    policy.act(make_obs(next_puck, step=step + 2))
    return step + 3


def _score(policy: EnsemblePolicy, step: int, next_puck: float = 0.4) -> int:
    policy.act(make_obs(0.5, vx=2.0, step=step))
    policy.act(make_obs(MOUTH - 0.03, vx=2.0, step=step + 1))
    policy.act(make_obs(next_puck, step=step + 2))
    return step + 3


def test_when_stepped_expect_every_member_acts_on_every_cycle():
    policy, members = _ensemble()
    policy.reset(make_obs(0.3, step=0))
    for step in range(5):
        policy.act(make_obs(0.3 + 0.01 * step, vx=0.5, step=step))
    for member in members.values():
        assert member.acts == [0, 1, 2, 3, 4]


def test_when_match_starts_expect_balanced_and_its_target():
    policy, members = _ensemble()
    policy.reset(make_obs(0.3, step=0))
    command = policy.act(make_obs(0.3, step=0))
    assert policy.active is Strategy.BALANCED
    assert command.strategy is Strategy.BALANCED
    np.testing.assert_allclose(command.position, members[Strategy.BALANCED].raw_target)


def test_when_act_is_called_without_reset_expect_a_match_start():
    policy, members = _ensemble()
    policy.act(make_obs(0.3, step=0))
    assert all(member.resets == [0] for member in members.values())
    assert policy.estimate.score == (0, 0)


def test_when_puck_resets_expect_all_members_reset():
    policy, members = _ensemble()
    policy.reset(make_obs(0.3, step=0))
    policy.act(make_obs(0.3, step=0))
    _score(policy, 1)
    for member in members.values():
        assert member.resets == [0, 3]


def test_when_tracking_jump_without_new_puck_expect_no_reset():
    policy, members = _ensemble()
    policy.reset(make_obs(0.3, step=0))
    policy.act(make_obs(0.3, vx=1.0, step=0))
    policy.act(make_obs(0.6, vx=1.0, step=1))  # held readings catching up: moving, not at rest
    assert members[Strategy.BALANCED].resets == [0]


def test_when_a_goal_is_conceded_expect_aggressive_at_once_at_the_reset():
    policy, _ = _ensemble()
    policy.reset(make_obs(-0.3, step=0))
    policy.act(make_obs(-0.3, step=0))
    _concede(policy, 1)
    assert policy.estimate.score == (0, 1)
    assert policy.active is Strategy.AGGRESSIVE


def test_when_scoring_twice_and_puck_starts_on_own_half_expect_defensive():
    policy, _ = _ensemble()
    policy.reset(make_obs(0.3, step=0))
    policy.act(make_obs(0.3, step=0))
    step = _score(policy, 1)
    assert policy.active is Strategy.BALANCED  # lead 1
    _score(policy, step, next_puck=-0.4)
    assert policy.estimate.score == (2, 0)
    assert policy.active is Strategy.DEFENSIVE


def test_when_defensive_and_puck_leaves_its_reach_expect_balanced():
    policy, _ = _ensemble()
    policy.reset(make_obs(0.3, step=0))
    policy.act(make_obs(0.3, step=0))
    step = _score(policy, _score(policy, 1), next_puck=-0.4)
    assert policy.active is Strategy.DEFENSIVE
    policy.act(make_obs(-0.12, vx=1.0, step=step))
    assert policy.active is Strategy.DEFENSIVE
    policy.act(make_obs(-0.08, vx=1.0, step=step + 1))  # world x >= -0.1, leaving: safe
    assert policy.active is Strategy.BALANCED


def test_when_tie_enters_last_fifth_expect_switch_only_at_a_safe_moment():
    policy, _ = _ensemble(match_steps=100)
    policy.reset(make_obs(-0.3, step=0))
    for step in range(80):
        policy.act(make_obs(-0.3, step=step))
    # Tie in the last 20 %: aggressive is wanted, but the puck sits on the own half.
    for step in range(80, 85):
        policy.act(make_obs(-0.3, vx=-0.1, step=step))
    assert policy.active is Strategy.BALANCED
    policy.act(make_obs(0.05, vx=0.8, step=85))  # near the centre, moving away
    assert policy.active is Strategy.AGGRESSIVE


def test_when_switching_mid_play_expect_ema_to_continue_from_the_last_target():
    policy, members = _ensemble(match_steps=100)
    policy.reset(make_obs(0.5, step=0))
    last = None
    for step in range(80):
        last = policy.act(make_obs(0.5, step=step)).position
    command = policy.act(make_obs(0.5, vx=-0.1, step=80))  # far and slow: safe
    assert command.strategy is Strategy.AGGRESSIVE
    np.testing.assert_allclose(members[Strategy.AGGRESSIVE].seeds[-1], last)
    expected = 0.75 * last + 0.25 * members[Strategy.AGGRESSIVE].raw_target
    np.testing.assert_allclose(command.position, expected)


def test_when_expected_penalty_exceeds_the_limit_expect_aggressive_disabled():
    # 5 points per 500 steps = 0.01 per aggressive step; a limit of 0.05 trips after 6 steps.
    config = EnsembleConfig(rules=RuleConfig(aggressive_penalty_limit=0.05))
    policy, _ = _ensemble(config=config)
    policy.reset(make_obs(-0.3, step=0))
    policy.act(make_obs(-0.3, step=0))
    step = _concede(policy, 1)
    assert policy.active is Strategy.AGGRESSIVE
    for i in range(8):
        policy.act(make_obs(0.05, vx=0.8, step=step + i))
    assert policy.estimate.penalty > 0.05
    assert policy.active is Strategy.BALANCED


def test_when_output_expect_strategy_is_the_active_one():
    policy, members = _ensemble()
    policy.reset(make_obs(-0.3, step=0))
    policy.act(make_obs(-0.3, step=0))
    _concede(policy, 1)
    command = policy.act(make_obs(-0.4, step=4))
    assert command.strategy is Strategy.AGGRESSIVE is policy.active
    assert members[Strategy.AGGRESSIVE].acts[-1] == 4
    # Steps 0-2 balanced; the reset at step 3 switched at once; step 4 aggressive too.
    assert policy.steps_played == {
        Strategy.BALANCED: 3,
        Strategy.AGGRESSIVE: 2,
        Strategy.DEFENSIVE: 0,
    }
    assert policy.switches == 1


def test_when_a_member_lacks_smoothing_handover_expect_type_error():
    class NoHandover:
        def reset(self, obs):
            pass

        def act(self, obs):
            raise AssertionError("never called")

    members = fake_members()
    with pytest.raises(TypeError, match="defensive"):
        EnsemblePolicy(members[Strategy.BALANCED], members[Strategy.AGGRESSIVE], NoHandover())


def test_when_match_steps_is_not_positive_expect_value_error():
    member = FakeMember(Strategy.BALANCED, (0.8, 0.0))
    with pytest.raises(ValueError, match="match_steps"):
        EnsemblePolicy(member, member, member, match_steps=0)

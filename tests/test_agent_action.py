"""Action pipeline (docs/agent.md#action): EMA 0.75 on the normalised action, then workspace."""

from __future__ import annotations

import numpy as np
import pytest
from airhockey_description.types import Strategy
from airhockey_policy.agent.action import ActionFilter, denormalise, normalise


def test_when_actions_arrive_expect_ema_with_keep_factor_075():
    f = ActionFilter(Strategy.BALANCED)
    f.reset(None)
    np.testing.assert_allclose(f.smooth([1.0, -1.0]), [1.0, -1.0])  # first action passes
    np.testing.assert_allclose(f.smooth([0.0, 0.0]), [0.75, -0.75])
    np.testing.assert_allclose(f.smooth([0.0, 1.0]), [0.5625, -0.3125])


@pytest.mark.parametrize(
    ("strategy", "corner"),
    [
        (Strategy.BALANCED, (0.59915, -0.46585)),
        (Strategy.AGGRESSIVE, (0.58415, -0.47085)),
        (Strategy.DEFENSIVE, (0.59665, -0.46585)),
    ],
)
def test_when_action_is_a_corner_expect_the_strategys_workspace_corner(strategy, corner):
    np.testing.assert_allclose(denormalise(np.array([-1.0, -1.0]), strategy), corner)
    high = denormalise(np.array([1.0, 1.0]), strategy)
    assert high[0] == pytest.approx(1.365 if strategy is Strategy.DEFENSIVE else 1.36)


def test_when_filter_is_seeded_with_mallet_expect_target_starts_there():
    f = ActionFilter(Strategy.DEFENSIVE)
    f.reset(np.array([0.8, 0.1]))
    cmd = f(normalise(np.array([0.8, 0.1]), Strategy.DEFENSIVE))
    np.testing.assert_allclose(cmd.position, [0.8, 0.1], atol=1e-12)
    assert cmd.strategy is Strategy.DEFENSIVE


def test_when_action_is_nan_or_out_of_range_expect_hold_or_clip():
    f = ActionFilter(Strategy.BALANCED)
    f.reset(None)
    f.smooth([0.2, 0.2])
    np.testing.assert_allclose(f.smooth([np.nan, 0.0]), [0.2, 0.2])  # held
    np.testing.assert_allclose(f.smooth([5.0, -5.0]), [0.4, -0.1])  # clipped to +-1 first


def test_when_action_has_wrong_size_expect_clear_error():
    with pytest.raises(ValueError, match="2 values"):
        ActionFilter(Strategy.BALANCED).smooth([0.1, 0.2, 0.3])


def test_when_target_is_reachable_in_one_step_expect_invert_lands_on_it():
    f = ActionFilter(Strategy.BALANCED)
    f.reset(np.array([0.8, 0.0]))
    target = np.array([0.82, 0.05])  # close: the inverted raw action stays inside [-1, 1]
    raw = f.invert(target)
    assert np.all(np.abs(raw) < 1.0)
    np.testing.assert_allclose(f(raw).position, target, atol=1e-12)


def test_when_target_is_far_expect_invert_clipped_and_smoothing_moves_towards_it():
    f = ActionFilter(Strategy.BALANCED)
    f.reset(np.array([0.7, -0.3]))
    target = np.array([1.3, 0.4])
    before = np.linalg.norm(target - denormalise(f.smoothed, Strategy.BALANCED))
    raw = f.invert(target)
    np.testing.assert_allclose(raw, [1.0, 1.0])
    after = np.linalg.norm(target - f(raw).position)
    assert after < before

"""The ensemble built by the registry from DreamerV3 checkpoints (random weights: wiring only).

Checks what fakes cannot: the real members load, all three step every cycle, the output stays
in the active strategy's workspace, and a conceded goal switches to aggressive.
"""

import numpy as np
import pytest
from airhockey_description.types import Strategy
from airhockey_description.workspaces import WORKSPACES
from airhockey_policy.agent.registry import make_policy
from airhockey_policy.ensemble.policy import EnsemblePolicy
from ensemble_fakes import make_obs, write_untrained_policies


@pytest.fixture(scope="module")
def ensemble(tmp_path_factory) -> EnsemblePolicy:
    """Loaded once (the slow part); each test starts a new match with reset()."""
    root = write_untrained_policies(tmp_path_factory.mktemp("policies"))
    policy = make_policy("ensemble", checkpoints=root, match_steps=3000)
    assert isinstance(policy, EnsemblePolicy)
    return policy


def _inside(xy: np.ndarray, strategy: Strategy) -> bool:
    box = WORKSPACES[strategy]
    eps = 1e-9
    return box.x_min - eps <= xy[0] <= box.x_max + eps and abs(xy[1]) <= box.y_max + eps


def test_when_registry_builds_the_ensemble_expect_all_members_step_each_cycle(ensemble):
    policy = ensemble
    policy.reset(make_obs(0.3, step=0))
    seen = {s: [] for s in policy.members}
    for step in range(12):
        command = policy.act(make_obs(0.3 - 0.02 * step, vx=-1.0, step=step))
        assert command.strategy is policy.active
        assert _inside(command.position, command.strategy)
        for strategy, member in policy.members.items():
            seen[strategy].append(member.network.prev_action.clone())
    for strategy in policy.members:  # every recurrent policy acted on every step
        assert len(seen[strategy]) == 12
        assert not all(bool((a == seen[strategy][0]).all()) for a in seen[strategy][1:])


def test_when_dreamer_ensemble_concedes_expect_aggressive_target_in_its_box(ensemble):
    policy = ensemble
    policy.reset(make_obs(-0.3, step=0))
    policy.act(make_obs(-0.3, step=0))
    policy.act(make_obs(-0.6, vx=-2.0, step=1))
    policy.act(make_obs(-0.95, vx=-2.0, step=2))
    command = policy.act(make_obs(-0.4, step=3))  # new puck on the own half
    assert policy.estimate.score == (0, 1)
    assert command.strategy is Strategy.AGGRESSIVE
    assert _inside(command.position, Strategy.AGGRESSIVE)
    assert np.all(np.isfinite(command.position))

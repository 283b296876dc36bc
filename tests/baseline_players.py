"""Scripted players through their own guarded arms, for the baseline's match-level tests."""

from __future__ import annotations

import numpy as np
from airhockey_description.frames import Side
from airhockey_description.kinematics import ArmKinematics
from airhockey_description.types import MalletPolicy
from airhockey_ik.arm import GuardedArm
from airhockey_policy.baseline.agent import BaselinePolicy
from airhockey_policy.hold import HoldPolicy

Players = dict[Side, tuple[MalletPolicy, GuardedArm]]


def make_players(kinds: dict[Side, str], obs) -> Players:
    """`kinds[side]` is "baseline" or "hold"; each player is started on the match's first obs."""
    players: Players = {}
    for side, kind in kinds.items():
        kin = ArmKinematics()
        policy = BaselinePolicy(kin) if kind == "baseline" else HoldPolicy(kin)
        arm = GuardedArm(kin)
        arm.start(policy, obs[side])
        players[side] = (policy, arm)
    return players


def commands(players: Players, obs) -> dict:
    """Every player's guarded joint command for this step; a non-finite target or a latched
    guard fails the test at once."""
    out = {}
    for side, (policy, arm) in players.items():
        o = obs[side]
        target = policy.act(o)
        assert np.all(np.isfinite(target.position))
        step = arm.step(target, o.joint_positions, o.joint_velocities)
        assert not step.latched, step.message
        out[side] = step.command
    return out

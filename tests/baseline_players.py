"""Scripted players behind their own command guards, for the baseline's match-level tests."""

from __future__ import annotations

import numpy as np
from airhockey_description.frames import Side
from airhockey_description.kinematics import ArmKinematics
from airhockey_description.types import Strategy
from airhockey_ik.guard import CommandGuard, GuardConfig
from airhockey_policy.baseline.agent import BaselinePolicy
from airhockey_policy.hold import HoldPolicy

Players = dict[Side, tuple[object, CommandGuard]]


def make_players(kinds: dict[Side, str], obs) -> Players:
    """`kinds[side]` is "baseline" or "hold"; each player is reset on the match's first obs."""
    players: Players = {}
    for side, kind in kinds.items():
        kin = ArmKinematics()
        policy = BaselinePolicy(kin) if kind == "baseline" else HoldPolicy(kin)
        guard = CommandGuard(kin, GuardConfig(strategy=Strategy.BASELINE))
        guard.reset(obs[side].joint_positions)
        policy.reset(obs[side])
        players[side] = (policy, guard)
    return players


def commands(players: Players, obs) -> dict:
    """Every player's guarded joint command for this step; a non-finite target or a latched
    guard fails the test at once."""
    out = {}
    for side, (policy, guard) in players.items():
        o = obs[side]
        target = policy.act(o).position
        assert np.all(np.isfinite(target))
        step = guard.step(target, o.joint_positions, o.joint_velocities)
        assert not step.latched, step.message
        out[side] = step.command
    return out

"""The challenge baseline's switching rule: a tactic runs 15 steps before it is reviewed."""

from __future__ import annotations

import numpy as np
from airhockey_policy.challenge_baseline.tactics import Tactic, TacticConfig, TacticMachine
from airhockey_policy.challenge_baseline.tracker import PuckTracker

CONFIG = TacticConfig()


def _still_puck(machine: TacticMachine, xy: tuple[float, float]) -> None:
    """The tracked puck at rest at `xy` (robot frame), counted as seen this step."""
    machine.tracker.reset(np.array(xy), 0.0)
    machine.tracker.step(np.array(xy), 0.0)
    machine.observe()


def _machine_in_smash() -> TacticMachine:
    """A machine that has just switched READY -> SMASH for a resting puck in the hitting area
    (and started the smash: the planner clears `fresh` and `finished`)."""
    machine = TacticMachine(PuckTracker(), CONFIG)
    for _ in range(CONFIG.confirm_steps + 1):  # the puck counts as slow after 4 steps
        _still_puck(machine, (1.0, 0.1))
        machine.update(piece_done=True)
    assert machine.state.tactic is Tactic.SMASH
    machine.state.fresh = machine.state.finished = False
    return machine


def test_when_the_smash_is_no_longer_called_for_expect_no_switch_within_15_steps():
    machine = _machine_in_smash()
    switched_after = None
    for step in range(1, 40):
        _still_puck(machine, (1.9, 0.0))  # now on the opponent's half: nothing to smash
        machine.update(piece_done=True)
        if machine.state.tactic is not Tactic.SMASH:
            switched_after = step
            break
    # 15 steps counted, then a review each step; SMASH gives up after more than 4 of them.
    assert switched_after == CONFIG.switch_min_steps + 1 + CONFIG.leave_reviews + 1
    assert machine.state.tactic is Tactic.READY


def test_when_the_smash_has_finished_expect_it_reviewed_at_once():
    machine = _machine_in_smash()
    machine.state.finished = True  # its last piece is planned: no dwell
    steps = 0
    while machine.state.tactic is Tactic.SMASH and steps < 40:
        _still_puck(machine, (1.9, 0.0))
        machine.update(piece_done=True)
        steps += 1
    assert steps == CONFIG.leave_reviews + 1


def test_when_a_piece_is_still_running_expect_the_tactic_kept_past_its_reviews():
    machine = _machine_in_smash()
    for _ in range(40):
        _still_puck(machine, (1.9, 0.0))
        machine.update(piece_done=False)
    assert machine.state.tactic is Tactic.SMASH
    assert machine.state.leave > CONFIG.leave_reviews

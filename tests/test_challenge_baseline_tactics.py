"""The challenge baseline's switching rule: a tactic runs 15 steps before it is reviewed."""

from __future__ import annotations

import numpy as np
import pytest
from airhockey_description.kinematics import ArmKinematics
from airhockey_policy.challenge_baseline.planner import PlannerConfig, TacticPlanner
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


def test_when_a_slow_puck_lies_short_of_the_hitting_area_expect_prepare_to_push_it_homewards():
    """[C]'s PREPARE rule for a slow puck nearer than x = 0.8: the mallet comes round to its far
    side and pushes it at 0.2 m/s towards the own end (a fifth of that outwards). In front of
    the own goal this pushes the puck in: a weakness of [C]'s agent, kept here on purpose."""
    machine = TacticMachine(PuckTracker(), CONFIG)
    puck = (0.68, 0.12)
    for _ in range(CONFIG.confirm_steps + 1):
        _still_puck(machine, puck)
        machine.update(piece_done=True)
    assert machine.state.tactic is Tactic.PREPARE
    planner = TacticPlanner(ArmKinematics(), CONFIG)
    home = np.array(PlannerConfig().home)
    assert planner.wants_plan(machine.state, home, True, machine.can_smash)
    joints = np.array([0.0, -0.1961, 0.0, -1.8436, 0.0, 0.9704, 0.0])  # mallet at home
    assert planner.plan(machine.state, home, np.zeros(2), (joints, np.zeros(7))) is not None
    goal, velocity = planner.path.sample(np.array([planner.path.duration]))
    assert goal[0][0] > puck[0]  # behind the puck as seen from the own goal
    assert velocity[0][0] < 0.0 < velocity[0][1]  # towards the own end, outwards
    assert np.hypot(*velocity[0]) == pytest.approx(PlannerConfig().push_speed, rel=0.05)

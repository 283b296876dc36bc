"""The strike search: open-loop plans through a strategy's pipeline from a serve."""

from __future__ import annotations

import json

import numpy as np
import pytest
from strike_search import (
    HOLD_STEPS,
    WAYPOINTS,
    Serve,
    main,
    plan_actions,
    play_plan,
    serve_spots,
    start,
)


def test_when_plan_values_are_out_of_range_expect_targets_clipped_and_holds_bounded():
    theta = np.tile([3.0, -2.0, 100.0], WAYPOINTS)
    actions = plan_actions(theta)
    assert len(actions) == WAYPOINTS * HOLD_STEPS[1]
    np.testing.assert_array_equal(actions[0], [1.0, -1.0])
    assert len(plan_actions(np.tile([0.0, 0.0, -5.0], WAYPOINTS))) == WAYPOINTS * HOLD_STEPS[0]


def test_when_serve_spots_are_drawn_expect_the_start_area_of_the_own_half():
    spots = np.array(serve_spots(50, seed=3))
    assert np.all((spots[:, 0] >= 1.51 - 0.7) & (spots[:, 0] <= 1.51 - 0.2))
    assert np.all(np.abs(spots[:, 1]) <= 0.39105)


@pytest.mark.slow
def test_when_a_plan_is_replayed_expect_the_same_outcome_and_a_strike_moves_the_puck_forward():
    serve = Serve("aggressive", "hold", (1.2, 0.0), seed=4, iterations=1, population=1)
    strike = np.tile([0.9, 0.0, 25.0], WAYPOINTS)  # straight through the puck
    idle = np.tile([-1.0, 0.0, 25.0], WAYPOINTS)  # stay home: the puck rests
    first, again = play_plan(serve, strike), play_plan(serve, strike)
    assert first == again
    resting, _ = play_plan(serve, idle)
    assert first[0] > resting + 0.5  # the struck puck got much nearer the opponent mallet


def test_when_population_is_zero_expect_exit_2_with_message(capsys):
    assert main(["--population", "0"]) == 2
    assert "--population" in capsys.readouterr().err


@pytest.mark.slow
def test_when_search_runs_against_hold_expect_a_scoring_strike_found(capsys):
    # A static goalkeeper leaves most of the goal open: a short search finds goals.
    argv = ["--opponent", "hold", "--serves", "1", "--iterations", "8", "--population", "16"]
    assert main([*argv, "--workers", "1"]) == 0
    report = json.loads(capsys.readouterr().out.strip().splitlines()[-1])["strike_search"]
    assert report["serves"] == 1 and report["rows"][0]["rollouts"] == 128
    assert report["serves_with_goals"] == 1


@pytest.mark.slow
def test_when_rally_is_one_expect_the_search_to_start_at_the_opponents_return():
    # The demonstrator serves, the baseline sends the puck back: the start state has the puck
    # just over the centre line on the learner's half, coming towards it.
    spot = serve_spots(1, seed=0)[0]
    env = start(Serve("aggressive", "baseline", spot, seed=0, iterations=1, population=1, rally=1))
    assert env is not None
    view = env.learner_view
    assert 1.3 < view.puck_position[0] <= 1.51
    assert view.puck_velocity[0] < -0.3
    assert view.step > 50  # the serve and its return were played first

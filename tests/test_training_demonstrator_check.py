"""The demonstrator check: the teacher's play through a strategy's learner pipeline."""

from __future__ import annotations

import json

import pytest
from demonstrator_check import main


@pytest.mark.slow
def test_when_hold_fouls_and_demonstrator_shoots_from_rest_expect_goal_counted(capsys):
    # Seed 0's first puck rests on hold's half: hold fouls after 15 s, the next puck starts on
    # the learner's half and the aggressive demonstrator (noise off) scores from rest.
    argv = ["--strategy", "aggressive", "--no-noise", "--matches", "1", "--steps", "1200"]
    assert main(argv) == 0
    report = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    result = report["strategies"]["aggressive"]
    assert report["noise"] is False and report["opponent"] == "hold"
    assert result["per_match"]["opp_fouls"] == 1.0
    assert result["shots_from_rest"] == {"goal": 1, "own_foul": 0, "other": 0}
    assert result["per_match"]["goals"] == 1.0 and result["wins"] == 1


def test_when_matches_is_zero_expect_exit_2_with_message(capsys):
    assert main(["--matches", "0"]) == 2
    assert "--matches and --steps must be >= 1" in capsys.readouterr().err


def test_when_planner_override_names_no_planner_field_expect_exit_2_with_message(capsys):
    assert main(["--matches", "1", "--steps", "10", "--planner", "no_such_knob=1"]) == 2
    assert "unknown PlannerConfig fields ['no_such_knob']" in capsys.readouterr().err

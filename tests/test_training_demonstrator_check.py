"""The demonstrator check: the teacher's play through a strategy's learner pipeline."""

from __future__ import annotations

import json

import numpy as np
import pytest
from airhockey_policy.agent.registry import CHECKPOINTS_DIR
from demonstrator_check import CloneGap, main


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


def test_when_top_speed_is_asked_expect_aggressive_fastest_and_posture_mode_faster_forwards(
    capsys,
):
    # The IK's velocity scale (aggressive 1.0, balanced 0.5, defensive 0.45) bounds every move;
    # in the paper's posture reaching forwards needs the slow shoulder and elbow, sideways
    # mostly the base joint; the posture mode straightens the elbow for forward moves.
    assert main(["--top-speed"]) == 0
    speeds = json.loads(capsys.readouterr().out.strip().splitlines()[-1])["top_speed"]
    for mode in ("paper", "posture"):
        rows = speeds[mode]
        for move in ("forward", "diagonal", "sideways"):
            assert rows["aggressive"][move] > rows["balanced"][move] > rows["defensive"][move]
    for row in speeds["paper"].values():
        assert 0.3 < row["forward"] < row["diagonal"] < row["sideways"] < 3.5
    assert speeds["paper"]["aggressive"]["forward"] < 1.1
    assert speeds["posture"]["aggressive"]["forward"] >= 1.5
    for name, row in speeds["posture"].items():
        assert row["forward"] > 1.4 * speeds["paper"][name]["forward"]


def test_when_aggressive_demonstrator_serves_against_hold_expect_most_serves_scored(capsys):
    # Resting pucks in the start area of the learner's half, hold in front of its goal: the
    # demonstrator's straight shots get past a static goalkeeper from most spots (8 of these 10;
    # the other two are not in within the 400 steps) and never foul or concede.
    argv = ["--strategy", "aggressive", "--no-noise", "--serves", "10", "--serve-steps", "400"]
    assert main(argv) == 0
    report = json.loads(capsys.readouterr().out.strip().splitlines()[-1])["serves"]["aggressive"]
    assert report["goal"] >= 7
    assert report["conceded"] == report["own_foul"] == 0


def test_when_serve_steps_is_zero_expect_exit_2_with_message(capsys):
    assert main(["--serves", "2", "--serve-steps", "0"]) == 2
    assert "--serves and --serve-steps must be >= 1" in capsys.readouterr().err


def test_when_push_rule_names_no_push_field_expect_exit_2_with_message(capsys):
    assert main(["--serves", "1", "--push", "0.1", "--push-rule", "aim_x=1"]) == 2
    assert "unknown or misplaced PushConfig fields ['aim_x']" in capsys.readouterr().err


def test_when_clone_holds_still_while_label_moves_expect_stall_and_jump_counted():
    gap = CloneGap()
    mallet = np.array([0.8, 0.0])
    gap.add(mallet, np.array([0.81, 0.0]), np.array([1.0, 0.0]))  # stall: asks 0.2 m, does 1 cm
    gap.add(mallet, np.array([0.95, 0.0]), np.array([1.0, 0.3]))  # moves; label jumps 0.3 m
    gap.add(mallet, np.array([0.80, 0.0]), np.array([0.95, 0.3]))  # label 0.34 m away: stall
    summary = gap.summary()
    assert summary["steps"] == 3
    assert summary["stall_share"] == round(2 / 3, 4)
    assert summary["label_jump_share"] == round(1 / 3, 4)
    assert summary["label_error_median_m"] == round(float(np.hypot(0.05, 0.3)), 4)


def test_when_shipped_clone_serves_expect_clone_gap_over_every_step(capsys):
    clone = CHECKPOINTS_DIR / "aggressive"
    argv = ["--strategy", "aggressive", "--serves", "1", "--serve-steps", "20"]
    argv += ["--clone", str(clone)]
    assert main(argv) == 0
    row = json.loads(capsys.readouterr().out.strip().splitlines()[-1])["serves"]["aggressive"]
    assert row["clone_gap"]["steps"] == 20
    assert 0.0 <= row["clone_gap"]["stall_share"] <= 1.0
    assert row["none"] == 1


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--clone", "x"], "--clone needs --serves"),
        (["--serves", "1", "--clone", "/no/such/policy"], "does not exist"),
    ],
)
def test_when_clone_is_unusable_expect_exit_2_with_message(capsys, argv, message):
    assert main(argv) == 2
    assert message in capsys.readouterr().err

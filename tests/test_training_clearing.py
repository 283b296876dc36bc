"""Clearing trials: a puck at rest on the agent's half, cleared or fouled (clearing_check.py)."""

from __future__ import annotations

import json

import clearing_check
import pytest
from airhockey_training.clearing import TrialSpec, in_start_area, run_trial, summarise


@pytest.mark.slow
def test_when_agent_is_hold_expect_its_own_foul_after_15_s():
    trial = run_trial(TrialSpec("hold", "baseline", seed=3))
    assert trial["outcome"] == "own_foul"
    assert 750 <= trial["steps"] <= 760
    assert trial["spot"][0] < 0.0  # on the left (the agent's) half


@pytest.mark.slow
def test_when_agent_is_baseline_expect_the_puck_cleared_within_seconds():
    quick = run_trial(TrialSpec("baseline", "baseline", seed=0))
    assert quick["outcome"] == "cleared" and quick["steps"] < 250
    # Seed 3's spot takes the baseline several attempts (~480 steps), still before its foul.
    slow = run_trial(TrialSpec("baseline", "baseline", seed=3))
    assert slow["outcome"] == "cleared" and slow["steps"] < 750


def test_when_trials_are_summarised_expect_counts_inside_and_beyond_the_start_area():
    trials = [
        {"spot": [-0.5, 0.1], "outcome": "cleared", "steps": 100},
        {"spot": [-0.9, 0.45], "outcome": "own_foul", "steps": 751},
        {"spot": [-0.3, -0.45], "outcome": "cleared", "steps": 300},
    ]
    assert in_start_area(trials[0]["spot"]) and not in_start_area(trials[2]["spot"])
    s = summarise(trials)
    assert s["all"]["trials"] == 3 and s["all"]["cleared"] == 2
    assert s["all"]["clear_s_mean"] == pytest.approx(4.0)
    assert s["start_area"] == s["start_area"] | {"trials": 1, "cleared": 1, "own_foul": 0}
    assert s["beyond"]["own_foul"] == 1 and s["beyond"]["clear_s_mean"] == pytest.approx(6.0)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--agent", "hold", "--trials", "0"], "must be >= 1"),
        (["--agent", "no/such/policy"], "no/such/policy"),
    ],
)
def test_when_arguments_are_bad_expect_exit_2_with_a_message(argv, message, capsys):
    assert clearing_check.main(argv) == 2
    assert message in capsys.readouterr().err


@pytest.mark.slow
def test_when_run_expect_the_summary_as_the_last_json_line(capsys):
    assert clearing_check.main(["--agent", "hold", "--trials", "1", "--workers", "1"]) == 0
    last = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert last["agent"] == "hold" and last["all"]["own_foul"] == 1
    assert len(last["trials"]) == 1


@pytest.mark.slow
def test_when_trial_is_a_serve_expect_a_start_area_spot_and_play_on_to_the_goal():
    # The baseline serving against hold: past the centre line the trial goes on, to its goal.
    trial = run_trial(TrialSpec("baseline", "hold", seed=2, limit_steps=500, serve=True))
    assert in_start_area(trial["spot"])
    assert trial["outcome"] == "scored"

"""experiments/tools/flood_check.py's figures: the computation-time share of the points, the
answers seen per observation, the arms charged although they answered in time."""

from __future__ import annotations

import flood_check
import pytest

MS = 1e-3
STEP = flood_check.STEP_NS


def arm_report(points: float, **episodes: int) -> dict:
    counts = dict.fromkeys(
        ("joint_position", "joint_velocity", "end_effector", "link_height", "computation_time"), 0
    )
    return {"penalty_points": points, "penalised_episodes": counts | episodes}


def test_when_state_and_computation_time_penalties_mix_expect_only_the_time_part():
    # joint velocity 1 point per episode, end effector 3: 2 x 1 + 3 of the 7.5 are the state's
    report = arm_report(7.5, joint_velocity=2, end_effector=1, computation_time=2)
    assert flood_check.computation_time_points(report) == pytest.approx(2.5)
    assert flood_check.computation_time_points(arm_report(0.0)) == 0.0


def test_when_an_observation_goes_unanswered_or_slowly_expect_it_counted_and_not_in_time():
    observed = {k * STEP: 10.0 + 0.02 * k for k in range(7)}
    observed[3 * STEP] += 0.03  # the bridge sent this one 30 ms late
    answered = {s: t + 5 * MS for s, t in observed.items()}
    figures = flood_check.answer_figures(observed, answered, steps=6)
    # stamp 0 (sent before the release) and 6 (after the last step) are no step's to answer
    assert figures["observations"] == 5 and figures["unanswered"] == 0
    assert figures["answered_in_time"] and figures["answers_over_20ms"] == 0
    assert figures["max_observation_gap_ms"] == pytest.approx(50.0)
    del answered[2 * STEP]
    answered[4 * STEP] += 20 * MS
    figures = flood_check.answer_figures(observed, answered, steps=6)
    assert figures["unanswered"] == 1 and figures["answers_over_20ms"] == 1
    assert figures["max_answer_ms"] == pytest.approx(25.0)
    assert not figures["answered_in_time"]


def test_when_an_arm_answered_in_time_but_was_charged_expect_it_listed_as_the_bridges_fault():
    def run(condition: str, seed: int, left_points: float, left_in_time: bool) -> dict:
        arms = {
            "left": {"computation_time_points": left_points, "answered_in_time": left_in_time},
            "right": {"computation_time_points": 0.5, "answered_in_time": False},
        }
        for figures in arms.values():
            figures |= dict.fromkeys(set(flood_check.SUMMARY_KEYS) - figures.keys(), 0)
        flood = {"achieved_hz": 999.0} if condition == "flood" else None
        return {
            "condition": condition,
            "seed": seed,
            "flooded": ["left"] if flood else [],
            "flood": flood,
            "match_over": True,
            "steps_per_s": 50.0,
            "pacing_resyncs": 0,
            "arms": arms,
        }

    runs = [run("baseline", 0, 0.0, True), run("flood", 0, 1.0, True), run("flood", 1, 2.0, False)]
    summary = flood_check.summarize(runs)
    assert summary["charged_although_answered_in_time"] == [
        {"condition": "flood", "seed": 0, "arm": "left", "points": 1.0}
    ]
    assert summary["flood"]["left"]["computation_time_points"] == [1.0, 2.0]
    assert summary["flood"]["flood_hz"] == [999.0, 999.0] and summary["baseline"]["runs"] == 1

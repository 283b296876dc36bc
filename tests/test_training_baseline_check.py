"""The baseline's acceptance checks that probe its goalkeeping."""

from __future__ import annotations

import pytest
from airhockey_description.frames import Side
from baseline_check import measure_bank_goals, play_match, summarise_self


@pytest.mark.slow
def test_when_on_target_steep_shots_are_played_expect_the_baseline_to_stop_most_of_them():
    # Shots that reach the goal past a holding mallet exist at every speed; the baseline's
    # goalkeeping (predicted crossings, DEFEND) concedes at most those, and fewer.
    result = measure_bank_goals(starts=1, seed=11, speeds=(3.0,))
    row = result["3 m/s"]
    assert row["shots"] == 28
    assert row["hold"] > 0
    assert row["baseline"] < row["hold"]


def test_when_a_short_self_play_match_is_played_expect_its_crossings_counted():
    # A served puck that a strike sends over the centre line is counted with its speed; the
    # summary pools the crossings of all matches.
    report = play_match({Side.LEFT: "baseline", Side.RIGHT: "baseline"}, steps=400, seed=0)
    speeds = report["crossing_speeds"]
    assert len(speeds) >= 1
    assert all(0.0 <= v < 10.0 for v in speeds)
    summary = summarise_self([report, report])
    assert summary["crossings_per_match"] == len(speeds)
    assert summary["crossing_speed_max"] == pytest.approx(max(speeds))
    goals = sum(report["arms"][s]["goals"] for s in ("left", "right"))
    assert summary["goals_per_match"] == goals

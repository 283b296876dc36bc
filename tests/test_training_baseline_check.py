"""The baseline's acceptance checks that probe its goalkeeping."""

from __future__ import annotations

import pytest
from baseline_check import measure_bank_goals


@pytest.mark.slow
def test_when_on_target_steep_shots_are_played_expect_the_baseline_to_stop_most_of_them():
    # Shots that reach the goal past a holding mallet exist at every speed; the baseline's
    # goalkeeping (predicted crossings, DEFEND) concedes at most those, and fewer.
    result = measure_bank_goals(starts=1, seed=11, speeds=(3.0,))
    row = result["3 m/s"]
    assert row["shots"] == 28
    assert row["hold"] > 0
    assert row["baseline"] < row["hold"]

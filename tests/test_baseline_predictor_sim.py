"""The baseline's crossing prediction against shots simulated in the tournament scene (MuJoCo)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from airhockey_description.frames import BASE_FRAMES, Side
from airhockey_policy.baseline.predictor import PuckTracker
from airhockey_sim_bridge.sim.scene import build_model, puck_indices

FRAME = BASE_FRAMES[Side.LEFT]
LINE_X = 0.9  # robot frame, inside the DEFEND band
SUBSTEPS = 20


@pytest.fixture(scope="module")
def scene():
    model = build_model()
    return model, mujoco.MjData(model), puck_indices(model)


def _shoot(scene, start_world, velocity_world, readings_after_bounce: int):
    """Simulate one shot; return (prediction made after the bounce, simulated crossing)."""
    model, data, puck = scene
    mujoco.mj_resetData(model, data)
    data.qpos[puck.qpos[:2]] = start_world
    data.qvel[puck.dof[:2]] = velocity_world
    line_world = FRAME.to_world(np.array([LINE_X, 0.0, 0.0]))[0]
    tracker = PuckTracker()
    prediction, crossing, bounced_at, vy0 = None, None, None, np.sign(velocity_world[1])
    for step in range(150):
        for _ in range(SUBSTEPS):
            before = data.qpos[puck.qpos[:2]].copy()
            mujoco.mj_step(model, data)
            after = data.qpos[puck.qpos[:2]].copy()
            if crossing is None and before[0] > line_world >= after[0]:
                frac = (before[0] - line_world) / (before[0] - after[0])
                crossing = before + frac * (after - before)
        reading = FRAME.to_robot(np.array([*data.qpos[puck.qpos[:2]], 0.0]))[:2]
        state = tracker.update(reading)
        if bounced_at is None and np.sign(state.velocity[1]) == -vy0:
            bounced_at = step
        if bounced_at is not None and step == bounced_at + readings_after_bounce:
            prediction = tracker.predictor.crossing(state, LINE_X)
        if crossing is not None:
            break
    assert crossing is not None, "the shot never reached the line"
    return prediction, FRAME.to_robot(np.array([*crossing, 0.0]))[:2]


@pytest.mark.parametrize(
    ("start", "velocity"),
    [((0.5, 0.1), (-1.6, 1.2)), ((0.4, -0.2), (-2.2, -1.0)), ((0.6, 0.0), (-1.9, 1.6))],
)
def test_when_shot_bounces_off_side_rim_expect_crossing_within_2cm(scene, start, velocity):
    prediction, simulated = _shoot(scene, np.array(start), np.array(velocity), 5)
    assert prediction is not None and prediction.bounces == 0
    assert prediction.time >= 0.1  # made early enough to act on (>= 5 control steps)
    assert np.hypot(*(prediction.position - simulated)) < 0.02

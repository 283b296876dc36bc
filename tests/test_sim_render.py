"""Offscreen rendering of a recorded match (issue 3, item 8)."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest
from airhockey_description.frames import Side
from airhockey_sim_bridge.sim import render
from airhockey_sim_bridge.sim.match import MatchConfig, MatchEnv
from PIL import Image

# MuJoCo picks its GL backend when first imported, so rendering runs in a child process.
GL_ENV = {**os.environ, "MUJOCO_GL": "egl"}


def _egl_available() -> bool:
    probe = "import mujoco; mujoco.GLContext(8, 8).make_current()"
    return (
        subprocess.run([sys.executable, "-c", probe], env=GL_ENV, capture_output=True).returncode
        == 0
    )


def _recorded(steps: int) -> np.ndarray:
    env = MatchEnv(MatchConfig(record=True), seed=0)
    env.reset(puck_position=[-0.3, 0.0], puck_velocity=[1.5, 0.5])
    for _ in range(steps):
        env.step(dict.fromkeys(Side))
    return np.array(env.trajectory)


def test_when_a_match_is_recorded_expect_one_frame_per_step_that_round_trips(tmp_path):
    qpos = _recorded(12)
    assert qpos.shape[0] == 13  # the reset state plus one per step
    path = tmp_path / "match.npz"
    render.save_trajectory(path, qpos)
    np.testing.assert_array_equal(render.load_trajectory(path), qpos)


def test_when_rendering_a_recording_from_the_cli_expect_a_gif_showing_the_puck_move(tmp_path):
    if not _egl_available():
        pytest.skip("no EGL offscreen GL on this host")
    recording = tmp_path / "match.npz"
    render.save_trajectory(recording, _recorded(10))
    out = tmp_path / "match.gif"
    args = ["--trajectory", str(recording), "--out", str(out), "--camera", "top"]
    args += ["--width", "160", "--height", "90", "--every", "5"]
    done = subprocess.run(
        [sys.executable, "-m", "airhockey_sim_bridge.sim.render", *args],
        env=GL_ENV,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    gif = Image.open(out)
    assert gif.n_frames == 3 and gif.size == (160, 90)
    first = np.asarray(gif.convert("RGB"), dtype=int)
    gif.seek(2)
    assert np.abs(first - np.asarray(gif.convert("RGB"), dtype=int)).sum() > 0


def test_when_output_format_is_unknown_expect_a_clear_error(tmp_path):
    with pytest.raises(ValueError, match=r"\.gif or \.mp4"):
        render.write_video(iter([np.zeros((4, 4, 3), np.uint8)]), tmp_path / "x.avi", fps=10)


def test_when_recording_has_the_wrong_width_expect_a_clear_error():
    with pytest.raises(ValueError, match="shape"):
        next(render.render_frames(np.zeros((3, 5))))

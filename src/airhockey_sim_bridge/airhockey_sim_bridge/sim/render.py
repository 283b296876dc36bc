"""Render a match offscreen (MuJoCo's Renderer) to a GIF or MP4.

A match is rendered from its recorded joint positions: `MatchConfig(record=True)` keeps every
control step's qpos in `MatchEnv.trajectory`; `save_trajectory` writes it to an .npz. Rendering
needs an offscreen GL: EGL works on this machine (the default set below); OSMesa is not
installed. GIFs are written with Pillow; MP4 needs an `ffmpeg` executable on PATH.

    python -m airhockey_sim_bridge.sim.render --trajectory match.npz --out match.gif
    python -m airhockey_sim_bridge.sim.render --demo-steps 150 --out demo.gif
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # must precede the first `import mujoco`

import argparse
import shutil
import subprocess
from collections.abc import Iterator, Sequence
from pathlib import Path

import mujoco
import numpy as np
from airhockey_description.files import atomic_path
from airhockey_description.frames import Side
from PIL import Image

from .scene import CONTROL_DT, SceneOptions, build_model

CAMERAS = ("overview", "top")


def save_trajectory(path: str | Path, qpos: Sequence[np.ndarray]) -> None:
    """Write recorded qpos frames (one per control step) atomically to an .npz file."""
    path = Path(path)
    frames = np.asarray(qpos, dtype=float)
    with atomic_path(path, suffix=".npz") as tmp:
        np.savez_compressed(tmp, qpos=frames, control_dt=CONTROL_DT)


def load_trajectory(path: str | Path) -> np.ndarray:
    with np.load(path) as data:
        return np.asarray(data["qpos"], dtype=float)


def render_frames(
    qpos: np.ndarray,
    *,
    width: int = 640,
    height: int = 360,
    camera: str = "overview",
    every: int = 2,
) -> Iterator[np.ndarray]:
    """RGB frames (height, width, 3) of every `every`-th recorded step."""
    model = build_model(SceneOptions(visual=True))
    if qpos.ndim != 2 or qpos.shape[1] != model.nq:
        raise ValueError(f"qpos must have shape (steps, {model.nq}), got {qpos.shape}")
    if camera not in CAMERAS:
        raise ValueError(f"camera must be one of {CAMERAS}, got {camera!r}")
    data = mujoco.MjData(model)
    with mujoco.Renderer(model, height=height, width=width) as renderer:
        for q in qpos[:: max(1, every)]:
            data.qpos[:] = q
            mujoco.mj_kinematics(model, data)
            mujoco.mj_comPos(model, data)
            mujoco.mj_camlight(model, data)  # cameras are placed here, not in mj_kinematics
            renderer.update_scene(data, camera=camera)
            yield renderer.render().copy()


def write_video(frames: Iterator[np.ndarray], path: str | Path, fps: float) -> int:
    """Write frames to a .gif (Pillow) or .mp4 (ffmpeg) atomically; returns the frame count."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ValueError(f"output must end in .gif or .mp4, got {path.name}")
    if suffix == ".mp4" and shutil.which("ffmpeg") is None:
        raise RuntimeError("MP4 output needs ffmpeg on PATH (not installed); write a .gif instead")
    images = list(frames)
    if not images:
        raise ValueError("no frames to write")
    with atomic_path(path, suffix=suffix) as tmp:
        if suffix == ".gif":
            first, *rest = (Image.fromarray(img) for img in images)
            first.save(tmp, save_all=True, append_images=rest, duration=round(1000 / fps), loop=0)
        else:
            h, w, _ = images[0].shape
            cmd = ["ffmpeg", "-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgb24"]
            cmd += ["-s", f"{w}x{h}", "-r", str(fps), "-i", "-", "-pix_fmt", "yuv420p", str(tmp)]
            subprocess.run(cmd, input=b"".join(img.tobytes() for img in images), check=True)
    return len(images)


def demo_trajectory(steps: int, seed: int = 0) -> np.ndarray:
    """A short recorded match without agents: both arms hold, a puck is shot across."""
    from .match import MatchConfig, MatchEnv

    env = MatchEnv(MatchConfig(record=True), seed=seed)
    env.reset(puck_position=[-0.4, -0.2], puck_velocity=[1.6, 0.9])
    for _ in range(steps):
        if env.step(dict.fromkeys(Side)).events.match_over:
            break
    return np.array(env.trajectory)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument("--trajectory", type=Path, help=".npz written by save_trajectory")
    source.add_argument("--demo-steps", type=int, help="simulate a short demo of this many steps")
    parser.add_argument("--out", type=Path, required=True, help="output .gif or .mp4")
    parser.add_argument("--camera", choices=CAMERAS, default="overview")
    parser.add_argument("--width", type=int, default=640)
    parser.add_argument("--height", type=int, default=360)
    parser.add_argument("--every", type=int, default=2, help="render every n-th control step")
    args = parser.parse_args(argv)
    if args.trajectory is not None:
        qpos = load_trajectory(args.trajectory)
    else:
        qpos = demo_trajectory(args.demo_steps)
    fps = 1.0 / (CONTROL_DT * max(1, args.every))  # real time
    frames = render_frames(
        qpos, width=args.width, height=args.height, camera=args.camera, every=args.every
    )
    count = write_video(frames, args.out, fps)
    print(f"wrote {count} frames to {args.out} at {fps:.1f} fps")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

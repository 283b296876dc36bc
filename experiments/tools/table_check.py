"""Free-puck paths on this table beside the same shots on the challenge's own table model.

The reference is [C]'s `air_hockey_challenge/environments/data/table.xml` (the tournament stage:
rims with solref 0.0075 / 0.1 and the rim mesh `iiwas/assets/table_rim.stl`), loaded by this
repository's MuJoCo from a checkout of github.com/AirHockeyChallenge/air_hockey_challenge (no
venv of its own needed). Both scenes run without gravity, so the arms of this one stay clear of
the table and only puck, rims and surface take part. Random shots from the middle of the table
(0.5-3.5 m/s in any direction, yaw rate +-10 rad/s) run for `--seconds`; a shot's error is the
largest distance between the two puck centres, sampled every control step, while the puck is
on the table in both. Last stdout line: one JSON object.

    python experiments/tools/table_check.py [--shots 40] [--challenge-repo /tmp/challenge]
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

import mujoco
import numpy as np
from airhockey_sim_bridge.sim.scene import build_model, puck_indices

DEFAULT_REPO = os.environ.get("CHALLENGE_REPO", "/tmp/challenge")
DATA = Path("air_hockey_challenge/environments/data")
PHYSICS_STEPS_PER_SAMPLE = 20  # one control step
ON_TABLE_X = 1.0  # m: beyond this |x| the puck is in a goal (or out)


def challenge_model(repo: Path) -> mujoco.MjModel:
    """[C]'s table alone; its rim mesh is found where the arm files' meshdir points."""
    spec = mujoco.MjSpec.from_file(str(repo / DATA / "table.xml"))
    spec.meshdir = str(repo / DATA / "iiwas" / "assets")
    return spec.compile()


def puck_path(model: mujoco.MjModel, qpos: list[int], dof: list[int], shot, steps: int):
    """Puck (x, y) every control step from `shot` = (x, y, vx, vy, yaw rate)."""
    data = mujoco.MjData(model)
    data.qpos[qpos] = (shot[0], shot[1], 0.0)
    data.qvel[dof] = shot[2:]
    out = []
    for i in range(steps):
        mujoco.mj_step(model, data)
        if i % PHYSICS_STEPS_PER_SAMPLE == PHYSICS_STEPS_PER_SAMPLE - 1:
            out.append(data.qpos[qpos[:2]].copy())
    return np.array(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--shots", type=int, default=40)
    ap.add_argument("--seconds", type=float, default=2.0, help="simulated time per shot")
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--challenge-repo", default=DEFAULT_REPO, help="checkout of [C]")
    args = ap.parse_args()
    repo = Path(args.challenge_repo)
    if not (repo / DATA / "table.xml").is_file():
        raise SystemExit(f"table_check.py: no {DATA / 'table.xml'} under {repo} (--challenge-repo)")
    ours = build_model()
    p = puck_indices(ours)
    theirs = challenge_model(repo)
    for model in (ours, theirs):
        model.opt.gravity[:] = 0.0
    ids = [theirs.joint(n).id for n in ("puck_x", "puck_y", "puck_yaw")]
    their_q = [int(theirs.jnt_qposadr[i]) for i in ids]
    their_v = [int(theirs.jnt_dofadr[i]) for i in ids]
    steps = round(args.seconds / ours.opt.timestep)
    rng = np.random.default_rng(args.seed)
    errors = []
    for _ in range(args.shots):
        heading, speed = rng.uniform(0.0, 2.0 * np.pi), rng.uniform(0.5, 3.5)
        shot = (
            rng.uniform(-0.6, 0.6),
            rng.uniform(-0.35, 0.35),
            speed * np.cos(heading),
            speed * np.sin(heading),
            rng.uniform(-10.0, 10.0),
        )
        a = puck_path(ours, list(p.qpos), list(p.dof), shot, steps)
        b = puck_path(theirs, their_q, their_v, shot, steps)
        on = (np.abs(a[:, 0]) < ON_TABLE_X) & (np.abs(b[:, 0]) < ON_TABLE_X)
        n = len(on) if on.all() else int(np.argmin(on))
        errors.append(float(np.max(np.hypot(*(a[:n] - b[:n]).T))) if n else 0.0)
    e = np.array(errors)
    result = {
        "shots": len(e),
        "seconds": args.seconds,
        "error_median_m": float(np.median(e)),
        "error_max_m": float(e.max()),
        "shots_over_1mm": int((e > 1e-3).sum()),
        "shots_under_1um": int((e < 1e-6).sum()),
    }
    print(json.dumps(result))


if __name__ == "__main__":
    main()

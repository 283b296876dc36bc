"""The goalkeeping shot set of `baseline_check.py --goalkeeping` played in the challenge's own env.

The reference for `challenge_baseline`'s goalkeeping: the challenge's agent (its BaselineAgent,
github.com/AirHockeyChallenge/air_hockey_challenge, `baseline/baseline_agent`) in goal in its
tournament env (IiwaPositionTournament, the tournament's cubic interpolation, order 3), the other
arm holding its initial posture, on the very shots this repo's tool plays (same starts, aims,
speeds; puck placed after the env's reset, yaw rate 0 as at the tournament's serves). Per band:
goals conceded and shots returned over the centre line, by the agent and by a holding mallet (the
control). No 20 ms compute limit is applied (the machine's load would decide it).

The challenge's env runs in a subprocess under its own Python (as tracking_check.py's; its
`--help` says how to set it up outside the repository); the agent also needs `dm_control`,
`nlopt` and `osqp` in that venv. With ros2_ws/env.sh sourced:

    python experiments/tools/challenge_goalkeeping.py [--shots-per-band 10]
        [--challenge-python /tmp/chvenv/bin/python] [--challenge-repo /tmp/challenge]

About 10 s of CPU per shot and agent. Last stdout line: one JSON object.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

from tracking_check import DEFAULT_PYTHON, DEFAULT_REPO, _available

STEPS = 200  # 4 s per shot, as baseline_check.py's


def serve(repo: str, steps: int) -> None:
    """Runs under the challenge's Python: reads the bands (JSON on stdin), prints one line per
    band and agent."""
    sys.path.insert(0, repo)
    import numpy as np
    from air_hockey_challenge.framework.air_hockey_challenge_wrapper import (  # type: ignore
        AirHockeyChallengeWrapper,
    )
    from baseline.baseline_agent.baseline_agent import BaselineAgent  # type: ignore

    env = AirHockeyChallengeWrapper("tournament", interpolation_order=(3, 3))
    base = env.base_env
    shot: dict = {}
    tournament_setup = base.setup

    def setup(obs: object) -> None:
        tournament_setup(obs)  # arms, timers and a random serve; then the shot replaces it
        (x, y), (vx, vy) = shot["start"], shot["velocity"]
        for name, value in (("x_pos", x), ("y_pos", y), ("x_vel", vx), ("y_vel", vy)):
            base._write_data("puck_" + name, value)
        base._write_data("puck_yaw_vel", 0.0)

    base.setup = setup
    hold = np.vstack([base.init_state, np.zeros(7)])
    table = base.env_info["table"]
    goal_x, goal_y = table["length"] / 2, table["goal_width"] / 2
    for band, shots in json.load(sys.stdin).items():
        for kind in ("hold", "agent"):
            conceded = returned = 0
            for i, (start, velocity) in enumerate(shots):
                np.random.seed(i)
                shot.update(start=start, velocity=velocity)
                obs = env.reset()
                agent = BaselineAgent(env.env_info, agent_id=1) if kind == "agent" else None
                if agent is not None:
                    agent.episode_start()
                x_prev, back = start[0], False
                for _ in range(steps):
                    action = hold if agent is None else agent.draw_action(np.split(obs, 2)[0])
                    obs, _, done, _ = env.step((action, hold))
                    x = float(base._data.joint("puck_x").qpos[0])
                    y = float(base._data.joint("puck_y").qpos[0])
                    back |= x_prev <= 0.0 < x and base._data.joint("puck_x").qvel[0] > 0.0
                    x_prev = x
                    if done:
                        conceded += int(x < -goal_x and abs(y) < goal_y)
                        break
                returned += int(back)
            row = {"band": band, "kind": kind, "conceded": conceded, "returned": returned}
            print(json.dumps(row), flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.epilog = __doc__.split("\n\n", 1)[1]
    parser.add_argument("--shots-per-band", type=int, default=10)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--steps", type=int, default=STEPS)
    parser.add_argument("--challenge-python", default=DEFAULT_PYTHON)
    parser.add_argument("--challenge-repo", default=DEFAULT_REPO)
    parser.add_argument("--serve", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.serve:
        serve(args.challenge_repo, args.steps)
        return
    missing = _available(args.challenge_python, args.challenge_repo)
    if missing:
        sys.exit(f"challenge's env ABSENT: {missing}")
    from baseline_check import goalkeeping_shots

    bands = {
        band: [[start.tolist(), velocity.tolist()] for start, velocity in shots]
        for band, shots in goalkeeping_shots(args.shots_per_band, args.seed).items()
    }
    command = [args.challenge_python, str(Path(__file__).resolve()), "--serve"]
    command += ["--challenge-repo", args.challenge_repo, "--steps", str(args.steps)]
    proc = subprocess.Popen(command, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    assert proc.stdin is not None and proc.stdout is not None
    proc.stdin.write(json.dumps(bands))
    proc.stdin.close()
    out: dict = {"shots_per_band": args.shots_per_band, "bands": {}}
    for line in proc.stdout:
        row = json.loads(line)
        out["bands"].setdefault(row["band"], {})[row["kind"]] = {
            "conceded": row["conceded"],
            "returned": row["returned"],
        }
        print(f"{row['band']} {row['kind']}: {row['conceded']} conceded, {row['returned']} back")
    if proc.wait() != 0:
        sys.exit("the challenge's env exited (see its stderr above)")
    for kind in ("hold", "agent"):
        rows = [b[kind] for b in out["bands"].values()]
        out[kind] = {k: sum(r[k] for r in rows) for k in ("conceded", "returned")}
    print(json.dumps(out))


if __name__ == "__main__":
    main()

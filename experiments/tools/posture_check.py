"""Where the posture IK mode's elbow table comes from: the forward speed ceiling by posture.

The ceiling of a posture is the fastest forward (+x) mallet move the pseudo-inverse step can
ask for with the mallet height held and every joint within 95 % of its velocity limit:
1 / max_i |(J+ e_x)_i| / v_i. Per radius r of the mallet from the base axis it scans the
planar postures (joints 1, 3, 5, 7 at 0; joint 4 on a grid, joints 2 and 6 solved for the
mallet point), keeps those with every joint within `--limit-fraction` of its limit and elbow
and wrist above `--min-height`, and prints the best joint 4 angle and its ceiling, beside the
ceiling of the table's posture (`airhockey_ik.ik.ELBOW_TABLE`) and of the initial posture's
family (joint 4 at -1.84, the paper mode's posture near home).

    python experiments/tools/posture_check.py [--limit-fraction 0.8 --min-height 0.35]

`--jumps N` instead plays N control steps of random target jumps (a new uniform action every
`--hold` steps, held) through the aggressive learner's whole pipeline (EMA, guard, simulated
arm; the other arm holding, no noise) in each IK mode, and counts the simulation's constraint
violations and the mallet's largest height error: how each mode's step holds the height when
every move is a fast one.

Last stdout line: one JSON object.
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np
from airhockey_description.kinematics import ArmKinematics
from airhockey_description.limits import IIWA14, Q0
from airhockey_description.workspaces import MALLET_Z
from airhockey_ik.guard import GuardConfig
from airhockey_ik.ik import DEFAULT_POSTURE

FORWARD = np.array([1.0, 0.0, 0.0])
RADII = np.round(np.arange(0.55, 1.451, 0.05), 3)
ELBOWS = np.round(np.arange(-1.9, 0.001, 0.025), 3)


def ceiling(jacobian: np.ndarray) -> float:
    """Fastest forward mallet speed [m/s] of the pseudo-inverse step within 95 % of the limits."""
    qd = np.linalg.pinv(jacobian) @ FORWARD
    return float(1.0 / np.max(np.abs(qd) / IIWA14.velocity_constraint))


def planar(kin: ArmKinematics, radius: float, elbow: float) -> np.ndarray | None:
    """The planar posture with joint 4 at `elbow` and the mallet at (radius, 0, MALLET_Z)."""
    q = np.array([0.0, 0.5, 0.0, elbow, 0.0, 1.0, 0.0])
    for _ in range(60):
        ee, jac = kin.ee_jacobian(q)
        error = np.array([radius - ee[0], MALLET_Z - ee[2]])
        if np.linalg.norm(error) < 1e-9:
            return q
        step = np.linalg.lstsq(jac[[0, 2]][:, [1, 5]], error, rcond=None)[0]
        q[[1, 5]] += step
    return None


def best_elbow(
    kin: ArmKinematics, radius: float, limit_fraction: float, min_height: float
) -> tuple[float, float] | None:
    """(joint 4 angle, ceiling) of the fastest admissible planar posture at `radius`."""
    best = None
    for elbow in ELBOWS:
        q = planar(kin, radius, elbow)
        if q is None or np.any(np.abs(q) > limit_fraction * IIWA14.position):
            continue
        if min(kin.elbow_wrist_z(q)) < min_height:
            continue
        c = ceiling(kin.jacobian(q))
        if best is None or c > best[1]:
            best = (float(elbow), c)
    return best


def jumps(steps: int, hold: int, seed: int, ik_mode: str, velocity_cap: float) -> dict:
    """Violations and height error [mm] of `steps` random target jumps (aggressive pipeline),
    the learner's guard capping joint speeds at `velocity_cap` of the limits."""
    import dataclasses

    from airhockey_description.limits import CARTESIAN
    from airhockey_description.types import Strategy
    from airhockey_ik.arm import GuardedArm, guard_configs
    from airhockey_policy.hold import HoldPolicy
    from airhockey_training.config import NoiseConfig
    from airhockey_training.env import EnvConfig, TrainingEnv

    config = EnvConfig(
        strategy=Strategy.AGGRESSIVE,
        match_steps=steps + 1,
        noise=dataclasses.replace(NoiseConfig(), enabled=False),
        ik_mode=ik_mode,
    )
    env = TrainingEnv(config, lambda: ("hold", HoldPolicy()), seed=seed)
    env._arm = GuardedArm(env.kin, guard_configs(ik_mode=ik_mode, velocity_cap=velocity_cap))
    env._arm.use(env.strategy)
    rng = np.random.default_rng(seed)
    env.reset()
    errors, outside, action = [], 0, np.zeros(2, dtype=np.float32)
    for i in range(steps):
        if i % hold == 0:
            action = rng.uniform(-1.0, 1.0, 2).astype(np.float32)
        if env.step(action).is_last:
            env.reset()
        z = float(env._match.ee_position(env.side)[2])
        errors.append(abs(z - MALLET_Z))
        outside += not CARTESIAN.ee_z_min < z < CARTESIAN.ee_z_max
    return {
        "violations": env.report()["arms"][env.side.value]["violations"],
        "steps_outside_height_band": outside,
        "height_error_max_mm": round(1e3 * max(errors), 2),
        "height_error_p99_mm": round(1e3 * float(np.percentile(errors, 99)), 2),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--limit-fraction", type=float, default=0.8)
    parser.add_argument("--min-height", type=float, default=0.35, help="m, elbow and wrist")
    parser.add_argument("--jumps", type=int, default=0, metavar="N", help="see above")
    parser.add_argument("--hold", type=int, default=15, help="steps each jump's target is held")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--velocity-cap",
        type=float,
        default=GuardConfig.velocity_cap,
        help="with --jumps: the guard's joint speed cap, a fraction of the limits "
        "(default %(default)s)",
    )
    args = parser.parse_args(argv)
    if args.jumps:
        if args.jumps < 1 or args.hold < 1 or not 0.0 < args.velocity_cap <= 0.95:
            print(
                "posture_check.py: --jumps and --hold must be >= 1, --velocity-cap in (0, 0.95]",
                file=sys.stderr,
            )
            return 2
        from airhockey_ik.ik import IK_MODES

        rows = {}
        for mode in IK_MODES:
            rows[mode] = jumps(args.jumps, args.hold, args.seed, mode, args.velocity_cap)
            print(f"{mode:8s} {args.jumps} steps of target jumps: {rows[mode]}", flush=True)
        summary = {"steps": args.jumps, "hold": args.hold, "velocity_cap": args.velocity_cap}
        print(json.dumps({"jumps": rows, **summary}))
        return 0
    if not (0.0 < args.limit_fraction <= 0.95 and args.min_height > 0.0):
        print(
            "posture_check.py: need 0 < --limit-fraction <= 0.95, --min-height > 0", file=sys.stderr
        )
        return 2
    kin = ArmKinematics()
    rows = []
    for r in RADII:
        best = best_elbow(kin, float(r), args.limit_fraction, args.min_height)
        table_q = planar(kin, float(r), DEFAULT_POSTURE.elbow_angle(float(r)))
        home_q = planar(kin, float(r), float(Q0[3]))
        row = {
            "radius": float(r),
            "best_elbow": None if best is None else round(best[0], 3),
            "best_ceiling": None if best is None else round(best[1], 2),
            "table_elbow": round(DEFAULT_POSTURE.elbow_angle(float(r)), 3),
            "table_ceiling": None if table_q is None else round(ceiling(kin.jacobian(table_q)), 2),
            "home_family_ceiling": None
            if home_q is None
            else round(ceiling(kin.jacobian(home_q)), 2),
        }
        rows.append(row)
        print(
            f"r {row['radius']:.2f} m: best joint 4 {row['best_elbow']} rad, ceiling "
            f"{row['best_ceiling']} m/s | table {row['table_elbow']} rad: {row['table_ceiling']} "
            f"m/s | joint 4 at {Q0[3]:.2f}: {row['home_family_ceiling']} m/s",
            flush=True,
        )
    summary = {"limit_fraction": args.limit_fraction, "min_height": args.min_height}
    print(json.dumps({"posture_ceilings": rows, **summary}))
    return 0


if __name__ == "__main__":
    sys.exit(main())

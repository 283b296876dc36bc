"""How well the scripted baseline plays: its matches, physics, predictor, shots and saves.

What `evaluate.py` does not show: per-arm compute time, rim restitution, crossing-prediction
errors, shot bias and conversion, and saves by kind of shot (the figures of docs/results.md).

  python experiments/tools/baseline_check.py --hold 10 --self 20 --steps 3000  # matches
  python experiments/tools/baseline_check.py --rim 40          # rim restitution
  python experiments/tools/baseline_check.py --predictor 30    # crossing errors
  python experiments/tools/baseline_check.py --aim 20          # shot direction bias
  python experiments/tools/baseline_check.py --shots 40        # goals per shot vs hold
  python experiments/tools/baseline_check.py --saves 40        # shots at its goal
  python experiments/tools/baseline_check.py --fast-saves 30   # faster and bank shots
  python experiments/tools/baseline_check.py --steep-saves 20  # several rim bounces
  python experiments/tools/baseline_check.py --bank-goals 10   # on-target steep shots
  python experiments/tools/baseline_check.py --goalkeeping 10 --agent challenge_baseline  # in goal
  python experiments/tools/baseline_check.py --strikes --agent challenge_baseline  # from rest

`--agent` names the registry policy that `--goalkeeping` and `--strikes` measure (default
`baseline`); the other measurements are the scripted baseline's.

Each arm runs its policy and its own CommandGuard, as in deployment; the compute time of a step
is policy.act + guard.step, measured per arm in wall time and in thread CPU time. The match is
given the CPU time (its rule holds a command that took over 20 ms): on a machine shared with
other processes the wall time mostly measures preemption. The last stdout line is one JSON
object.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial

import mujoco
import numpy as np
from airhockey_description.frames import BASE_FRAMES, Side
from airhockey_description.geometry import TABLE
from airhockey_description.kinematics import ArmKinematics
from airhockey_description.types import ArmCommand, ArmObservation, Strategy
from airhockey_ik.guard import CommandGuard, GuardConfig
from airhockey_ik.ik import IK_MODES
from airhockey_policy.agent.registry import make_policy
from airhockey_policy.baseline.agent import BaselinePolicy
from airhockey_policy.baseline.predictor import PuckTracker
from airhockey_sim_bridge.sim.match import MatchConfig, MatchEnv
from airhockey_sim_bridge.sim.monitor import POINTS
from airhockey_sim_bridge.sim.scene import build_model, puck_indices

PolicyFactory = Callable[[ArmKinematics], object]
TABLE_GOAL_X = TABLE.half_length  # goal line, world |x|
# 1.5 points per 500-step episode over a 45000-step match (docs/rules_and_penalties.md#winner)
PENALTY_LIMIT = 135.0


@dataclass
class ArmPlayer:
    policy: object
    guard: CommandGuard
    kind: str


# The IK step of every player's guard (`--ik-mode`): one setting for the whole run.
IK_MODE = {"mode": "paper"}


def _player(kind: str) -> ArmPlayer:
    """A registry policy (`baseline`, `hold`, `challenge_baseline`, ...) behind the guard of the
    scripted players (the widest box)."""
    kin = ArmKinematics()
    policy = make_policy(kind, kinematics=kin)
    config = GuardConfig(strategy=Strategy.BASELINE, ik_mode=IK_MODE["mode"])
    return ArmPlayer(policy, CommandGuard(kin, config), kind)


def _reset(players: dict[Side, ArmPlayer], obs: dict[Side, ArmObservation]) -> None:
    """Each guard holds its arm's measured q; each policy starts from its observation."""
    for side, p in players.items():
        p.guard.reset(obs[side].joint_positions)
        p.policy.reset(obs[side])


def _guarded_commands(
    players: dict[Side, ArmPlayer], obs: dict[Side, ArmObservation]
) -> dict[Side, ArmCommand]:
    """One untimed cycle of every arm: policy target through its guard."""
    commands = {}
    for side, p in players.items():
        o = obs[side]
        target = p.policy.act(o).position
        commands[side] = p.guard.step(target, o.joint_positions, o.joint_velocities).command
    return commands


def play_match(kinds: dict[Side, str], steps: int, seed: int) -> dict:
    """One match; returns the MatchEnv report plus per-arm compute-time statistics."""
    env = MatchEnv(MatchConfig(steps=steps), seed=seed)
    obs = env.reset(seed=seed)
    players = {side: _player(kinds[side]) for side in Side}
    _reset(players, obs)
    compute = {side: [] for side in Side}
    policy_compute = {side: [] for side in Side}
    policy_cpu = {side: [] for side in Side}
    latched = {side: 0 for side in Side}
    crossings: list[float] = []  # puck speed (m/s) at each crossing of the centre line
    last_x = None
    while True:
        commands, times = {}, {}
        for side, p in players.items():
            o = obs[side]
            t0, c0 = time.perf_counter(), time.thread_time()
            target = p.policy.act(o)
            policy_cpu[side].append(time.thread_time() - c0)
            policy_compute[side].append(time.perf_counter() - t0)
            result = p.guard.step(target.position, o.joint_positions, o.joint_velocities)
            compute[side].append(time.perf_counter() - t0)
            times[side] = time.thread_time() - c0
            latched[side] += int(result.latched)
            commands[side] = result.command
        res = env.step(commands, compute_time=times)
        obs = res.observations
        x = float(res.puck_world.position[0])
        if last_x is not None and (last_x < 0.0) != (x < 0.0):
            crossings.append(float(np.hypot(*res.puck_world.velocity[:2])))
        last_x = x
        if res.events.reset_reason is not None and int(res.events.reset_reason) != 0:
            last_x = None  # the new puck's placement is no crossing
            for side, p in players.items():
                p.policy.reset(obs[side])
        if res.events.match_over:
            break
    report = env.report()
    report["crossing_speeds"] = crossings
    for side in Side:
        t = np.array(compute[side]) * 1e3
        arm = report["arms"][side.value]
        arm["policy"] = kinds[side]
        arm["compute_ms"] = {
            "mean": float(t.mean()),
            "p99": float(np.percentile(t, 99)),
            "max": float(t.max()),
        }
        tp = np.array(policy_compute[side]) * 1e3
        tc = np.array(policy_cpu[side]) * 1e3
        arm["policy_compute_ms"] = {"mean": float(tp.mean()), "p99": float(np.percentile(tp, 99))}
        arm["policy_cpu_ms"] = {"p99": float(np.percentile(tc, 99)), "max": float(tc.max())}
        arm["latched_steps"] = latched[side]
        episodes = arm["penalised_episodes"]
        arm["penalty_points_motion"] = sum(POINTS[v] * episodes[v.value] for v in POINTS)
    return report


def run_series(kinds: dict[Side, str], n: int, steps: int, seed0: int) -> list[dict]:
    reports = []
    for i in range(n):
        t0 = time.perf_counter()
        r = play_match(kinds, steps, seed0 + i)
        lf, rr = r["arms"]["left"], r["arms"]["right"]
        print(
            f"match {i} seed {seed0 + i}: {kinds[Side.LEFT]} {lf['score']} ({lf['goals']} goals) - "
            f"{rr['score']} ({rr['goals']} goals) {kinds[Side.RIGHT]}  winner {r['winner']}  "
            f"penalty {lf['penalty_points']} / {rr['penalty_points']} "
            f"(motion {lf['penalty_points_motion']} / {rr['penalty_points_motion']})  "
            f"p99 act cpu {lf['policy_cpu_ms']['p99']:.2f} / {rr['policy_cpu_ms']['p99']:.2f} "
            f"wall {lf['policy_compute_ms']['p99']:.2f} / {rr['policy_compute_ms']['p99']:.2f} "
            f"act+guard {lf['compute_ms']['p99']:.2f} / {rr['compute_ms']['p99']:.2f} ms  "
            f"violations {lf['violations']} / {rr['violations']}  "
            f"[{time.perf_counter() - t0:.0f} s]",
            flush=True,
        )
        reports.append(r)
    return reports


def summarise_vs_hold(reports: list[dict]) -> dict:
    base, hold = (np.array([r["arms"][s]["goals"] for r in reports]) for s in ("left", "right"))
    return {
        "matches": len(reports),
        "goals_per_match": float(base.mean()),
        "min_goals": int(base.min()),
        "conceded_total": int(hold.sum()),
        "baseline_penalty_max": max(r["arms"]["left"]["penalty_points"] for r in reports),
        "baseline_motion_penalty_max": max(
            r["arms"]["left"]["penalty_points_motion"] for r in reports
        ),
        "act_cpu_p99_ms_max": max(r["arms"]["left"]["policy_cpu_ms"]["p99"] for r in reports),
        "act_p99_ms_max": max(r["arms"]["left"]["policy_compute_ms"]["p99"] for r in reports),
        "act_guard_p99_ms_max": max(r["arms"]["left"]["compute_ms"]["p99"] for r in reports),
    }


def summarise_self(reports: list[dict]) -> dict:
    wins = {"left": 0, "right": 0, "draw": 0}
    for r in reports:
        wins[r["winner"]] += 1
    decided = wins["left"] + wins["right"]
    speeds = np.array([v for r in reports for v in r["crossing_speeds"]])
    return {
        "matches": len(reports),
        "wins": wins,
        "crossings_per_match": len(speeds) / len(reports),
        "crossing_speed_mean": float(speeds.mean()) if len(speeds) else 0.0,
        "crossing_speed_max": float(speeds.max()) if len(speeds) else 0.0,
        "max_win_share_of_decided": max(wins["left"], wins["right"]) / decided if decided else 0.0,
        # both arms' goals: a match of two equal agents scores this many in all
        "goals_per_match": float(
            np.mean([sum(r["arms"][s]["goals"] for s in ("left", "right")) for r in reports])
        ),
        "penalty_max": max(
            r["arms"][s]["penalty_points"] for r in reports for s in ("left", "right")
        ),
        "motion_penalty_max": max(
            r["arms"][s]["penalty_points_motion"] for r in reports for s in ("left", "right")
        ),
        "act_cpu_p99_ms_max": max(
            r["arms"][s]["policy_cpu_ms"]["p99"] for r in reports for s in ("left", "right")
        ),
        "act_p99_ms_max": max(
            r["arms"][s]["policy_compute_ms"]["p99"] for r in reports for s in ("left", "right")
        ),
        "act_guard_p99_ms_max": max(
            r["arms"][s]["compute_ms"]["p99"] for r in reports for s in ("left", "right")
        ),
    }


def measure_rim(n: int, seed: int) -> dict:
    """Normal restitution and tangential retention of side-rim bounces in the match scene."""
    model = build_model()
    data = mujoco.MjData(model)
    puck = puck_indices(model)
    rng = np.random.default_rng(seed)
    decay = np.exp(-0.5 * 0.02)  # the 20 ms between the two velocity samples
    normal, tangent = [], []
    for _ in range(n):
        mujoco.mj_resetData(model, data)
        ang = np.deg2rad(rng.uniform(35.0, 80.0))
        side = rng.choice([-1.0, 1.0])
        speed = rng.uniform(0.5, 3.0)
        data.qpos[puck.qpos[:2]] = rng.uniform(-0.2, 0.2), rng.uniform(-0.1, 0.1)
        data.qvel[puck.dof[:2]] = (
            speed * np.cos(ang) * rng.choice([-1.0, 1.0]),
            side * speed * np.sin(ang),
        )
        history = []
        for _ in range(3000):
            mujoco.mj_step(model, data)
            history.append(data.qvel[puck.dof[:2]].copy())
            if len(history) > 30 and np.sign(history[-30][1]) == -side:
                break
        h = np.array(history)
        j = int(np.argmax(np.sign(h[:, 1]) == -side))
        v_in, v_out = h[j - 10], h[j + 10]
        if j < 10 or np.sign(v_in[0]) != np.sign(v_out[0]):
            continue  # an end rim was involved
        normal.append(-v_out[1] / v_in[1] / decay)
        tangent.append(v_out[0] / v_in[0] / decay)
    e_n, e_t = np.array(normal), np.array(tangent)
    return {
        "bounces": len(e_n),
        "normal_median": float(np.median(e_n)),
        "normal_mean": float(e_n.mean()),
        "normal_min": float(e_n.min()),
        "normal_max": float(e_n.max()),
        "tangent_median": float(np.median(e_t)),
        "tangent_std": float(e_t.std()),
    }


def measure_aim(n: int, seed: int) -> dict:
    """Shots at the goal centre from random resting pucks (baseline vs hold): the angle the puck
    leaves at vs the contact line's angle t, fitted as out = (1 + b) t + a sign(t), and the
    remaining error against the wanted direction with the planner's current aim_bias."""
    frame = BASE_FRAMES[Side.LEFT]
    rng = np.random.default_rng(seed)
    contact_line, wanted, out = [], [], []
    for i in range(n):
        puck = np.array([rng.uniform(0.9, 1.25), rng.uniform(-0.3, 0.3)])
        env = MatchEnv(MatchConfig(steps=300), seed=seed + i)
        obs = env.reset(puck_position=frame.to_world(np.array([*puck, 0.0]))[:2])
        players = {Side.LEFT: _player("baseline"), Side.RIGHT: _player("hold")}
        base = players[Side.LEFT].policy
        planner = dataclasses.replace(base.config.planner, goal_aim_y=(0.0,), bank_shots=False)
        base = BaselinePolicy(base.kinematics, dataclasses.replace(base.config, planner=planner))
        players[Side.LEFT].policy = base
        _reset(players, obs)
        shot = None
        for _ in range(300):
            commands = _guarded_commands(players, obs)
            shot = base._shot if shot is None and base._phase.value == "strike" else shot
            res = env.step(commands)
            obs = res.observations
            v = frame.vec_to_robot(np.array([*res.puck_world.velocity[:2], 0.0]))[:2]
            if shot is not None and np.hypot(*v) > 0.3:
                contact_line.append(np.arctan2(shot.direction[1], shot.direction[0]))
                wanted.append(np.arctan2(*(shot.aim - puck)[::-1]))
                out.append(np.arctan2(v[1], v[0]))
                break
    t, w, o = np.array(contact_line), np.array(wanted), np.array(out)
    (a, b), *_ = np.linalg.lstsq(np.stack([np.sign(t), t], 1), o - t, rcond=None)
    err = np.degrees(o - w)
    return {
        "shots": len(t),
        "fit_a_rad": float(a),
        "fit_b": float(b),
        "error_deg_mean_abs": float(np.abs(err).mean()),
        "error_deg_max_abs": float(np.abs(err).max()),
    }


def measure_conversion(n: int, seed: int) -> dict:
    """One shot per episode at a resting puck drawn from the start distribution on the baseline's
    half (docs/rules_and_penalties.md#puck-placement), against hold: how often it scores, and how
    long it takes."""
    frame = BASE_FRAMES[Side.LEFT]
    rng = np.random.default_rng(seed)
    steps_to_goal, misses = [], []
    for i in range(n):
        puck = np.array([frame.to_robot(np.array([-rng.uniform(0.2, 0.7), 0.0, 0.0]))[0], 0.0])
        puck[1] = rng.uniform(-0.39105, 0.39105)
        env = MatchEnv(MatchConfig(steps=400), seed=seed + i)
        obs = env.reset(puck_position=frame.to_world(np.array([*puck, 0.0]))[:2])
        players = {Side.LEFT: _player("baseline"), Side.RIGHT: _player("hold")}
        _reset(players, obs)
        scored = None
        for k in range(400):
            commands = _guarded_commands(players, obs)
            res = env.step(commands)
            obs = res.observations
            if res.events.reset_reason is not None and int(res.events.reset_reason) != 0:
                scored = k + 1 if res.events.goal_by is Side.LEFT else None
                break
        if scored is None:
            misses.append([round(float(v), 3) for v in puck])
        else:
            steps_to_goal.append(scored)
    return {
        "shots": n,
        "goals": len(steps_to_goal),
        "steps_to_goal_mean": float(np.mean(steps_to_goal)) if steps_to_goal else None,
        "steps_to_goal_max": int(max(steps_to_goal)) if steps_to_goal else None,
        "missed_from": misses,
    }


def measure_saves(n: int, seed: int) -> dict:
    """Shots at the baseline's goal that pass a holding mallet's reach (start on the far half,
    0.8-2.0 m/s, aimed 83-90 mm off the goal centre): how many each defender concedes and how
    many it sends back over the centre line, the baseline against a holding mallet's."""
    rng = np.random.default_rng(seed)
    shots = []
    for _ in range(n):
        start = np.array([rng.uniform(0.1, 0.6), rng.uniform(-0.35, 0.35)])
        goal = np.array([-TABLE_GOAL_X, rng.choice([-1.0, 1.0]) * rng.uniform(0.083, 0.09)])
        shots.append((start, rng.uniform(0.8, 2.0) * (goal - start) / np.hypot(*(goal - start))))
    out: dict = {"shots": n}
    for kind in ("hold", "baseline"):
        conceded, returned = _defend(kind, shots, seed, 150)
        out[kind] = {"conceded": conceded, "returned_over_centre": returned}
    return out


def _start_and_aim(rng: np.random.Generator, bank: bool) -> tuple[np.ndarray, np.ndarray]:
    """A shot's start on the far half (x 0.1-0.6 m, |y| <= 0.35 m, world frame) and its aim
    point within 90 mm of the left goal's centre, or (a bank) that point mirrored in the side
    rim nearer the start: where the shot sets of `--fast-saves` and `--goalkeeping` aim."""
    half_width = TABLE.half_width - TABLE.puck_radius  # puck centre at a side rim
    start = np.array([rng.uniform(0.1, 0.6), rng.uniform(-0.35, 0.35)])
    aim_y = rng.choice([-1.0, 1.0]) * rng.uniform(0.0, 0.09)
    if bank:
        aim_y = 2.0 * math.copysign(half_width, start[1]) - aim_y
    return start, np.array([-TABLE_GOAL_X, aim_y])


def measure_fast_saves(n: int, seed: int) -> dict:
    """Harder shots than `--saves`: from the far half at 1-1.5, 2-3 and 3-4 m/s, direct or off
    one side rim, aimed anywhere within 90 mm of the goal centre; goals conceded per band (n
    shots each) by a holding mallet (the control: what gets past a static goalkeeper) and by
    the baseline. Tells whether speed or a bank beats its goalkeeping."""
    out: dict = {"shots_per_band": n}
    for bank in (False, True):
        for low, high in ((1.0, 1.5), (2.0, 3.0), (3.0, 4.0)):
            rng = np.random.default_rng(seed)
            shots = []
            for _ in range(n):
                start, aim = _start_and_aim(rng, bank)
                shots.append(
                    (start, rng.uniform(low, high) * (aim - start) / np.hypot(*(aim - start)))
                )
            band = f"{'bank' if bank else 'direct'} {low}-{high} m/s"
            out[band] = {kind: _defend(kind, shots, seed, 200)[0] for kind in ("hold", "baseline")}
    return out


def measure_steep_saves(n: int, seed: int) -> dict:
    """Steep shots that bounce off both side rims on the way: from the far half at 2, 3 and
    4 m/s, 50, 60 and 70 deg (+-5) off the table's long axis, either way; goals conceded per
    cell (n shots each) by a holding mallet and by the baseline. Its predictor models each
    bounce, and its errors grow with the number of bounces: does that open the goal?"""
    out: dict = {"shots_per_cell": n}
    for speed in (2.0, 3.0, 4.0):
        for angle in (50.0, 60.0, 70.0):
            rng = np.random.default_rng(seed)
            shots = []
            for _ in range(n):
                start = np.array([rng.uniform(0.1, 0.6), rng.uniform(-0.35, 0.35)])
                a = math.radians(angle + rng.uniform(-5.0, 5.0)) * rng.choice([-1.0, 1.0])
                shots.append((start, speed * np.array([-math.cos(a), math.sin(a)])))
            cell = f"{speed:.0f} m/s {angle:.0f} deg"
            out[cell] = {kind: _defend(kind, shots, seed, 250)[0] for kind in ("hold", "baseline")}
    return out


def measure_bank_goals(starts: int, seed: int, speeds: tuple[float, ...] = (2.0, 3.0)) -> dict:
    """Which steep shots get past the baseline? From `starts` spots on the far half, at each
    speed, every angle of 40-66 deg (2 deg apart) off the table's long axis, either way: first
    the shots a holding mallet concedes (they reach the goal: mostly double banks), then how
    many of those the baseline concedes too. `--steep-saves` draws angles at random instead;
    this asks what share of the shots that are on target it fails to stop."""
    rng = np.random.default_rng(seed)
    points = [np.array([rng.uniform(0.15, 0.6), rng.uniform(-0.3, 0.3)]) for _ in range(starts)]
    angles = np.radians(np.arange(40.0, 67.0, 2.0))
    out: dict = {"starts": starts, "angles_deg": "40-66 step 2, either way"}
    for speed in speeds:
        shots = [
            (p, speed * np.array([-math.cos(a), sign * math.sin(a)]))
            for p in points
            for a in angles
            for sign in (1.0, -1.0)
        ]
        on_target = [shot for shot in shots if _defend("hold", [shot], seed, 300)[0]]
        beaten = sum(_defend("baseline", [shot], seed, 300)[0] for shot in on_target)
        out[f"{speed:.0f} m/s"] = {"shots": len(shots), "hold": len(on_target), "baseline": beaten}
    return out


def _defend(kind: str, shots: list, seed: int, steps: int) -> tuple[int, int]:
    """Play each (start, velocity) shot at the left goal, `kind` defending against hold:
    goals conceded and shots sent back over the centre line."""
    conceded = returned = 0
    for i, (start, velocity) in enumerate(shots):
        env = MatchEnv(MatchConfig(steps=steps), seed=seed + i)
        obs = env.reset(puck_position=start, puck_velocity=velocity)
        players = {Side.LEFT: _player(kind), Side.RIGHT: _player("hold")}
        _reset(players, obs)
        sent_back = False
        for _ in range(steps):
            res = env.step(_guarded_commands(players, obs))
            obs = res.observations
            puck = res.puck_world
            sent_back |= bool(puck.position[0] > 0.0 and puck.velocity[0] > 0.0)
            if res.events.reset_reason is not None and int(res.events.reset_reason) != 0:
                conceded += int(res.events.goal_by is Side.RIGHT)
                break
        returned += int(sent_back)
    return conceded, returned


GOALKEEPING_SPEEDS = (1.5, 2.5, 3.5)  # m/s


@dataclass(frozen=True)
class ShotOutcome:
    conceded: bool
    return_speed: float | None  # puck speed when it crossed the centre line back, if it did


def goalkeeping_shots(n: int, seed: int) -> dict[str, list[tuple[np.ndarray, np.ndarray]]]:
    """`n` shots per band at the left goal from the far half (x 0.1-0.6 m, |y| <= 0.35 m,
    world frame), aimed within 90 mm of the goal centre, direct or off the nearer side rim, at
    each of GOALKEEPING_SPEEDS; the same spots and aims in every band."""
    bands = {}
    for bank in (False, True):
        for speed in GOALKEEPING_SPEEDS:
            rng = np.random.default_rng(seed)
            shots = []
            for _ in range(n):
                start, aim = _start_and_aim(rng, bank)
                shots.append((start, speed * (aim - start) / np.hypot(*(aim - start))))
            bands[f"{'bank' if bank else 'direct'} {speed} m/s"] = shots
    return bands


def _keep_goal(
    kind: str, shot: tuple[np.ndarray, np.ndarray], seed: int, steps: int
) -> ShotOutcome:
    """One shot at the left goal, `kind` in goal and the right arm holding, until a puck reset
    or `steps`: conceded?, and the speed of a return over the centre line."""
    start, velocity = shot
    env = MatchEnv(MatchConfig(steps=steps), seed=seed)
    obs = env.reset(puck_position=start, puck_velocity=velocity)
    players = {Side.LEFT: _player(kind), Side.RIGHT: _player("hold")}
    _reset(players, obs)
    x = float(start[0])
    return_speed = None
    for _ in range(steps):
        res = env.step(_guarded_commands(players, obs))
        obs = res.observations
        puck = res.puck_world
        if return_speed is None and x <= 0.0 < puck.position[0] and puck.velocity[0] > 0.0:
            return_speed = float(np.hypot(*puck.velocity[:2]))
        x = float(puck.position[0])
        if res.events.reset_reason is not None and int(res.events.reset_reason) != 0:
            return ShotOutcome(res.events.goal_by is Side.RIGHT, return_speed)
    return ShotOutcome(False, return_speed)


def measure_goalkeeping(n: int, seed: int, agent: str = "baseline", steps: int = 200) -> dict:
    """The goalkeeping shot set (`goalkeeping_shots`) against `agent` and, as the control, a
    holding mallet, each shot played for `steps` (4 s): goals conceded per band, how many of
    the holding mallet's goals the agent saves, and the shots it sends back over the centre
    line with their median speed there."""
    out: dict = {"agent": agent, "shots_per_band": n, "bands": {}}
    conceded = hold_conceded = saved = 0
    speeds: list[float] = []
    for band, shots in goalkeeping_shots(n, seed).items():
        row = {"hold": 0, "conceded": 0, "returned": 0}
        for i, shot in enumerate(shots):
            held = _keep_goal("hold", shot, seed + i, steps).conceded
            outcome = _keep_goal(agent, shot, seed + i, steps)
            row["hold"] += int(held)
            row["conceded"] += int(outcome.conceded)
            saved += int(held and not outcome.conceded)
            if outcome.return_speed is not None:
                row["returned"] += 1
                speeds.append(outcome.return_speed)
        conceded += row["conceded"]
        hold_conceded += row["hold"]
        out["bands"][band] = row
        print(f"{band}: {row}", flush=True)
    total = 2 * len(GOALKEEPING_SPEEDS) * n
    out.update(
        shots=total,
        conceded=conceded,
        conceded_share=conceded / total,
        hold_conceded=hold_conceded,
        saved_of_hold=saved,
        returned=len(speeds),
        returned_share=len(speeds) / total,
        return_speed_median=float(np.median(speeds)) if speeds else None,
    )
    return out


STRIKE_SPOTS = tuple((x, y) for x in (0.9, 1.05, 1.2) for y in (-0.25, 0.0, 0.25))  # robot frame


def measure_strikes(agent: str = "baseline", seed: int = 0, steps: int = 300) -> dict:
    """Strikes from rest: a resting puck at each of STRIKE_SPOTS on the left arm's half, the
    right arm holding; the peak mallet speed up to the hit and the puck's speed just after
    (its peak within 5 steps of the first motion), and whether it scored."""
    frame = BASE_FRAMES[Side.LEFT]
    rows = []
    for x, y in STRIKE_SPOTS:
        env = MatchEnv(MatchConfig(steps=steps), seed=seed)
        obs = env.reset(puck_position=frame.to_world(np.array([x, y, 0.0]))[:2])
        players = {Side.LEFT: _player(agent), Side.RIGHT: _player("hold")}
        _reset(players, obs)
        kin = players[Side.LEFT].guard.kin
        mallet = kin.fk(obs[Side.LEFT].joint_positions)[:2]
        mallet_peak = puck_peak = 0.0
        hit_step = goal = None
        for k in range(steps):
            res = env.step(_guarded_commands(players, obs))
            obs = res.observations
            now = kin.fk(obs[Side.LEFT].joint_positions)[:2]
            puck_speed = float(np.hypot(*res.puck_world.velocity[:2]))
            if hit_step is None:
                mallet_peak = max(mallet_peak, float(np.hypot(*(now - mallet))) / 0.02)
                hit_step = k if puck_speed > 0.05 else None
            mallet = now
            if hit_step is not None and k <= hit_step + 5:
                puck_peak = max(puck_peak, puck_speed)
            if res.events.reset_reason is not None and int(res.events.reset_reason) != 0:
                goal = res.events.goal_by is Side.LEFT
                break
        rows.append(
            {
                "spot": [x, y],
                "hit_step": hit_step,
                "mallet_peak": round(mallet_peak, 3),
                "puck": round(puck_peak, 3),
                "goal": bool(goal),
            }
        )
        print(rows[-1], flush=True)
    hit = [r for r in rows if r["hit_step"] is not None]
    return {
        "agent": agent,
        "spots": len(rows),
        "hit": len(hit),
        "goals": sum(r["goal"] for r in rows),
        "mallet_peak_range": [
            min(r["mallet_peak"] for r in hit),
            max(r["mallet_peak"] for r in hit),
        ]
        if hit
        else None,
        "puck_range": [min(r["puck"] for r in hit), max(r["puck"] for r in hit)] if hit else None,
        "rows": rows,
    }


def measure_predictor(n: int, seed: int, noise: float = 0.0) -> dict:
    """Crossing error (robot x = 0.9, left arm) for random one-bounce shots, predicted 0.16 s
    after the shot (before the bounce) and 5 readings after the bounce."""
    model = build_model()
    data = mujoco.MjData(model)
    puck = puck_indices(model)
    frame = BASE_FRAMES[Side.LEFT]
    line = frame.to_world(np.array([0.9, 0.0, 0.0]))[0]
    rng = np.random.default_rng(seed)
    before_err, after_err = [], []
    for _ in range(n):
        mujoco.mj_resetData(model, data)
        p0 = np.array([rng.uniform(0.2, 0.6), rng.uniform(-0.3, 0.3)])
        wall = np.array([rng.uniform(-0.3, 0.1), rng.choice([-1.0, 1.0]) * 0.48735])
        v0 = (wall - p0) / np.hypot(*(wall - p0)) * rng.uniform(1.5, 3.0)
        data.qpos[puck.qpos[:2]], data.qvel[puck.dof[:2]] = p0, v0
        tracker = PuckTracker()
        early = late = crossing = bounced = None
        for step in range(150):
            for _ in range(20):
                prev = data.qpos[puck.qpos[:2]].copy()
                mujoco.mj_step(model, data)
                cur = data.qpos[puck.qpos[:2]].copy()
                if crossing is None and prev[0] > line >= cur[0]:
                    crossing = prev + (cur - prev) * (prev[0] - line) / (prev[0] - cur[0])
            if bounced is None and np.sign(data.qvel[puck.dof[1]]) != np.sign(v0[1]):
                bounced = step
            reading = frame.to_robot(np.array([*cur, 0.0]))[:2] + rng.normal(0.0, noise, 2)
            state = tracker.update(reading)
            if step == 7 and bounced is None:
                early = tracker.predictor.crossing(state, 0.9)
            if bounced is not None and step == bounced + 5:
                late = tracker.predictor.crossing(state, 0.9)
            if crossing is not None:
                break
        if crossing is None or bounced is None or early is None or early.bounces != 1:
            continue
        truth = frame.to_robot(np.array([*crossing, 0.0]))[:2]
        before_err.append(np.hypot(*(early.position - truth)))
        if late is not None and late.bounces == 0:
            after_err.append(np.hypot(*(late.position - truth)))
    b, a = np.array(before_err), np.array(after_err)
    return {
        "shots": len(b),
        "noise_m": noise,
        "before_bounce_median_m": float(np.median(b)),
        "before_bounce_within_2cm": float(np.mean(b < 0.02)),
        "after_bounce_median_m": float(np.median(a)),
        "after_bounce_within_2cm": float(np.mean(a < 0.02)),
        "after_bounce_max_m": float(a.max()),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--hold", type=int, default=0, help="matches baseline (left) vs hold (right)")
    ap.add_argument("--self", dest="self_play", type=int, default=0, help="--agent vs itself")
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--rim", type=int, default=0, help="rim bounces to measure")
    ap.add_argument("--predictor", type=int, default=0, help="one-bounce shots to predict")
    ap.add_argument("--shots", type=int, default=0, help="single shots vs hold (conversion)")
    ap.add_argument("--aim", type=int, default=0, help="shots to fit the aim bias with")
    ap.add_argument("--saves", type=int, default=0, help="shots at the baseline's goal")
    ap.add_argument("--fast-saves", type=int, default=0, help="faster and bank shots, per band")
    ap.add_argument("--steep-saves", type=int, default=0, help="shots off both rims, per cell")
    ap.add_argument("--bank-goals", type=int, default=0, help="starts of on-target steep shots")
    ap.add_argument("--noise", type=float, default=0.0, help="puck reading noise for --predictor")
    ap.add_argument("--goalkeeping", type=int, default=0, help="shots per band at --agent's goal")
    ap.add_argument("--strikes", action="store_true", help="--agent's strikes from rest")
    ap.add_argument("--agent", default="baseline", help="registry policy of the three above")
    ap.add_argument("--ik-mode", choices=IK_MODES, default="paper", help="every player's IK step")
    args = ap.parse_args()
    IK_MODE["mode"] = args.ik_mode
    out: dict = {}
    # (flag, output key, measurement): each flag's value is the measurement's count.
    measurements = (
        ("rim", "rim", measure_rim),
        ("shots", "conversion", measure_conversion),
        ("aim", "aim", measure_aim),
        ("saves", "saves", measure_saves),
        ("fast_saves", "fast_saves", measure_fast_saves),
        ("steep_saves", "steep_saves", measure_steep_saves),
        ("bank_goals", "bank_goals", measure_bank_goals),
        ("predictor", "predictor", partial(measure_predictor, noise=args.noise)),
        ("goalkeeping", "goalkeeping", partial(measure_goalkeeping, agent=args.agent)),
    )
    for flag, key, measure in measurements:
        count = getattr(args, flag)
        if count:
            out[key] = measure(count, args.seed)
            print(out[key])
    if args.strikes:
        out["strikes"] = measure_strikes(args.agent, args.seed)
    if args.hold:
        reps = run_series(
            {Side.LEFT: "baseline", Side.RIGHT: "hold"}, args.hold, args.steps, args.seed
        )
        out["vs_hold"] = summarise_vs_hold(reps)
    if args.self_play:
        reps = run_series(
            {Side.LEFT: args.agent, Side.RIGHT: args.agent},
            args.self_play,
            args.steps,
            args.seed + 1000,
        )
        out["self_play"] = summarise_self(reps)
    print(json.dumps(out))


if __name__ == "__main__":
    main()

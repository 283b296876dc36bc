"""Bit-level fingerprint of seeded MatchEnv runs: the reference that speed work on the simulation
must reproduce exactly (same hash before and after a change, on the same machine and wheels).

Scenarios cover the fast affine path, limiter clipping, cubic and exact control, both arm
trackings (the challenge's, the default, and "ideal"), observation
noise (incl. latency and tracking loss), disturbances with rule resets (goals, stuck, out of
bounds, fouls), held / invalid / late commands, and the IK + guard closed loop. Every step's
observations, events, true puck state, game status and the raw MuJoCo state are hashed, then the
final report.

    python tests/sim_fingerprint.py [--steps 2000]

Last stdout line: one JSON object (per-scenario SHA-256 and a combined one).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import struct
from collections.abc import Callable

import numpy as np
from airhockey_description.frames import Side
from airhockey_description.kinematics import ArmKinematics
from airhockey_description.limits import IIWA14
from airhockey_description.types import ArmCommand, Strategy
from airhockey_description.workspaces import WORKSPACES
from airhockey_ik.guard import CommandGuard, GuardConfig
from airhockey_sim_bridge.sim.match import MatchConfig, MatchEnv, StepResult
from airhockey_sim_bridge.sim.noise import DisturbanceConfig, NoiseConfig
from airhockey_sim_bridge.sim.rules import RulesConfig


class Hasher:
    """SHA-256 over a canonical byte form of numbers, strings, enums and containers."""

    def __init__(self) -> None:
        self._h = hashlib.sha256()

    def add(self, value: object) -> None:
        h = self._h
        if value is None:
            h.update(b"N")
        elif isinstance(value, bool | np.bool_):
            h.update(b"T" if value else b"F")
        elif isinstance(value, int | np.integer) and not hasattr(value, "value"):
            h.update(b"i" + str(int(value)).encode())
        elif isinstance(value, float | np.floating):
            h.update(b"f" + struct.pack("<d", float(value)))
        elif isinstance(value, str):
            h.update(b"s" + value.encode())
        elif isinstance(value, np.ndarray):
            a = np.ascontiguousarray(value, dtype=np.float64)
            h.update(b"a" + str(a.shape).encode() + a.tobytes())
        elif hasattr(value, "value") and hasattr(value, "name"):  # enums (Side, ResetReason)
            h.update(b"e" + type(value).__name__.encode() + str(value.name).encode())
        elif isinstance(value, dict):
            h.update(b"{")
            for k in sorted(value, key=str):
                self.add(k)
                self.add(value[k])
            h.update(b"}")
        elif isinstance(value, list | tuple):
            h.update(b"[")
            for v in value:
                self.add(v)
            h.update(b"]")
        elif hasattr(value, "__dataclass_fields__"):
            h.update(b"d" + type(value).__name__.encode())
            for name in value.__dataclass_fields__:
                self.add(name)
                self.add(getattr(value, name))
        else:
            raise TypeError(f"cannot hash {type(value).__name__}")

    def hexdigest(self) -> str:
        return self._h.hexdigest()


def _add_step(h: Hasher, env: MatchEnv, result: StepResult) -> None:
    h.add(result)
    d = env.data
    for a in (d.qpos, d.qvel, d.act, d.ctrl, d.qacc, d.qfrc_actuator, d.site_xpos, d.xpos):
        h.add(np.array(a))
    h.add(float(d.time))


Policy = Callable[[MatchEnv, int, dict], tuple[dict, dict | None]]


def _scripted(env: MatchEnv, k: int, obs: dict) -> tuple[dict, dict | None]:
    """Sines on all joints, occasional limit-hitting jumps, bad and missing commands, late ones."""
    del obs
    amp = 0.5 * IIWA14.velocity / (2 * np.pi)
    phase = 2 * np.pi * 0.02 * k
    commands: dict = {}
    for i, side in enumerate(Side):
        q = env.initial_q + amp * np.sin(phase + i)
        qd = amp * 2 * np.pi * np.cos(phase + i)
        if k % 97 == 13:  # a jump the limiter must clip
            q = q + 0.3
        commands[side] = ArmCommand(q, qd)
    if k % 53 == 7:
        commands[Side.LEFT] = ArmCommand(np.full(7, np.nan), np.zeros(7))
    if k % 71 == 3:
        commands[Side.RIGHT] = None
    if k % 89 == 5:
        commands[Side.RIGHT] = ArmCommand([1, 2], "x")  # type: ignore[arg-type]
    times = {Side.LEFT: 0.001 * (k % 30), Side.RIGHT: float("nan") if k % 41 == 0 else 0.004}
    return commands, times


def _hold(env: MatchEnv, k: int, obs: dict) -> tuple[dict, dict | None]:
    del k, obs
    return {s: ArmCommand(env.initial_q, np.zeros(7)) for s in Side}, None


def _noisy(steps: int, **extra: object) -> MatchConfig:
    return MatchConfig(
        steps=steps,
        noise={
            Side.LEFT: NoiseConfig.paper(),
            Side.RIGHT: NoiseConfig(
                puck_position_std=0.003,
                opponent_mallet_std=0.02,
                tracking_loss_hazard=2e-3,
                latency_steps=(1, 3),
            ),
        },
        disturbance=DisturbanceConfig(
            impulse_probability=0.1,
            impulse_std=1.5,
            damping_scale=(0.5, 2.0),
            rim_damping_scale=(0.8, 1.2),
        ),
        rules=RulesConfig(foul_time=2.0, max_speed=3.5),
        **extra,  # type: ignore[arg-type]
    )


def _scenarios(steps: int) -> dict[str, tuple[MatchConfig, Policy, int, dict]]:
    short = max(steps // 10, 50)
    centre = dict(puck_position=(0.05, 0.1))  # at rest in the centre zone: stuck at once
    return {
        "noisy_scripted": (_noisy(steps), _scripted, steps, {}),
        # the match ends, is reset with the streams continuing, and goes on
        "noisy_hold": (_noisy(steps // 2), _hold, steps, centre),
        "plain_hold": (MatchConfig(), _hold, steps, centre),
        "q_linear": (_noisy(steps, interpolation="q_linear"), _scripted, short, {}),
        "cubic": (_noisy(steps, interpolation="cubic"), _scripted, short, {}),
        "exact": (_noisy(steps, control="exact"), _scripted, short, {}),
        # the previous arm tracking (full-model feed-forward, true velocity damped)
        "ideal": (_noisy(steps, tracking="ideal"), _scripted, steps, {}),
        "bare": (MatchConfig(rules_enabled=False, monitor_enabled=False), _scripted, short, {}),
    }


def run_scenario(
    config: MatchConfig, policy: Policy, steps: int, start: dict, seed: int = 3
) -> str:
    h = Hasher()
    env = MatchEnv(config, seed=seed)
    obs = env.reset(seed=seed, **start)
    h.add(obs)
    for k in range(steps):
        if env.match_over:
            h.add(env.report())
            obs = env.reset()  # streams continue
            h.add(obs)
        commands, times = policy(env, k, obs)
        result = env.step(commands, times)
        _add_step(h, env, result)
        obs = result.observations
    h.add(env.report())
    return h.hexdigest()


def run_ik(steps: int, seed: int = 3) -> str:
    """The bench's ik_track loop (guard + IK closed on noisy observations), hashed."""
    h = Hasher()
    env = MatchEnv(_noisy(steps), seed=seed)
    obs = env.reset()
    box = WORKSPACES[Strategy.BALANCED]
    centre = np.array([(box.x_min + box.x_max) / 2, 0.0])
    radius = np.array([0.45 * (box.x_max - box.x_min), 0.9 * box.y_max])
    guards = {
        s: CommandGuard(ArmKinematics(), GuardConfig(strategy=Strategy.BALANCED)) for s in Side
    }
    for side, guard in guards.items():
        guard.reset(obs[side].joint_positions)
    for k in range(steps):
        phase = 2 * np.pi * 0.7 * 0.02 * k
        target = centre + radius * np.array([np.cos(phase), np.sin(phase)])
        if k % 101 == 50:
            target = np.array([np.nan, 0.0])
        commands = {}
        for side, guard in guards.items():
            out = guard.step(target, obs[side].joint_positions, obs[side].joint_velocities)
            h.add(out.command)
            commands[side] = out.command
        result = env.step(commands)
        _add_step(h, env, result)
        obs = result.observations
    h.add(env.report())
    return h.hexdigest()


def fingerprint(steps: int) -> dict[str, str]:
    out = {name: run_scenario(*args) for name, args in _scenarios(steps).items()}
    out["ik_track"] = run_ik(max(steps // 4, 50))
    total = hashlib.sha256("".join(out[k] for k in sorted(out)).encode()).hexdigest()
    out["all"] = total
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=2000)
    args = parser.parse_args()
    result = fingerprint(args.steps)
    for name, digest in result.items():
        print(f"{name:16s} {digest}")
    print(json.dumps({"fingerprint": "sim", "steps": args.steps, **result}))


if __name__ == "__main__":
    main()

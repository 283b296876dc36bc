"""IK + command guard: per-cycle compute time and a fuzz run counting unsafe commands.

Timing: `--cycles` guard steps (one arm) with targets that jump every 10 cycles and a measured
state that lags the command (first-order tracker), p50 / p99 / max in ms of wall time (the
target: p99 <= 0.2 ms) and of this thread's CPU time (the same without the time the OS gave to
other processes: on a shared, loaded machine the wall p99 measures the load, not the code).

Fuzz: `--fuzz` targets (random in the workspace, far outside, NaN, inf, 1e9, sudden jumps every
cycle, malformed arrays, a NaN measured state now and then), the three strategies in turn.
Every command the guard returns (what a node would publish) is re-checked independently with
MuJoCo's kinematics of the same MJCF against the constraint bounds
(docs/rules_and_penalties.md). Target: zero unsafe commands.
Latches are counted and cleared at once (as the training env does at a reset).

    make bench BENCH=ik [ARGS="--cycles 10000 --fuzz 100000 --ik-mode posture"]

`--ik-mode` picks the IK step (paper, the default, or posture) for both parts.

Last stdout line: one JSON object.
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import platform
import time
from collections import Counter

import mujoco
import numpy as np
from airhockey_description.kinematics import ArmKinematics
from airhockey_description.limits import CARTESIAN, IIWA14, Q0
from airhockey_description.paths import ARM_MJCF
from airhockey_description.types import Strategy
from airhockey_description.workspaces import WORKSPACES
from airhockey_ik.guard import CommandGuard, GuardConfig
from airhockey_ik.ik import IK_MODES

STRATEGIES = (Strategy.BALANCED, Strategy.AGGRESSIVE, Strategy.DEFENSIVE)


class IndependentCheck:
    """The constraints (docs/rules_and_penalties.md) checked by MuJoCo, not by the guard."""

    def __init__(self) -> None:
        self.model = mujoco.MjModel.from_xml_path(str(ARM_MJCF))
        self.data = mujoco.MjData(self.model)
        self.ee = self.model.site("ee").id
        self.elbow = self.model.body("link4").id
        self.wrist = self.model.body("link7").id

    def unsafe(self, q: np.ndarray, qd: np.ndarray) -> str | None:
        if q.shape != (7,) or qd.shape != (7,):
            return "shape"
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd))):
            return "non-finite"
        if np.any(np.abs(q) > IIWA14.position_constraint):
            return "joint position"
        if np.any(np.abs(qd) > IIWA14.velocity_constraint):
            return "joint velocity"
        self.data.qpos[:7] = q
        mujoco.mj_kinematics(self.model, self.data)
        x, y, z = self.data.site_xpos[self.ee]
        c = CARTESIAN
        if not (x > c.ee_x_min and abs(y) < c.ee_y_abs_max and c.ee_z_min < z < c.ee_z_max):
            return "end effector"
        if self.data.xpos[self.elbow][2] <= c.link_z_min:
            return "elbow"
        if self.data.xpos[self.wrist][2] <= c.link_z_min:
            return "wrist"
        return None


def track(q_meas: np.ndarray, q_cmd: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A lagging, slightly noisy measured position (a stand-in for the PD-tracked arm)."""
    return q_meas + 0.6 * (q_cmd - q_meas) + rng.normal(0.0, 1e-4, size=7)


def timing(cycles: int, seed: int, ik_mode: str = "paper") -> dict:
    rng = np.random.default_rng(seed)
    kin = ArmKinematics()
    guard = CommandGuard(kin, GuardConfig(strategy=Strategy.BALANCED, ik_mode=ik_mode))
    guard.reset(Q0)
    w = WORKSPACES[Strategy.BALANCED]
    q, qd = Q0.copy(), np.zeros(7)
    times = np.empty(cycles)
    cpu = np.empty(cycles)
    gc.disable()  # the collector is the caller's business; measure the guard itself
    try:
        for i in range(cycles):
            if i % 10 == 0:
                target = np.array([rng.uniform(w.x_min, w.x_max), rng.uniform(-w.y_max, w.y_max)])
            c0 = time.thread_time()
            t0 = time.perf_counter()
            result = guard.step(target, q, qd)
            times[i] = time.perf_counter() - t0
            cpu[i] = time.thread_time() - c0
            q = track(q, result.command.position, rng)
            qd = result.command.velocity
    finally:
        gc.enable()
    ms, cpu_ms = times * 1e3, cpu * 1e3
    return {
        "p50_ms": float(np.percentile(ms, 50)),
        "p99_ms": float(np.percentile(ms, 99)),
        "max_ms": float(ms.max()),
        "mean_ms": float(ms.mean()),
        # CPU time of this thread: the compute alone, without time spent descheduled
        "cpu_p50_ms": float(np.percentile(cpu_ms, 50)),
        "cpu_p99_ms": float(np.percentile(cpu_ms, 99)),
        "cpu_max_ms": float(cpu_ms.max()),
    }


def fuzz_target(rng: np.random.Generator, w, previous: np.ndarray) -> object:
    kind = rng.random()
    if kind < 0.35:  # inside the workspace
        return np.array([rng.uniform(w.x_min, w.x_max), rng.uniform(-w.y_max, w.y_max)])
    if kind < 0.55:  # far outside, up to 10 m
        return rng.uniform(-10.0, 10.0, size=2)
    if kind < 0.62:
        return np.array([np.nan, rng.uniform(-1, 1)])
    if kind < 0.69:
        return np.array([rng.choice([np.inf, -np.inf]), rng.uniform(-1, 1)])
    if kind < 0.76:
        return rng.choice([1e9, -1e9], size=2)
    if kind < 0.80:
        return rng.uniform(-1, 2, size=rng.choice([1, 4, 7]))  # malformed length
    if kind < 0.83:
        return np.append(rng.uniform(0.6, 1.3, 2), rng.uniform(-5, 5))  # xyz with a wild z
    return previous  # hold the last target for a while


def fuzz(n: int, seed: int, ik_mode: str = "paper") -> dict:
    rng = np.random.default_rng(seed + 1)
    kin = ArmKinematics()
    check = IndependentCheck()
    unsafe: Counter[str] = Counter()
    statuses: Counter[str] = Counter()
    latches = 0
    published = 0
    target: object = np.array([0.9, 0.0])
    q, qd = Q0.copy(), np.zeros(7)
    per_strategy = max(1, n // len(STRATEGIES))
    guard = CommandGuard(kin, GuardConfig(strategy=STRATEGIES[0], ik_mode=ik_mode))
    guard.reset(Q0)
    for i in range(n):
        strategy = STRATEGIES[min(i // per_strategy, len(STRATEGIES) - 1)]
        if guard.config.strategy != strategy:
            guard.config = GuardConfig(strategy=strategy, ik_mode=ik_mode)
        w = WORKSPACES[strategy]
        if rng.random() < 0.5:  # half the cycles: a sudden jump to a new target
            target = fuzz_target(rng, w, np.asarray(target))
        q_in = q.copy()
        if rng.random() < 0.01:
            q_in[rng.integers(7)] = np.nan
        result = guard.step(target, q_in, qd)
        published += 1
        statuses[result.status.name] += 1
        reason = check.unsafe(result.command.position, result.command.velocity)
        if reason is not None:
            unsafe[reason] += 1
        if result.latched:
            latches += 1
            guard.clear_fault()
        q = track(q, result.command.position, rng)
        qd = result.command.velocity
    return {
        "published": published,
        "unsafe": sum(unsafe.values()),
        "unsafe_by_reason": dict(unsafe),
        "latched_refusals": latches,
        "statuses": dict(statuses),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cycles", type=int, default=10_000)
    parser.add_argument("--fuzz", type=int, default=100_000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--ik-mode", choices=IK_MODES, default="paper", help="the IK step")
    args = parser.parse_args()
    t0 = time.perf_counter()
    timed = timing(args.cycles, args.seed, args.ik_mode)
    print(
        f"IK + guard per cycle over {args.cycles} cycles: p50 {timed['p50_ms']:.4f} ms, "
        f"p99 {timed['p99_ms']:.4f} ms, max {timed['max_ms']:.4f} ms (target p99 <= 0.2 ms)"
    )
    print(
        f"  thread CPU time: p50 {timed['cpu_p50_ms']:.4f} ms, p99 {timed['cpu_p99_ms']:.4f} ms, "
        f"max {timed['cpu_max_ms']:.4f} ms (wall minus time descheduled by other load)"
    )
    fuzzed = fuzz(args.fuzz, args.seed, args.ik_mode)
    print(
        f"fuzz: {fuzzed['published']} commands, {fuzzed['unsafe']} unsafe "
        f"{fuzzed['unsafe_by_reason']}, {fuzzed['latched_refusals']} latched refusals"
    )
    print(f"statuses: {fuzzed['statuses']}")
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    print(
        json.dumps(
            {
                "bench": "ik",
                "ik_mode": args.ik_mode,
                "cycles": args.cycles,
                **timed,
                "p99_target_ms": 0.2,
                "p99_ok": timed["p99_ms"] <= 0.2,
                "fuzz_targets": args.fuzz,
                "unsafe_commands": fuzzed["unsafe"],
                "unsafe_by_reason": fuzzed["unsafe_by_reason"],
                "latched_refusals": fuzzed["latched_refusals"],
                "statuses": fuzzed["statuses"],
                "cpu": platform.processor() or platform.machine(),
                "load_avg_1min": load,
                "wall_s": round(time.perf_counter() - t0, 1),
            }
        )
    )


if __name__ == "__main__":
    main()

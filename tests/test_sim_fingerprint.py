"""Seeded MatchEnv runs are pinned bit for bit (tests/sim_fingerprint.py): speed work on the sim,
the control path, the monitor, the rules, the noise or the IK must not change a single bit.

The pinned digests were recorded before the issue-3 speed work (commit 0834790) and reproduced
after it. Floating-point results depend on the numeric libraries and the CPU's kernels, so the
pin is only compared in the environment it was recorded in; elsewhere the replay test still
checks that the same seed gives the same digests twice in one process.
"""

from __future__ import annotations

import platform
from pathlib import Path

import mujoco
import numpy as np
import pinocchio
import pytest
from sim_fingerprint import fingerprint

STEPS = 200
RECORDED_IN = {
    "numpy": "2.4.6",
    "mujoco": "4.0.1",
    "pinocchio": "4.1.0",
    "machine": "x86_64",
    "cpu": "AMD EPYC",
}
PINNED = {
    "noisy_scripted": "968626d76f39b0de581e64ad9c112b1f4bc97a8c31cf126b12dc062989ba7821",
    "noisy_hold": "f9dcb469763dd1410aac94d477aef81fa2e88b8fa0771b65b48682735f0a5eb1",
    "plain_hold": "1dc9b951fee839f1f74360f6845794b8f9e67dcdb982b7bba2cf5483ee7455ad",
    "q_linear": "c2ffd99310f77fe3b23bc63477666de6cb696e8d38cf49594aca2aa544fbfcc4",
    "cubic": "66323968f79a5c3b4d12f97c94f123e074273be3e49b4c22632920a0df6d80f2",
    "exact": "d226383ed340efe12c1f121b5da22a0544f528b1fc91265f3121028b366fd180",
    "bare": "50682a7cd590bb8e6136d22df422734af9dc62e27f0a6ba9c97922fc7f8adfd8",
    "ik_track": "204230842bf986792496084140acf1766defaef5001e3ef004551e3995db71d0",
}


def _cpu_model() -> str:
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.exists():
        for line in cpuinfo.read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    return platform.processor()


def _environment() -> dict[str, str]:
    return {
        "numpy": np.__version__,
        "mujoco": mujoco.__version__,
        "pinocchio": pinocchio.__version__,
        "machine": platform.machine(),
        "cpu": _cpu_model(),
    }


@pytest.fixture(scope="module")
def digests() -> dict[str, str]:
    return fingerprint(STEPS)


def test_when_seeded_runs_are_replayed_expect_the_pinned_bits(digests):
    if _environment() != RECORDED_IN:
        pytest.skip(f"digests pinned in {RECORDED_IN}, this is {_environment()}")
    assert {k: digests[k] for k in PINNED} == PINNED


def test_when_the_same_seed_runs_twice_expect_the_same_digests(digests):
    again = fingerprint(STEPS)
    assert again == digests
    assert len(set(PINNED)) == len({digests[k] for k in PINNED})  # the scenarios differ

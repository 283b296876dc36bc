"""Seeded MatchEnv runs are pinned bit for bit (tests/sim_fingerprint.py): speed work on the sim,
the control path, the monitor, the rules, the noise or the IK must not change a single bit.

The pinned digests are those of the default scene (MuJoCo's implicit joint damping on, the
challenge's integrator setting), from `python tests/sim_fingerprint.py --steps 200`; a change to
the physics itself changes them all, since every scenario has damped joints. Floating-point
results depend on the numeric libraries and the CPU's kernels, so the pin is only compared in the
environment it was recorded in; elsewhere the replay test still checks that the same seed gives
the same digests twice in one process.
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
    "simd": "avx2,fma,avx512f",
}
PINNED = {
    "noisy_scripted": "4834ff8be58726fa7812506d08eb3ccbe76170749357b6ce8875d952714192a9",
    "noisy_hold": "46e528bc8bf8fd885255b39f858aa7c28915c712b79d267619d87aedb2c594a5",
    "plain_hold": "1bd35fe5ab79e93a2bb779ab84049c94e6da51b23f57f58dd1e56c35c85f1c25",
    "q_linear": "db0e09ac59dab9377ad0cf1fc3b1e7294f91d24e29fbee09104e4b8357831ed8",
    "cubic": "da6b3c145223adea9cd51bd0b8c0a43e4ac62c9d25339238e9286142668227e6",
    "exact": "b1e39177c7e90493e37612d3869bffd4541a9aafdad259dd1384f74d075aa2b6",
    "bare": "8e8959f3fd9698428f3dee3fdae6210a368b3f7415393ba12acae6d9631d6035",
    "ik_track": "67ef203b8be14133c068a78a5143bb08261e50488355499ac0fa963252378ba0",
}


def _cpu_model() -> str:
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.exists():
        for line in cpuinfo.read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    return platform.processor()


def _vector_units() -> str:
    """The SIMD extensions that pick BLAS and MuJoCo kernels: two CPUs of one model name
    (e.g. "AMD EPYC" with and without AVX-512) round a small matmul differently."""
    cpuinfo = Path("/proc/cpuinfo")
    flags: set[str] = set()
    if cpuinfo.exists():
        for line in cpuinfo.read_text().splitlines():
            if line.startswith("flags"):
                flags = set(line.split(":", 1)[1].split())
                break
    return ",".join(f for f in ("avx2", "fma", "avx512f") if f in flags)


def _environment() -> dict[str, str]:
    return {
        "numpy": np.__version__,
        "mujoco": mujoco.__version__,
        "pinocchio": pinocchio.__version__,
        "machine": platform.machine(),
        "cpu": _cpu_model(),
        "simd": _vector_units(),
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

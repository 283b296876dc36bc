"""Seeded MatchEnv runs are pinned bit for bit (tests/sim_fingerprint.py): speed work on the sim,
the control path, the monitor, the rules, the noise or the IK must not change a single bit.

The pinned digests are those of the default scene (MuJoCo's implicit joint damping on, the
challenge's integrator setting), from `python tests/sim_fingerprint.py --steps 200`; a change to
the physics itself changes them all, since every scenario has damped joints. Floating-point
results depend on the numeric libraries and the CPU's kernels, so the pin is only compared in the
environment it was recorded in; elsewhere the replay test still checks that the same seed gives
the same digests twice in one process.

"ideal" (MatchConfig(tracking="ideal")) was pinned to the digest noisy_scripted had before the
challenge's arm tracking became the default: the ideal tracking is that controller, bit for bit.
The mallet-puck contact's friction (the challenge's mixing, docs/table_and_robot.md) moved the
three scenarios with mallet contacts (noisy_scripted, ideal, ik_track), re-pinned then.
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
    "noisy_scripted": "3c0614f02ddd965dc88a3040963e4e11cba8332dc66fbed676927f19b2d03866",
    "noisy_hold": "1393857766c6063df1d3c7c4011b77b82e2b170ef544464d125cf9ac9cdfc7c3",
    "plain_hold": "c538ad14b7559d5b841db6233f0dfa1b1370e3b4af3eb2692782fe79e7ec351f",
    "q_linear": "236658ecb54d021ecf24108b7d75e9b60c8ca3a91ef01c42cd4a54b062440c57",
    "cubic": "6489ddd2c3db37cb88ab8534bb1652638defb123037177a8602db91e0a2774cf",
    "exact": "c93271f3a9e44598b10f0aafcba6a36ca72a7d98baa140fb4976cee78e44f11e",
    "ideal": "5141ebd394bad491c5f351d0d04390ab14a0e3c8a5c15e88d9af5ca01c1210a3",
    "bare": "7875da33fcd40e0d59a97547e474fabe0c6455f0e350e9e80b1d0e0a325eeabc",
    "ik_track": "8acae8a547ea191f62ad27f9300ecd1acef6fbb710138b6568bcbf6b3e8950b5",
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

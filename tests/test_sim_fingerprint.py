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
The tournament stage's rims (solref 0.0075 / 0.1, the rim mesh) moved every scenario whose puck
meets a rim; all were re-pinned then, on a CPU without AVX-512.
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
    "simd": "avx2,fma",
}
PINNED = {
    "noisy_scripted": "350c276a8fb8ea7695857d4e201d5285241392b04669d11d8dad6e0c8a799343",
    "noisy_hold": "2f5754155ec26abe3a53b96ff7962b9bb7b64b524feb7f19cb493e4604d02306",
    "plain_hold": "c538ad14b7559d5b841db6233f0dfa1b1370e3b4af3eb2692782fe79e7ec351f",
    "q_linear": "22134c3fbb4e02590ab105f97ab7a3a5cad8d482443b4d9ee3185ec3c04a0d87",
    "cubic": "dee0d845d2e3a776b157a217989db6451513e5c52a1a69bdb504c4d557d64be6",
    "exact": "8b0f841a5b1a34b2fc1b4ca9a9145653d86bb6a8caeabe45821afe8c474ed3d1",
    "ideal": "a4b2832c5ddedc76f44bf105d4746c685a56df536701e828e4bd8b89a964cb8b",
    "bare": "7875da33fcd40e0d59a97547e474fabe0c6455f0e350e9e80b1d0e0a325eeabc",
    "ik_track": "fb4f186ddf37efcc17d60eeecc1ca5247355f491a0f4404209f79ded538ca5e4",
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

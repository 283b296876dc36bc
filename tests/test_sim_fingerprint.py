"""Seeded MatchEnv runs are pinned bit for bit (tests/sim_fingerprint.py): speed work on the sim,
the control path, the monitor, the rules, the noise or the IK must not change a single bit.

The pinned digests are those of the default scene (MuJoCo's implicit joint damping on, the
challenge's integrator setting), from `python tests/sim_fingerprint.py --steps 200`; a change to
the physics itself changes them all, since every scenario has damped joints. Floating-point
results depend on the numeric libraries and the CPU's kernels, so the pin is only compared in the
environment it was recorded in; elsewhere the replay test still checks that the same seed gives
the same digests twice in one process.

"ideal" (MatchConfig(tracking="ideal")) is pinned to the digest noisy_scripted had before the
challenge's arm tracking became the default: the ideal tracking is that controller, bit for bit.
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
    "noisy_scripted": "89245cf6c4a000f0516954810732bc3c10344c1c50bfcb7a3d3f1e4fe935a7d9",
    "noisy_hold": "d934616fc4b2d8c52493a2dbcc8ea264f92115142d8bd0666d8f34b5fa3ffd80",
    "plain_hold": "37123961b748b8dda3fcab73bcc275ac84b1145df06ef53e3ee0b5234a17fdd4",
    "q_linear": "24ddd49356a5227a4afdae8fa68bd44fdfea1ddbc41aef2180ffb2ad094e8d58",
    "cubic": "0b36a63abfffb265157e80e5bf0217eaa2ee51663f992bee8b06ee16f37b157e",
    "exact": "4681eed56dd1f55bb9ba634ee878b05a6bec548864965cac1d87975e63672925",
    "ideal": "fc5f17b623fd0e798bb612427fb83ef55e0cc8abe7eef793e0bc0a7631ba86da",
    "bare": "8785feed0d7175c6358a18ffdf83adbcf1b723d013313a9ab85de4459f6b433c",
    "ik_track": "1426cdd4d49a1a4be364ae7b8f6fdc2214a77bad14d8ee4e6d2f2078ff2271bf",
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

"""One name -> policy factory for evaluation, training opponents and the policy node.

Specs: `baseline` (our scripted opponent), `challenge_baseline` (the Robot Air Hockey
Challenge's own baseline agent, rebuilt: `challenge_baseline.agent`), `hold`, `ensemble` (or
`ensemble:<root>` with <root>/<strategy>/ policy directories, e.g. freshly trained ones), a
strategy name (`balanced`, `aggressive`, `defensive`: the shipped checkpoint of that strategy)
or a path to a policy directory (see `policy_files`).
Shipped checkpoints live in `airhockey_policy/checkpoints/<strategy>/`; the environment variable
AIRHOCKEY_CHECKPOINTS points at another root with the same layout.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from airhockey_description.types import MalletPolicy

from airhockey_policy.agent.policy_files import LEARNED, META_FILE, WEIGHTS_FILE, recorded_ik_mode

CHECKPOINTS_DIR = Path(__file__).resolve().parent.parent / "checkpoints"
SCRIPTED = ("baseline", "challenge_baseline", "hold")
NAMED = (*SCRIPTED, "ensemble", *LEARNED)
# Scripted players that are faithful only behind one IK step: the challenge's agent strikes
# forwards at up to 1.34 m/s, which the paper's step holds to about 1 m/s (docs/opponents.md).
PREFERRED_IK_MODE = {"challenge_baseline": "posture"}


def preferred_ik_mode(specs: tuple[str, ...], default: str = "paper") -> str:
    """The IK step the scripted players want (PREFERRED_IK_MODE) where only scripted players
    play, else `default`: a learned policy's own step decides wherever one plays."""
    if not all(spec in SCRIPTED for spec in specs):
        return default
    return next((PREFERRED_IK_MODE[s] for s in specs if s in PREFERRED_IK_MODE), default)


def match_ik_mode(specs: tuple[str, ...]) -> str:
    """The IK step of a match between `specs` when none is asked for: the one the policy
    directories learned with, else the scripted players' preference, else paper; a
    ValueError where two policy directories disagree."""
    return recorded_ik_mode(specs, preferred_ik_mode(specs))


def checkpoints_root(root: Path | str | None = None) -> Path:
    if root is not None:
        return Path(root)
    env = os.environ.get("AIRHOCKEY_CHECKPOINTS")
    return Path(env) if env else CHECKPOINTS_DIR


def shipped_checkpoint(name: str, root: Path | str | None = None) -> Path:
    """Directory of a shipped strategy checkpoint; a clear error when it is not there."""
    directory = checkpoints_root(root) / name
    if not ((directory / META_FILE).is_file() and (directory / WEIGHTS_FILE).is_file()):
        raise FileNotFoundError(
            f"no shipped '{name}' checkpoint: expected {directory}/{META_FILE} and "
            f"{WEIGHTS_FILE}. Train one (python training/train.py --strategy {name} ...) and "
            f"copy its <run>/policy directory there, or set AIRHOCKEY_CHECKPOINTS."
        )
    return directory


def make_policy(
    spec: str,
    *,
    kinematics: Any = None,
    seed: int = 0,
    match_steps: int = 45_000,
    deterministic: bool = True,
    checkpoints: Path | str | None = None,
    device: str = "cpu",
    backend: str = "torch",
) -> MalletPolicy:
    """Build the policy named by `spec` (see the module docstring); `backend` picks how a
    learned policy runs its step (`torch` or `onnx`, see `dreamer.inference.BACKENDS`)."""
    if kinematics is None:
        from airhockey_description.kinematics import ArmKinematics

        kinematics = ArmKinematics()
    if spec == "baseline":
        from airhockey_policy.baseline.agent import BaselinePolicy

        return BaselinePolicy(kinematics)
    if spec == "challenge_baseline":
        from airhockey_policy.challenge_baseline.agent import ChallengeBaselinePolicy

        return ChallengeBaselinePolicy(kinematics)
    if spec == "hold":
        from airhockey_policy.hold import HoldPolicy

        return HoldPolicy(kinematics)
    from airhockey_policy.agent.dreamer_policy import DreamerPolicy

    def dreamer(path: Path, member_seed: int) -> DreamerPolicy:
        return DreamerPolicy(
            path,
            kinematics=kinematics,
            seed=member_seed,
            deterministic=deterministic,
            device=device,
            backend=backend,
        )

    if spec == "ensemble" or spec.startswith("ensemble:"):
        from airhockey_policy.ensemble.policy import EnsemblePolicy

        if spec.startswith("ensemble:"):
            checkpoints = spec.split(":", 1)[1]
        members = {
            name: dreamer(shipped_checkpoint(name, checkpoints), seed + i)
            for i, name in enumerate(LEARNED)
        }
        return EnsemblePolicy(**members, match_steps=match_steps)
    if spec in LEARNED:
        return dreamer(shipped_checkpoint(spec, checkpoints), seed)
    path = Path(spec).expanduser()
    if not path.exists():
        raise ValueError(f"unknown policy {spec!r}: not one of {list(NAMED)} and no such path")
    return dreamer(path, seed)

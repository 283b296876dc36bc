"""Atomic checkpoints of the whole learner, loaded back only after validation."""

from __future__ import annotations

import dataclasses
import zipfile
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import torch
from airhockey_description.files import atomic_path

from .agent import DreamerAgent
from .config import DreamerConfig

FORMAT = "airhockey-dreamerv3/1"
# Config fields a resumed learner may take new values of: they weigh or schedule the losses,
# none changes a tensor shape, the replay layout or the optimiser's state.
# Loss weights and schedule, the step size (the optimiser's moments stay; a long run that
# oscillates continues with a smaller one), the actor's std floor (the same outputs give a std
# at most the old floor apart: a precise task lets a trained actor below it), and the replay's
# capacity (a smaller one keeps the newest steps: a resumed run can drop experience labelled by
# an older demonstrator).
RESUME_MAY_CHANGE = (
    "lr",
    "minstd",
    "bc_scale",
    "bc_keyframe",
    "actent",
    "train_ratio",
    "imag_horizon",
    "imag_last",
    "replay_capacity",
    "compile",  # how the update runs, not what it computes
    "bf16",
)


class CheckpointError(ValueError):
    """A checkpoint that is unreadable or does not match what the caller expects."""


def save_checkpoint(path: str | Path, agent: DreamerAgent, optimizer: bool = True) -> None:
    """Weights, optimiser and normaliser state, counters, `agent.extra` (the caller's own
    counters, e.g. environment steps) and config in one file; `optimizer=False` leaves out the
    optimiser moments (a policy export: a third of the size, enough to act). Written to a
    temporary file in the same folder, fsynced, then os.replace()d: a kill at any moment leaves
    either the previous checkpoint or the new one, never a torn file."""
    path = Path(path)
    payload = {
        "format": FORMAT,
        "config": agent.config.to_dict(),
        "obs_dim": agent.obs_dim,
        "act_dim": agent.act_dim,
        "seed": agent.seed,
        "updates": agent.updates,
        "modules": {k: m.state_dict() for k, m in agent.modules().items()},
        "generator": agent.generator.get_state(),
        "extra": dict(agent.extra),
    }
    if optimizer:
        payload["optimizer"] = agent.opt.state_dict()
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        torch.save(payload, tmp)


def _read(path: Path) -> dict[str, Any]:
    """The payload of a checkpoint file. Damage is named in one line: torch.load's own errors
    are empty (an empty file) or several lines that suggest an unsafe load (random bytes)."""
    if not path.is_file():
        raise CheckpointError(f"no checkpoint at {path}")
    size = path.stat().st_size
    if size == 0:
        raise CheckpointError(f"checkpoint {path} is empty (0 bytes)")
    if not zipfile.is_zipfile(path):  # what torch.save writes; a cut-short one has no index
        raise CheckpointError(
            f"checkpoint {path} is damaged or no checkpoint: {size} bytes but not the zip "
            "archive torch.save writes"
        )
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:
        lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
        detail = f"{type(exc).__name__}: {lines[0]}" if lines else type(exc).__name__
        raise CheckpointError(f"checkpoint {path} is unreadable: {detail}") from exc
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise CheckpointError(f"{path} is not a {FORMAT} checkpoint")
    return payload


def _load_into(agent: DreamerAgent, payload: dict[str, Any], path: Path) -> None:
    for name, module in agent.modules().items():
        state = payload["modules"].get(name)
        if state is None:
            raise CheckpointError(f"checkpoint {path} lacks module {name!r}")
        own = module.state_dict()
        if set(state) != set(own):
            missing, unexpected = sorted(set(own) - set(state)), sorted(set(state) - set(own))
            raise CheckpointError(
                f"checkpoint {path} module {name!r}: missing {missing}, unexpected {unexpected}"
            )
        for key, value in state.items():
            if value.shape != own[key].shape:
                raise CheckpointError(
                    f"checkpoint {path} {name}.{key} has shape {tuple(value.shape)}, "
                    f"expected {tuple(own[key].shape)}"
                )
        module.load_state_dict(state)
    if "optimizer" in payload:  # absent in policy exports: the optimiser starts fresh
        agent.opt.load_state_dict(payload["optimizer"])
        for group in agent.opt.param_groups:  # the saved state carries the saved step size
            group["lr"] = agent.config.lr
    agent.generator.set_state(payload["generator"])
    agent.updates = int(payload["updates"])
    agent.extra = dict(payload["extra"])


def load_checkpoint(
    path: str | Path,
    device: str | torch.device | None = "cpu",
    expect_config: DreamerConfig | None = None,
    expect_dims: tuple[int, int] | None = None,
    may_change: Iterable[str] = (),
) -> DreamerAgent:
    """Rebuild the learner from a checkpoint. Raises CheckpointError with the reason when the
    file is torn or foreign, when its config or (obs_dim, act_dim) differ from the expected
    ones, or when any tensor shape disagrees with the rebuilt networks. Fields in
    `may_change` (loss weights, schedule, step size; never shapes or the optimiser's
    moments) take the expected config's values instead, e.g. a resumed run that fades out
    behaviour cloning."""
    path = Path(path)
    payload = _read(path)
    try:
        config = DreamerConfig.from_dict(payload["config"])
    except (TypeError, ValueError) as exc:
        raise CheckpointError(f"checkpoint {path} has an invalid config: {exc}") from exc
    if expect_config is not None:
        unknown = sorted(set(may_change) - set(RESUME_MAY_CHANGE))
        if unknown:
            raise ValueError(f"fields {unknown} cannot change at resume: {RESUME_MAY_CHANGE}")
        changed = {k: getattr(expect_config, k) for k in may_change}
        config = dataclasses.replace(config, **changed)
    if expect_config is not None and config != expect_config:
        want, got = expect_config.to_dict(), config.to_dict()
        diff = {k: (got[k], want[k]) for k in want if got[k] != want[k]}
        raise CheckpointError(f"checkpoint {path} config differs (saved, expected): {diff}")
    dims = (int(payload["obs_dim"]), int(payload["act_dim"]))
    if expect_dims is not None and dims != tuple(expect_dims):
        raise CheckpointError(
            f"checkpoint {path} is for (obs_dim, act_dim) = {dims}, expected {tuple(expect_dims)}"
        )
    agent = DreamerAgent(config, *dims, device=device, seed=int(payload["seed"]))
    _load_into(agent, payload, path)
    return agent

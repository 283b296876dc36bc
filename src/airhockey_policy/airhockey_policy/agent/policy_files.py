"""The on-disk layout of a trained policy, shared by training exports, the self-play pool, the
shipped checkpoints and the policy node:

    <policy dir>/agent.json   {"format", "strategy", "dreamer_size", "dreamer", "env_steps", ...}
    <policy dir>/agent.pt     the DreamerV3 weights (airhockey_policy.dreamer.checkpoint)

A directory is written next to its destination and renamed into place, so a reader never sees a
half-written policy.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from airhockey_description.files import atomic_dir
from airhockey_description.types import Strategy

FORMAT = "airhockey-policy/1"
META_FILE = "agent.json"
WEIGHTS_FILE = "agent.pt"
LEARNED = {s.name.lower(): s for s in (Strategy.BALANCED, Strategy.AGGRESSIVE, Strategy.DEFENSIVE)}


@dataclass(frozen=True)
class PolicyFiles:
    directory: Path
    strategy: Strategy
    weights: Path
    meta: dict[str, Any]


def resolve_policy_dir(path: Path) -> Path:
    """Accept the directory itself or either of its two files."""
    path = Path(path)
    if path.is_file() and path.name in (META_FILE, WEIGHTS_FILE):
        return path.parent
    return path


def read_policy_dir(path: Path) -> PolicyFiles:
    directory = resolve_policy_dir(path)
    if not directory.is_dir():
        raise FileNotFoundError(f"policy directory {directory} does not exist")
    meta_file, weights = directory / META_FILE, directory / WEIGHTS_FILE
    for f in (meta_file, weights):
        if not f.is_file():
            raise FileNotFoundError(
                f"policy directory {directory} lacks {f.name} "
                f"(a policy is {META_FILE} + {WEIGHTS_FILE})"
            )
    try:
        meta = json.loads(meta_file.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"{meta_file} is not valid JSON: {exc}") from None
    if meta.get("format") != FORMAT:
        raise ValueError(f"{meta_file}: format {meta.get('format')!r}, expected {FORMAT!r}")
    strategy = LEARNED.get(str(meta.get("strategy")))
    if strategy is None:
        raise ValueError(f"{meta_file}: strategy {meta.get('strategy')!r} not in {list(LEARNED)}")
    return PolicyFiles(directory=directory, strategy=strategy, weights=weights, meta=meta)


def write_policy_dir(
    directory: Path,
    strategy: str,
    save_weights: Callable[[Path], None],
    meta: dict[str, Any] | None = None,
) -> Path:
    """Write (or atomically replace) a policy directory; `save_weights(path)` writes agent.pt."""
    if strategy not in LEARNED:
        raise ValueError(f"strategy {strategy!r} not in {list(LEARNED)}")
    directory = Path(directory)
    with atomic_dir(directory) as tmp:
        save_weights(tmp / WEIGHTS_FILE)
        data = {"format": FORMAT, "strategy": strategy, **(meta or {})}
        (tmp / META_FILE).write_text(json.dumps(data, indent=1))
    return directory


def recorded_ik_mode(specs: tuple[str, ...], default: str = "paper") -> str:
    """The IK step the policy directories among `specs` learned with (agent.json `ik_mode`),
    else `default` (registry names and older policies); a ValueError if two of them learned
    with different ones: one arm-pipeline setting serves both arms of a match."""
    modes = {
        str(read_policy_dir(Path(spec)).meta.get("ik_mode", default))
        for spec in specs
        if Path(spec).is_dir()
    }
    if len(modes) > 1:
        raise ValueError(
            f"the policies learned with different IK modes {sorted(modes)}: choose one"
        )
    return modes.pop() if modes else default

"""DreamerV3 hyper-parameters as one frozen dataclass plus named size presets.

See docs/training_recipe.md#dreamerv3.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
from dataclasses import dataclass
from typing import Any

# The value types a field of each annotation accepts (an int is a float's value too).
_FIELD_KINDS: dict[str, tuple[type, ...]] = {"int": (int,), "float": (int, float), "bool": (bool,)}


@dataclass(frozen=True)
class DreamerConfig:
    """Every knob of the 2024 recipe; defaults are the reference values (size1m network)."""

    # Network sizes.
    deter: int = 512
    hidden: int = 64
    classes: int = 4
    stoch: int = 32
    blocks: int = 8
    units: int = 64
    enc_layers: int = 3
    dec_layers: int = 3
    rew_layers: int = 1
    con_layers: int = 1
    actor_layers: int = 3
    critic_layers: int = 3
    img_layers: int = 2
    obs_layers: int = 1
    dyn_layers: int = 1
    norm_eps: float = 1e-4
    unimix: float = 0.01
    bins: int = 255
    bin_range: float = 20.0
    # World-model losses.
    free_nats: float = 1.0
    dyn_scale: float = 1.0
    rep_scale: float = 0.1
    rec_scale: float = 1.0
    rew_scale: float = 1.0
    con_scale: float = 1.0
    # Actor-critic.
    discount_horizon: float = 333.0
    imag_horizon: int = 15
    imag_last: int = 0  # imagine from the last K replayed steps of each chunk; 0 = all
    lam: float = 0.95
    actent: float = 3e-4
    minstd: float = 0.1
    maxstd: float = 1.0
    slowreg: float = 1.0
    slow_decay: float = 0.98
    retnorm_decay: float = 0.99
    retnorm_limit: float = 1.0
    retnorm_lo: float = 5.0
    retnorm_hi: float = 95.0
    policy_scale: float = 1.0
    value_scale: float = 1.0
    repval_scale: float = 0.3
    # Behaviour cloning of demonstrated replay steps (not in the paper; 0 = off): the actor also
    # maximises the likelihood of a demonstrator's actions, on the posterior features of the
    # replayed steps it chose, with this weight. A warm start for budgets far below the paper's.
    bc_scale: float = 0.0
    # Keyframe weighting of that term (0 = uniform): a demonstrated step weighs
    # 1 + bc_keyframe * |label - previous action| (normalised units), so that the steps where
    # the teacher asks for something other than what the agent just did, the strike starts and
    # the states where a clone stalls, are not drowned by the many steps where copying its own
    # previous action already matches the label (the copycat problem of cloning with memory).
    bc_keyframe: float = 0.0
    # Optimiser (one LaProp for all parameters).
    lr: float = 4e-5
    eps: float = 1e-20
    beta1: float = 0.9
    beta2: float = 0.999
    agc: float = 0.3
    agc_pmin: float = 1e-3
    warmup: int = 1000
    # Replay and schedule.
    batch_size: int = 16
    batch_length: int = 64
    replay_context: int = 1
    train_ratio: float = 512.0
    replay_capacity: int = 5_000_000
    replay_mem_gb: float = 8.0
    # Speed options.
    bf16: bool = False
    # torch.compile the update's forward pass (world-model roll, imagination, losses) and so,
    # through AOTAutograd, its backward: same mathematics, far fewer kernel launches on small
    # batches. The first update pays the compile (printed by the trainer); False = eager.
    compile: bool = False

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):  # a YAML "1e-4" is a string: refuse it here, by name
            kinds = _FIELD_KINDS[f.type]
            value = getattr(self, f.name)
            if not isinstance(value, kinds) or (isinstance(value, bool) and bool not in kinds):
                raise ValueError(f"DreamerConfig.{f.name} must be {f.type}, got {value!r}")
        positive = ("deter", "hidden", "classes", "stoch", "blocks", "units", "batch_size")
        for name in positive:
            if getattr(self, name) <= 0:
                value = getattr(self, name)
                raise ValueError(f"DreamerConfig.{name} must be positive, got {value}")
        if self.deter % self.blocks:
            raise ValueError(f"deter ({self.deter}) must be divisible by blocks ({self.blocks})")
        if self.bins % 2 == 0:
            raise ValueError(f"bins must be odd so that zero is a bin, got {self.bins}")
        if self.classes > 255:
            raise ValueError("classes must fit in uint8 (the replay stores latent indices)")
        if self.imag_horizon < 1 or self.batch_length < 2:
            raise ValueError("imag_horizon must be >= 1 and batch_length >= 2")
        if not 0 <= self.imag_last <= self.batch_length:
            raise ValueError("imag_last must be in [0, batch_length] (0 = every replayed step)")
        if not (math.isfinite(self.bc_scale) and self.bc_scale >= 0.0):
            raise ValueError(f"bc_scale must be >= 0, got {self.bc_scale}")
        if not (math.isfinite(self.bc_keyframe) and self.bc_keyframe >= 0.0):
            raise ValueError(f"bc_keyframe must be >= 0, got {self.bc_keyframe}")
        if self.replay_context not in (0, 1):
            raise ValueError("replay_context must be 0 or 1")

    @property
    def stoch_flat(self) -> int:
        return self.stoch * self.classes

    @property
    def discount(self) -> float:
        """Per-step discount of the returns (and the continue target of terminal-free steps)."""
        return 1.0 - 1.0 / self.discount_horizon

    @property
    def feat_dim(self) -> int:
        return self.deter + self.stoch_flat

    @property
    def updates_per_env_step(self) -> float:
        """The train ratio's reference meaning: replayed steps per environment step."""
        return self.train_ratio / (self.batch_size * self.batch_length)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> DreamerConfig:
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ValueError(f"unknown DreamerConfig fields: {unknown}")
        # A float field given as text that reads as a number takes that number (YAML 1.1
        # leaves "1e-4" a string): a config saved so, in a checkpoint too, stays readable.
        floats = {f.name for f in dataclasses.fields(cls) if f.type == "float"}
        values = dict(values)
        for name in floats & set(values):
            if isinstance(values[name], str):
                with contextlib.suppress(ValueError):  # else __post_init__ names the field
                    values[name] = float(values[name])
        return cls(**values)


_SIZES: dict[str, dict[str, int]] = {
    "size1m": {"deter": 512, "hidden": 64, "classes": 4, "units": 64},
    "size12m": {"deter": 2048, "hidden": 256, "classes": 16, "units": 256},
    "size25m": {"deter": 3072, "hidden": 384, "classes": 24, "units": 384},
}
PRESETS: tuple[str, ...] = tuple(_SIZES)


def preset(name: str, **overrides: Any) -> DreamerConfig:
    """A size preset with optional field overrides, e.g. preset("size12m", imag_horizon=50)."""
    if name not in _SIZES:
        raise ValueError(f"unknown preset {name!r}; choose one of {PRESETS}")
    values = {**_SIZES[name], **overrides}
    known = {f.name for f in dataclasses.fields(DreamerConfig)}
    unknown = sorted(set(values) - known)
    if unknown:
        raise ValueError(f"unknown DreamerConfig fields: {unknown}")
    return DreamerConfig(**values)

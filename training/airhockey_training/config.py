"""The training run's configuration: one dataclass tree, saved in full with every run.

Any field can be overridden from the command line as `--set key=value` (nested keys with dots,
values parsed as YAML: `--set dreamer.imag_horizon=50 --set selfplay.enabled=false`).
"""

from __future__ import annotations

import dataclasses
import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from airhockey_description.files import atomic_write_text
from airhockey_sim_bridge.sim.noise import NoiseConfig as SimNoiseConfig

STRATEGIES = ("balanced", "aggressive", "defensive")
DEMO_ACTIONS = ("target", "inverse")
BACKENDS = ("inline", "mp", "ray")
PINNABLE = ("baseline", "challenge_baseline")  # scripted registry policies for pool entry 0


@dataclass
class NoiseConfig:
    """Learner-only stochasticity (docs/rules_and_penalties.md); opponents see the clean game.

    `sim` is what the simulation does to the learner's observations (its per-arm NoiseConfig);
    the two other kinds live on the agent side, after the observation's forward kinematics and
    on the action, where the simulation does not reach."""

    enabled: bool = True
    own_mallet_std: float = 0.0005  # m
    action_std: float = 0.0005  # m, on the de-normalised target
    sim: SimNoiseConfig = field(default_factory=SimNoiseConfig.paper)


# config.yaml files of the runs in experiments/records name the simulation's noise fields flat
# in `noise`, by these names: load_config reads them into `noise.sim`.
FLAT_SIM_NOISE = {
    "puck_std": "puck_position_std",
    "puck_yaw_std": "puck_yaw_std",
    "opponent_mallet_std": "opponent_mallet_std",
    "tracking_hazard_rate": "tracking_loss_hazard",
    "tracking_hold_steps": "tracking_loss_steps",
}


@dataclass
class SelfPlayConfig:
    """Fictitious self-play (docs/training_recipe.md): the pool starts with the pinned baseline."""

    enabled: bool = True
    # The registry policy that plays the pool's pinned scripted entry 0: "baseline" (the strong
    # goalkeeper) or "challenge_baseline" (the challenge's own agent, the paper's opponent).
    pinned: str = "baseline"
    capacity: int = 25
    snapshot_every_episodes: int = 1000
    prefill: list[str] = field(default_factory=list)  # checkpoint paths added at the start
    prefill_strategies: list[str] = field(default_factory=list)  # their strategies (same order)


@dataclass
class TrainConfig:
    # What an episode is (tasks.py): "tournament" (one puck of a match against the pool), or a
    # qualifying task ("hit", "defend") with its own start, end, success and reward.
    task: str = "tournament"
    # Field overrides of the task's rules (tasks.py), e.g. {"max_steps": 300, "approach": 2.0}.
    task_rules: dict[str, Any] = field(default_factory=dict)
    strategy: str = "balanced"
    preset: str = "cpu"
    seed: int = 0
    device: str = "cpu"  # learner device: cpu, cuda, cuda:N or auto (CUDA when present)
    total_steps: int = 1_000_000  # environment steps of the learner
    workers: int = 1  # environment worker processes (0 = run the env in the learner process)
    backend: str = "mp"  # inline | mp | ray
    torch_threads: int = 1  # intra-op threads of the learner process
    prefill_steps: int = 2_000  # env steps collected before the first update
    demo_steps: int = 0  # the run's first env steps are played by the baseline demonstrator
    # The demonstrator also labels the learner's own steps with the action it would take there
    # (DAgger): behaviour cloning (dreamer.bc_scale) then covers the states the learner visits.
    expert_labels: bool = False
    # What the demonstrator's action is: "target", its mallet target normalised as a policy
    # would output it (the EMA then lags it by a few steps; a smooth label), or "inverse", the
    # raw action that moves the EMA onto the target at once (exact motion, but a label that
    # saturates at +-1 whenever the filter is away from the target).
    demo_action: str = "inverse"
    # PlannerConfig overrides of the demonstrator's baseline (never the baseline opponent's),
    # e.g. {"line_up_tolerance": 0.08}: the baseline strikes only once its mallet sits within
    # 5 mm of the run-up point, a precision a clone does not reach, so its DAgger labels on the
    # clone's states would keep saying "line up" (docs/results.md, Cloning diagnostics).
    demo_planner: dict[str, Any] = field(default_factory=dict)
    # > 0: where the demonstrator's baseline would SMASH or PREPARE a slow puck, it follows the
    # memoryless push rule instead (pusher.py), driving its target this far (m) past the puck: a
    # label a clone can match from one observation. 0 = the baseline's own line-up and strike.
    demo_push: float = 0.0
    # PushConfig overrides of that rule (pusher.py), e.g. {"bank_image": 5.0, "behind": 0.2}:
    # double-bank shots from a 0.2 m run-up, the one kind of shot found to beat the baseline.
    demo_push_rule: dict[str, Any] = field(default_factory=dict)
    reward_shaping: float = 0.0  # potential-based shaping scale (shaping.py); 0 = sparse only
    # Share of puck placements replaced by a rest spot anywhere on the learner's half
    # (starts.py): corners and rims the rules' start area never produces. 0 = the rules' only.
    curriculum_starts: float = 0.0
    # One fixed opponent instead of the self-play pool: an agent spec of the registry
    # (baseline, hold, a policy directory), e.g. the paper's "trained only against the baseline".
    fixed_opponent: str = ""
    match_steps: int = 45_000  # a match restarts after this many control steps
    # Both arms' IK step (airhockey_ik.ik.IK_MODES): "paper" (the paper's) or "posture" (height
    # first and null-space posture control: a forward mallet about 1.5x as fast).
    ik_mode: str = "paper"
    max_episode_steps: int = 3_000  # an episode without a puck reset is truncated here
    dreamer_size: str = "size1m"
    dreamer: dict[str, Any] = field(default_factory=dict)  # DreamerConfig overrides
    noise: NoiseConfig = field(default_factory=NoiseConfig)
    selfplay: SelfPlayConfig = field(default_factory=SelfPlayConfig)
    chunk_steps: int = 64  # env steps a worker plays per request of the learner
    save_replay: bool = True  # checkpoint the replay too (resume keeps the experience)
    checkpoint_every_s: float = 600.0
    sync_every_updates: int = 50  # how often workers pick up the learner's weights
    history_every_episodes: int = 1000  # kept policy snapshots (two-step uses 8 of them)
    log_every_steps: int = 1_000
    score_window: int = 100  # episodes in the "recent score" of the progress bar

    def validate(self) -> None:
        if self.strategy not in STRATEGIES:
            raise ValueError(f"strategy must be one of {STRATEGIES}, got {self.strategy!r}")
        from airhockey_training.tasks import TOURNAMENT, make_task

        make_task(self.task, self.task_rules)  # raises on unknown tasks or rule fields
        if self.task != TOURNAMENT and (self.reward_shaping or self.curriculum_starts):
            raise ValueError(
                f"task {self.task!r} has its own starts and shaping: reward_shaping and "
                "curriculum_starts must be 0"
            )
        from airhockey_ik.ik import check_ik_mode

        check_ik_mode(self.ik_mode)
        if self.backend not in BACKENDS:
            raise ValueError(f"backend must be one of {BACKENDS}, got {self.backend!r}")
        if self.workers < 0 or self.total_steps <= 0 or self.match_steps <= 0:
            raise ValueError("workers must be >= 0 and total_steps, match_steps > 0")
        if self.backend != "inline" and self.workers == 0:
            raise ValueError("workers = 0 needs backend 'inline'")
        if self.demo_action not in DEMO_ACTIONS:
            raise ValueError(f"demo_action must be one of {DEMO_ACTIONS}, got {self.demo_action!r}")
        from airhockey_policy.baseline.planner import PlannerConfig

        unknown = sorted(
            set(self.demo_planner) - {f.name for f in dataclasses.fields(PlannerConfig)}
        )
        if unknown:
            raise ValueError(f"demo_planner: unknown PlannerConfig fields {unknown}")
        if not (math.isfinite(self.demo_push) and 0.0 <= self.demo_push <= 0.5):
            raise ValueError(f"demo_push must be in [0, 0.5] m, got {self.demo_push!r}")
        from airhockey_training.pusher import push_config

        push_config(self.demo_push, self.demo_push_rule)  # raises on unknown or bad fields
        if self.demo_push_rule and self.demo_push == 0.0:
            raise ValueError("demo_push_rule has no effect unless demo_push > 0")
        from airhockey_training.starts import CurriculumStarts

        CurriculumStarts(self.curriculum_starts)  # raises outside [0, 1]
        if self.selfplay.pinned not in PINNABLE:
            raise ValueError(
                f"selfplay.pinned {self.selfplay.pinned!r} is not one of {list(PINNABLE)}"
            )
        if len(self.selfplay.prefill) != len(self.selfplay.prefill_strategies):
            raise ValueError("selfplay.prefill and selfplay.prefill_strategies differ in length")
        if self.fixed_opponent:
            from airhockey_policy.agent.registry import NAMED

            known = self.fixed_opponent in NAMED or self.fixed_opponent.startswith("ensemble:")
            if not known and not Path(self.fixed_opponent).expanduser().exists():
                raise ValueError(
                    f"fixed_opponent {self.fixed_opponent!r} is neither one of {list(NAMED)} "
                    "nor an existing policy directory"
                )
        from airhockey_policy.dreamer.config import preset

        preset(self.dreamer_size, **self.dreamer)  # raises on unknown sizes or fields

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> TrainConfig:
        return _from_dict(cls, values)


def _from_dict(cls: type, values: dict[str, Any]) -> Any:
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(values) - set(fields))
    if unknown:
        raise ValueError(f"unknown {cls.__name__} fields: {unknown}")
    kwargs = {}
    for name, value in values.items():
        sub = _dataclass_type(fields[name])
        if sub is not None and isinstance(value, dict):
            value = _from_dict(sub, value)
        elif isinstance(value, list) and isinstance(fields[name].default, tuple):
            value = tuple(value)
        kwargs[name] = value
    return cls(**kwargs)


def _dataclass_type(f: dataclasses.Field) -> type | None:
    """The config section a field holds, by its annotation (a string under __future__)."""
    sections = {
        "NoiseConfig": NoiseConfig,
        "SimNoiseConfig": SimNoiseConfig,
        "SelfPlayConfig": SelfPlayConfig,
    }
    return sections.get(str(f.type))


# A number in exponent form without a dot ("1e-4", "4E+5"), which YAML 1.1 leaves a string.
_EXPONENT = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+")
# Dict sections whose keys are checked by validate() (DreamerConfig, PlannerConfig, task fields)
# rather than by the override, so any of their fields can be set when the default is empty.
OPEN_SECTIONS = ("dreamer", "demo_planner", "demo_push_rule", "task_rules")


def apply_overrides(config: TrainConfig, overrides: list[str]) -> TrainConfig:
    """Return a copy with `key=value` overrides applied (YAML-typed values, dotted keys)."""
    values = config.to_dict()
    for item in overrides:
        if "=" not in item:
            raise ValueError(f"override {item!r} is not key=value")
        key, raw = item.split("=", 1)
        parts = key.strip().split(".")
        target = values
        for part in parts[:-1]:
            if part not in target or not isinstance(target[part], dict):
                raise ValueError(f"override {key!r}: {part!r} is not a config section")
            target = target[part]
        leaf = parts[-1]
        open_section = any(target is values.get(name) for name in OPEN_SECTIONS)
        if not open_section and leaf not in target:
            raise ValueError(f"override {key!r}: unknown field {leaf!r}")
        value = yaml.safe_load(raw)
        if isinstance(value, str) and _EXPONENT.fullmatch(value.strip()):
            value = float(value)  # YAML 1.1 reads "1e-4" (no dot) as a string
        old = target.get(leaf)
        if isinstance(old, int | float) and isinstance(value, str):
            try:
                value = float(value)  # YAML reads "1e6" as a string
            except ValueError:
                raise ValueError(f"override {key!r} needs a number, got {raw!r}") from None
        if isinstance(old, int) and not isinstance(old, bool) and isinstance(value, float):
            if not value.is_integer():
                raise ValueError(f"override {key!r} needs an integer, got {raw}")
            value = int(value)
        target[leaf] = value
    return TrainConfig.from_dict(values)


def save_config(config: TrainConfig, path: Path) -> None:
    plain = json.loads(json.dumps(config.to_dict()))  # tuples -> lists for safe_dump
    atomic_write_text(path, yaml.safe_dump(plain, sort_keys=False))


def load_config(path: Path) -> TrainConfig:
    """A run's config.yaml, in either noise layout (flat sim fields or `noise.sim`)."""
    values = yaml.safe_load(Path(path).read_text())
    noise = values.get("noise")
    if isinstance(noise, dict) and FLAT_SIM_NOISE.keys() & noise.keys():
        flat = {FLAT_SIM_NOISE[k]: noise.pop(k) for k in list(noise) if k in FLAT_SIM_NOISE}
        noise["sim"] = {**noise.get("sim", {}), **flat}
    return TrainConfig.from_dict(values)

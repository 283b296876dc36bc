"""The sim bridge's parameters: one table (name, default, description) and its validation.

The node declares every entry of `PARAMETERS` as a read-only ROS parameter and hands the values
to `bridge_config`, which builds the MatchConfig and refuses bad values with one line
(`ConfigError`), so a typo stops the node at start instead of running a different match.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from airhockey_description.frames import Side

from .sim.match import MatchConfig
from .sim.noise import DisturbanceConfig, NoiseConfig

MODES = ("realtime", "lockstep")
INTERPOLATIONS = ("linear", "cubic", "q_linear")


@dataclass(frozen=True)
class Parameter:
    name: str
    default: Any
    description: str


_NOISE = (
    ("puck_position_std", 0.0, "m, std of the puck x/y reading (paper: 0.002)"),
    ("puck_yaw_std", 0.0, "rad, std of the puck yaw reading (paper: 0.002)"),
    ("opponent_mallet_std", 0.0, "m, std of the opponent mallet reading (paper: 0.01)"),
    ("tracking_loss_hazard", 0.0, "loss-of-tracking hazard growth per step (paper: 5e-6)"),
    ("tracking_loss_steps", [2, 4], "[lo, hi] steps a lost puck reading is held"),
    ("latency_steps", [0, 0], "[lo, hi] steps of puck observation delay, drawn per puck"),
)

PARAMETERS: tuple[Parameter, ...] = (
    Parameter("seed", 0, "seed of the match (puck placement, noise, disturbances)"),
    Parameter("mode", "realtime", "realtime (paced on a monotonic clock) | lockstep"),
    Parameter("real_time_factor", 1.0, "realtime: sim seconds per wall second"),
    Parameter("max_lag", 0.1, "realtime: wall s behind schedule after which pacing re-syncs"),
    Parameter(
        "lockstep_timeout",
        1.0,
        "lockstep: wall s to wait for an arm's command before it counts as late (hold)",
    ),
    Parameter(
        "controlled_arms",
        ["left", "right"],
        "lockstep: arms whose commands each step waits for (others always hold)",
    ),
    Parameter("match_steps", 45000, "control steps (20 ms) in a match"),
    Parameter("interpolation", "linear", "linear (order -1) | cubic (order 3) | q_linear"),
    Parameter("start_paused", False, "start paused (use /sim/pause or /sim/step to advance)"),
    Parameter("exit_on_match_end", False, "exit (code 0) once the match report is out"),
    Parameter("record_mcap", "", "path of an MCAP recording of the published topics ('' off)"),
    Parameter("report_path", "", "path of the JSON match report written at the end ('' off)"),
    *(
        Parameter(f"noise.{side.value}.{name}", default, text)
        for side in Side
        for name, default, text in _NOISE
    ),
    Parameter("disturbance.impulse_probability", 0.0, "chance per step of a random puck impulse"),
    Parameter("disturbance.impulse_std", 0.0, "m/s, std of the impulse per axis"),
    Parameter("disturbance.damping_scale", [1.0, 1.0], "[lo, hi] puck damping factor per puck"),
    Parameter("disturbance.rim_damping_scale", [1.0, 1.0], "[lo, hi] rim damping factor"),
)


class ConfigError(ValueError):
    """A parameter value the bridge cannot run with; the message is one line."""


@dataclass(frozen=True)
class BridgeConfig:
    seed: int = 0
    mode: str = "realtime"
    real_time_factor: float = 1.0
    max_lag: float = 0.1
    lockstep_timeout: float = 1.0
    controlled_arms: tuple[Side, ...] = (Side.LEFT, Side.RIGHT)
    start_paused: bool = False
    exit_on_match_end: bool = False
    record_mcap: str = ""
    report_path: str = ""
    match: MatchConfig = field(default_factory=MatchConfig)

    @property
    def lockstep(self) -> bool:
        return self.mode == "lockstep"


def _positive(values: dict[str, Any], name: str) -> float:
    value = float(values[name])
    if not (math.isfinite(value) and value > 0):
        raise ConfigError(f"{name} must be a finite number > 0, got {values[name]!r}")
    return value


def _non_negative(values: dict[str, Any], name: str) -> float:
    value = float(values[name])
    if not (math.isfinite(value) and value >= 0):
        raise ConfigError(f"{name} must be a finite number >= 0, got {values[name]!r}")
    return value


def _pair(values: dict[str, Any], name: str, kind: type) -> tuple:
    raw = list(values[name])
    pair = tuple(kind(v) for v in raw)
    if len(pair) != 2 or not all(math.isfinite(v) and v >= 0 for v in pair) or pair[0] > pair[1]:
        raise ConfigError(f"{name} must be [lo, hi] with 0 <= lo <= hi, got {raw!r}")
    return pair


def _choice(values: dict[str, Any], name: str, choices: tuple[str, ...]) -> str:
    value = values[name]
    if value not in choices:
        raise ConfigError(f"{name} must be one of {' | '.join(choices)}, got {value!r}")
    return value


def _noise(values: dict[str, Any], side: Side) -> NoiseConfig:
    key = f"noise.{side.value}."
    return NoiseConfig(
        puck_position_std=_non_negative(values, key + "puck_position_std"),
        puck_yaw_std=_non_negative(values, key + "puck_yaw_std"),
        opponent_mallet_std=_non_negative(values, key + "opponent_mallet_std"),
        tracking_loss_hazard=_non_negative(values, key + "tracking_loss_hazard"),
        tracking_loss_steps=_pair(values, key + "tracking_loss_steps", int),
        latency_steps=_pair(values, key + "latency_steps", int),
    )


def bridge_config(overrides: dict[str, Any] | None = None) -> BridgeConfig:
    """Validated configuration from parameter values (missing ones take their defaults)."""
    values = {p.name: p.default for p in PARAMETERS}
    unknown = set(overrides or {}) - set(values)
    if unknown:
        raise ConfigError(f"unknown parameter(s) {sorted(unknown)}")
    values.update(overrides or {})
    steps = int(values["match_steps"])
    if steps <= 0:
        raise ConfigError(f"match_steps must be > 0, got {steps}")
    arms = list(values["controlled_arms"])
    bad = [a for a in arms if a not in {s.value for s in Side}]
    if bad or len(set(arms)) != len(arms):
        raise ConfigError(f"controlled_arms must list distinct arms of left, right; got {arms!r}")
    probability = _non_negative(values, "disturbance.impulse_probability")
    if probability > 1:
        raise ConfigError(f"disturbance.impulse_probability must be <= 1, got {probability}")
    disturbance = DisturbanceConfig(
        impulse_probability=probability,
        impulse_std=_non_negative(values, "disturbance.impulse_std"),
        damping_scale=_pair(values, "disturbance.damping_scale", float),
        rim_damping_scale=_pair(values, "disturbance.rim_damping_scale", float),
    )
    match = MatchConfig(
        steps=steps,
        interpolation=_choice(values, "interpolation", INTERPOLATIONS),
        noise={side: _noise(values, side) for side in Side},
        disturbance=disturbance,
    )
    return BridgeConfig(
        seed=int(values["seed"]),
        mode=_choice(values, "mode", MODES),
        real_time_factor=_positive(values, "real_time_factor"),
        max_lag=_non_negative(values, "max_lag"),
        lockstep_timeout=_positive(values, "lockstep_timeout"),
        controlled_arms=tuple(Side(a) for a in arms),
        start_paused=bool(values["start_paused"]),
        exit_on_match_end=bool(values["exit_on_match_end"]),
        record_mcap=str(values["record_mcap"]),
        report_path=str(values["report_path"]),
        match=match,
    )

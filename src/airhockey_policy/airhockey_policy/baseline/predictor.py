"""Puck tracking and prediction for the scripted baseline, in one arm's robot frame.

A Kalman filter on the observed puck position (the baseline sees only what an agent sees), a
free-puck model whose velocity decays exponentially (slide-joint damping: exp(-k t)), and a
rim-bounce model (normal restitution, tangential retention). Between bounces the decay is the
same on both axes, so the puck moves on straight segments and every event time is analytic.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from airhockey_description.frames import BASE_OFFSET_X
from airhockey_description.geometry import TABLE

CONTROL_DT = 0.02  # s, one control step (docs/control.md#timing)


@dataclass(frozen=True)
class PuckModel:
    """Free-puck dynamics of the simulation, robot frame.

    damping: the MuJoCo slide damping 0.005 on 0.01 kg gives speed ~ exp(-0.5 t).
    restitution_*: measured in the simulation (see experiments/tools/baseline_check.py --rim); the
    normal value scatters from shot to shot (stiff rim contact resolved in ~1 physics step).
    """

    damping: float = 0.5  # 1/s
    restitution_normal: float = 0.74
    restitution_tangent: float = 0.85
    centre_x: float = BASE_OFFSET_X
    half_length: float = TABLE.half_length - TABLE.puck_radius  # puck centre reach along x
    half_width: float = TABLE.half_width - TABLE.puck_radius  # puck centre reach along y
    goal_half_width: float = TABLE.goal_half_width

    @property
    def x_min(self) -> float:
        return self.centre_x - self.half_length

    @property
    def x_max(self) -> float:
        return self.centre_x + self.half_length


@dataclass(frozen=True)
class PuckState:
    """Position and velocity of the puck centre, robot frame."""

    position: np.ndarray  # (2,) m
    velocity: np.ndarray  # (2,) m/s

    @property
    def speed(self) -> float:
        return float(np.hypot(*self.velocity))


@dataclass(frozen=True)
class Crossing:
    """Where and when the puck reaches a line x = const."""

    time: float  # s from now
    position: np.ndarray  # (2,)
    velocity: np.ndarray  # (2,)
    bounces: int


def _travel_time(distance: float, speed: float, damping: float) -> float:
    """Time to cover `distance` (same sign as `speed`) under exponential decay; inf if never."""
    if distance == 0.0:
        return 0.0
    if speed == 0.0 or distance * speed < 0.0:
        return math.inf
    ratio = damping * distance / speed
    if ratio >= 1.0:
        return math.inf
    return -math.log1p(-ratio) / damping if damping > 0.0 else distance / speed


def _advance(
    position: np.ndarray, velocity: np.ndarray, t: float, damping: float
) -> tuple[np.ndarray, np.ndarray]:
    decay = math.exp(-damping * t)
    gain = (1.0 - decay) / damping if damping > 0.0 else t
    return position + velocity * gain, velocity * decay


class PuckPredictor:
    """Bounce-aware propagation of a puck state (pure function of the model)."""

    def __init__(self, model: PuckModel | None = None, max_bounces: int = 4) -> None:
        self.model = model or PuckModel()
        self.max_bounces = max_bounces

    def _next_wall(self, p: np.ndarray, v: np.ndarray) -> tuple[float, int]:
        """Time to the next rim contact and its axis (0: end rim, 1: side rim)."""
        m = self.model
        t_side = math.inf
        if v[1] != 0.0:
            wall = m.half_width if v[1] > 0 else -m.half_width
            t_side = _travel_time(wall - p[1], v[1], m.damping)
        t_end = math.inf
        if v[0] != 0.0:
            wall = m.x_max if v[0] > 0 else m.x_min
            t_end = _travel_time(wall - p[0], v[0], m.damping)
        return (t_side, 1) if t_side <= t_end else (t_end, 0)

    def _bounce(self, v: np.ndarray, axis: int) -> np.ndarray:
        m = self.model
        out = v * m.restitution_tangent
        out[axis] = -v[axis] * m.restitution_normal
        return out

    def propagate(self, state: PuckState, t: float) -> PuckState:
        """State after `t` seconds, bouncing off the rims (a goal stops the puck at the line)."""
        p = np.array(state.position, dtype=float)
        v = np.array(state.velocity, dtype=float)
        remaining = t
        for _ in range(self.max_bounces + 1):
            t_wall, axis = self._next_wall(p, v)
            if t_wall >= remaining:
                p, v = _advance(p, v, remaining, self.model.damping)
                return PuckState(p, v)
            p, v = _advance(p, v, t_wall, self.model.damping)
            remaining -= t_wall
            if axis == 0 and abs(p[1]) <= self.model.goal_half_width:
                return PuckState(p, np.zeros(2))
            v = self._bounce(v, axis)
        return PuckState(p, v)

    def crossing(self, state: PuckState, x_line: float, horizon: float = 3.0) -> Crossing | None:
        """First time within `horizon` that the puck centre reaches x = x_line, else None."""
        p = np.array(state.position, dtype=float)
        v = np.array(state.velocity, dtype=float)
        elapsed = 0.0
        for bounces in range(self.max_bounces + 1):
            t_line = _travel_time(x_line - p[0], v[0], self.model.damping)
            t_wall, axis = self._next_wall(p, v)
            if t_line <= t_wall:
                if elapsed + t_line > horizon:
                    return None
                p_hit, v_hit = _advance(p, v, t_line, self.model.damping)
                return Crossing(elapsed + t_line, p_hit, v_hit, bounces)
            if elapsed + t_wall > horizon:
                return None
            p, v = _advance(p, v, t_wall, self.model.damping)
            elapsed += t_wall
            if axis == 0 and abs(p[1]) <= self.model.goal_half_width:
                return None
            v = self._bounce(v, axis)
        return None


@dataclass(frozen=True)
class TrackerConfig:
    """Kalman filter tuning.

    position_noise: observation noise (the paper's training noise is 2 mm).
    acceleration_noise: white-acceleration process noise; covers spin and model error. Kept
        low (0.15 m/s^2): at 2.0 a resting puck read with 2 mm noise showed ~4 cm/s of phantom
        drift, enough to spoil the aim of a strike (hits are caught by `gate` instead).
    jump_distance: a reading this far from the prediction is a new puck (reset), not motion.
    gate: innovation (m) above which the velocity is re-learnt, e.g. after a mallet hit.
    """

    dt: float = CONTROL_DT
    position_noise: float = 0.002
    acceleration_noise: float = 0.15
    bounce_velocity_noise: float = 0.3
    hit_velocity_noise: float = 2.0
    jump_distance: float = 0.25
    gate: float = 0.015


class PuckTracker:
    """Kalman filter on the puck position with a decaying-velocity model, bounce-aware.

    The model, the noise and the measurement are separable per axis, so the 4-state filter is
    run as two 2-state filters (position, velocity) in scalar arithmetic: a few microseconds.
    """

    def __init__(
        self, config: TrackerConfig | None = None, predictor: PuckPredictor | None = None
    ) -> None:
        self.config = c = config or TrackerConfig()
        self.predictor = predictor or PuckPredictor()
        k = self.predictor.model.damping
        self._decay = math.exp(-k * c.dt)
        self._gain = (1.0 - self._decay) / k if k > 0.0 else c.dt
        a2 = c.acceleration_noise**2
        self._q = (a2 * c.dt**4 / 4, a2 * c.dt**3 / 2, a2 * c.dt**2)  # pp, pv, vv
        self.mean = np.zeros(4)  # x, y, vx, vy
        self._cov = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]  # per axis: pp, pv, vv
        self.initialised = False

    def reset(self, position: np.ndarray) -> None:
        """Start from a puck at rest at `position` (docs/rules_and_penalties.md#puck-placement)."""
        self.mean = np.array([position[0], position[1], 0.0, 0.0], dtype=float)
        self._cov = [[self.config.position_noise**2, 0.0, 0.05**2] for _ in range(2)]
        self.initialised = True

    @property
    def state(self) -> PuckState:
        return PuckState(self.mean[:2].copy(), self.mean[2:].copy())

    def _predict(self, extra_velocity_var: float = 0.0) -> None:
        before = self.state
        after = self.predictor.propagate(before, self.config.dt)
        g, d = self._gain, self._decay
        qpp, qpv, qvv = self._q
        bounce_var = self.config.bounce_velocity_noise**2
        for axis in range(2):
            pp, pv, vv = self._cov[axis]
            vv += extra_velocity_var
            pp, pv, vv = (
                pp + 2 * g * pv + g * g * vv + qpp,
                d * pv + g * d * vv + qpv,
                d * d * vv + qvv,
            )
            if (after.velocity[axis] > 0.0) != (before.velocity[axis] > 0.0):
                vv += bounce_var
            self._cov[axis] = [pp, pv, vv]
        self.mean = np.concatenate([after.position, after.velocity])

    def _correct(self, z: np.ndarray) -> None:
        r = self.config.position_noise**2
        for axis in range(2):
            pp, pv, vv = self._cov[axis]
            innovation = float(z[axis] - self.mean[axis])
            s = pp + r
            kp, kv = pp / s, pv / s
            self.mean[axis] += kp * innovation
            self.mean[axis + 2] += kv * innovation
            self._cov[axis] = [(1 - kp) * pp, (1 - kp) * pv, vv - kv * pv]

    def update(self, position: np.ndarray, tracked: bool = True) -> PuckState:
        """One control step: predict, then correct with the reading unless it is unusable."""
        z = np.asarray(position, dtype=float)
        usable = tracked and z.shape == (2,) and bool(np.all(np.isfinite(z)))
        if not self.initialised:
            if usable:
                self.reset(z)
            return self.state
        prior_mean, prior_cov = self.mean.copy(), [list(c) for c in self._cov]
        self._predict()
        if not usable:
            return self.state
        miss = math.hypot(z[0] - self.mean[0], z[1] - self.mean[1])
        if miss > self.config.jump_distance:
            self.reset(z)
            return self.state
        if miss > self.config.gate:
            # The puck was hit: let the velocity be re-learnt from this very reading.
            self.mean, self._cov = prior_mean, prior_cov
            self._predict(self.config.hit_velocity_noise**2)
        self._correct(z)
        return self.state

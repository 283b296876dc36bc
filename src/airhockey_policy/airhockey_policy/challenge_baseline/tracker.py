"""The challenge baseline's puck tracker: a 6-state Kalman filter with its own rim-bounce model.

State (robot frame): x, y, vx, vy, yaw, yaw rate; measured: x, y, yaw. Between rim contacts the
velocity decays by a factor (1 - dt * damping) per step; a step whose displacement crosses a
rim is split at the contact, where a linear map in the rim's frame (tangent, inward normal,
spin) gives the outgoing velocity and spin. The constants are the challenge's own and do not
match our simulation on purpose (its puck decays at 0.5 1/s, not ~0.23, and its rims are not
this model): the opponent should predict exactly as badly as the one the paper played.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from airhockey_description.frames import BASE_OFFSET_X
from airhockey_description.geometry import TABLE

CONTROL_DT = 0.02  # s
_EDGE = 1e-6  # a contact exactly at either end of the step or of a rim does not count
_STILL = 1e-2  # m/s: a prediction stops early once the puck is this slow (it stays put)


@dataclass(frozen=True)
class TrackerConfig:
    """The challenge's identified puck model and filter noise (its `kalman_filter.py`)."""

    dt: float = CONTROL_DT
    damping: tuple[float, float] = (0.2125, 0.2562)  # 1/s, x and y
    # Rim contact, in the rim's frame: tangent speed, normal speed, spin after the contact.
    tangent_retention: float = 0.8407
    spin_to_tangent: float = 7.714e-4  # m/s per rad/s
    normal_restitution: float = 0.79
    tangent_to_spin: float = -6.4807  # rad/s per m/s
    normal_to_spin: float = 6.3255  # rad/s per m/s, signed by the sliding direction
    spin_retention: float = 0.8387
    # Process noise per step (x, y, vx, vy, yaw, yaw rate) and its rim-contact replacement
    # (tangent, normal, spin block in the rim's frame), observation noise (x, y, yaw).
    process_variance: tuple[float, ...] = (
        8.908e-07,
        5.499e-07,
        2.5416e-04,
        3.8023e-04,
        7.190e-02,
        1.5802,
    )
    rim_covariance: tuple[tuple[float, float, float], ...] = (
        (0.20956, 0.034628, -1.0349),
        (0.034628, 0.094122, -1.6703),
        (-1.0349, -1.6703, 178.04),
    )
    observation_variance: tuple[float, float, float] = (5.0650e-07, 8.3995e-07, 1.6573e-03)
    initial_variance: float = 1.0


@dataclass(frozen=True)
class Prediction:
    """The tracked state propagated ahead, and how far ahead it got (s)."""

    state: np.ndarray  # (6,) x, y, vx, vy, yaw, yaw rate
    time: float

    @property
    def position(self) -> np.ndarray:
        return self.state[:2]

    @property
    def velocity(self) -> np.ndarray:
        return self.state[2:4]


@dataclass(frozen=True)
class _Rim:
    """One rim of the puck-centre rectangle: a segment start -> end, the table on its left."""

    start: np.ndarray
    end: np.ndarray

    @property
    def tangent(self) -> np.ndarray:
        d = self.end - self.start
        return d / float(np.hypot(*d))

    @property
    def normal(self) -> np.ndarray:  # inward: the tangent turned by +90 deg
        t = self.tangent
        return np.array([-t[1], t[0]])


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


class PuckTracker:
    """The filter plus the propagation the tactics ask for (`predict`)."""

    def __init__(self, config: TrackerConfig | None = None) -> None:
        self.config = c = config or TrackerConfig()
        half_x = TABLE.half_length - TABLE.puck_radius
        half_y = TABLE.half_width - TABLE.puck_radius
        self.lower = np.array([BASE_OFFSET_X - half_x, -half_y])
        self.upper = np.array([BASE_OFFSET_X + half_x, half_y])
        (x0, y0), (x1, y1) = self.lower, self.upper
        corners = [np.array(p) for p in ((x0, y0), (x1, y0), (x1, y1), (x0, y1))]
        self._rims = [_Rim(corners[i], corners[(i + 1) % 4]) for i in range(4)]
        self._rim_floats = [
            (*map(float, r.start), *map(float, r.end - r.start)) for r in self._rims
        ]
        self._box = ((float(x0), float(y0)), (float(x1), float(y1)))
        self._stopped = (np.eye(6), np.zeros((6, 6)))
        self._free = np.eye(6)
        self._free[0, 2] = self._free[1, 3] = self._free[4, 5] = c.dt
        self._free[2, 2] = 1.0 - c.dt * c.damping[0]
        self._free[3, 3] = 1.0 - c.dt * c.damping[1]
        self._process = np.diag(c.process_variance)
        self._rim_cov = np.array(c.rim_covariance)
        self._observe = np.zeros((3, 6))
        self._observe[0, 0] = self._observe[1, 1] = self._observe[2, 4] = 1.0
        self._observation_cov = np.diag(c.observation_variance)
        self.state = np.zeros(6)
        self.cov = np.eye(6) * c.initial_variance

    def reset(self, position: np.ndarray, yaw: float) -> None:
        """A puck at rest at the reading (the challenge restarts its filter at each episode)."""
        self.state = np.array([position[0], position[1], 0.0, 0.0, yaw, 0.0], dtype=float)
        self.cov = np.eye(6) * self.config.initial_variance

    def step(self, position: np.ndarray, yaw: float, usable: bool = True) -> None:
        """Predict one control step, then correct with the reading (unless it is unusable)."""
        transition, noise = self.transition(self.state)
        self.state = self._advance(transition, self.state)
        self.cov = transition @ self.cov @ transition.T + noise
        if not usable:
            return
        innovation = np.array(
            [
                position[0] - self.state[0],
                position[1] - self.state[1],
                _wrap(yaw - self.state[4]),
            ]
        )
        h = self._observe
        gain = self.cov @ h.T @ np.linalg.inv(h @ self.cov @ h.T + self._observation_cov)
        self.state = self.state + gain @ innovation
        self.cov = (np.eye(6) - gain @ h) @ self.cov

    def predict(self, horizon: float, stop_x: float | None = None) -> Prediction:
        """The state `horizon` s ahead, step by step; stops before the puck crosses x = stop_x
        (the time then says when) and early for a puck that has come to rest (time = horizon)."""
        state, elapsed = self.state.copy(), 0.0
        for _ in range(round(horizon / self.config.dt)):
            nxt = self._advance(self.transition(state)[0], state)
            if stop_x is not None and nxt[0] < stop_x:
                break
            if math.hypot(state[2], state[3]) < _STILL and math.hypot(nxt[2], nxt[3]) < _STILL:
                elapsed = horizon
                break
            elapsed += self.config.dt
            state = nxt
        return Prediction(state, elapsed)

    def transition(self, state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Linear map and process noise of one step from `state`.

        Inside the opponent's goal mouth a puck about to cross the goal line stops there, as
        does one found outside the table; its own goal mouth bounces like a rim (the challenge's
        model never predicts conceding). Plain floats: the tactics propagate ~50 steps a pass.
        """
        x, y, vx, vy = (float(v) for v in state[:4])
        dt = self.config.dt
        step_x, step_y = vx * dt, vy * dt
        (x_min, y_min), (x_max, y_max) = self._box
        if abs(y) < TABLE.goal_half_width:
            if x + step_x > x_max:
                return self._stopped
        elif x < x_min or y < y_min or x > x_max or y > y_max:
            return self._stopped
        contact = self._first_contact(x, y, step_x, step_y)
        if contact is None:
            return self._free, self._process
        fraction, rim = contact
        return self._bounce(state, fraction, rim)

    def _first_contact(
        self, x: float, y: float, step_x: float, step_y: float
    ) -> tuple[float, _Rim] | None:
        """Earliest rim the step's displacement crosses: (fraction of the step, rim)."""
        best: tuple[float, _Rim] | None = None
        for rim, (sx, sy, ax, ay) in zip(self._rims, self._rim_floats, strict=True):
            denominator = ax * step_y - ay * step_x
            if denominator == 0.0:
                continue
            ox, oy = sx - x, sy - y
            s = (ax * oy - ay * ox) / denominator
            r = (step_x * oy - step_y * ox) / denominator
            inside = _EDGE < s < 1.0 - _EDGE and _EDGE < r < 1.0 - _EDGE
            if inside and (best is None or s < best[0]):
                best = (s, rim)
        return best

    def _bounce(
        self, state: np.ndarray, fraction: float, rim: _Rim
    ) -> tuple[np.ndarray, np.ndarray]:
        """Move `fraction` of the step undamped, apply the rim map, move the rest undamped."""
        c, dt = self.config, self.config.dt
        rotation = np.vstack([rim.tangent, rim.normal])  # world velocity -> (tangent, normal)
        local_v = rotation @ state[2:4]
        slide = 1.0 if local_v[0] + state[5] * TABLE.puck_radius >= 0.0 else -1.0
        local = np.array(
            [
                [c.tangent_retention, 0.0, c.spin_to_tangent],
                [0.0, -c.normal_restitution, 0.0],
                [c.tangent_to_spin, slide * c.normal_to_spin, c.spin_retention],
            ]
        )
        to_local = np.zeros((3, 3))
        to_local[:2, :2] = rotation
        to_local[2, 2] = 1.0
        contact = np.eye(6)
        velocity_and_spin = [2, 3, 5]
        contact[np.ix_(velocity_and_spin, velocity_and_spin)] = to_local.T @ local @ to_local
        before, after = np.eye(6), np.eye(6)
        before[0, 2] = before[1, 3] = before[4, 5] = fraction * dt
        after[0, 2] = after[1, 3] = after[4, 5] = (1.0 - fraction) * dt
        noise = np.zeros((6, 6))
        noise[np.ix_(velocity_and_spin, velocity_and_spin)] = to_local.T @ self._rim_cov @ to_local
        return after @ contact @ before, noise

    @staticmethod
    def _advance(transition: np.ndarray, state: np.ndarray) -> np.ndarray:
        out = transition @ state
        out[4] = _wrap(float(out[4]))
        return out

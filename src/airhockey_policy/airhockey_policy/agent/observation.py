"""The 40-value observation of the learned agents (docs/agent.md#observation).

Training, evaluation and the policy node build it with this one class, so a policy sees exactly
the inputs it was trained on. Layout (robot frame, every value in [-1, 1]):

    [0]      fault timer = clip(side * t / 15, -1, 1); side = -1 on the own half
    [1:8]    joint positions / position limits
    [8:28]   puck xy, 10 frames, oldest first
    [28:32]  puck yaw (sin, cos), 2 frames
    [32:36]  own mallet xy from forward kinematics of q, 2 frames
    [36:40]  opponent mallet xy, 2 frames

Positions are normalised over the puck's reachable table area, so that x = 0 is the centre line.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from airhockey_description.frames import BASE_OFFSET_X
from airhockey_description.geometry import TABLE
from airhockey_description.limits import IIWA14, N_JOINTS
from airhockey_description.types import ArmObservation

OBS_DIM = 40
PUCK_STACK = 10
YAW_STACK = 2
MALLET_STACK = 2
FAULT_TIME_S = 15.0

# The puck centre's reachable area in the robot frame: the field shrunk by the puck radius.
TABLE_CENTRE_X = BASE_OFFSET_X
X_HALF_RANGE = TABLE.half_length - TABLE.puck_radius  # 0.94235 -> x in [0.56765, 2.45235]
Y_HALF_RANGE = TABLE.half_width - TABLE.puck_radius  # 0.48735

# Slices of the observation vector, for tests and for readers of logged observations.
SLICES: dict[str, slice] = {
    "fault_timer": slice(0, 1),
    "joints": slice(1, 8),
    "puck_xy": slice(8, 28),
    "puck_yaw": slice(28, 32),
    "own_mallet_xy": slice(32, 36),
    "opponent_mallet_xy": slice(36, 40),
}

# A newly placed puck: at rest, 0.2..0.7 m from the centre line, |y| <= 0.39105
# (docs/rules_and_penalties.md#puck-placement).
_START_X = (0.2, 0.7)
_START_Y = 0.39105
_START_MARGIN = 0.02
RESET_JUMP_M = 0.05  # a stuck puck (|x| < 0.15) re-placed at |x| >= 0.2 jumps at least this far
RESET_MAX_SPEED = 0.1  # m/s; a new puck is at rest
_DEFAULT_DT = 0.02


class ForwardKinematics(Protocol):
    def fk(self, q: np.ndarray) -> np.ndarray:
        """Mallet point (3,) in the robot frame."""
        ...


def normalise_xy(xy: np.ndarray) -> np.ndarray:
    """Robot-frame table position -> [-1, 1]^2, x = 0 at the centre line."""
    xy = np.asarray(xy, dtype=np.float64)
    out = np.array([(xy[0] - TABLE_CENTRE_X) / X_HALF_RANGE, xy[1] / Y_HALF_RANGE])
    return np.clip(out, -1.0, 1.0)


def _finite_or(value: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    """Element-wise: keep finite entries, take the fallback where non-finite (a safe hold)."""
    value = np.asarray(value, dtype=np.float64)
    return np.where(np.isfinite(value), value, fallback)


def _vector(obs: ArmObservation, name: str, size: int) -> np.ndarray:
    arr = np.asarray(getattr(obs, name), dtype=np.float64).reshape(-1)
    if arr.size < size:
        raise ValueError(f"ArmObservation.{name} needs at least {size} values, got {arr.size}")
    return arr[:size]


def detect_puck_reset(prev_obs: ArmObservation | None, obs: ArmObservation) -> bool:
    """True when a new puck was placed between two consecutive observations.

    A reset shows as a position jump to a puck at rest inside the start area
    (docs/rules_and_penalties.md#puck-placement). Requiring rest and the start area keeps the
    jump after a loss of tracking (held readings, then the true position) from counting as a
    reset.
    """
    if prev_obs is None:
        return False
    prev = np.asarray(prev_obs.puck_position, dtype=np.float64)[:2]
    cur = np.asarray(obs.puck_position, dtype=np.float64)[:2]
    if not (np.all(np.isfinite(prev)) and np.all(np.isfinite(cur))):
        return False
    if np.linalg.norm(cur - prev) <= RESET_JUMP_M:
        return False
    dist = abs(cur[0] - TABLE_CENTRE_X)
    in_start = (
        _START_X[0] - _START_MARGIN <= dist <= _START_X[1] + _START_MARGIN
        and abs(cur[1]) <= _START_Y + _START_MARGIN
    )
    speed = np.linalg.norm(np.asarray(obs.puck_velocity, dtype=np.float64)[:2])
    at_rest = not np.isfinite(speed) or speed < RESET_MAX_SPEED
    return bool(in_start and at_rest)


@dataclass
class _Frame:
    puck_xy: np.ndarray
    yaw_sc: np.ndarray
    own_xy: np.ndarray
    opp_xy: np.ndarray
    joints: np.ndarray


class ObservationBuilder:
    """Stateful builder: keeps the frame stacks and the fault timer between steps.

    Call `reset(obs)` at every episode start (a new puck), then `build(obs)` once per control step
    (including the first). Non-finite readings are replaced by the last finite ones, so a bad
    sensor value never reaches the network as NaN.
    """

    def __init__(self, kinematics: ForwardKinematics) -> None:
        self._kin = kinematics
        self._puck: deque[np.ndarray] = deque(maxlen=PUCK_STACK)
        self._yaw: deque[np.ndarray] = deque(maxlen=YAW_STACK)
        self._own: deque[np.ndarray] = deque(maxlen=MALLET_STACK)
        self._opp: deque[np.ndarray] = deque(maxlen=MALLET_STACK)
        self._last: _Frame | None = None
        self._last_time = 0.0
        self._side_time = 0.0
        self._puck_own_half = True
        self._fresh = True

    def reset(self, obs: ArmObservation, keep_fault_timer: bool = False) -> None:
        """Start an episode: the next `build` fills every stack with copies of its frame.

        The fault timer restarts too (a new puck restarts the rules' timer), unless
        `keep_fault_timer` (an episode cut short in training while the same puck plays on).
        """
        keep = keep_fault_timer and self._last is not None
        self._last = None
        self._fresh = True
        frame = self._frame(obs)
        self._last = frame
        if not keep:
            self._side_time = 0.0
            self._puck_own_half = bool(frame.puck_xy[0] < 0.0)
            self._last_time = float(obs.time) if np.isfinite(obs.time) else 0.0

    def build(self, obs: ArmObservation, own_mallet_offset: np.ndarray | None = None) -> np.ndarray:
        """The observation vector; `own_mallet_offset` (m) is the training's mallet noise."""
        if self._last is None:
            self.reset(obs)
        frame = self._frame(obs, own_mallet_offset)
        self._advance_timer(obs, frame)
        if self._fresh:
            for stack, value, n in (
                (self._puck, frame.puck_xy, PUCK_STACK),
                (self._yaw, frame.yaw_sc, YAW_STACK),
                (self._own, frame.own_xy, MALLET_STACK),
                (self._opp, frame.opp_xy, MALLET_STACK),
            ):
                stack.clear()
                stack.extend([value] * n)
            self._fresh = False
        else:
            self._puck.append(frame.puck_xy)
            self._yaw.append(frame.yaw_sc)
            self._own.append(frame.own_xy)
            self._opp.append(frame.opp_xy)
        self._last = frame
        side = -1.0 if self._puck_own_half else 1.0
        timer = np.clip(side * self._side_time / FAULT_TIME_S, -1.0, 1.0)
        out = np.concatenate(
            [
                [timer],
                frame.joints,
                np.concatenate(self._puck),
                np.concatenate(self._yaw),
                np.concatenate(self._own),
                np.concatenate(self._opp),
            ]
        )
        return out.astype(np.float32)

    def _advance_timer(self, obs: ArmObservation, frame: _Frame) -> None:
        t = float(obs.time)
        dt = t - self._last_time if np.isfinite(t) else _DEFAULT_DT
        if not np.isfinite(dt) or dt < 0.0:
            dt = _DEFAULT_DT
        if np.isfinite(t):
            self._last_time = t
        own_half = bool(frame.puck_xy[0] < 0.0)
        if own_half != self._puck_own_half:
            self._puck_own_half = own_half
            self._side_time = 0.0
        else:
            self._side_time += dt

    def _frame(self, obs: ArmObservation, own_offset: np.ndarray | None = None) -> _Frame:
        last = self._last
        zeros2 = np.zeros(2)
        q_raw = _vector(obs, "joint_positions", N_JOINTS)
        q = _finite_or(q_raw, last.joints * IIWA14.position if last else np.zeros(N_JOINTS))
        puck = _finite_or(
            normalise_xy(_vector(obs, "puck_position", 2)), last.puck_xy if last else zeros2
        )
        yaw = float(obs.puck_yaw)
        yaw_sc = (
            np.array([np.sin(yaw), np.cos(yaw)])
            if np.isfinite(yaw)
            else (last.yaw_sc if last else np.array([0.0, 1.0]))
        )
        opp = _finite_or(
            normalise_xy(_vector(obs, "opponent_mallet", 2)), last.opp_xy if last else zeros2
        )
        own_xy = np.asarray(self._kin.fk(q), dtype=np.float64)[:2]
        if own_offset is not None:
            own_xy = own_xy + np.asarray(own_offset, dtype=np.float64)[:2]
        own = _finite_or(normalise_xy(own_xy), last.own_xy if last else zeros2)
        joints = np.clip(q / IIWA14.position, -1.0, 1.0)
        return _Frame(puck_xy=puck, yaw_sc=yaw_sc, own_xy=own, opp_xy=opp, joints=joints)

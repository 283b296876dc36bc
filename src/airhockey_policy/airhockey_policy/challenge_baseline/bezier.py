"""The challenge baseline's mallet path: a cubic Bezier curve in the plane with a Bezier time law.

The curve joins the start (position and velocity) to the goal (position and velocity); its inner
control points lie on the rays along the start velocity and back along the goal velocity, cut
at the boundary of the mallet's area, so the path leaves and arrives tangentially. A second
cubic Bezier in the (time, curve parameter) plane sets the speed: its end slopes match the
start and goal speeds. A plan can be re-targeted mid-way (`retarget`): the part already
travelled is cut off and the end moved, with the speed there kept.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from airhockey_description.frames import BASE_OFFSET_X
from airhockey_description.geometry import TABLE

_STILL = 1e-3  # m/s: a start or goal slower than this has no tangent
_SHORT = 1e-3  # m: a start handle shorter than this gives no start speed
_BISECTIONS = 12  # then Newton steps: the time law is smooth and monotone
_NEWTON_STEPS = 3


@dataclass(frozen=True)
class Boundary:
    """Where the tangent rays are cut: the mallet centre's reach on the own half, robot frame
    (the challenge's rectangle: the table less a mallet radius, up to 0.1 m before the centre
    line)."""

    x_min: float = BASE_OFFSET_X - (TABLE.half_length - TABLE.mallet_radius)
    x_max: float = BASE_OFFSET_X - 0.1
    y_abs: float = TABLE.half_width - TABLE.mallet_radius

    def ray_length(self, origin: np.ndarray, direction: np.ndarray) -> float:
        """Smallest h > 0 with origin + h * direction on a boundary line; 0 when the direction
        is (almost) zero or no such line is ahead."""
        if float(np.hypot(*direction)) <= _STILL:
            return 0.0
        hits = []
        for axis, bounds in ((0, (self.x_min, self.x_max)), (1, (-self.y_abs, self.y_abs))):
            if direction[axis] != 0.0:
                hits += [(b - origin[axis]) / direction[axis] for b in bounds]
        ahead = [h for h in hits if h > 0.0]
        return min(ahead) if ahead else 0.0


def _closest_on_segment(
    a: np.ndarray, b: np.ndarray, p: np.ndarray, lo: float = 0.0, hi: float = 1.0
) -> np.ndarray:
    """The point of a -> b nearest to p, its parameter kept in [lo, hi]."""
    d = b - a
    length2 = float(d @ d)
    s = 0.0 if length2 == 0.0 else float(np.clip((p - a) @ d / length2, 0.0, 1.0))
    s = min(max(s, lo), hi)
    return a + s * d


def _meeting_points(
    a0: np.ndarray,
    a1: np.ndarray,
    b0: np.ndarray,
    b1: np.ndarray,
    a_range: tuple[float, float],
    b_range: tuple[float, float],
) -> tuple[np.ndarray, np.ndarray]:
    """Where the lines a0 -> a1 and b0 -> b1 meet, each parameter clipped into its range
    (midpoints for parallel lines, a projection where one segment is a point)."""
    da, db = a1 - a0, b1 - b0
    cross = float(da[0] * db[1] - da[1] * db[0])
    if cross != 0.0:
        w = b0 - a0
        s = (w[0] * db[1] - w[1] * db[0]) / cross
        t = (w[0] * da[1] - w[1] * da[0]) / cross
        s = min(max(min(max(s, 0.0), 1.0), a_range[0]), a_range[1])
        t = min(max(min(max(t, 0.0), 1.0), b_range[0]), b_range[1])
        return a0 + s * da, b0 + t * db
    if not db.any():
        return _closest_on_segment(a0, a1, b1, *a_range), b0
    if not da.any():
        return a0, _closest_on_segment(b0, b1, a0, *b_range)
    return a0 + 0.5 * da, b0 + 0.5 * db


def _cubic(points: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Bezier value at parameters s (n,) for control points (4, d): (n, d)."""
    s = s[:, None]
    r = 1.0 - s
    return (
        r**3 * points[0] + 3 * r * r * s * points[1] + 3 * r * s * s * points[2] + s**3 * points[3]
    )


def _cubic_slope(points: np.ndarray, s: np.ndarray) -> np.ndarray:
    s = s[:, None]
    r = 1.0 - s
    return 3 * (
        r * r * (points[1] - points[0])
        + 2 * r * s * (points[2] - points[1])
        + s * s * (points[3] - points[2])
    )


class BezierPath:
    """A timed path; t = 0 is its start, `duration` its end (a multiple of the step)."""

    def __init__(self, boundary: Boundary, dt: float) -> None:
        self.boundary = boundary
        self.dt = dt
        self.points = np.zeros((4, 2))
        self.clock = np.zeros((4, 2))  # (time, curve parameter) control points
        self.duration = 0.0

    def plan(
        self,
        start: np.ndarray,
        start_velocity: np.ndarray,
        goal: np.ndarray,
        goal_velocity: np.ndarray,
        duration: float,
    ) -> None:
        """A fresh path from the start state to the goal state in `duration` s.

        Each handle reaches at least 0.15 s of travel at its end's speed along its ray (the ray
        cut at the boundary); with both ends moving the handles go where the two rays meet.
        """
        b = self.boundary
        start, goal = np.asarray(start, dtype=float), np.asarray(goal, dtype=float)
        h_start = b.ray_length(start, start_velocity)
        h_goal = b.ray_length(goal, -goal_velocity)
        ray_end = start + start_velocity * h_start
        ray_start = goal - goal_velocity * h_goal
        keep_start = min(0.15 / h_start, 1.0) if h_start > 0.0 else 0.0
        keep_goal = min(0.15 / h_goal, 1.0) if h_goal > 0.0 else 0.0
        p1, p2 = start, goal
        if h_start > 0.0 and h_goal > 0.0:
            p1, p2 = _meeting_points(
                start, ray_end, ray_start, goal, (keep_start, 1.0), (0.0, 1.0 - keep_goal)
            )
        elif h_goal > 0.0:
            p2 = _closest_on_segment(ray_start, goal, start, 0.0, 1.0 - keep_goal)
        elif h_start > 0.0:
            p1 = _closest_on_segment(start, ray_end, goal, keep_start, 1.0)
        start_rate = _rate(start_velocity, p1 - start) if h_start > 0.0 else 0.0
        goal_rate = _rate(goal_velocity, goal - p2) if h_goal > 0.0 else 0.0
        self.points = np.array([start, p1, p2, goal])
        self.duration = self._on_grid(duration)
        self._set_clock(start_rate, goal_rate)

    def retarget(
        self, elapsed: float, goal: np.ndarray, goal_velocity: np.ndarray, duration: float
    ) -> None:
        """Restart the path at `elapsed` s (position and velocity there kept) towards a new
        goal state, to be reached `duration` s from then."""
        s, rate = self._parameter(np.array([elapsed]))
        s0, rate0 = float(s[0]), float(rate[0])
        old = self.points
        velocity = _cubic_slope(old, s)[0] * rate0
        h_goal = self.boundary.ray_length(goal, -goal_velocity)
        goal = np.asarray(goal, dtype=float)
        if h_goal > 0.0:
            ray_start = goal - goal_velocity * h_goal
            keep = min(0.1 / h_goal, 1.0)
            _, handle = _meeting_points(
                old[0], old[1], ray_start, goal, (0.0, 1.0), (0.0, 1.0 - keep)
            )
        else:
            handle = goal
        r = 1.0 - s0
        p0 = _cubic(old, s)[0]
        p1 = r * r * old[1] + 2 * r * s0 * old[2] + s0 * s0 * old[3]
        p2 = r * handle + s0 * goal
        self.points = np.array([p0, p1, p2, goal])
        self.duration = self._on_grid(duration)
        start_rate = _rate(velocity, p1 - p0) if float(np.hypot(*(p1 - p0))) > _SHORT else 0.0
        goal_rate = _rate(goal_velocity, goal - p2) if h_goal > 0.0 else 0.0
        self._set_clock(start_rate, goal_rate)

    def sample(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Positions (n, 2) and velocities (n, 2) at the given times (within the duration)."""
        s, rate = self._parameter(np.asarray(times, dtype=float))
        return _cubic(self.points, s), _cubic_slope(self.points, s) * rate[:, None]

    def _on_grid(self, duration: float) -> float:
        return round(duration / self.dt) * self.dt

    def _set_clock(self, start_rate: float, goal_rate: float) -> None:
        """The time law: curve parameter 0 -> 1 over the duration, leaving with slope
        `start_rate` and arriving with `goal_rate` (1/s); a straight line when both are 0."""
        total = self.duration
        if start_rate == 0.0 and goal_rate == 0.0:
            self.clock = np.array(
                [[0.0, 0.0], [total / 3, 1 / 3], [2 * total / 3, 2 / 3], [total, 1.0]]
            )
            return
        span = min(1.0 / (start_rate + goal_rate), total)
        if span == total:
            lead = 0.5
        elif start_rate == 0.0:
            lead = 0.1  # a start from rest waits, then runs up to the goal speed
        elif goal_rate == 0.0:
            lead = 0.9
        else:
            lead = 0.5
        self.clock = np.array(
            [
                [0.0, 0.0],
                [lead * span, start_rate * lead * span],
                [total - (1.0 - lead) * span, 1.0 - goal_rate * (1.0 - lead) * span],
                [total, 1.0],
            ]
        )

    def _parameter(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Curve parameter and its time derivative at `times`: the time law's own parameter is
        found by bisection, then polished by Newton steps (its time coordinate is monotone)."""
        clock_t = self.clock[:, :1]
        lo, hi = np.zeros(len(times)), np.ones(len(times))
        for _ in range(_BISECTIONS):
            mid = 0.5 * (lo + hi)
            early = _cubic(clock_t, mid)[:, 0] < times
            lo, hi = np.where(early, mid, lo), np.where(early, hi, mid)
        tau = 0.5 * (lo + hi)
        for _ in range(_NEWTON_STEPS):
            slope = _cubic_slope(clock_t, tau)[:, 0]
            step = np.divide(
                _cubic(clock_t, tau)[:, 0] - times, slope, where=slope > 0.0, out=np.zeros_like(tau)
            )
            tau = np.clip(tau - step, lo, hi)
        value = _cubic(self.clock, tau)
        slope = _cubic_slope(self.clock, tau)
        with np.errstate(divide="ignore", invalid="ignore"):
            rate = np.where(slope[:, 0] > 0.0, slope[:, 1] / slope[:, 0], 0.0)
        return value[:, 1], rate


def _rate(velocity: np.ndarray, handle: np.ndarray) -> float:
    """Time-law slope that gives `velocity` along a Bezier end handle (|dp/ds| = 3 |handle|)."""
    length = float(np.hypot(*handle))
    return float(np.hypot(*velocity)) / (3.0 * length) if length > 0.0 else 0.0

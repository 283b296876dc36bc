"""Cartesian mallet paths for the baseline's tactics, robot frame.

A path is a polyline with a time stamp per vertex; the policy samples it one control step ahead
and hands that point to the IK and command guard as the mallet target, so the path's timing sets
the mallet speed (the guard only ever slows it down). Paths are rebuilt every few steps from the
newest puck estimate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from airhockey_description.frames import BASE_OFFSET_X
from airhockey_description.geometry import TABLE
from airhockey_description.types import Strategy
from airhockey_description.workspaces import WORKSPACES

from .predictor import PuckModel, PuckPredictor, PuckState

CONTACT_DISTANCE = TABLE.mallet_radius + TABLE.puck_radius
GOAL_X = BASE_OFFSET_X + TABLE.half_length  # opponent goal line, robot frame
# The end rims' rounded goal-mouth corners, radius 0.005, centred at x = +-0.979, y = +-0.13
# (docs/table_and_robot.md#table): a shot past them must clear them like posts.
POST_RADIUS = 0.005
POSTS = tuple(
    np.array([GOAL_X + POST_RADIUS, side * (TABLE.goal_half_width + POST_RADIUS)])
    for side in (1.0, -1.0)
)


@dataclass(frozen=True)
class PlannerConfig:
    """Speeds and distances of the tactic paths (the challenge: hit 1.2 m/s, push 0.2 m/s)."""

    ready_position: tuple[float, float] = (0.65, 0.0)
    x_min: float = WORKSPACES[Strategy.BASELINE].x_min + 0.02  # clear of the ee constraint
    x_max: float = WORKSPACES[Strategy.BASELINE].x_max
    y_abs_max: float = WORKSPACES[Strategy.BASELINE].y_max - 0.015
    travel_speed: float = 1.5  # m/s, repositioning
    ready_speed: float = 0.8
    hit_speed: float = 1.2
    push_speed: float = 0.2
    run_up: float = 0.12  # m behind the contact point where a hit starts
    follow_through: float = 0.2  # m past the puck centre
    push_distance: float = 0.15
    clearance: float = 0.02  # m kept between mallet and puck while going around it
    line_up_tolerance: float = 0.005  # m from the run-up point before a hit is committed
    line_up_speed: float = 0.1  # m/s, mallet speed below which it counts as lined up
    defend_run_up: float = 0.05  # m behind the block point where DEFEND waits
    defend_speed: float = 0.8  # m/s of the return swing
    defend_follow: float = 0.08  # m past the block point
    # A return at most 30 deg off head-on keeps the mallet within half a contact distance of
    # the puck's path (sin 30 deg = 0.5).
    defend_max_turn: float = math.radians(30.0)
    # Mallet-puck restitution: in the sim a resting puck leaves a ~0.8 m/s strike at ~1.09 m/s.
    mallet_restitution: float = 0.36
    tracking_lag: float = 0.06  # s the mallet trails its target (IK weight 0.25: ~3 cycles)
    prepare_goal: tuple[float, float] = (1.05, 0.0)  # where PREPARE pushes the puck to
    goal_aim_y: tuple[float, ...] = tuple(np.linspace(-0.09, 0.09, 19))
    bank_shots: bool = True
    bank_penalty: float = 0.01  # rad of margin a bank shot gives up (rim restitution scatters)
    # Hits leave the mallet at angle (1 + b) * t + a * sign(t) for a contact line at angle t
    # to the robot x axis; the contact line is pre-turned to cancel it. (a [rad], b) fitted in
    # the simulation with the challenge's arm tracking, whose lag turns hits 3x more than ideal
    # tracking does: `python experiments/tools/baseline_check.py --aim 20` (mean error 0.14 deg).
    aim_bias: tuple[float, float] = (0.0046, -0.128)


@dataclass(frozen=True)
class Path:
    """Time-stamped polyline; sampling clamps to its ends."""

    points: np.ndarray  # (n, 2)
    times: np.ndarray  # (n,) non-decreasing, times[0] = 0

    @staticmethod
    def hold(point: np.ndarray) -> Path:
        return Path(np.asarray(point, dtype=float).reshape(1, 2), np.zeros(1))

    @staticmethod
    def through(start: np.ndarray, legs: list[tuple[np.ndarray, float]]) -> Path:
        """Start at `start`; each leg is (vertex, speed along the leg, m/s)."""
        points = [np.asarray(start, dtype=float)]
        times = [0.0]
        for vertex, speed in legs:
            v = np.asarray(vertex, dtype=float)
            dist = float(np.hypot(*(v - points[-1])))
            times.append(times[-1] + dist / max(speed, 1e-6))
            points.append(v)
        return Path(np.array(points), np.array(times))

    @property
    def duration(self) -> float:
        return float(self.times[-1])

    def sample(self, t: float) -> np.ndarray:
        if t <= 0.0 or len(self.times) == 1:
            return self.points[0].copy()
        if t >= self.times[-1]:
            return self.points[-1].copy()
        i = int(np.searchsorted(self.times, t, side="right")) - 1
        span = self.times[i + 1] - self.times[i]
        frac = 0.0 if span <= 0.0 else (t - self.times[i]) / span
        return self.points[i] + frac * (self.points[i + 1] - self.points[i])


@dataclass(frozen=True)
class ShotPlan:
    """A hit or push: where to line up, where to touch the puck and how fast to go through."""

    run_up: np.ndarray  # (2,) where the mallet waits before the strike
    contact: np.ndarray  # (2,) mallet centre at the moment it touches the puck
    direction: np.ndarray  # (2,) unit, the direction the puck should leave in
    speed: float  # m/s along the strike
    follow: float  # m the strike continues past the contact point
    aim: np.ndarray  # (2,) the point aimed at (goal, rim point of a bank shot, push target)


class Planner:
    """Builds the path of each tactic."""

    def __init__(self, config: PlannerConfig | None = None, model: PuckModel | None = None):
        self.config = config or PlannerConfig()
        self.model = model or PuckModel()
        self.predictor = PuckPredictor(self.model)
        self._direct = np.array([[GOAL_X, gy] for gy in self.config.goal_aim_y])

    def clip(self, point: np.ndarray) -> np.ndarray:
        c = self.config
        return np.array(
            [np.clip(point[0], c.x_min, c.x_max), np.clip(point[1], -c.y_abs_max, c.y_abs_max)]
        )

    def in_workspace(self, point: np.ndarray, tol: float = 1e-9) -> bool:
        c = self.config
        return c.x_min - tol <= point[0] <= c.x_max + tol and abs(point[1]) <= c.y_abs_max + tol

    # READY ---------------------------------------------------------------------------------
    def ready(self, mallet: np.ndarray, puck: PuckState) -> Path:
        home = np.array(self.config.ready_position)
        return self._go_to(mallet, home, puck.position, self.config.ready_speed)

    # DEFEND --------------------------------------------------------------------------------
    def defend(
        self,
        mallet: np.ndarray,
        intercept: np.ndarray,
        incoming: np.ndarray,
        arrival: float,
        aim: np.ndarray,
    ) -> Path:
        """Meet the puck at the intercept point with a swing that returns it towards `aim`.

        The mallet waits behind the contact point and swings through it along the contact
        normal, timed so that it gets there as the puck does. The normal is turned at most
        `defend_max_turn` off head-on, so the waiting point stays within half a contact
        distance of the puck's path and even a mistimed swing still blocks.
        """
        c = self.config
        normal = self.return_normal(incoming, aim - intercept)
        block = self.clip(intercept - normal * CONTACT_DISTANCE)
        wait_at = self.clip(block - normal * c.defend_run_up)
        end = self._last_inside(block, block + normal * c.defend_follow)
        reach = Path.through(mallet, [(wait_at, c.travel_speed)])
        swing = c.defend_run_up / c.defend_speed
        start = max(arrival - swing - c.tracking_lag, reach.duration)
        through = start + swing + c.defend_follow / c.defend_speed
        times = [*reach.times, start, start + swing, through]
        points = np.vstack([reach.points, wait_at, block, end])
        return Path(points, np.maximum.accumulate(np.array(times)))

    def return_normal(self, incoming: np.ndarray, wanted: np.ndarray) -> np.ndarray:
        """Contact normal (unit, mallet to puck) whose hit sends a puck arriving with velocity
        `incoming` closest to the direction `wanted`.

        A frictionless mallet moving at `defend_speed` along the normal n changes only the
        normal velocity: v_out = v + (1 + e) (s - v.n) n, the tangential part stays.
        """
        c = self.config
        v = np.asarray(incoming, dtype=float)
        speed = float(np.hypot(*v))
        head_on = math.atan2(-v[1], -v[0]) if speed > 1e-6 else math.atan2(wanted[1], wanted[0])
        turns = head_on + np.linspace(-c.defend_max_turn, c.defend_max_turn, 41)
        normals = np.stack([np.cos(turns), np.sin(turns)], axis=1)  # (41, 2)
        push = (1.0 + c.mallet_restitution) * np.maximum(c.defend_speed - normals @ v, 0.0)
        out = v + push[:, None] * normals
        wanted_angle = math.atan2(wanted[1], wanted[0])
        miss = np.abs(np.angle(np.exp(1j * (np.arctan2(out[:, 1], out[:, 0]) - wanted_angle))))
        return normals[int(np.argmin(miss))]

    def return_aim(self, puck: np.ndarray, opponent: np.ndarray) -> np.ndarray:
        """The direct aim at the opponent goal with the widest margin past its mallet."""
        return self._direct[int(np.argmax(self._direct_margins(puck, opponent)))].copy()

    # SMASH / PREPARE -----------------------------------------------------------------------
    def aim_points(self, puck: np.ndarray) -> list[np.ndarray]:
        """Direct shots across the goal mouth plus bank shots off either side rim."""
        m = self.model
        aims = list(self._direct)
        if self.config.bank_shots:
            ratio = m.restitution_normal / m.restitution_tangent
            for wall in (m.half_width, -m.half_width):
                a = wall - puck[1]
                x_wall = (ratio * a * GOAL_X + wall * puck[0]) / (wall + ratio * a)
                if puck[0] < x_wall < GOAL_X:
                    aims.append(np.array([x_wall, wall]))
        return aims

    def shot(
        self, puck: np.ndarray, aim: np.ndarray, speed: float, follow: float | None = None
    ) -> ShotPlan | None:
        """Line up behind `puck` on the line to `aim`; None if the contact point is unreachable."""
        c = self.config
        direction = aim - puck
        norm = float(np.hypot(*direction))
        if norm < 1e-6:
            return None
        wanted = math.atan2(direction[1], direction[0])
        a, b = c.aim_bias
        angle = (wanted - math.copysign(a, wanted)) / (1.0 + b)
        u = np.array([math.cos(angle), math.sin(angle)])
        contact = puck - u * CONTACT_DISTANCE
        if not self.in_workspace(contact):
            return None
        run_up = contact - u * c.run_up
        run_up_ws = self.clip(run_up)
        if np.hypot(*(run_up_ws - run_up)) > 0.5 * c.run_up:
            return None
        follow = CONTACT_DISTANCE + c.follow_through if follow is None else follow
        return ShotPlan(run_up_ws, contact, u, speed, follow, aim)

    def strike(self, plan: ShotPlan, mallet: np.ndarray) -> Path:
        """From where the mallet actually is, through the contact point and on.

        The puck leaves along the line from the mallet centre to the puck centre at contact, so
        passing exactly through the contact point matters, not the direction of arrival.
        """
        line = plan.contact - mallet
        length = float(np.hypot(*line))
        u = line / length if length > 1e-3 else plan.direction
        end = self._last_inside(plan.contact, plan.contact + u * plan.follow)
        return Path.through(mallet, [(plan.contact, plan.speed), (end, plan.speed)])

    def best_shot(self, puck: np.ndarray, opponent: np.ndarray) -> ShotPlan | None:
        """The feasible shot with the widest angular margin past the opponent mallet and posts."""
        aims = self.aim_points(puck)
        scores = [self._margin(puck, aim, opponent) for aim in aims[len(self._direct) :]]
        scores = np.concatenate([self._direct_margins(puck, opponent), scores])
        scores[len(self._direct) :] -= self.config.bank_penalty
        for i in np.argsort(-scores):
            plan = self.shot(puck, aims[i], self.config.hit_speed)
            if plan is not None:
                return plan
        return None

    def _direct_margins(self, puck: np.ndarray, opponent: np.ndarray) -> np.ndarray:
        """`_margin` of every direct aim at once (the per-step compute budget is 2 ms)."""
        seg = self._direct - puck  # (n, 2)
        length2 = np.maximum(np.einsum("ij,ij->i", seg, seg), 1e-12)
        margin = np.full(len(seg), np.inf)
        for obstacle, reach in self._obstacles(opponent):
            s = np.clip((seg @ (obstacle - puck)) / length2, 0.0, 1.0)
            gap = np.hypot(*(puck + s[:, None] * seg - obstacle).T)
            along = np.maximum(s * np.sqrt(length2), 0.05)
            margin = np.minimum(margin, (gap - reach) / along)
        return margin

    @staticmethod
    def _obstacles(opponent: np.ndarray) -> list[tuple[np.ndarray, float]]:
        out = [(post, TABLE.puck_radius + POST_RADIUS) for post in POSTS]
        if np.all(np.isfinite(opponent)):
            out.append((opponent, CONTACT_DISTANCE))
        return out

    def prepare(self, puck: np.ndarray) -> ShotPlan | None:
        """A slow push towards the middle of the SMASH area; the run-up is clipped to reach."""
        c = self.config
        target = np.array(c.prepare_goal)
        for aim in (target, np.array([GOAL_X, 0.0])):  # into the SMASH area, else forwards
            plan = self.shot(puck, aim, c.push_speed, follow=c.push_distance)
            if plan is not None:
                return plan
        # Against a rim the mallet cannot get behind the puck: push from the reachable side.
        away = (target - puck) / max(float(np.hypot(*(target - puck))), 1e-6)
        run_up = self.clip(puck - away * (CONTACT_DISTANCE + c.run_up))
        direction = puck - run_up
        norm = float(np.hypot(*direction))
        if norm < 1e-6:
            return None
        u = direction / norm
        contact = puck - u * CONTACT_DISTANCE
        return ShotPlan(run_up, contact, u, c.push_speed, c.push_distance, target)

    def approach(self, mallet: np.ndarray, plan: ShotPlan, puck: np.ndarray) -> Path:
        """To the run-up point without touching the puck on the way."""
        return self._go_to(mallet, plan.run_up, puck, self.config.travel_speed)

    # helpers -------------------------------------------------------------------------------
    def _go_to(self, start: np.ndarray, goal: np.ndarray, puck: np.ndarray, speed: float) -> Path:
        """Straight to `goal`, or via one detour vertex beside the puck if the line hits it."""
        start = np.asarray(start, dtype=float)
        goal = self.clip(goal)
        keep_out = CONTACT_DISTANCE + self.config.clearance
        seg = goal - start
        length = float(np.hypot(*seg))
        if length < 1e-6:
            return Path.hold(goal)
        s = float(np.clip(np.dot(puck - start, seg) / length**2, 0.0, 1.0))
        closest = start + s * seg
        gap = float(np.hypot(*(puck - closest)))
        if gap >= keep_out or s in (0.0, 1.0):
            return Path.through(start, [(goal, speed)])
        normal = np.array([-seg[1], seg[0]]) / length
        side = 1.0 if np.dot(closest - puck, normal) >= 0.0 else -1.0
        offset = normal * (keep_out + 0.01)
        detour = puck + side * offset
        if not self.in_workspace(detour):  # no room on that side (rim): go round the other
            detour = puck - side * offset
        return Path.through(start, [(self.clip(detour), speed), (goal, speed)])

    def _last_inside(self, start: np.ndarray, end: np.ndarray) -> np.ndarray:
        """The last point of the segment start -> end inside the workspace (start is inside)."""
        if self.in_workspace(end):
            return end
        lo, hi = 0.0, 1.0
        for _ in range(20):
            mid = 0.5 * (lo + hi)
            if self.in_workspace(start + mid * (end - start)):
                lo = mid
            else:
                hi = mid
        return start + lo * (end - start)

    def _margin(self, puck: np.ndarray, aim: np.ndarray, opponent: np.ndarray) -> float:
        """Smallest angular margin (rad) by which the puck's path misses the opponent mallet
        and the goal posts: the aim error the shot tolerates."""
        legs = [(puck, aim)]
        if aim[0] < GOAL_X:  # bank shot: rim point, then on to the goal centre
            legs.append((aim, np.array([GOAL_X, 0.0])))
        margin = math.inf
        travelled = 0.0
        for a, b in legs:
            for obstacle, reach in self._obstacles(opponent):
                gap, along = _segment_distance(a, b, obstacle)
                margin = min(margin, (gap - reach) / max(travelled + along, 0.05))
            travelled += float(np.hypot(*(b - a)))
        return margin


def _segment_distance(a: np.ndarray, b: np.ndarray, p: np.ndarray) -> tuple[float, float]:
    """Distance from p to the segment a-b and how far along the segment the closest point is."""
    ax, ay, bx, by, px, py = float(a[0]), float(a[1]), float(b[0]), float(b[1]), p[0], p[1]
    sx, sy = bx - ax, by - ay
    length2 = max(sx * sx + sy * sy, 1e-12)
    s = min(max(((px - ax) * sx + (py - ay) * sy) / length2, 0.0), 1.0)
    gap = math.hypot(px - ax - s * sx, py - ay - s * sy)
    return gap, s * math.sqrt(length2)

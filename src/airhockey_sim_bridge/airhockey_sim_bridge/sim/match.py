"""Two-agent air hockey match environment: the tournament simulation without ROS.

One `step` is one 20 ms control cycle: both arms' [q, qdot] commands are interpolated over 20
physics substeps of 1 ms, limited, turned into PD + feed-forward torques (control.py) and
simulated; then the rules, the constraint monitor and each arm's observation are updated.

Arm tracking (`MatchConfig.tracking`) is the challenge's by default, with its two flaws, so
that an agent meets here the tracking errors it will meet there:
- the feed-forward (M qdd + bias) comes from an arm model without the mallet body
  (scene.build_feedforward_model), so the PD alone holds the mallet's weight and it sags;
- the PD damps the per-substep filtered joint velocity (scene.VELOCITY_FILTER), not the
  true one, and that filter state is the reported joint velocity.
The filter runs inside MuJoCo (scene.py: one filter-dynamics damping actuator per joint); the
step loop only copies qvel into their ctrl before each substep, so a cycle is 20 `mj_step`
calls with one small numpy call between them. "ideal" is the full-model feed-forward with the
true velocity damped (the actuators' own Kd) and the velocity filter applied once per control
step to the reported velocity.

Speed ("ideal"): for the affine interpolations ("linear", "q_linear") without limiter clipping
the 20 substeps are a single `mj_step(nstep=20)` call (the integrator actuators ramp their set
points in C). Cubic interpolation or a clipped cycle steps substep by substep from Python with
exact per-substep set points. `MatchConfig(control="exact")` recomputes the challenge's torque
from the state at every substep (with either tracking): the reference the fast path is tested
against. Around mj_step (about
two thirds of a step) the Python per step is kept small: MjData views and flat gathers cached at
construction, few numpy calls on small arrays, plain floats where numpy's per-call cost would
dominate. Any such change must keep seeded runs bit-identical: tests/test_sim_fingerprint.py.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np
from airhockey_description.frames import BASE_FRAMES, Side
from airhockey_description.geometry import TABLE
from airhockey_description.limits import IIWA14, N_JOINTS, Q0
from airhockey_description.types import ArmCommand, ArmObservation

from .control import (
    AffineCycle,
    Interpolation,
    JointLimiter,
    activations,
    interpolate,
    mallet_angles_from_rows,
    mallet_flat_angles,
    pd_torque,
)
from .monitor import CONTROL_BUDGET, ConstraintMonitor, violations
from .noise import DisturbanceConfig, NoiseConfig, ObservationNoise, PuckReading
from .rules import ResetReason, Rules, RulesConfig
from .scene import (
    CONTROL_DT,
    KD,
    KP,
    MALLET_KD,
    MALLET_KP,
    SUBSTEPS,
    TRACKING,
    VELOCITY_FILTER,
    SceneOptions,
    arm_indices,
    build_feedforward_model,
    build_model,
    prefix,
    puck_indices,
)

EE_HOME = np.array([0.65, 0.0, 0.1645])  # robot frame
PUCK_HEIGHT = TABLE.puck_half_height  # world z of the puck centre
# A drawn start placement closer than this to a mallet centre is drawn again (the two radii
# and 1 cm), at most START_DRAWS times.
START_CLEARANCE = TABLE.mallet_radius + TABLE.puck_radius + 0.01
START_DRAWS = 20

SIDES = (Side.LEFT, Side.RIGHT)  # order of the stacked 14-joint vectors
_KP14 = np.tile(KP, 2)
_KD14 = np.tile(KD, 2)
_TORQUE14 = np.tile(IIWA14.torque, 2)
_ZERO7 = np.zeros(N_JOINTS)
_ZERO7.setflags(write=False)
_MALLET_LEAD = MALLET_KD / MALLET_KP  # s: the velocity reference's share of the mallet set point


@dataclass
class MatchConfig:
    """All physics, rules and noise settings; the defaults are the challenge's."""

    steps: int = 45000  # match length in control steps
    interpolation: str = "linear"  # "linear" (order -1), "cubic" (order 3), "q_linear" (order 1)
    noise: dict[Side, NoiseConfig] = field(
        default_factory=lambda: {side: NoiseConfig() for side in Side}
    )
    disturbance: DisturbanceConfig = field(default_factory=DisturbanceConfig)
    rules: RulesConfig = field(default_factory=RulesConfig)
    scene: SceneOptions = field(default_factory=SceneOptions)
    rules_enabled: bool = True
    monitor_enabled: bool = True
    record: bool = False  # keep every step's qpos (for render.py)
    control: str = "fast"  # "fast" (cycle-level feed-forward) or "exact" (per-substep reference)
    # "challenge": its feed-forward without the mallet and PD on the per-substep filtered
    # velocity (the mallet sags, joints overshoot from rest); "ideal": full model, true velocity
    tracking: str = "challenge"


@dataclass
class PuckWorldState:
    """True puck state, world frame (no noise)."""

    position: np.ndarray  # (3,) world [m]
    yaw: float  # [rad]
    velocity: np.ndarray  # (3,) vx, vy [m/s], yaw rate [rad/s]


@dataclass
class StepEvents:
    """What happened in one control step. After a goal, foul, stuck or out-of-bounds reset the
    env has already placed the next puck: `puck_at_event` is the state that triggered it."""

    goal_by: Side | None = None
    foul_by: Side | None = None
    reset_reason: ResetReason | None = None
    match_over: bool = False
    puck_at_event: PuckWorldState | None = None  # true puck state before the new placement
    held: dict[Side, bool] = field(default_factory=dict)  # command missing, late or invalid


@dataclass
class GameStatus:
    """Score keeping after a step; fault_timer/fault_side drive the foul rule.

    The rules: docs/rules_and_penalties.md.
    """

    step: int
    score: dict[Side, int]
    goals: dict[Side, int]
    faults: dict[Side, int]
    penalty_points: dict[Side, float]
    fault_timer: float
    fault_side: Side | None
    last_reset_reason: ResetReason
    match_over: bool


@dataclass
class StepResult:
    """One control step: observations (each arm's own robot frame, after any new placement),
    events, the true world-frame puck state and the game status."""

    observations: dict[Side, ArmObservation]
    events: StepEvents
    puck_world: PuckWorldState
    game: GameStatus


@dataclass
class _ArmState:
    monitor: ConstraintMonitor
    noise: ObservationNoise
    held_commands: int = 0
    invalid_commands: int = 0
    limiter_cycles: int = 0


class MatchEnv:
    """Two iiwa14 arms, one puck, the tournament rules. Same seed -> same trajectory."""

    def __init__(self, config: MatchConfig | None = None, seed: int = 0) -> None:
        self.config = config or MatchConfig()
        self.interpolation = Interpolation(self.config.interpolation)
        if self.config.control not in ("fast", "exact"):
            raise ValueError(f"control must be 'fast' or 'exact', not {self.config.control!r}")
        if self.config.tracking not in TRACKING:
            raise ValueError(f"tracking must be one of {TRACKING}, not {self.config.tracking!r}")
        self._exact = self.config.control == "exact"
        self._challenge = self.config.tracking == "challenge"
        self._affine = self.interpolation.affine and not self._exact  # closed-form ramp
        self.model = build_model(self.config.scene, self.config.tracking)
        self.data = mujoco.MjData(self.model)
        self.arm = {side: arm_indices(self.model, side) for side in Side}
        self.puck = puck_indices(self.model)
        self._index_model()
        if self._challenge:
            self._index_feedforward()
        self.rules = Rules(self.config.rules)
        self.initial_q = self._refine_home(Q0)
        self.trajectory: list[np.ndarray] = []
        self.reset(seed=seed)

    # ------------------------------------------------------------------ setup
    def _index_model(self) -> None:
        """Addresses and views the step loop uses (both arms stacked, LEFT then RIGHT)."""
        m = self.model
        self._nominal_puck_damping = self.model.dof_damping[self.puck.dof].copy()
        # Rim contact parameters (perturbed by the bounce disturbance): on the puck-rim pairs
        # when the scene lists pairs, else on the rim geoms themselves; kept in direct form,
        # whose second entry is the damping the disturbance scales.
        rims = {g for g in range(m.ngeom) if m.geom_priority[g] == 1}
        if m.npair:
            pairs = [i for i in range(m.npair) if {m.pair_geom1[i], m.pair_geom2[i]} & rims]
            self._rim_solref = direct_solref(m.pair_solref[pairs], m.opt.timestep)
            self._rim_rows = (m.pair_solref, np.array(pairs))
        else:
            rows = np.array(sorted(rims))
            self._rim_solref = direct_solref(m.geom_solref[rows], m.opt.timestep)
            self._rim_rows = (m.geom_solref, rows)
        self._mass = np.zeros((m.nv, m.nv))
        order = [self.arm[s] for s in SIDES]
        self._qpos14 = np.concatenate([a.qpos for a in order])
        self._dof14 = np.concatenate([a.dof for a in order])
        self._ix14 = np.ix_(self._dof14, self._dof14)
        self._act14 = _block(np.concatenate([a.actuators for a in order]))
        self._mallet_acts = _block(np.concatenate([a.mallet_actuators for a in order]))
        # Both arms' joints as (2, 7) strided views of qpos / qvel (each arm: 7 joints, then
        # its 2 mallet joints), so reading them needs no gather.
        first = int(order[0].qpos[0])
        if not np.array_equal(self._qpos14, _arm_layout(first)) or not np.array_equal(
            self._dof14, _arm_layout(int(order[0].dof[0]))
        ):
            raise RuntimeError("unexpected joint layout in the scene model")
        self._q_view = self.data.qpos[first : first + 18].reshape(2, 9)[:, :N_JOINTS]
        dof0 = int(order[0].dof[0])
        self._qd_view = self.data.qvel[dof0 : dof0 + 18].reshape(2, 9)[:, :N_JOINTS]
        self._limiter = JointLimiter(np.tile(IIWA14.position, 2), np.tile(IIWA14.velocity, 2))
        self._affine_cycle = AffineCycle(_KP14, _KD14, self._limiter)
        # (q, qd) rows, both arms stacked: the limited set point at the end of the last cycle
        # and this cycle's command (rows of one array, as AffineCycle takes them)
        self._set = np.zeros((2, 2 * N_JOINTS))
        self._set_q, self._set_qd = self._set
        self._cmd = np.zeros((2, 2 * N_JOINTS))
        self._q_cmd, self._qd_cmd = self._cmd
        self._ee_sites = np.array([a.ee_site for a in order])
        self._wrists = np.array([a.wrist_body for a in order])
        self._links = np.array([b for a in order for b in (a.elbow_body, a.wrist_body)])
        # Views of the MjData buffers the step loop reads and writes (they never move), so
        # that a step does no attribute lookups or 2-D fancy indexing on MjData: rows as
        # views, gathers as 1-D indices into flat views (the cheapest numpy gather).
        d = self.data
        self._act_arm, self._ctrl_arm = d.act[self._act14], d.ctrl[self._act14]
        self._act_mallet = d.act[self._mallet_acts]
        self._ctrl_mallet = d.ctrl[self._mallet_acts]
        self._mass_flat = self._mass.reshape(-1)
        self._mass_ix14 = self._dof14[:, None] * m.nv + self._dof14[None, :]
        self._bias_all = d.qfrc_bias
        self._wrist_rows = [d.xmat[b, 6:9] for b in self._wrists]  # link7 rotations, 3rd row
        self._ee_rows = [d.site_xpos[s] for s in self._ee_sites]
        self._link_z = d.xpos.reshape(-1), self._links * 3 + 2  # elbow, wrist heights
        puck_q, puck_v = _block(self.puck.qpos), _block(self.puck.dof)
        self._puck_qpos, self._puck_qvel = d.qpos[puck_q], d.qvel[puck_v]
        self._mallet_target = [0.0] * 4
        self._qd_f = np.zeros((2, N_JOINTS))  # low-pass filtered joint velocities
        # its factors as arrays (numpy converts a Python scalar operand at every call)
        self._filter_gain = np.full((2, N_JOINTS), VELOCITY_FILTER)
        self._filter_keep = np.full((2, N_JOINTS), 1 - VELOCITY_FILTER)
        frames = [BASE_FRAMES[s] for s in SIDES]
        # The arms' bases (docs/table_and_robot.md): yaw 0 or pi, so robot = sign * (world - t).
        for f in frames:
            assert np.allclose(np.abs(np.diag(f.rotation)), 1.0)
        self._sign = [float(f.rotation[0, 0]) for f in frames]  # +1 / -1 per arm
        self._base_list = [f.translation.tolist() for f in frames]
        self._yaw = [f.yaw for f in frames]

    def _index_feedforward(self) -> None:
        """The challenge's feed-forward model (no mallet) and the filtered-damping buffers."""
        ff = self._ff_model = build_feedforward_model()
        names = [prefix(s) + f"joint{j + 1}" for s in SIDES for j in range(N_JOINTS)]
        if ff.nv != 2 * N_JOINTS or [ff.joint(i).name for i in range(ff.nv)] != names:
            raise RuntimeError("unexpected joint layout in the feed-forward model")
        self._ff_data = mujoco.MjData(ff)
        self._ff_mass = np.zeros((ff.nv, ff.nv))
        self._ff_q = self._ff_data.qpos.reshape(2, N_JOINTS)
        self._ff_qd = self._ff_data.qvel.reshape(2, N_JOINTS)
        # the filtered-damping actuators (scene.py): their activations are the filter state,
        # their ctrl the velocity it is fed before each substep
        damping = _block(np.concatenate([self.arm[s].damping_actuators for s in SIDES]))
        self._act_damping = self.data.act[damping].reshape(2, N_JOINTS)
        self._ctrl_damping = self.data.ctrl[damping].reshape(2, N_JOINTS)

    def _feedforward_terms(self, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """M (14, 14) and bias (14,) of the mallet-less arms at joint state (q, qd), (2, 7) each."""
        self._ff_q[:] = q
        self._ff_qd[:] = qd
        mujoco.mj_forward(self._ff_model, self._ff_data)
        mujoco.mj_fullM(self._ff_model, self._ff_data, self._ff_mass)
        return self._ff_mass, self._ff_data.qfrc_bias

    def _refine_home(self, q: np.ndarray) -> np.ndarray:
        """q0 refined (damped least squares on the ee site) to put the ee at EE_HOME."""
        m, d = self.model, mujoco.MjData(self.model)
        a = self.arm[Side.LEFT]
        target = BASE_FRAMES[Side.LEFT].to_world(EE_HOME)
        q = q.copy()
        jac = np.zeros((3, m.nv))
        for _ in range(50):
            d.qpos[a.qpos] = q
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
            err = target - d.site_xpos[a.ee_site]
            if np.linalg.norm(err) < 1e-10:
                break
            mujoco.mj_jacSite(m, d, jac, None, a.ee_site)
            j = jac[:, a.dof]
            q = q + j.T @ np.linalg.solve(j @ j.T + 1e-9 * np.eye(3), err)
        return q

    def reset(
        self,
        *,
        seed: int | None = None,
        puck_position: np.ndarray | None = None,
        puck_velocity: np.ndarray | None = None,
        start_side: Side | None = None,
        arm_q: dict[Side, np.ndarray] | None = None,
    ) -> dict[Side, ArmObservation]:
        """New match: score cleared, arms at `arm_q` (default initial_q), a puck placed.

        `seed` restarts all random streams (None: they continue from the previous match).
        puck_position (x, y) / puck_velocity (vx, vy[, yaw rate]) are world frame; without a
        position the puck starts at rest at a random spot on `start_side` (random if None).
        """
        _valid_puck(puck_position if puck_position is not None else (0.0, 0.0), puck_velocity)
        for side, q in (arm_q or {}).items():
            q = np.asarray(q, float)
            if q.shape != (N_JOINTS,) or not np.all(np.isfinite(q)):
                raise ValueError(f"arm_q[{side.value}] must be 7 finite joint angles, got {q!r}")
        if seed is not None or not hasattr(self, "rng"):
            # Seeding restarts every random stream; without a seed they continue, so that
            # successive matches differ but the whole sequence is fixed by the first seed.
            seeds = np.random.SeedSequence(0 if seed is None else seed).spawn(3)
            self.rng = np.random.default_rng(seeds[0])
            self._noise_rngs = [np.random.default_rng(s) for s in seeds[1].spawn(2)]
            self._disturb_rng = np.random.default_rng(seeds[2])
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        self.rules.new_match()
        self.step_count = 0
        self.last_reset_reason = ResetReason.MATCH_START
        self.match_over = False
        self._arms: dict[Side, _ArmState] = {}
        for i, side in enumerate(SIDES):
            q = np.asarray(arm_q[side], float) if arm_q and side in arm_q else self.initial_q
            d.qpos[self.arm[side].qpos] = q
            self._set_q[i * N_JOINTS : (i + 1) * N_JOINTS] = q
            self._arms[side] = _ArmState(
                monitor=ConstraintMonitor(),
                noise=ObservationNoise(self.config.noise[side], self._noise_rngs[i]),
            )
        self._arm_list = [self._arms[s] for s in SIDES]
        mujoco.mj_kinematics(m, d)
        target = mallet_flat_angles(d.xmat[self._wrists])
        for i, a in enumerate(self.arm[s] for s in SIDES):
            d.qpos[a.mallet_qpos] = target[2 * i : 2 * i + 2]
            d.act[a.actuators] = d.qpos[a.qpos]
        d.act[self._mallet_acts] = target
        self._mallet_target = target
        self._set_qd[:] = 0.0
        self._qd_f[:] = 0.0
        self._place_puck(puck_position, puck_velocity, start_side)
        mujoco.mj_forward(m, d)
        self.trajectory = [d.qpos.copy()] if self.config.record else []
        return self._observe()

    def place_puck(
        self, position: np.ndarray, velocity: np.ndarray | None = None
    ) -> dict[Side, ArmObservation]:
        """Move the puck mid-match (world x, y; velocity vx, vy[, yaw rate], default at rest);
        the foul timer restarts as at any placement. Score, arms and time are untouched.
        Returns the observations of the new state. For training curricula."""
        self._place_puck(position, velocity)
        mujoco.mj_kinematics(self.model, self.data)
        return self._observe()

    def _place_puck(
        self,
        position: np.ndarray | None = None,
        velocity: np.ndarray | None = None,
        start_side: Side | None = None,
    ) -> None:
        m, d, p = self.model, self.data, self.puck
        if position is None:
            side = start_side if start_side is not None else self._random_side()
            xy, vel = _valid_puck(self._clear_start(side), velocity)
        else:
            xy, vel = _valid_puck(position, velocity)
        d.qpos[p.qpos] = (xy[0], xy[1], 0.0)
        d.qvel[p.dof] = vel
        self.rules.puck_placed(float(xy[0]))
        dist = self.config.disturbance
        if dist.damping_scale != (1.0, 1.0):
            m.dof_damping[p.dof] = self._nominal_puck_damping * self._disturb_rng.uniform(
                *dist.damping_scale
            )
        if dist.rim_damping_scale != (1.0, 1.0):
            table, rows = self._rim_rows
            solref = self._rim_solref.copy()
            solref[:, 1] *= self._disturb_rng.uniform(*dist.rim_damping_scale)
            table[rows] = solref
        for arm in self._arms.values():
            arm.noise.puck_placed()

    def _clear_start(self, side: Side) -> np.ndarray:
        """A start placement on `side`'s half away from both mallets: the arms keep their
        place across pucks, and a puck drawn onto a mallet would be shot off by the overlap.
        Draws again (up to `START_DRAWS` times) while a mallet is within reach."""
        mallets = [row[:2] for row in self._ee_rows]
        for _ in range(START_DRAWS):
            xy = self.rules.start_position(side, self.rng)
            if all(math.dist(xy, m) > START_CLEARANCE for m in mallets):
                break
        return xy

    def _random_side(self) -> Side:
        return Side.LEFT if self.rng.random() < 0.5 else Side.RIGHT

    # ------------------------------------------------------------------ step
    def _command(
        self, i: int, command: ArmCommand | None, late: bool
    ) -> tuple[np.ndarray, np.ndarray, bool]:
        """(q, qd) for arm i (SIDES order) to track this cycle; holds (previous position, zero
        velocity) when needed."""
        if command is not None and not late:
            try:
                q = np.asarray(command.position, float)
                qd = np.asarray(command.velocity, float)
            except (AttributeError, TypeError, ValueError):
                q = qd = _ZERO7[:0]  # not an ArmCommand of numbers: rejected below
            # any NaN or inf (or absurd magnitude) makes the squared norms non-finite
            if (
                q.shape == (N_JOINTS,)
                and qd.shape == (N_JOINTS,)
                and math.isfinite(q.dot(q) + qd.dot(qd))
            ):
                return q, qd, False
            self._arm_list[i].invalid_commands += 1
        self._arm_list[i].held_commands += 1
        return self._set_q[i * N_JOINTS : (i + 1) * N_JOINTS], _ZERO7, True

    def step(
        self,
        commands: dict[Side, ArmCommand | None],
        compute_time: dict[Side, float] | None = None,
    ) -> StepResult:
        """Advance one 20 ms control cycle. A None/missing/late/invalid command holds position."""
        if self.match_over:
            raise RuntimeError("the match is over; call reset() to start a new one")
        m, d = self.model, self.data
        times = compute_time or {}
        q_cmd, qd_cmd = self._q_cmd, self._qd_cmd
        if times:
            times = {
                s: t for s, t in times.items() if t is not None and math.isfinite(t) and t >= 0
            }
        held = {}
        for i, side in enumerate(SIDES):
            t = times.get(side) if times else None
            late = t is not None and t > CONTROL_BUDGET
            q, qd, held[side] = self._command(i, commands.get(side), late)
            q_cmd[i * N_JOINTS : (i + 1) * N_JOINTS] = q
            qd_cmd[i * N_JOINTS : (i + 1) * N_JOINTS] = qd
        events = StepEvents(held=held)
        if self._challenge:
            mass, bias = self._feedforward_terms(self._q_view, self._qd_f)
        else:
            mujoco.mj_fullM(m, d, self._mass)
            mass = self._mass_flat[self._mass_ix14]  # (14, 14)
            bias = self._bias_all[self._dof14]
        set_q, set_qd = self._set_q, self._set_qd
        mode = self.interpolation
        ramp = None
        if self._affine:
            ramp = self._affine_cycle(mode, self._set, self._cmd, mass, bias)
            if ramp is not None:
                set_q[:], set_qd[:] = q_cmd, ramp[2]
        if ramp is None:
            q, qd, qdd = interpolate(mode, set_q, set_qd, q_cmd, qd_cmd)
            q_free = q
            q, qd, qdd, clipped = self._limiter.apply(q, qd, qdd, set_q, set_qd)
            if clipped:
                for i, side in enumerate(SIDES):
                    cols = slice(i * N_JOINTS, (i + 1) * N_JOINTS)
                    if not np.array_equal(q[:, cols], q_free[:, cols]):
                        self._arms[side].limiter_cycles += 1
            set_q[:], set_qd[:] = q[-1], qd[-1]
        self._ramp_mallets()
        if self.config.disturbance.impulse_probability > 0:
            self._disturb()
        if self._exact:
            self._substeps_exact(q, qd, np.broadcast_to(qdd, q.shape))
        elif ramp is not None:
            self._act_arm[:] = ramp[0]
            self._ctrl_arm[:] = ramp[1]
            if self._challenge:
                self._substeps_filtered()
            else:
                mujoco.mj_step(m, d, SUBSTEPS)
        else:
            act = activations(q, qd, qdd, mass, bias, _KP14, _KD14)
            if self._challenge:
                self._substeps_filtered(act)
            else:
                self._substeps_table(act)
        mujoco.mj_kinematics(m, d)
        if self._challenge and not self._exact:
            # what the challenge reports: the filter fed once more, the cycle's last velocity
            self._qd_f = self._filter_gain * self._qd_view + self._filter_keep * self._act_damping
        elif not self._challenge:
            self._qd_f = self._filter_gain * self._qd_view + self._filter_keep * self._qd_f
        self.step_count += 1
        return self._after_physics(events, times)

    def _substeps_filtered(self, act: np.ndarray | None = None) -> None:
        """The 20 substeps with the PD damping the filtered velocity: before each, qvel into
        the damping actuators' ctrl (their filter dynamics update the state in the step) and,
        unless the set point ramps in the actuators, the activation row of `act` (20, 14)."""
        m, d, step, copy = self.model, self.data, mujoco.mj_step, np.copyto
        ctrl, qd = self._ctrl_damping, self._qd_view
        if act is None:
            for _ in range(SUBSTEPS):
                copy(ctrl, qd)
                step(m, d)
            return
        arm = self._act_arm
        self._ctrl_arm[:] = 0.0
        for row in act:
            copy(arm, row)
            copy(ctrl, qd)
            step(m, d)

    def _substeps_table(self, act: np.ndarray) -> None:
        d = self.data
        d.ctrl[self._act14] = 0.0
        for i in range(SUBSTEPS):
            d.act[self._act14] = act[i]
            mujoco.mj_step(self.model, d)

    def _substeps_exact(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> None:
        """Reference controller: the challenge's torque recomputed from the state every substep
        (with "challenge" tracking: from the mallet-less model and the filtered velocity, the
        filter updated after every substep, as the challenge's env does)."""
        m, d = self.model, self.data
        d.ctrl[self._act14] = 0.0
        if self._challenge:  # the damping is in tau: the damping actuators stay at 0
            self._act_damping[:] = 0.0
            self._ctrl_damping[:] = 0.0
        qd_f = self._qd_f.reshape(-1).copy()
        for i in range(SUBSTEPS):
            mujoco.mj_step1(m, d)
            q_now, qd_now = d.qpos[self._qpos14], d.qvel[self._dof14]
            if self._challenge:
                mass, bias = self._feedforward_terms(q_now.reshape(2, -1), qd_f.reshape(2, -1))
                qd_damped = qd_f
            else:
                mujoco.mj_fullM(m, d, self._mass)
                mass, bias = self._mass[self._ix14], d.qfrc_bias[self._dof14]
                qd_damped = qd_now
            tau = pd_torque(
                q[i], qd[i], qdd[i], q_now, qd_damped, mass, bias, _KP14, _KD14, _TORQUE14
            )
            if self._challenge:  # the actuators' bias is -Kp q only
                d.act[self._act14] = (tau + _KP14 * q_now) / _KP14
            else:
                d.act[self._act14] = (tau + _KP14 * q_now + _KD14 * qd_now) / _KP14
            mujoco.mj_step2(m, d)
            if self._challenge:
                qd_f = VELOCITY_FILTER * d.qvel[self._dof14] + (1 - VELOCITY_FILTER) * qd_f
        if self._challenge:
            self._qd_f = qd_f.reshape(2, N_JOINTS)

    def _ramp_mallets(self) -> None:
        """Mallet PD set points: the flat angles now, ramped (and fed forward as a velocity
        reference) at the rate of the last cycle, so the mallet stays flat while the arm moves."""
        target = mallet_angles_from_rows([row.tolist() for row in self._wrist_rows])
        act, ctrl, previous = self._act_mallet, self._ctrl_mallet, self._mallet_target
        for k, t in enumerate(target):
            rate = (t - previous[k]) / CONTROL_DT
            act[k] = t + _MALLET_LEAD * rate
            ctrl[k] = rate
        self._mallet_target = target

    def _disturb(self) -> None:
        dist = self.config.disturbance
        if self._disturb_rng.random() < dist.impulse_probability:
            self.data.qvel[self.puck.dof[:2]] += self._disturb_rng.normal(0.0, dist.impulse_std, 2)

    def puck_state(self) -> PuckWorldState:
        x, y, yaw = self._puck_qpos.tolist()
        return PuckWorldState(
            position=np.array([x, y, PUCK_HEIGHT]),
            yaw=math.atan2(math.sin(yaw), math.cos(yaw)),
            velocity=self._puck_qvel.copy(),
        )

    def _after_physics(self, events: StepEvents, times: dict[Side, float]) -> StepResult:
        d = self.data
        ee_world = [row.tolist() for row in self._ee_rows]
        if self.config.monitor_enabled:
            flat, index = self._link_z
            heights = flat[index].tolist()  # elbow, wrist of each arm
            ee, link_z = [], []  # own mallet point and link heights, robot frame
            for i, ((tx, ty, tz), c, (x, y, z)) in enumerate(
                zip(self._base_list, self._sign, ee_world, strict=True)
            ):
                ee.append((c * (x - tx), c * (y - ty), z - tz))
                link_z.append((heights[2 * i] - tz, heights[2 * i + 1] - tz))
            found = violations(self._q_view, self._qd_f, ee, link_z)
            for i, side in enumerate(SIDES):
                t = times.get(side) if times else None
                self._arm_list[i].monitor.record(found[i], t)
        puck = self.puck_state()
        if self.config.rules_enabled:
            event = self.rules.update(puck.position, puck.velocity, CONTROL_DT)
            if event.reset_reason is not None:
                events.goal_by, events.foul_by = event.goal_by, event.foul_by
                events.reset_reason = event.reset_reason
                events.puck_at_event = puck
                self.last_reset_reason = event.reset_reason
                self._place_puck(start_side=event.next_start)
                mujoco.mj_kinematics(self.model, d)
                puck = self.puck_state()
        if self.step_count >= self.config.steps:
            self.match_over = True
            events.match_over = True
        if self.config.record:
            self.trajectory.append(d.qpos.copy())
        return StepResult(
            observations=self._observe(puck, ee_world),
            events=events,
            puck_world=puck,
            game=self.status(),
        )

    # ------------------------------------------------------------------ views
    def _observe(
        self, puck: PuckWorldState | None = None, ee_world: list[list[float]] | None = None
    ) -> dict[Side, ArmObservation]:
        """Each arm's observation; `ee_world` is both arms' ee points (world), if known."""
        puck = puck or self.puck_state()
        if ee_world is None:
            ee_world = [row.tolist() for row in self._ee_rows]
        q = self._q_view.copy()
        qd = self._qd_f.copy()  # the filter state itself must not leak out
        px, py, _ = puck.position.tolist()
        vx, vy, w = puck.velocity.tolist()
        # Both arms' frame changes (robot = sign * (world - t) in x, y; z - t_z) in Python
        # floats, then one array whose slices are handed out: per arm puck (x, y), puck
        # velocity (3), opponent's mallet point (3).
        flat: list[float] = []
        for i, c in enumerate(self._sign):
            (tx, ty, tz), (ox, oy, oz) = self._base_list[i], ee_world[1 - i]
            flat += (c * (px - tx), c * (py - ty), c * vx, c * vy, w)
            flat += (c * (ox - tx), c * (oy - ty), oz - tz)
        values = np.array(flat)
        obs = {}
        time = self.data.time
        for i, side in enumerate(SIDES):
            row = 8 * i
            yaw = puck.yaw - self._yaw[i]
            yaw = math.atan2(math.sin(yaw), math.cos(yaw))
            position, velocity, tracked = values[row : row + 2], values[row + 2 : row + 5], True
            noise = self._arm_list[i].noise
            if noise.enabled:  # (disabled noise hands the true reading through)
                reading, tracked = noise.puck(PuckReading(position, yaw, velocity))
                # a delayed or held reading is shared with the noise buffer: hand out copies
                position, velocity = reading.position.copy(), reading.velocity.copy()
                yaw = reading.yaw
            obs[side] = ArmObservation(  # fresh arrays: callers may keep or modify them
                puck_position=position,
                puck_yaw=yaw,
                puck_velocity=velocity,
                puck_tracked=tracked,
                joint_positions=q[i],
                joint_velocities=qd[i],
                opponent_mallet=noise.opponent(values[row + 5 : row + 8]),
                time=time,
                step=self.step_count,
            )
        return obs

    def status(self) -> GameStatus:
        r = self.rules
        return GameStatus(
            step=self.step_count,
            score=dict(r.score),
            goals=dict(r.goals),
            faults=dict(r.faults),
            penalty_points={s: a.monitor.penalty_points for s, a in self._arms.items()},
            fault_timer=r.fault_timer,
            fault_side=r.fault_side,
            last_reset_reason=self.last_reset_reason,
            match_over=self.match_over,
        )

    def ee_position(self, side: Side) -> np.ndarray:
        """True end-effector point of `side` in its own robot frame."""
        return BASE_FRAMES[side].to_robot(self.data.site_xpos[self.arm[side].ee_site])

    def report(self) -> dict:
        return match_report(self)


def direct_solref(solref: np.ndarray, timestep: float) -> np.ndarray:
    """The same contacts' solref rows in MuJoCo's direct form (-stiffness, -damping).

    A standard row (time constant tc, damping ratio z) stands for stiffness 1 / (tc z)^2 and
    damping 2 / tc (both then divided by the same dmax powers as a direct row), with tc at least
    two time steps. Its second entry is not a damping, so scaling the bounce's damping alone
    needs this form; rows already direct pass unchanged.
    """
    out = np.array(solref, dtype=float)
    standard = out[:, 0] > 0
    tc = np.maximum(out[standard, 0], 2.0 * timestep)
    ratio = out[standard, 1]
    out[standard] = np.column_stack([-1.0 / (tc * ratio) ** 2, -2.0 / tc])
    return out


def _valid_puck(position: np.ndarray, velocity: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """World (x, y) and (vx, vy, yaw rate) of a requested puck; ValueError says what is wrong."""
    xy = np.asarray(position, float).ravel()
    vel = np.zeros(3)
    if velocity is not None:
        v = np.asarray(velocity, float).ravel()
        if v.size not in (2, 3):
            raise ValueError(f"puck velocity needs 2 or 3 values, got {v.size}")
        vel[: v.size] = v
    if xy.size not in (2, 3):
        raise ValueError(f"puck position needs 2 (or 3) values, got {xy.size}")
    xy = xy[:2]
    if not (np.all(np.isfinite(xy)) and np.all(np.isfinite(vel))):
        raise ValueError("puck position and velocity must be finite")
    x_max = TABLE.half_length - TABLE.puck_radius
    y_max = TABLE.half_width - TABLE.puck_radius
    if abs(xy[0]) > x_max or abs(xy[1]) > y_max:
        raise ValueError(
            f"puck position {xy.tolist()} is off the table (|x| <= {x_max:.4f}, "
            f"|y| <= {y_max:.4f} m, world frame)"
        )
    return xy, vel


def _block(indices: np.ndarray) -> slice:
    """The contiguous index range `indices` spans (the scene builder guarantees contiguity)."""
    lo, hi = int(indices[0]), int(indices[-1]) + 1
    if not np.array_equal(indices, np.arange(lo, hi)):
        raise RuntimeError(f"model elements {indices.tolist()} are not laid out contiguously")
    return slice(lo, hi)


def _arm_layout(first: int) -> np.ndarray:
    """Joint addresses of both arms when each is 7 joints followed by 2 mallet joints."""
    return np.concatenate([np.arange(first, first + 7), np.arange(first + 9, first + 16)])


def match_report(env: MatchEnv) -> dict:
    """Per-arm JSON-able match report: winner, score, goals, faults, penalties, timing.

    The fields: docs/rules_and_penalties.md, Match report.
    """
    status = env.status()
    winner = env.rules.winner(status.penalty_points, env.config.steps)
    arms = {}
    for side in Side:
        arm = env._arms[side]
        arms[side.value] = {
            "score": status.score[side],
            "goals": status.goals[side],
            "faults": status.faults[side],
            **arm.monitor.summary(),
            "held_commands": arm.held_commands,
            "invalid_commands": arm.invalid_commands,
            "limiter_cycles": arm.limiter_cycles,
        }
    return {
        "winner": winner.value if winner is not None else "draw",
        "steps": status.step,
        "match_over": status.match_over,
        "arms": arms,
    }

"""Build the two-arm air hockey MjModel from table.xml and the shared arm description.

The arm file (iiwa14.xml) is the one Pinocchio also loads; the simulation-only changes are made
here on a copy of its spec, so the shared file stays a plain kinematic/dynamic description:

- Joint torque motors become `general` actuators with integrator dynamics and an affine bias:
  force = Kp act - Kp q - Kd qd, clipped to the datasheet torque (forcerange). The activation
  act = q_d + (Kd qd_d + tau_ff) / Kp carries the set point and the feed-forward, and it
  integrates ctrl, so an affine-in-time set point over the 20 substeps is one (act, slope) pair
  and the substeps run inside one mj_step call (see control.py, match.py). That is the "ideal"
  tracking; with the challenge's (the default, `tracking="challenge"`) the PD damps the
  filtered velocity (VELOCITY_FILTER): the set-point actuator's force is Kp act - Kp q, and a
  second actuator per joint, with first-order filter dynamics (time constant 1 ms / a, Euler:
  act' = keep act + a ctrl) evaluated early (actearly), has the filter state as its activation
  and applies -Kd act. The step loop copies qvel into its ctrl before each substep; the sum of
  both is clipped to the datasheet torque at the joint (actuatorfrcrange), as the challenge
  clips its total torque.
- The passive mallet joints get the challenge's small PD (Kp 4, Kd 0.31) as integrator
  actuators whose target keeps the mallet axis vertical (ramped over the cycle, with a velocity
  reference, see match.py).
- Only the mallet collides, and only with the puck. Not with the rims: the constraint monitor's
  end-effector box is exactly the region where the mallet clears the rims (|y| < 0.519 - r and
  x > 1.51 - 0.974 + r in the robot frame), so rim contact could only happen to an arm already
  out of bounds (and penalised); leaving it out saves 12 mallet-rim tests per substep. The
  mallet-puck contact has friction, as in the challenge's model: its mallet geom is frictionless
  but of the puck's priority (0), and MuJoCo mixes equal priorities by the larger friction, the
  puck's 1 (condim 4, torsional 0.005). A glancing hit drags the puck along and spins it.
- Visual-only geoms (contype = conaffinity = 0, massless) are dropped from the physics model
  (they cost kinematics time at every substep); render.py builds the model with them. Bodies
  without joints are fused into their parents (same dynamics, fewer bodies per substep).
- Puck contacts use explicit pairs (see _use_explicit_pairs): no broadphase per substep.
- Joint damping is integrated implicitly (MuJoCo's eulerdamp flag on, its default), as in the
  challenge's simulation: the Euler step solves (M + h D) qacc = f, so the puck's glide decays
  by 1 / (1 + h b / m) per physics step instead of 1 - h b / m. The two differ by only 2.5e-7
  per step, but that moves the instant the puck reaches a rim, and the stiff rim contact turns
  the shift into a different bounce: with explicit damping a double bank shot ends 169 mm away
  after 100 control steps. The implicit step costs 3-5 % of a control step.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from airhockey_description.frames import BASE_FRAMES, Side
from airhockey_description.limits import IIWA14, JOINT_NAMES, N_JOINTS
from airhockey_description.paths import ARM_MJCF, MODELS_DIR

TABLE_MJCF = MODELS_DIR / "table.xml"

KP = np.array([1500.0, 1500.0, 1200.0, 1200.0, 1000.0, 1000.0, 500.0])
KD = np.array([60.0, 80.0, 60.0, 30.0, 10.0, 1.0, 0.5])
MALLET_KP = 4.0
MALLET_KD = 0.31
MALLET_JOINTS = ("mallet_joint_x", "mallet_joint_y")
MALLET_BODY = "mallet"  # the mallet below the universal joint (its mass: iiwa14.xml)

MALLET_CONTYPE = 4  # collides with the puck (conaffinity 5) only
MALLET_CONAFFINITY = 0

SUBSTEPS = 20
PHYSICS_DT = 0.001
CONTROL_DT = SUBSTEPS * PHYSICS_DT

VELOCITY_FILTER = 0.274
"""Gain a of the challenge's joint-velocity filter, qd_f = a qd + (1 - a) qd_f_prev, applied
after every 1 ms physics substep (the challenge's iiwa envs, `filter_ratio` in
air_hockey_challenge/environments/iiwas/env_single.py and env_double.py, update it in
`_create_observation`, which mushroom-rl's MuJoCo env calls after each substep). Its state is
both the joint velocity the env reports and the velocity the PD damps (the controller reads q
and qd from that observation), so it matters twice: the damping acts on a velocity that lags
the true one by (1 - a) / a = 2.65 substeps (2.65 ms), which lets joints overshoot their
velocity when they start from rest, and the constraint on the reported velocity sees the
filtered value. The discrete form is kept (not a continuous low-pass) because it is what the
challenge computes."""
TRACKING = ("challenge", "ideal")

assert N_JOINTS == len(KP) == len(KD)


@dataclass(frozen=True)
class SceneOptions:
    integrator: str = "euler"  # the challenge's (MuJoCo's default) integrator
    implicit_joint_damping: bool = True  # MuJoCo's eulerdamp, on in the challenge's sim
    joint_friction: bool = True  # datasheet frictionloss (costs constraint rows)
    visual: bool = False  # keep visual-only geoms (rendering)
    explicit_pairs: bool = True  # puck-rim / puck-mallet <pair>s instead of the broadphase


def prefix(side: Side) -> str:
    return f"{side.value}/"


def _add_pd_actuator(
    arm: mujoco.MjSpec, joint: str, kp: float, kd: float, torque: float | None
) -> mujoco.MjsActuator:
    act = arm.add_actuator()
    act.name = joint
    act.target = joint
    act.trntype = mujoco.mjtTrn.mjTRN_JOINT
    act.dyntype = mujoco.mjtDyn.mjDYN_INTEGRATOR
    act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
    act.biastype = mujoco.mjtBias.mjBIAS_AFFINE
    act.gainprm[0] = kp
    act.biasprm[:3] = [0.0, -kp, -kd]
    act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
    act.actlimited = mujoco.mjtLimited.mjLIMITED_FALSE
    if torque is None:
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_FALSE
    else:
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.forcerange = [-torque, torque]
    return act


def _add_filtered_damping(spec: mujoco.MjSpec, joint: str, kd: float) -> None:
    """-Kd qd_f on `joint`, qd_f the activation: filter dynamics fed qvel through ctrl."""
    act = spec.add_actuator()
    act.name = joint + "/damping"
    act.target = joint
    act.trntype = mujoco.mjtTrn.mjTRN_JOINT
    act.dyntype = mujoco.mjtDyn.mjDYN_FILTER
    act.dynprm[0] = PHYSICS_DT / VELOCITY_FILTER  # Euler: act += a (ctrl - act) per substep
    act.actearly = True  # the force uses the updated state, as the challenge's PD does
    act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
    act.gainprm[0] = -kd
    act.biastype = mujoco.mjtBias.mjBIAS_NONE
    act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
    act.actlimited = mujoco.mjtLimited.mjLIMITED_FALSE
    act.forcelimited = mujoco.mjtLimited.mjLIMITED_FALSE


def _prepare_arm(arm: mujoco.MjSpec, options: SceneOptions) -> None:
    for actuator in list(arm.actuators):
        arm.delete(actuator)
    if not options.joint_friction:
        for name in JOINT_NAMES:
            arm.joint(name).frictionloss = 0.0
    mallet = arm.geom("mallet")
    mallet.contype = MALLET_CONTYPE
    mallet.conaffinity = MALLET_CONAFFINITY


def _drop_visual_geoms(spec: mujoco.MjSpec) -> None:
    for geom in list(spec.geoms):
        if geom.contype == 0 and geom.conaffinity == 0:
            spec.delete(geom)


def build_spec(options: SceneOptions | None = None, tracking: str = "challenge") -> mujoco.MjSpec:
    """The scene; `tracking` ("challenge" or "ideal", see MatchConfig) shapes the arm actuators."""
    if tracking not in TRACKING:
        raise ValueError(f"tracking must be one of {TRACKING}, not {tracking!r}")
    options = options or SceneOptions()
    spec = mujoco.MjSpec.from_file(str(TABLE_MJCF))
    spec.compiler.fusestatic = True  # joint-less bodies (bases, mallet rods) merge into parents
    spec.option.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{options.integrator.upper()}")
    if not options.implicit_joint_damping:
        spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_EULERDAMP
    for side in Side:
        arm = mujoco.MjSpec.from_file(str(ARM_MJCF))
        _prepare_arm(arm, options)
        frame = BASE_FRAMES[side]
        attach = spec.worldbody.add_frame(pos=frame.translation, quat=frame.quat_wxyz)
        attach.attach_body(arm.body("base"), prefix(side), "")
    # Actuator order: both arms' joints (0..13), then the mallet joints (14..17), then (with
    # the challenge's tracking) the joints' filtered damping (18..31), so that the simulation
    # writes them as contiguous blocks.
    filtered = tracking == "challenge"
    for side in Side:
        for i, name in enumerate(JOINT_NAMES):
            torque = float(IIWA14.torque[i])
            act = _add_pd_actuator(spec, prefix(side) + name, KP[i], KD[i], torque)
            if filtered:
                act.biasprm[2] = 0.0
                act.forcelimited = mujoco.mjtLimited.mjLIMITED_FALSE
                joint = spec.joint(prefix(side) + name)
                joint.actfrclimited = mujoco.mjtLimited.mjLIMITED_TRUE
                joint.actfrcrange = [-torque, torque]
    for side in Side:
        for name in MALLET_JOINTS:
            _add_pd_actuator(spec, prefix(side) + name, MALLET_KP, MALLET_KD, None)
    if filtered:
        for side in Side:
            for i, name in enumerate(JOINT_NAMES):
                _add_filtered_damping(spec, prefix(side) + name, KD[i])
    if not options.visual:
        _drop_visual_geoms(spec)
    if options.explicit_pairs:
        _use_explicit_pairs(spec)
    return spec


def _use_explicit_pairs(spec: mujoco.MjSpec) -> None:
    """Replace bit-mask collision filtering by the only pairs that can touch.

    With contype/conaffinity MuJoCo runs a broadphase over all colliding geoms at every
    substep; the table has exactly 8 possible pairs (puck with each of the six rims and each
    mallet), so listing them skips the broadphase. Each pair carries the parameters MuJoCo's
    mixing would give the contact (`_mixed_contact`), so the contacts match.
    """
    geoms = {g.name: g for g in spec.geoms if g.name}
    puck = geoms["puck"]
    partners = [
        g
        for g in spec.geoms
        if g is not puck and (g.contype & puck.conaffinity or puck.contype & g.conaffinity)
    ]
    for g in partners:
        condim, friction, solref, solimp = _mixed_contact(puck, g)
        pair = spec.add_pair()
        pair.geomname1 = "puck"
        pair.geomname2 = g.name
        pair.condim = condim
        f = np.maximum(friction, mujoco.mjMINMU)
        pair.friction = [f[0], f[0], f[1], f[2], f[2]]
        pair.solref = solref
        pair.solimp = solimp
        pair.margin = max(g.margin, puck.margin)
        pair.gap = max(g.gap, puck.gap)
    for g in [puck, *partners]:
        g.contype = 0
        g.conaffinity = 0


def _mixed_contact(
    a: mujoco.MjsGeom, b: mujoco.MjsGeom
) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
    """condim, geom friction (slide, spin, roll), solref and solimp of a contact between `a`
    and `b` as MuJoCo mixes them for geoms without an explicit pair: the higher priority's
    own; at equal priority the larger condim and friction, solref and solimp averaged with
    solmix weights (solref in direct form, negative: the smaller of each)."""
    if a.priority != b.priority:
        high = a if a.priority > b.priority else b
        return high.condim, np.array(high.friction), np.array(high.solref), np.array(high.solimp)
    total = a.solmix + b.solmix
    mix = 0.5 if total < mujoco.mjMINVAL else a.solmix / total
    ref_a, ref_b = np.array(a.solref), np.array(b.solref)
    if ref_a[0] > 0 and ref_b[0] > 0:
        solref = mix * ref_a + (1.0 - mix) * ref_b
    else:
        solref = np.minimum(ref_a, ref_b)
    solimp = mix * np.array(a.solimp) + (1.0 - mix) * np.array(b.solimp)
    friction = np.maximum(np.array(a.friction), np.array(b.friction))
    return max(a.condim, b.condim), friction, solref, solimp


def build_model(options: SceneOptions | None = None, tracking: str = "challenge") -> mujoco.MjModel:
    return build_spec(options, tracking).compile()


def build_feedforward_model() -> mujoco.MjModel:
    """Both arms without their mallet bodies: the inverse-dynamics model of the challenge's
    feed-forward.

    The challenge's position controller takes M and the bias (gravity + Coriolis) for its
    feed-forward from a separate arm-only model (its iiwa_only.xml) that ends at the universal
    joint: the 0.283 kg mallet below it is missing, so the PD alone carries the mallet's weight
    and the mallet sags a few mm below its commanded height. Same arms and base frames as
    build_spec, so its 14 dofs are both arms' joints in SIDES order; no geoms, no constraints
    (only M and qfrc_bias are read from it).
    """
    spec = mujoco.MjSpec()
    spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
    for side in Side:
        arm = mujoco.MjSpec.from_file(str(ARM_MJCF))
        arm.delete(arm.body(MALLET_BODY))
        for geom in list(arm.geoms):
            arm.delete(geom)
        for actuator in list(arm.actuators):
            arm.delete(actuator)
        frame = BASE_FRAMES[side]
        attach = spec.worldbody.add_frame(pos=frame.translation, quat=frame.quat_wxyz)
        attach.attach_body(arm.body("base"), prefix(side), "")
    return spec.compile()


@dataclass(frozen=True)
class ArmIndices:
    """Addresses of one arm's elements in the compiled model."""

    qpos: np.ndarray  # (7,) arm joints
    dof: np.ndarray  # (7,)
    mallet_qpos: np.ndarray  # (2,)
    mallet_dof: np.ndarray  # (2,)
    actuators: np.ndarray  # (7,)
    mallet_actuators: np.ndarray  # (2,)
    damping_actuators: np.ndarray  # (7,) filtered damping; empty with the ideal tracking
    ee_site: int
    elbow_body: int  # link4
    wrist_body: int  # link7


@dataclass(frozen=True)
class PuckIndices:
    qpos: np.ndarray  # (3,) x, y, yaw
    dof: np.ndarray  # (3,)
    geom: int


def arm_indices(model: mujoco.MjModel, side: Side) -> ArmIndices:
    p = prefix(side)
    arm_joints = [model.joint(p + n) for n in JOINT_NAMES]
    mallet_joints = [model.joint(p + n) for n in MALLET_JOINTS]
    return ArmIndices(
        qpos=np.array([int(j.qposadr[0]) for j in arm_joints]),
        dof=np.array([int(j.dofadr[0]) for j in arm_joints]),
        mallet_qpos=np.array([int(j.qposadr[0]) for j in mallet_joints]),
        mallet_dof=np.array([int(j.dofadr[0]) for j in mallet_joints]),
        actuators=np.array([model.actuator(p + n).id for n in JOINT_NAMES]),
        mallet_actuators=np.array([model.actuator(p + n).id for n in MALLET_JOINTS]),
        damping_actuators=np.array(
            [model.actuator(p + n + "/damping").id for n in JOINT_NAMES if _has(model, p + n)],
            dtype=int,
        ),
        ee_site=model.site(p + "ee").id,
        elbow_body=model.body(p + "link4").id,
        wrist_body=model.body(p + "link7").id,
    )


def _has(model: mujoco.MjModel, joint: str) -> bool:
    """True when `joint` has a filtered-damping actuator."""
    return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, joint + "/damping") >= 0


def puck_indices(model: mujoco.MjModel) -> PuckIndices:
    joints = [model.joint(n) for n in ("puck_x", "puck_y", "puck_yaw")]
    return PuckIndices(
        qpos=np.array([int(j.qposadr[0]) for j in joints]),
        dof=np.array([int(j.dofadr[0]) for j in joints]),
        geom=model.geom("puck").id,
    )

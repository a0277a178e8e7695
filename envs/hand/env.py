"""The underactuated adaptive hand of Sec. 6.2, simulated in MuJoCo (MJX on the device, or native).

State x (4,): the object's position in the hand plane (mm) and the two servo loads (N m), which
[36] found sufficient under the quasi-static assumption; the simulator state keeps the full MuJoCo
state (qpos, qvel, ctrl). An action u = (g1, g2), g in {-1, 0, 1}^2 without (0, 0), moves the servo
targets by ``lam * u`` (plus servo noise), after which the hand settles for ``substeps`` physics
steps. Failure: the object is dropped (falls out of the plane or leaves the region where it can be
held) or a servo overloads. An episode starts from a grasp: both fingers close from the open pose on
an object placed between them (with a random offset) and the grasp settles. The start belief is a
Gaussian fitted to many grasps, as the paper does; the workspace is approximated from data
(``beliefjax.envs.hand.workspace``). There is no analytic success probability: the planner uses a learned
classifier.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from beliefjax.envs.hand import layout as L
from beliefjax.envs.hand import native
from beliefjax.envs.hand.workspace import DistanceField, Workspace, geodesic_field, held_workspace
from flax import struct
from mujoco import mjx

from beliefjax.dataclass_config import build
from beliefjax.env import ActionSpace, Env, Goal, Obstacles, as_array
from beliefjax.types import Belief

# The start belief fitted to 2,000 native grasps of the default configuration
# (python experiments/hand/fit_belief.py; docs/hand.md). tests/test_hand.py refits it from fresh grasps.
B0_MEAN = (0.01917720877, 118.2270782, 1.477842759, 1.477599047)
B0_COV = (
    (1.859874924, -0.01469063421, 0.01146658904, -0.01170206047),
    (-0.01469063421, 1.573197971, -0.0007375894444, -0.0005624593537),
    (0.01146658904, -0.0007375894444, 0.0001725761283, 2.970014491e-05),
    (-0.01170206047, -0.0005624593537, 2.970014491e-05, 0.0001755028934),
)


@dataclasses.dataclass(frozen=True)
class HandConfig:
    model_file: str = "adaptive_hand.xml"  # a file in models/, or a path
    object_radius: float = 18.0  # mm; the authors' Gazebo cylinder (the paper's text says 19.2 mm diameter)
    # the distal joint's moment arm on the tendon, the proximal's being 1 (theirs: force distribution [1, 0.5]);
    # a larger share makes a squeeze draw the object towards the palm. 0.7, not theirs: the share that gives
    # their arch's depth at |x| = 50 mm (docs/hand.md, "The distal share as a config value, and its default 0.7")
    distal_tendon_ratio: float = 0.7
    lam: float = 0.0005  # servo command step of one action (command in [0, 1]; theirs 0.00015)
    servo_noise: float = 0.0001  # std of each servo's executed step (command units)
    substeps: int = 50  # physics steps an action settles for (x timestep 2 ms = 0.1 s)
    grasp_target: float = 0.08  # servo command the grasp closes to (theirs: 0.08)
    grasp_target_std: float = 0.0007  # per-servo spread of the grasp command (calibration)
    close_steps: int = 150  # grasp: servo ramp, physics steps
    settle_steps: int = 100  # grasp: settling with the object supported
    release_steps: int = 150  # grasp: settling after the support lets go
    start_mean: tuple[float, float] = (0.0, 118.0)  # where the object is placed for a grasp, mm (theirs)
    start_jitter: tuple[float, float] = (2.0, 2.0)  # uniform offset half-widths, mm
    load_max: float = 12.0  # a servo overloads above this load, N m (theirs: 120 of their load units)
    command_range: tuple[float, float] = (0.003, 0.7)  # a servo command outside fails the step (theirs)
    prox_both: float = 1.5  # dropped: both proximal joints past this angle, rad (their rule)
    prox_one: float = 2.5  # dropped: one proximal joint past this angle, rad (their rule)
    drop_depth: float = 100.0  # dropped: the object this far below the plane, mm (their rule: 0.1 m)
    plane_low: tuple[float, float] = (-160.0, -20.0)  # left the hand: outside this in-plane box, mm
    plane_high: tuple[float, float] = (160.0, 200.0)
    b0_mean: tuple[float, ...] = B0_MEAN
    b0_cov: tuple[tuple[float, ...], ...] = B0_COV
    goal_center: tuple[float, float] = (40.0, 91.0)  # mm, a goal of the paper's Table 3
    goal_radius: float = 7.0  # mm, their planning goal radius
    # Circular obstacles (x, y, r) in mm on the object centre (Table 3's two sets: OBSTACLES_GOALS_1_3,
    # OBSTACLES_GOALS_4_6); the object's centre inside one is invalid for the planner and a failure in rollouts.
    obstacles: tuple[tuple[float, float, float], ...] = ()
    native_threads: int = 0  # threads of the native backend; 0: one per available core
    # mm per N m: the loads' weight in the planner's dominance distance (Env.dominance_scale), so that
    # beliefs at one position with different loads (a squeeze: 0.014 N m, 0.12 mm a step) are not merged;
    # 50: a squeeze step counts as 0.7 mm. 0: position only.
    dominance_load_scale: float = 50.0
    # a parameter file of ``python -m beliefjax.calibrate`` (a file in models/, or a path; docs/hand.md,
    # "Calibration"): its values replace the MJCF's (and grasp_target) after loading. None: the MJCF as it is.
    calibration: str | None = None

    def __post_init__(self):
        def positive(name, integer=False):
            v = getattr(self, name)
            ok = (isinstance(v, int) and not isinstance(v, bool)) if integer else isinstance(v, (int, float))
            if not ok or v <= 0:
                raise ValueError(f"hand: {name} = {v!r} must be a positive {'integer' if integer else 'number'}")

        for name in ("substeps", "close_steps", "settle_steps", "release_steps"):
            positive(name, integer=True)
        if not isinstance(self.distal_tendon_ratio, (int, float)) or not 0 < self.distal_tendon_ratio <= 2:
            raise ValueError(f"hand: distal_tendon_ratio = {self.distal_tendon_ratio!r} must be a number in (0, 2] "
                             "(the distal joint's moment arm on the tendon; the proximal's is 1; theirs 0.5)")
        for name in ("object_radius", "lam", "grasp_target", "load_max", "prox_both", "prox_one", "drop_depth",
                     "goal_radius"):
            positive(name)
        for name in ("servo_noise", "grasp_target_std", "dominance_load_scale"):
            if not isinstance(getattr(self, name), (int, float)) or getattr(self, name) < 0:
                raise ValueError(f"hand: {name} = {getattr(self, name)!r} must be a number >= 0")
        for name in ("start_mean", "start_jitter", "plane_low", "plane_high", "goal_center", "command_range"):
            if np.shape(getattr(self, name)) != (2,):
                raise ValueError(f"hand: {name} = {getattr(self, name)!r} must be two numbers (x, y) in mm")
        if not 0 <= self.command_range[0] < self.command_range[1] <= 1:
            raise ValueError(f"hand: command_range = {self.command_range} must be 0 <= low < high <= 1")
        if np.any(np.asarray(self.start_jitter) < 0):
            raise ValueError(f"hand: start_jitter = {self.start_jitter} must be >= 0")
        if np.any(np.asarray(self.plane_low) >= np.asarray(self.plane_high)):
            raise ValueError(f"hand: plane_low {self.plane_low} must be below plane_high {self.plane_high}")
        if np.shape(self.b0_mean) != (4,) or np.shape(self.b0_cov) != (4, 4):
            raise ValueError(f"hand: b0_mean must have 4 entries and b0_cov be 4 x 4, got shapes "
                             f"{np.shape(self.b0_mean)} and {np.shape(self.b0_cov)}")
        cov = np.asarray(self.b0_cov, np.float64)
        if not np.allclose(cov, cov.T) or np.any(np.linalg.eigvalsh(cov) <= 0):
            raise ValueError("hand: b0_cov must be symmetric positive definite")
        for i, o in enumerate(self.obstacles):
            if np.shape(o) != (3,) or not o[2] > 0:
                raise ValueError(f"hand: obstacles[{i}] = {o!r} must be (x, y, r) in mm with r > 0")
        if not isinstance(self.native_threads, int) or self.native_threads < 0:
            raise ValueError(f"hand: native_threads = {self.native_threads!r} must be an integer >= 0")

    @property
    def grasp_steps(self) -> tuple[int, int, int]:
        return self.close_steps, self.settle_steps, self.release_steps


@struct.dataclass
class HandParams:
    """The numbers of the hand: the MJX model itself and the task constants (positions in mm,
    loads in N m, servo angles in rad)."""

    model: mjx.Model
    lam: jax.Array
    servo_noise: jax.Array
    grasp_target: jax.Array
    grasp_target_std: jax.Array
    start_mean: jax.Array  # (2,)
    start_jitter: jax.Array  # (2,)
    load_max: jax.Array
    command_range: jax.Array  # (2,)
    prox_both: jax.Array
    prox_one: jax.Array
    drop_depth: jax.Array
    plane_low: jax.Array  # (2,)
    plane_high: jax.Array  # (2,)
    b0_mean: jax.Array  # (4,)
    b0_cov: jax.Array  # (4, 4)
    goal: Goal
    obstacles: Obstacles
    workspace: Workspace | None = None
    heuristic_field: DistanceField | None = None  # the planner's heuristic (Hand.heuristic); None: Euclidean

    def task(self, xp: Any = jnp) -> dict:
        """The constants the shared formulas of ``beliefjax.envs.hand.layout`` read."""
        names = ("lam", "servo_noise", "grasp_target", "grasp_target_std", "start_mean", "start_jitter",
                 "load_max", "command_range", "prox_both", "prox_one", "drop_depth", "plane_low", "plane_high")
        if xp is np:
            return {n: np.asarray(getattr(self, n), np.float64) for n in names}
        return {n: getattr(self, n) for n in names}


@struct.dataclass
class HandState:
    """The simulator state: MuJoCo's qpos (nq,), qvel (nv,) and the controls ctrl (nu,)."""

    qpos: jax.Array
    qvel: jax.Array
    ctrl: jax.Array


# Table 3's obstacles (x, y, r) in mm, from the authors' result sets: one set for goals 1-3, one for goals 4-6.
OBSTACLES_GOALS_1_3 = ((-38.0, 117.1, 4.0), (-33.0, 106.2, 4.0), (-52.5, 105.2, 4.0), (43.0, 111.5, 6.0),
                       (59.0, 80.0, 3.0), (36.5, 94.0, 4.0))
OBSTACLES_GOALS_4_6 = ((-47.0, 111.0, 5.0), (-22.0, 107.0, 4.0), (-60.0, 87.0, 4.0), (50.0, 104.0, 3.0),
                       (61.0, 87.0, 3.0), (32.0, 102.0, 6.0))


def obstacles_of(circles, inflation: float = 1.0) -> Obstacles:
    """``Obstacles`` of circles (x, y, r) in mm, their radii times ``inflation``."""
    c = np.asarray(circles, np.float32).reshape(-1, 3)
    none = Obstacles.none(2)
    return Obstacles(none.box_low, none.box_high, jnp.asarray(c[:, :2]), jnp.asarray(c[:, 2] * float(inflation)))


def _where(cond: jax.Array, a: HandState, b: HandState) -> HandState:
    return jax.tree.map(lambda x, y: jnp.where(cond, x, y), a, b)


_GRID = np.array([(i, j) for i in (-1, 0, 1) for j in (-1, 0, 1) if (i, j) != (0, 0)], np.float32)


def load_model(model_file: str) -> mujoco.MjModel:
    """The host ``MjModel`` of a file in ``models/`` or of a path."""
    from beliefjax import mjcf

    p = Path(model_file)
    path = p if p.is_file() else mjcf.path(model_file)
    try:
        return mujoco.MjModel.from_xml_path(str(path))
    except ValueError as e:
        raise ValueError(f"hand: cannot load MJCF {path}: {e}") from None


def set_object_radius(m: mujoco.MjModel, radius: float, source: str = "model") -> None:
    """Give the object's collision capsule (and its visual cylinder, if any) the radius ``radius`` (m)."""
    gid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, L.OBJECT)
    if gid < 0:
        raise L.ModelError(f"{source}: no geom named {L.OBJECT!r}")
    m.geom_size[gid, 0] = radius
    m.geom_rbound[gid] = radius + m.geom_size[gid, 1]
    m.geom_aabb[gid, 3:] = (radius, radius, radius + m.geom_size[gid, 1])
    vid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "object_visual")
    if vid >= 0:
        m.geom_size[vid, 0] = radius


def set_distal_tendon_ratio(m: mujoco.MjModel, ratio: float, source: str = "model") -> None:
    """Give each servo's tendon the moment arm ``ratio`` on its distal joint (the wrap of the tendon on
    ``l_dist`` / ``r_dist``)."""
    for finger in ("l", "r"):
        tid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TENDON, f"{finger}_tendon")
        jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"{finger}_dist")
        if tid < 0 or jid < 0:
            raise L.ModelError(f"{source}: no tendon {finger}_tendon or joint {finger}_dist")
        wraps = [w for w in range(m.tendon_adr[tid], m.tendon_adr[tid] + m.tendon_num[tid])
                 if m.wrap_type[w] == mujoco.mjtWrap.mjWRAP_JOINT and m.wrap_objid[w] == jid]
        if len(wraps) != 1:
            raise L.ModelError(f"{source}: tendon {finger}_tendon must wrap joint {finger}_dist once")
        m.wrap_prm[wraps[0]] = ratio


# The parameters a calibration sets (``python -m beliefjax.calibrate``), in SI units, both fingers alike:
# name -> (MjModel field, the names of the joints / actuators / pairs it is indexed by, column).
# ``grasp_command`` is the task's grasp_target, not a model field.
CALIBRATION_FIELDS: dict[str, tuple[str, tuple[str, ...], int]] = {
    "prox_stiffness": ("jnt_stiffness", ("l_prox", "r_prox"), -1),  # N m/rad
    "dist_stiffness": ("jnt_stiffness", ("l_dist", "r_dist"), -1),
    "prox_rest": ("qpos_spring", ("l_prox", "r_prox"), -1),  # rad, the springs' rest angles
    "dist_rest": ("qpos_spring", ("l_dist", "r_dist"), -1),
    "finger_damping": ("dof_damping", L.FINGER_JOINTS, -1),  # N m s/rad
    "finger_armature": ("dof_armature", L.FINGER_JOINTS, -1),  # kg m^2
    "spin_damping": ("dof_damping", ("obj_spin",), -1),  # N m s/rad, the object's spin
    "spin_armature": ("dof_armature", ("obj_spin",), -1),  # kg m^2, added to the object's own inertia
    "slide_damping": ("dof_damping", L.OBJECT_JOINTS, -1),  # N s/m
    "friction": ("pair_friction", (), 0),  # sliding friction of every pair (both tangential directions)
    "contact_timeconst": ("pair_solref", (), 0),  # s
    "contact_dampratio": ("pair_solref", (), 1),
    "solimp_dmin": ("pair_solimp", (), 0),
    "servo_gain": ("actuator_gainprm", L.SERVOS, 0),  # N m of tendon tension per unit command
    "tendon_stiffness": ("actuator_biasprm", L.SERVOS, 1),  # N m/rad of tendon length (stored negated)
}
CALIBRATION_NAMES = ("distal_ratio", *CALIBRATION_FIELDS, "object_mass", "grasp_command")
CALIBRATION_FORMAT = "beliefjax-hand-calibration"


def _calibration_index(m: mujoco.MjModel, field: str, names: tuple[str, ...]) -> np.ndarray:
    if not names:
        return np.arange(m.npair)
    if field.startswith("actuator"):
        return np.array([mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in names])
    j = np.array([mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in names])
    return m.jnt_qposadr[j] if field == "qpos_spring" else m.jnt_dofadr[j] if field.startswith("dof") else j


def calibration_value(m: mujoco.MjModel, name: str) -> float:
    """The current value of a calibration parameter ``name`` (``CALIBRATION_NAMES``) in ``m`` (SI units)."""
    if name == "distal_ratio":
        tid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TENDON, "l_tendon")
        jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "l_dist")
        w = [w for w in range(m.tendon_adr[tid], m.tendon_adr[tid] + m.tendon_num[tid]) if m.wrap_objid[w] == jid]
        return float(m.wrap_prm[w[0]])
    if name == "object_mass":
        return float(m.body_mass[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, L.OBJECT)])
    field, names, col = CALIBRATION_FIELDS[name]
    a = getattr(m, field)[_calibration_index(m, field, names)]
    v = float((a if col < 0 else a[:, col])[0])
    return -v if name == "tendon_stiffness" else v


def apply_calibration(m: mujoco.MjModel, values: dict[str, float], source: str = "calibration") -> None:
    """Write calibrated parameters ``values`` (name -> SI value; ``grasp_command`` is skipped: a task
    constant) into ``m`` in place and recompute its derived constants (``mj_setConst``)."""
    for name, v in values.items():
        v = float(v)
        if name not in CALIBRATION_NAMES or not np.isfinite(v):
            raise ValueError(f"{source}: {name} = {v!r}: not a finite value of a calibration parameter "
                             f"{list(CALIBRATION_NAMES)}")
        if name == "distal_ratio":
            set_distal_tendon_ratio(m, v, source=source)
        elif name == "object_mass":
            b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, L.OBJECT)
            m.body_inertia[b] *= v / m.body_mass[b]
            m.body_mass[b] = v
        elif name in CALIBRATION_FIELDS:
            field, names, col = CALIBRATION_FIELDS[name]
            arr, idx = getattr(m, field), _calibration_index(m, field, names)
            v = -v if name == "tendon_stiffness" else v
            if col < 0:
                arr[idx] = v
            else:
                arr[idx, col] = v
                if name == "friction":
                    arr[idx, 1] = v
    mujoco.mj_setConst(m, mujoco.MjData(m))


def load_calibration(path: str) -> dict[str, float]:
    """The parameter values (name -> SI value) of a calibration file (a file in models/, or a path)."""
    import json

    from beliefjax import mjcf

    p = Path(path)
    p = p if p.is_file() else mjcf.path(path)
    try:
        doc = json.loads(Path(p).read_text())
    except (OSError, ValueError) as e:
        raise ValueError(f"hand: cannot read calibration {path}: {e}") from None
    if not isinstance(doc, dict) or doc.get("format") != CALIBRATION_FORMAT or \
            not isinstance(doc.get("parameters"), dict):
        raise ValueError(f"hand: {p} is not a calibration file (format {CALIBRATION_FORMAT!r} with 'parameters')")
    return {k: float(v) for k, v in doc["parameters"].items()}


def step_data(model: mjx.Model) -> mjx.Data:
    """``mjx.make_data(model)`` with the dtypes ``mjx.step`` returns, so that it can be a scan's carry
    (under jax_enable_x64 a step returns some integer fields as int64)."""
    d = mjx.make_data(model)
    return jax.tree.map(lambda a, t: a.astype(t.dtype), d, jax.eval_shape(lambda d: mjx.step(model, d), d))


def obstacle_circles(params: HandParams) -> np.ndarray:
    """``params.obstacles`` as (K, 3) float64 circles (x, y, r) in mm, for the native backend."""
    return np.concatenate([np.asarray(params.obstacles.ball_center, np.float64).reshape(-1, 2),
                           np.asarray(params.obstacles.ball_radius, np.float64).reshape(-1, 1)], axis=1)


@dataclasses.dataclass(frozen=True)
class Hand(Env):
    config: HandConfig = HandConfig()
    name: str = "hand"
    mj_model: mujoco.MjModel = dataclasses.field(init=False, repr=False, compare=False)
    layout: L.Layout = dataclasses.field(init=False, repr=False, compare=False)
    calibration: dict = dataclasses.field(init=False, repr=False, compare=False)  # HandConfig.calibration's values

    def __post_init__(self):
        m = load_model(self.config.model_file)
        set_object_radius(m, self.config.object_radius / 1000.0, source=self.config.model_file)
        set_distal_tendon_ratio(m, self.config.distal_tendon_ratio, source=self.config.model_file)
        values = load_calibration(self.config.calibration) if self.config.calibration else {}
        if values:
            apply_calibration(m, values, source=self.config.calibration)
        object.__setattr__(self, "calibration", values)
        object.__setattr__(self, "mj_model", m)
        object.__setattr__(self, "layout", L.Layout.of(m, source=self.config.model_file))

    @property
    def state_dim(self) -> int:
        return 4

    @property
    def goal_dim(self) -> int:
        return 2

    @property
    def dominance_scale(self) -> tuple[float, ...]:
        s = float(self.config.dominance_load_scale)
        return (1.0, 1.0, s, s)

    # -- parameters ----------------------------------------------------------------------------
    def default_params(self) -> HandParams:
        c = self.config
        return HandParams(
            model=mjx.put_model(self.mj_model, impl="jax"),  # the JAX backend, whatever the device
            lam=as_array(c.lam), servo_noise=as_array(c.servo_noise),
            grasp_target=as_array(self.calibration.get("grasp_command", c.grasp_target)),
            grasp_target_std=as_array(c.grasp_target_std),
            start_mean=as_array(c.start_mean), start_jitter=as_array(c.start_jitter),
            load_max=as_array(c.load_max), command_range=as_array(c.command_range),
            prox_both=as_array(c.prox_both), prox_one=as_array(c.prox_one), drop_depth=as_array(c.drop_depth),
            plane_low=as_array(c.plane_low), plane_high=as_array(c.plane_high),
            b0_mean=as_array(c.b0_mean), b0_cov=as_array(c.b0_cov),
            goal=Goal(as_array(c.goal_center), as_array(c.goal_radius)),
            obstacles=obstacles_of(c.obstacles),
        )

    def action_space(self, params: HandParams) -> ActionSpace:
        return ActionSpace(-jnp.ones(2, jnp.float32), jnp.ones(2, jnp.float32), jnp.asarray(_GRID))

    def goal(self, params: HandParams) -> Goal:
        return params.goal

    def obstacles(self, params: HandParams) -> Obstacles:
        return params.obstacles

    def heuristic(self, params: HandParams, x: jax.Array, goal: Goal) -> jax.Array:
        """The planner's cost-to-go estimate: the geodesic distance of ``params.heuristic_field`` (around
        the obstacles, inside the workspace; ``with_geodesic_heuristic``) when set, else the Euclidean
        distance to the goal centre (the paper's)."""
        if params.heuristic_field is None:
            return self.goal_distance(params, x, goal.center)
        return params.heuristic_field.at(x[..., :2])

    def with_geodesic_heuristic(self, params: HandParams, center: Any, radius: float, circles: Any = None,
                                workspace: Workspace | None = None) -> HandParams:
        """``params`` whose planner heuristic is the shortest-path distance to the goal ball (``center``,
        ``radius`` mm) through ``workspace`` (default ``params.workspace``; one is required) around the
        (K, 3) ``circles`` (x, y, r mm; default: ``params.obstacles``' balls)."""
        workspace = params.workspace if workspace is None else workspace
        if workspace is None:
            raise ValueError("hand: the geodesic heuristic needs params.workspace (Hand.fit_workspace)")
        if circles is None:
            circles = np.concatenate([np.asarray(params.obstacles.ball_center, np.float64),
                                      np.asarray(params.obstacles.ball_radius, np.float64)[:, None]], axis=1)
        field = geodesic_field(workspace, np.asarray(center, np.float64), float(radius), circles)
        return params.replace(heuristic_field=field)

    def in_workspace(self, params: HandParams, p: jax.Array) -> jax.Array:
        """Inside the data workspace (``params.workspace``, where the object has been held) when one is
        set, else inside the in-plane box."""
        p = p[..., :2]
        if params.workspace is not None:
            return params.workspace.contains(p)
        return jnp.all((p >= params.plane_low) & (p <= params.plane_high))

    def is_valid(self, params: HandParams, x: jax.Array) -> jax.Array:
        """Inside the in-plane box, inside the data workspace when one is set, outside obstacles."""
        p = x[..., :2]
        ok = jnp.all((p >= params.plane_low) & (p <= params.plane_high)) & ~params.obstacles.contains(p)
        if params.workspace is not None:
            ok = ok & params.workspace.contains(p)
        return ok

    # -- dynamics (MJX) ------------------------------------------------------------------------
    def simulate(self, params: HandParams, s: HandState, ctrl: jax.Array, num_steps: int | None = None) -> HandState:
        """Physics steps from s: ``ctrl`` (K, nu) one control per step, or (nu,) held for ``num_steps``."""
        model = params.model
        d = step_data(model).replace(qpos=s.qpos, qvel=s.qvel)
        if ctrl.ndim == 1:
            def body(d, _):
                return mjx.step(model, d), None

            d, _ = jax.lax.scan(body, d.replace(ctrl=ctrl), None, length=num_steps)
            return HandState(d.qpos, d.qvel, ctrl)

        def body_seq(d, c):
            return mjx.step(model, d.replace(ctrl=c)), None

        d, _ = jax.lax.scan(body_seq, d, ctrl)
        return HandState(d.qpos, d.qvel, ctrl[-1])

    def placed(self, params: HandParams, start_mm: jax.Array) -> HandState:
        """The open hand at rest with the object placed at ``start_mm`` (2,)."""
        lay = self.layout
        qpos0 = params.model.qpos0
        qpos = qpos0.at[lay.obj_qadr[:2]].set(start_mm / 1000.0 - jnp.asarray(lay.obj_offset[:2], qpos0.dtype))
        return HandState(qpos, jnp.zeros(lay.nv, qpos0.dtype), jnp.zeros(lay.nu, qpos0.dtype))

    def grasp(self, params: HandParams, start_mm: jax.Array, targets: jax.Array) -> HandState:
        """The grasp procedure for an object placed at ``start_mm`` (2,), closing the servos to
        ``targets`` (2,) (see ``layout.grasp_schedule``)."""
        sched = L.grasp_schedule(jnp, self.layout, targets, *self.config.grasp_steps)
        placed = self.placed(params, start_mm)
        s = self.simulate(params, placed, sched.astype(params.model.qpos0.dtype))
        # a grasp that went numerically wrong leaves the object unheld (as native MuJoCo's reset does)
        return _where(L.finite(jnp, s.qpos, s.qvel), s, placed.replace(ctrl=s.ctrl))

    def init_state(self, params: HandParams, *, key: jax.Array) -> HandState:
        """A grasp of the object placed uniformly within ``start_jitter`` of ``start_mean``, with
        servo targets ``grasp_target`` plus Gaussian ``grasp_target_std`` each."""
        k_start, k_target = jax.random.split(key)
        start = params.start_mean + params.start_jitter * jax.random.uniform(k_start, (2,), minval=-1.0, maxval=1.0)
        targets = params.grasp_target + params.grasp_target_std * jax.random.normal(k_target, (2,))
        return self.grasp(params, start, targets)

    def step(self, params: HandParams, s: HandState, u: jax.Array, *, key: jax.Array) -> tuple[HandState, jax.Array]:
        noise = params.servo_noise * jax.random.normal(key, (2,))
        ctrl = L.servo_targets(jnp, self.layout, params.task(), s.ctrl, u, noise)
        s_next = self.simulate(params, s.replace(ctrl=ctrl), ctrl, self.config.substeps)
        # a step that went numerically wrong is a failure, and the state keeps its last finite value
        ok = L.finite(jnp, s_next.qpos, s_next.qvel)
        s_next = _where(ok, s_next, s.replace(ctrl=ctrl))
        return s_next, self.failed(params, s_next) | ~ok

    def failed(self, params: HandParams, s: HandState) -> jax.Array:
        return L.failed(jnp, self.layout, L.actuator_arrays(params.model), params.task(), s.qpos, s.qvel, s.ctrl)

    def observe(self, params: HandParams, s: HandState) -> jax.Array:
        return L.observe(jnp, self.layout, L.actuator_arrays(params.model), s.qpos, s.qvel, s.ctrl)

    def object_position(self, params: HandParams, s: HandState) -> jax.Array:
        """(3,) object position (mm), including its height relative to the plane."""
        return L.object_position_mm(jnp, self.layout, s.qpos)

    # -- beliefs -------------------------------------------------------------------------------
    def initial_belief(self, params: HandParams, num_particles: int, *, key: jax.Array) -> Belief:
        """b_0: ``num_particles`` draws of the Gaussian fitted to grasps (``b0_mean``, ``b0_cov``)."""
        # a square root of b0_cov by eigendecomposition: robust where grasps leave it nearly flat
        w, v = jnp.linalg.eigh(params.b0_cov)
        root = v * jnp.sqrt(jnp.clip(w, 0.0))
        z = jax.random.normal(key, (num_particles, 4))
        return Belief(params.b0_mean + z @ root.T)

    # -- collection ----------------------------------------------------------------------------
    def collect_backends(self) -> tuple[str, ...]:
        """'mjx': the generic vmapped path of ``beliefjax.collect`` on MJX; 'native': MuJoCo on CPU threads."""
        return ("mjx", "native")

    def collect_precision(self, backend: str) -> str:
        """float64 for MJX: in float32 it loses the object in a few grasps and departs from native MuJoCo
        by up to 7e-3 in qpos on a fast close/open (docs/hand.md, target 5); in float64 it agrees to 6e-5."""
        return "float64"

    def native_sim(self) -> native.NativeSim:
        return native.NativeSim(self.mj_model, self.config.native_threads)

    def collect_shard(self, params: HandParams, cfg: Any, shard_index: int) -> dict[str, np.ndarray]:
        """One shard on the native backend: (E, T, ...) arrays x, u, x_next, failed, alive.

        Simulates ``self.mj_model`` (``params.model`` is its MJX copy; the task constants come from params).
        """
        with self.native_sim() as sim:
            return native.collect_shard(sim, self.layout, params.task(np), self.config.grasp_steps,
                                        self.config.substeps, _GRID.astype(np.float64), cfg.seed, shard_index,
                                        cfg.episodes_per_shard, cfg.episode_length, cfg.max_hold)

    def grasps_native(self, params: HandParams, num: int, seed: int, sim: native.NativeSim | None = None):
        """``num`` grasps on the native backend: (qpos, qvel, ctrl) arrays and their observations (num, 4)."""
        rng = np.random.default_rng(np.random.SeedSequence([seed, 0x6a5]))
        p = params.task(np)
        own = sim is None
        sim = self.native_sim() if own else sim
        try:
            qpos, qvel, ctrl = native.grasp(sim, self.layout, self.config.grasp_steps,
                                            *native.sample_grasps(rng, p, num))
        finally:
            if own:
                sim.close()
        x = L.observe(np, self.layout, L.actuator_arrays(self.mj_model), qpos, qvel, ctrl)
        return (qpos, qvel, ctrl), x

    def native_system(self, params: HandParams, sim: native.NativeSim | None = None) -> native.NativeSystem:
        """The true system for closed-loop control (``beliefjax.closed_loop.run``'s ``system``): one
        native execution, failing on a drop or on entering an obstacle of ``params.obstacles`` (their
        radii as given: pass the true ones)."""
        return native.NativeSystem(sim or self.native_sim(), self.layout, params.task(np), self.config.grasp_steps,
                                   self.config.substeps, obstacle_circles(params))

    def execute(self, params: HandParams, actions: np.ndarray, num: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
        """The true hand: ``rollouts_native`` (native MuJoCo from fresh grasps), as ``(x, alive)``."""
        r = self.rollouts_native(params, actions, num, seed)
        return r["x"], r["alive"]

    def fit_workspace(self, params: HandParams, x: np.ndarray, *, cell: float = 1.0, min_count: int = 2,
                      grow: int = 4) -> HandParams:
        """``params`` with the workspace of the held object positions ``x[:, :2]`` (mm): ``held_workspace``."""
        return params.replace(workspace=held_workspace(np.asarray(x)[:, :2], cell, min_count, grow))

    def rollouts_native(self, params: HandParams, actions: np.ndarray, num: int, seed: int,
                        sim: native.NativeSim | None = None) -> dict[str, np.ndarray]:
        """``num`` executions of a plan ``actions`` (T, 2) in native MuJoCo (the true system), each from
        a fresh grasp drawn as the start distribution (b_0 is fitted to such grasps); a rollout fails on
        a drop or on the object's centre entering an obstacle of ``params.obstacles`` (their true radii).
        Deterministic given ``seed``. Returns ``native.rollout_actions``'s arrays."""
        rng = np.random.default_rng(np.random.SeedSequence([seed, 0x7a3]))
        circles = obstacle_circles(params)
        own = sim is None
        sim = self.native_sim() if own else sim
        try:
            return native.rollout_actions(sim, self.layout, params.task(np), self.config.grasp_steps,
                                          self.config.substeps, np.asarray(actions, np.float64).reshape(-1, 2),
                                          rng, int(num), circles)
        finally:
            if own:
                sim.close()


def fit_initial_belief(env: Hand, params: HandParams, num_grasps: int = 2000, seed: int = 0):
    """Fit b_0 as the paper does: a Gaussian over the states of ``num_grasps`` grasps (native backend).

    Returns (mean (4,), cov (4, 4), held fraction); grasps that dropped the object are left out.
    """
    (qpos, qvel, ctrl), x = env.grasps_native(params, num_grasps, seed)
    fail = L.failed(np, env.layout, L.actuator_arrays(env.mj_model), params.task(np), qpos, qvel, ctrl)
    held = x[~fail]
    if len(held) < 2:
        raise RuntimeError(f"hand: only {len(held)} of {num_grasps} grasps held the object; check the config")
    return held.mean(0), np.cov(held, rowvar=False), float(len(held) / num_grasps)


def _config_from(overrides: dict[str, Any]) -> HandConfig:
    return build(HandConfig, overrides, what="hand", ignore=("name",))


def make_hand(**overrides: Any) -> Hand:
    """The hand with the default configuration; any ``HandConfig`` field can be overridden."""
    return Hand(_config_from(overrides))

"""A real Yale T42 hand, known only from its recordings (Sec. 6.2.2; avishais/t42_autonomous_system).

State x (4,): the object's position (x, y) in mm in the overhead camera's frame and the two actuator
loads in their Dynamixel servos' raw units (load 1 positive, load 2 negative at a grasp), the columns
0, 1, 11 and 12 of the authors' recorder. Actions: their nine, increments of the two actuator angles
in units of their ``finger_move_offset`` (``beliefjax/conf/importing/t42.yaml``): (1, 1) and (-1, -1)
close and open both fingers, (1, -1) and (-1, 1) roll the object sideways, (+-1.5, 0) and (0, +-1.5)
move one finger, (0, 0) holds.

There is no simulator: the env has no true dynamics. ``step`` (and so ``beliefjax.rollout``) raises,
saying that a real hand is needed; ``simulated`` is False, which tells ``beliefjax.train`` and the
rollouts. What the env does hold is what planning on learned models needs:

- the start belief b_0, a Gaussian ``b0_mean`` / ``b0_cov`` fitted to recorded first states (the
  default: the 90 v0 test paths of the blue hand's 15 objects, pooled); ``start_belief`` names a
  dataset or a set of executions whose manifest's ``start_belief`` (the importer fits it to that
  import's first states: one object's file gives that object's) replaces them;
- a workspace: the bounding box ``workspace_low`` / ``workspace_high`` of the recorded positions by
  default, or the occupancy grid of a dataset's held positions (``fit_workspace``, the rule of
  ``beliefjax.envs.hand.workspace.held_workspace``, as the plan CLI's ``workspace.data`` fits it);
- validity: inside the workspace, outside obstacles, and both loads within ``load_max`` (their
  ``hand.py`` refuses a move beyond 280 units). Drops come from the learned failure classifier
  (``python -m beliefjax.train model=classifier``): there is no analytic success probability;
- a goal ball (``goal_center``, ``goal_radius``) on x, y.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from beliefjax.dataclass_config import build
from beliefjax.env import ActionSpace, Env, Goal, Obstacles, as_array
from beliefjax.types import Belief

# Their nine actions, as the importing=t42 preset lists them (the order of their recorder's set).
ACTIONS = ((0.0, 0.0), (1.0, 1.0), (-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.5, 0.0), (-1.5, 0.0), (0.0, 1.5),
           (0.0, -1.5))

# b_0 fitted to the first states of the 90 v0 test paths of the blue hand (15 objects: cre55, cyl20, cyl30,
# cyl35, cyl45, egg50, elp40, poly10, poly6, rec10, rec60, sem60, sqr30, str40, tri50), pooled: numpy's
# mean and (N - 1) covariance of those states (python -m beliefjax.importer env=t42 importing=t42 ... prints it).
B0_MEAN = (24.67972166, 106.14048776, 84.65555556, -112.67777778)
B0_COV = (
    (35.901227, -5.455537, 21.165689, 11.803019),
    (-5.455537, 27.142351, -15.500087, -13.990193),
    (21.165689, -15.500087, 227.801373, -38.011361),
    (11.803019, -13.990193, -38.011361, 92.647815),
)

NO_HAND = ("env 't42' is a real T42 hand known only from its recordings: it has no simulator, so there are no "
           "true dynamics to step, roll out or collect from; a real hand is needed (plan on learned models, "
           "python -m beliefjax.train model=gp|bnn|classifier data=<an import of its recordings>)")


@dataclasses.dataclass(frozen=True)
class T42Config:
    b0_mean: tuple[float, ...] = B0_MEAN
    b0_cov: tuple[tuple[float, ...], ...] = B0_COV
    # a dataset or executions directory (beliefjax.importer): its manifest's start_belief replaces b0_mean / b0_cov
    start_belief: str | None = None
    # the bounding box of the recorded object positions (mm; v0 paths: x -41...100, y 68...120), a few mm wider
    workspace_low: tuple[float, float] = (-45.0, 65.0)
    workspace_high: tuple[float, float] = (105.0, 125.0)
    load_max: float = 280.0  # raw servo units: their hand.py refuses a move with |load| above it
    goal_center: tuple[float, float] = (40.0, 100.0)  # mm, camera frame: well inside the recorded region
    goal_radius: float = 5.0  # mm
    obstacles: tuple[tuple[float, float, float], ...] = ()  # circles (x, y, r) in mm on the object's centre
    # mm per raw load unit in the planner's dominance distance: a 10-unit load change counts as 1 mm
    # (a step's median load change is 0-1 units, its 90th percentile 7-12; a step's median motion 0.23 mm)
    dominance_load_scale: float = 0.1

    def __post_init__(self):
        if np.shape(self.b0_mean) != (4,) or np.shape(self.b0_cov) != (4, 4):
            raise ValueError(f"t42: b0_mean must have 4 entries and b0_cov be 4 x 4, got shapes "
                             f"{np.shape(self.b0_mean)} and {np.shape(self.b0_cov)}")
        cov = np.asarray(self.b0_cov, np.float64)
        if not np.all(np.isfinite(cov)) or not np.allclose(cov, cov.T) or np.any(np.linalg.eigvalsh(cov) <= 0):
            raise ValueError("t42: b0_cov must be symmetric positive definite")
        for name in ("workspace_low", "workspace_high", "goal_center"):
            v = np.asarray(getattr(self, name), np.float64)
            if v.shape != (2,) or not np.all(np.isfinite(v)):
                raise ValueError(f"t42: {name} = {getattr(self, name)!r} must be two finite numbers (x, y) in mm")
        lo, hi = np.asarray(self.workspace_low), np.asarray(self.workspace_high)
        if np.any(lo >= hi):
            raise ValueError(f"t42: workspace_low {self.workspace_low} must be below workspace_high "
                             f"{self.workspace_high}")
        g = np.asarray(self.goal_center)
        if np.any(g < lo) or np.any(g > hi):
            raise ValueError(f"t42: goal_center {self.goal_center} lies outside the workspace box "
                             f"{self.workspace_low} - {self.workspace_high}")
        for name in ("goal_radius", "load_max"):
            if not isinstance(getattr(self, name), (int, float)) or not getattr(self, name) > 0:
                raise ValueError(f"t42: {name} = {getattr(self, name)!r} must be a positive number")
        if not isinstance(self.dominance_load_scale, (int, float)) or self.dominance_load_scale < 0:
            raise ValueError(f"t42: dominance_load_scale = {self.dominance_load_scale!r} must be a number >= 0")
        for i, o in enumerate(self.obstacles):
            if np.shape(o) != (3,) or not o[2] > 0:
                raise ValueError(f"t42: obstacles[{i}] = {o!r} must be (x, y, r) in mm with r > 0")


@struct.dataclass
class T42Params:
    """b0_mean (4,), b0_cov (4, 4); workspace_low, workspace_high (2,) mm; load_max (); goal; obstacles;
    workspace: an occupancy grid of held positions (``fit_workspace``), None: the box."""

    b0_mean: jax.Array
    b0_cov: jax.Array
    workspace_low: jax.Array
    workspace_high: jax.Array
    load_max: jax.Array
    goal: Goal
    obstacles: Obstacles
    workspace: Any = None  # beliefjax.envs.hand.workspace.Workspace | None


def read_start_belief(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """(mean (4,), cov (4, 4)) of the ``start_belief`` in the manifest of a dataset or executions dir."""
    f = Path(path) / "manifest.json"
    if not f.is_file():
        raise ValueError(f"t42: start_belief = {str(path)!r} has no manifest.json (an import of python -m "
                         "beliefjax.importer importing=t42 ...)")
    b0 = json.loads(f.read_text()).get("start_belief")
    if not b0:
        raise ValueError(f"t42: {f} records no start_belief (an import of at least 5 paths fits one)")
    mean, cov = np.asarray(b0["mean"], np.float64), np.asarray(b0["cov"], np.float64)
    if mean.shape != (4,) or cov.shape != (4, 4):
        raise ValueError(f"t42: {f}'s start_belief has shapes {mean.shape} and {cov.shape}, not (4,) and (4, 4)")
    return mean, cov


@dataclasses.dataclass(frozen=True)
class T42(Env):
    config: T42Config = T42Config()
    name: str = "t42"

    @property
    def state_dim(self) -> int:
        return 4

    @property
    def goal_dim(self) -> int:
        return 2

    @property
    def simulated(self) -> bool:
        return False

    @property
    def dominance_scale(self) -> tuple[float, ...]:
        s = float(self.config.dominance_load_scale)
        return (1.0, 1.0, s, s)

    def default_params(self) -> T42Params:
        c = self.config
        mean, cov = np.asarray(c.b0_mean), np.asarray(c.b0_cov)
        if c.start_belief is not None:
            mean, cov = read_start_belief(c.start_belief)
        circles = np.asarray(c.obstacles, np.float32).reshape(-1, 3)
        none = Obstacles.none(2)
        obstacles = Obstacles(none.box_low, none.box_high, jnp.asarray(circles[:, :2]), jnp.asarray(circles[:, 2]))
        return T42Params(b0_mean=as_array(mean), b0_cov=as_array(cov), workspace_low=as_array(c.workspace_low),
                         workspace_high=as_array(c.workspace_high), load_max=as_array(c.load_max),
                         goal=Goal(as_array(c.goal_center), as_array(c.goal_radius)), obstacles=obstacles)

    def action_space(self, params: T42Params) -> ActionSpace:
        a = jnp.asarray(np.asarray(ACTIONS, np.float32))
        return ActionSpace(a.min(0), a.max(0), a)

    def goal(self, params: T42Params) -> Goal:
        return params.goal

    def obstacles(self, params: T42Params) -> Obstacles:
        return params.obstacles

    def in_workspace(self, params: T42Params, p: jax.Array) -> jax.Array:
        """Inside the fitted occupancy grid when one is set, else inside the bounding box."""
        p = p[..., :2]
        if params.workspace is not None:
            return params.workspace.contains(p)
        return jnp.all((p >= params.workspace_low) & (p <= params.workspace_high))

    def is_valid(self, params: T42Params, x: jax.Array) -> jax.Array:
        """In the workspace, outside obstacles, both loads within ``load_max`` (raw units)."""
        loads_ok = jnp.all(jnp.abs(x[..., 2:4]) <= params.load_max)
        return self.in_workspace(params, x) & ~params.obstacles.contains(x[..., :2]) & loads_ok

    # -- the start belief (what was recorded) --------------------------------------------------
    def init_state(self, params: T42Params, *, key: jax.Array) -> jax.Array:
        """One draw of b_0 (the Gaussian fitted to recorded first states), not a simulated grasp."""
        return self.initial_belief(params, 1, key=key).particles[0]

    def initial_belief(self, params: T42Params, num_particles: int, *, key: jax.Array) -> Belief:
        """b_0: ``num_particles`` draws of N(b0_mean, b0_cov)."""
        w, v = jnp.linalg.eigh(params.b0_cov)
        root = v * jnp.sqrt(jnp.clip(w, 0.0))
        z = jax.random.normal(key, (num_particles, 4))
        return Belief(params.b0_mean + z @ root.T)

    # -- no true system ------------------------------------------------------------------------
    def step(self, params: T42Params, s: jax.Array, u: jax.Array, *, key: jax.Array):
        raise NotImplementedError(NO_HAND)

    def sample_state(self, params: T42Params, *, key: jax.Array) -> jax.Array:
        raise NotImplementedError(NO_HAND)

    def execute(self, params: T42Params, actions: np.ndarray, num: int, seed: int):
        raise NotImplementedError(NO_HAND)

    def collect_shard(self, params: T42Params, cfg: Any, shard_index: int):
        raise NotImplementedError(NO_HAND)

    def fit_workspace(self, params: T42Params, x: np.ndarray, *, cell: float = 1.0, min_count: int = 2,
                      grow: int = 4) -> T42Params:
        """``params`` with the occupancy workspace of held object positions ``x[:, :2]`` (mm), by the
        hand's rule (``held_workspace``: cells of ``cell`` mm with ``min_count`` positions, grown by
        ``grow`` cells)."""
        from beliefjax.envs.hand.workspace import held_workspace  # MuJoCo is imported only here

        return params.replace(workspace=held_workspace(np.asarray(x)[:, :2], cell, min_count, grow))


def make_t42(**overrides: Any) -> T42:
    """The real T42 with the default configuration; any ``T42Config`` field can be overridden."""
    return T42(build(T42Config, overrides, what="t42", ignore=("name",)), name="t42")

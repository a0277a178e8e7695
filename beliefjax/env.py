"""The environment interface every system implements, and the registry.

An environment object holds static configuration only (sizes, names, host-side models such as an
``MjModel``); everything numeric that may be swept, vmapped or saved lives in its ``params`` pytree.
The simulator state ``s`` may be richer than the observable planning state ``x = observe(params, s)``
(the hand keeps the full MuJoCo state; point2d's simulator state is its observation).
"""

from __future__ import annotations

import abc
import dataclasses
import typing
from collections.abc import Sequence
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from beliefjax.types import Belief

Params = Any
SimState = Any


@struct.dataclass
class ActionSpace:
    """Discrete action list or continuous box.

    actions: (A, m) the discrete actions, or None for a continuous space;
    low, high: (m,) bounds of the action box (for a discrete space, the hull of its actions).
    """

    low: jax.Array
    high: jax.Array
    actions: jax.Array | None = None

    @property
    def discrete(self) -> bool:
        return self.actions is not None

    @property
    def dim(self) -> int:
        return int(self.low.shape[-1])

    @property
    def num_actions(self) -> int:
        if self.actions is None:
            raise ValueError("a continuous action space has no finite action count")
        return int(self.actions.shape[0])

    def sample(self, *, key: jax.Array) -> jax.Array:
        """(m,) one action: uniform over the list, or uniform in the box."""
        if self.actions is not None:
            return self.actions[jax.random.randint(key, (), 0, self.actions.shape[0])]
        return jax.random.uniform(key, self.low.shape, minval=self.low, maxval=self.high)


@struct.dataclass
class Goal:
    """A goal region: the ball of ``radius`` around ``center`` (n,) in the goal coordinates."""

    center: jax.Array
    radius: jax.Array


@struct.dataclass
class Obstacles:
    """Axis-aligned boxes and balls in the goal coordinates; empty arrays when there are none.

    box_low, box_high: (B, g); ball_center: (C, g); ball_radius: (C,).
    """

    box_low: jax.Array
    box_high: jax.Array
    ball_center: jax.Array
    ball_radius: jax.Array

    @staticmethod
    def none(dim: int) -> Obstacles:
        z = jnp.zeros((0, dim), jnp.float32)
        return Obstacles(z, z, z, jnp.zeros((0,), jnp.float32))

    def contains(self, p: jax.Array) -> jax.Array:
        """Whether point p (g,) lies inside any obstacle."""
        in_box = jnp.any(jnp.all((p >= self.box_low) & (p <= self.box_high), axis=-1))
        in_ball = jnp.any(jnp.sum((p - self.ball_center) ** 2, axis=-1) <= self.ball_radius**2)
        return in_box | in_ball


class Env(abc.ABC):
    """A system: ground-truth stochastic dynamics, validity, actions, start belief, goal, obstacles.

    Subclasses are frozen dataclasses of static configuration (``config``, a frozen dataclass of
    the system's settings, and ``name``). All methods are pure functions of their arguments and
    trace under ``jit``/``vmap``; they are written for one state.

    Required: ``state_dim``, ``default_params``, ``action_space``, ``goal``, ``init_state``, ``step``.
    Everything else has a default that fits a system whose goal is a Euclidean ball on the first
    ``goal_dim`` state coordinates. Optional capabilities, each declared here with the behaviour of a
    system that lacks it: ``success_probability`` (an analytic per-step success probability, for
    planning with the true model; ``has_success_probability`` tells), ``in_workspace`` (a reachable
    region of the goal coordinates; default: everywhere), ``collect_shard`` (a data-collection
    backend other than the generic ``"jax"`` one; named by ``collect_backends``), ``execute`` (the
    true system's executions of a plan by another path than the vmapped ``step``, e.g. native MuJoCo;
    default: none, rollouts step the env) and ``fit_workspace`` (a reachable region learned from a
    dataset's states; default: refused).
    """

    name: str
    config: Any

    # -- sizes -------------------------------------------------------------------------------
    @property
    @abc.abstractmethod
    def state_dim(self) -> int:
        """n, the observable (planning) state dimension."""

    @property
    def goal_dim(self) -> int:
        """Dimensions of the state that the goal and obstacles are expressed in (a prefix of x)."""
        return self.state_dim

    @property
    def dominance_scale(self) -> tuple[float, ...]:
        """Weight of each state coordinate (n,) in the distance of the planner's dominance pruning
        (``PlannerConfig.dominance_radius`` is a radius in it): a node prunes another only where they
        are this close. Default: 1 on the goal coordinates, 0 on the rest (beliefs that differ only in
        the others count as the same state); a system whose other coordinates shape its future (the
        hand's loads) weights them in."""
        return (1.0,) * self.goal_dim + (0.0,) * (self.state_dim - self.goal_dim)

    # -- parameters --------------------------------------------------------------------------
    @abc.abstractmethod
    def default_params(self) -> Params:
        """The physical parameters pytree of this configuration."""

    @abc.abstractmethod
    def action_space(self, params: Params) -> ActionSpace: ...

    @abc.abstractmethod
    def goal(self, params: Params) -> Goal: ...

    def obstacles(self, params: Params) -> Obstacles:
        return Obstacles.none(self.goal_dim)

    def sample_action(self, params: Params, *, key: jax.Array) -> jax.Array:
        """(m,) one candidate action for the planner (a continuous action space). Default: uniform
        over ``action_space`` (``ActionSpace.sample``); an env may bias its candidates here."""
        return self.action_space(params).sample(key=key)

    # -- goal: distance, test, heuristic -----------------------------------------------------
    def goal_distance(self, params: Params, x: jax.Array, center: jax.Array | None = None) -> jax.Array:
        """Distance of state x (n,) to a goal centre (goal_dim,) (default: the env's goal centre) in
        the metric of the goal region: the goal is ``goal_distance <= radius``. Default: Euclidean on
        the first ``goal_dim`` coordinates. The planner's goal fraction, its moved goal ball (Fig. 2
        right) and the rollouts' reached test all use it; a system with angles wraps them here."""
        c = self.goal(params).center if center is None else center
        return jnp.linalg.norm(x[..., : self.goal_dim] - c, axis=-1)

    def in_goal(self, params: Params, x: jax.Array, goal: Goal | None = None) -> jax.Array:
        """Whether state x lies in the goal region (default: the env's goal)."""
        goal = self.goal(params) if goal is None else goal
        return self.goal_distance(params, x, goal.center) <= goal.radius

    def heuristic(self, params: Params, x: jax.Array, goal: Goal) -> jax.Array:
        """h(x), the planner's estimate of the cost to reach ``goal`` from state x, for node
        selection and action ordering (Sec. 5.2). Default: ``goal_distance`` (the paper's
        Euclidean distance in state space). Only ordering depends on it: pruning by the best
        solution's cost uses ``goal_distance``, which never overestimates the path length."""
        return self.goal_distance(params, x, goal.center)

    def in_workspace(self, params: Params, p: jax.Array) -> jax.Array:
        """Whether goal-coordinate point p (goal_dim,) lies in the region the system can reach.
        Default: everywhere. Goals outside it are refused before planning."""
        return jnp.ones((), bool)

    # -- dynamics ----------------------------------------------------------------------------
    @abc.abstractmethod
    def init_state(self, params: Params, *, key: jax.Array) -> SimState:
        """One simulator state drawn from the start distribution."""

    def sample_state(self, params: Params, *, key: jax.Array) -> SimState:
        """One simulator state spread over the region where data is collected (default: start)."""
        return self.init_state(params, key=key)

    @abc.abstractmethod
    def step(self, params: Params, s: SimState, u: jax.Array, *, key: jax.Array) -> tuple[SimState, jax.Array]:
        """Ground truth: ``(s_next, failed)`` after applying action u (m,) in s."""

    def observe(self, params: Params, s: SimState) -> jax.Array:
        """The observable state x (n,) of simulator state s."""
        return s

    def is_valid(self, params: Params, x: jax.Array) -> jax.Array:
        """Deterministic validity of an observable state: inside the workspace, outside obstacles."""
        return ~self.obstacles(params).contains(x[..., : self.goal_dim])

    def success_probability(self, params: Params, x: jax.Array, u: jax.Array) -> jax.Array:
        """P(the step from observable state x under u does not fail): the analytic p_s, where the
        system has one (``has_success_probability``). Systems without it need a learned classifier."""
        raise NotImplementedError(f"env {self.name!r} has no analytic success probability; fit a failure "
                                  "classifier (python -m beliefjax.train model=classifier ...)")

    @property
    def has_success_probability(self) -> bool:
        return type(self).success_probability is not Env.success_probability

    @property
    def simulated(self) -> bool:
        """Whether ``step`` is a true system (a simulator) that rollouts, collection and model reports
        may run. False for a system known only from recordings (a real hand, ``envs/t42``): its ``step``
        raises, and planning uses learned models only."""
        return True

    # -- beliefs -----------------------------------------------------------------------------
    def initial_belief(self, params: Params, num_particles: int, *, key: jax.Array) -> Belief:
        """The start belief b_0 as ``num_particles`` particles."""
        keys = jax.random.split(key, num_particles)
        s = jax.vmap(lambda k: self.init_state(params, key=k))(keys)
        return Belief(jax.vmap(lambda si: self.observe(params, si))(s))

    # -- execution and data-fitted regions ---------------------------------------------------
    def execute(self, params: Params, actions: np.ndarray, num: int, seed: int) -> tuple[np.ndarray, np.ndarray] | None:
        """``num`` executions of a plan ``actions`` (T, m) in the true system by the env's own path:
        ``(states (num, T + 1, n), alive (num, T + 1))``, a failed execution's state held at its
        failure; deterministic given ``seed``. None (the default): ``beliefjax.rollout`` steps the env."""
        return None

    def fit_workspace(self, params: Params, x: np.ndarray, **options: Any) -> Params:
        """``params`` with a workspace fitted to held states ``x`` (N, n) of a dataset (the planner's
        particles must stay in it, goals outside it are refused)."""
        raise ValueError(f"env {self.name!r} has no workspace to fit from data")

    # -- collection --------------------------------------------------------------------------
    def collect_backends(self) -> tuple[str, ...]:
        """Names of the data-collection backends; 'jax' runs ``step`` vmapped on the device, any
        other is served by ``collect_shard``."""
        return ("jax",)

    def collect_precision(self, backend: str) -> str:
        """The float precision ``beliefjax.collect`` simulates ``backend`` in when its config leaves it
        null: 'float32', or 'float64' for a system whose simulation needs it."""
        return "float32"

    def collect_shard(self, params: Params, cfg: Any, shard_index: int) -> dict[str, np.ndarray]:
        """One shard of transitions from a backend other than 'jax' (the arrays of
        ``beliefjax.data``'s shard format)."""
        raise NotImplementedError(f"env {self.name!r} has only the 'jax' collection backend")


def params_class(name: str, config_cls: type, *, exclude: Sequence[str] = (),
                 extra: dict[str, Any] | None = None) -> type:
    """A ``struct.dataclass`` params pytree derived from a config dataclass, without repeating its fields.

    Every field of ``config_cls`` hinted ``float`` or a tuple of floats becomes an array leaf of the
    same name (``device_values`` fills them), but those in ``exclude``; ``extra`` adds the derived
    leaves (name -> type). Integer, boolean and string fields fix shapes or branches, so they stay
    static on the config.
    """
    hints = typing.get_type_hints(config_cls)
    fields = {f.name: jax.Array for f in dataclasses.fields(config_cls)
              if f.name not in exclude and _is_float_hint(hints[f.name])}
    fields.update(extra or {})
    module = getattr(config_cls, "__module__", __name__)
    cls = type(name, (), {"__annotations__": fields, "__module__": module,
                          "__doc__": f"The device parameters of a {config_cls.__name__}: {', '.join(fields)}."})
    return struct.dataclass(cls)


def device_values(config: Any, params_cls: type) -> dict[str, jax.Array]:
    """The float32 arrays of the config fields that ``params_cls`` (from ``params_class``) shares with it."""
    names = {f.name for f in dataclasses.fields(params_cls)}
    return {f.name: as_array(getattr(config, f.name)) for f in dataclasses.fields(config) if f.name in names}


def _is_float_hint(hint: Any) -> bool:
    if hint is float:
        return True
    args = typing.get_args(hint)
    return typing.get_origin(hint) is tuple and bool(args) and all(a is float or a is Ellipsis for a in args)


def as_array(x: Any, dtype: Any = np.float32) -> jax.Array:
    return jnp.asarray(np.asarray(x, dtype=dtype))

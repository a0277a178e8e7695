"""Rollouts of a plan in the true system and their statistics (Sec. 6.1, "Metrics").

A plan is open loop (the problem is a NOMDP, Sec. 3): its action sequence is executed ``N`` times
from states drawn from the start distribution, with the env's true stochastic ``step``; rollouts are
vmapped, time is a ``lax.scan``. A rollout is *valid* if no step failed, and *reached* the goal if
it is valid and its final state lies within the reaching radius of the goal centre (0.1 on point2d,
larger than the planning radius 0.08, as in the authors' experiments).

``RolloutResult.stats`` gives one plan's rates; the metrics of a set of trials (Table 2's columns)
are computed in ``experiments/metrics.py``.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from beliefjax.env import Env, Goal

_BUCKET = 32  # horizons are padded to a multiple of this, so plans of similar length share a compile


def rollout_states(env: Env, params: Any, actions: jax.Array, mask: jax.Array, *, key: jax.Array,
                   num_rollouts: int) -> tuple[jax.Array, jax.Array]:
    """``(states (N, T + 1, n), alive (N, T + 1))`` of N rollouts of actions (T, m).

    ``mask`` (T,) marks the real steps of a padded horizon (padding leaves the state unchanged). After
    a failure the state stays at the state of failure and ``alive`` is False from there on.
    """

    def one(k):
        k0, k_run = jax.random.split(k)
        s0 = env.init_state(params, key=k0)

        def body(carry, inp):
            s, alive = carry
            u, real, kk = inp
            s_next, failed = env.step(params, s, u, key=kk)
            move = alive & real
            s = jax.tree.map(lambda a, b: jnp.where(move, b, a), s, s_next)
            alive = alive & ~(failed & real)
            return (s, alive), (env.observe(params, s), alive)

        keys = jax.random.split(k_run, actions.shape[0])
        _, (xs, alive) = jax.lax.scan(body, (s0, jnp.asarray(True)), (actions, mask, keys))
        x0 = env.observe(params, s0)
        return jnp.concatenate([x0[None], xs]), jnp.concatenate([jnp.ones((1,), bool), alive])

    return jax.vmap(one)(jax.random.split(key, num_rollouts))


@functools.partial(jax.jit, static_argnames=("env", "num_rollouts"))
def _rollout_jit(env, params, actions, mask, key, num_rollouts):
    return rollout_states(env, params, actions, mask, key=key, num_rollouts=num_rollouts)


@functools.partial(jax.jit, static_argnames=("env",))
def _in_goal(env, params, x, goal):
    return jax.vmap(lambda xi: env.in_goal(params, xi, goal))(x)


@dataclasses.dataclass
class RolloutResult:
    """N rollouts of one plan: states (N, T + 1, n), valid / reached (N,), failed_step (N,) (-1: none)."""

    states: np.ndarray
    valid: np.ndarray
    reached: np.ndarray
    failed_step: np.ndarray
    reach_radius: float

    @property
    def valid_rate(self) -> float:
        return float(np.mean(self.valid)) if len(self.valid) else float("nan")

    @property
    def reached_rate(self) -> float:
        return float(np.mean(self.reached)) if len(self.reached) else float("nan")

    def stats(self) -> dict[str, Any]:
        return dict(num_rollouts=int(len(self.valid)), valid_rate=self.valid_rate, reached_rate=self.reached_rate,
                    reach_radius=self.reach_radius)


def rollout(env: Env, actions: np.ndarray | jax.Array, *, key: jax.Array, num_rollouts: int = 25,
            reach_radius: float = 0.1, params: Any = None, goal: Goal | None = None) -> RolloutResult:
    """Execute ``actions`` (T, m) ``num_rollouts`` times in the true env; metrics against ``goal``
    (default: the env's goal centre) with radius ``reach_radius``."""
    if not env.simulated:
        raise ValueError(f"rollout: env {env.name!r} has no true system to execute a plan in (a real hand is "
                         "needed); its plans carry only their predicted validity and reach")
    if not (isinstance(num_rollouts, int) and num_rollouts >= 1):
        raise ValueError(f"rollout: num_rollouts = {num_rollouts!r} must be an integer >= 1")
    if not reach_radius > 0:
        raise ValueError(f"rollout: reach_radius = {reach_radius!r} must be positive")
    params = env.default_params() if params is None else params
    goal = env.goal(params) if goal is None else goal
    m = env.action_space(params).dim
    actions = np.asarray(actions, np.float32).reshape(-1, m)
    t = len(actions)
    horizon = max(_BUCKET, int(math.ceil(t / _BUCKET)) * _BUCKET)
    padded = np.zeros((horizon, m), np.float32)
    padded[:t] = actions
    mask = np.arange(horizon) < t
    executed = None
    if type(env).execute is not Env.execute:  # the env's own true system (the hand: native MuJoCo)
        executed = env.execute(params, actions, num_rollouts, int(jax.random.randint(key, (), 0, 2**31 - 1)))
    if executed is not None:
        xs, alive = (np.asarray(a) for a in executed)
    else:
        xs, alive = _rollout_jit(env, params, jnp.asarray(padded), jnp.asarray(mask), key, num_rollouts)
        xs, alive = np.asarray(xs)[:, : t + 1], np.asarray(alive)[:, : t + 1]
    reach = Goal(jnp.asarray(goal.center, jnp.float32), jnp.asarray(reach_radius, jnp.float32))
    in_goal = np.asarray(_in_goal(env, params, jnp.asarray(xs[:, -1]), reach))  # the env's goal metric
    valid = alive[:, -1]
    failed_step = np.where(valid, -1, np.argmin(alive, axis=1) - 1)
    return RolloutResult(states=xs, valid=valid, reached=valid & in_goal, failed_step=failed_step,
                         reach_radius=float(reach_radius))

"""The belief core: particle propagation (Alg. 1) and goal overlap by mean-shift (Fig. 2, right).

Everything here is written for one belief and traces under ``jit``/``vmap``; the planner vmaps
``propagate`` and ``goal_overlap`` over its (node, action) pairs.

Validity of a step, exactly as implemented by ``propagate``:

1. Alg. 1, lines 3-8: every particle ``x_i`` draws ``r_i ~ U[0, 1]`` and fails when
   ``r_i > p_s(x_i, u)`` (the classifier). ``M_f`` counts the failures.
2. Alg. 1, line 10: each failed particle is replaced by a copy of a survivor drawn uniformly among the
   survivors (fixed shapes: a survivor index per slot, on the device).
3. Alg. 1, line 11 / eq. (4): all ``M`` particles go through the transition model.
4. Geometry (optional, ``env`` given): a propagated particle that leaves the valid region
   (``env.is_valid`` false: outside the workspace or inside an obstacle) fails too. ``M_g`` counts
   them and they are replaced, as in 2, by copies of the propagated survivors.
5. ``p_valid = (1 - M_f / M) (1 - M_g / M)``: eq. (5) for the classifier, times the fraction of the
   classifier's survivors that stay in the valid region. Both failure kinds end an execution, and
   the geometric check sees only the ``M`` particles left after step 2, so the product (not
   ``1 - (M_f + M_g) / M``) is the estimate of the step's success probability.
   If every particle fails, ``p_valid = 0`` and the particles are returned unchanged.

Non-finite model outputs: a particle whose ``p_s`` is NaN fails (it counts in ``M_f``: no evidence
that the step succeeds); a next state that is not finite is neither a survivor nor a geometric
failure here: it stays in the returned particles, and the planner prunes such a child and counts it
in ``stats.nonfinite`` (a belief with no next state for some particle cannot be continued).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp

from beliefjax.env import Env, Goal
from beliefjax.models.base import BeliefModel
from beliefjax.types import Belief


def duplicate_survivors(particles: jax.Array, survive: jax.Array, r: jax.Array) -> jax.Array:
    """Replace failed particles by copies of survivors (Alg. 1, line 10).

    particles: (M, n); survive: (M,) bool; r: (M,) uniforms in [0, 1). Failed slot ``i`` receives
    survivor number ``floor(r_i * S)`` (0-based, in index order) of the ``S`` survivors. With no
    survivor the particles are returned unchanged.
    """
    survive = survive.astype(bool)
    n_survive = jnp.sum(survive)
    rank = jnp.minimum(jnp.floor(r * n_survive).astype(jnp.int32), jnp.maximum(n_survive - 1, 0))
    # cumsum(survive)[j] is the number of survivors up to and including j; the first index where it
    # reaches rank + 1 is that survivor.
    src = jnp.searchsorted(jnp.cumsum(survive.astype(jnp.int32)), rank + 1, side="left")
    src = jnp.clip(src, 0, particles.shape[0] - 1)
    replaced = jnp.where(survive[:, None], particles, particles[src])
    return jnp.where(n_survive > 0, replaced, particles)


def propagate(model: BeliefModel, belief: Belief, u: jax.Array, *, key: jax.Array, env: Env | None = None,
              env_params: Any = None, deterministic: bool = False,
              validity_threshold: float | None = None) -> tuple[Belief, jax.Array]:
    """Particle propagation, Alg. 1: ``(belief_next, p_valid)`` for one belief and one action.

    belief.particles: (M, n); u: (m,). Returns the next belief (M, n) and the scalar ``p_valid``.

    - ``deterministic``: propagate with the model's predictive mean instead of a sample (STANDARD).
    - ``validity_threshold``: a particle survives iff ``p_s >= validity_threshold`` instead of by a
      random draw (STANDARD thresholds at 0.5).
    - ``env``/``env_params``: also fail particles whose next state is not ``env.is_valid``
      (the module docstring gives the exact rule).
    """
    x = belief.particles
    m = x.shape[0]
    k_valid, k_dup, k_model, k_dup_env = jax.random.split(key, 4)

    p_s = model.validity.p_success_particles(model.validity_params, x, u)
    if validity_threshold is None:
        r = jax.vmap(jax.random.uniform)(jax.random.split(k_valid, m))
        # Alg. 1 line 3: the particle fails if random([0, 1]) > p_s. Written as survival iff
        # r <= p_s, so that a NaN p_s fails the particle (``~(r > nan)`` would let it survive).
        survive = r <= p_s
    else:
        survive = p_s >= validity_threshold  # False for NaN too
    frac_class = jnp.mean(survive.astype(jnp.float32))  # 1 - M_f / M, eq. (5)
    x = duplicate_survivors(x, survive, jax.vmap(jax.random.uniform)(jax.random.split(k_dup, m)))

    if deterministic:
        x_next = model.transition.predict_particles(model.transition_params, x, u)[0]
    else:
        x_next = model.transition.sample_particles(model.transition_params, x, u, key=k_model)

    p_valid = frac_class
    if env is not None:
        # A non-finite next state (a model that returned NaN / inf) is not a geometric failure: it is
        # left in place so that the planner prunes the child and counts it (``stats.nonfinite``).
        ok = jax.vmap(lambda xi: env.is_valid(env_params, xi))(x_next) | ~jnp.all(jnp.isfinite(x_next), axis=-1)
        p_valid = p_valid * jnp.mean(ok.astype(jnp.float32))
        x_next = duplicate_survivors(x_next, ok, jax.vmap(jax.random.uniform)(jax.random.split(k_dup_env, m)))
    return Belief(x_next), p_valid


def propagate_sequence(model: BeliefModel, belief: Belief, actions: jax.Array, *, key: jax.Array,
                       env: Env | None = None, env_params: Any = None) -> tuple[jax.Array, jax.Array]:
    """Alg. 1 along an action sequence (T, m), one ``lax.scan``: the particles after each step
    (T, M, n) and the path's p_valid so far, the product of the steps' (T,). Step t uses the t-th key of
    ``jax.random.split(key, T)``."""

    def body(carry, inp):
        x, pv = carry
        u, k = inp
        b, p = propagate(model, Belief(x), u, key=k, env=env, env_params=env_params)
        return (b.particles, pv * p), (b.particles, pv * p)

    x0 = belief.particles
    _, (xs, pvs) = jax.lax.scan(body, (x0, jnp.ones((), x0.dtype)),
                                (actions, jax.random.split(key, actions.shape[0])))
    return xs, pvs


def expected_p_valid(model: BeliefModel, belief: Belief, u: jax.Array,
                     validity_threshold: float | None = None) -> jax.Array:
    """The classifier's expected ``p_valid`` of a step: mean ``p_s`` over the particles (or the
    fraction at or above ``validity_threshold``). Scalar."""
    p_s = model.validity.p_success_particles(model.validity_params, belief.particles, u)
    p_s = jnp.where(jnp.isnan(p_s), 0.0, p_s)  # as in ``propagate``: a NaN p_s fails its particle
    if validity_threshold is not None:
        p_s = (p_s >= validity_threshold).astype(jnp.float32)
    return jnp.mean(p_s)


# --------------------------------------------------------------------------------------------------
# Goal overlap (Fig. 2, right)
# --------------------------------------------------------------------------------------------------
def mean_shift_mode(points: jax.Array, *, bandwidth: float | jax.Array, iterations: int = 20,
                    num_seeds: int = 8) -> tuple[jax.Array, jax.Array]:
    """The densest mode of a point set by Gaussian-kernel mean-shift: ``(mode (g,), density ())``.

    points: (M, g). Seeds: the mean and ``num_seeds - 1`` points spread over the set (fixed
    indices); each runs ``iterations`` mean-shift updates (a ``lax.fori_loop``); the converged seed
    with the highest kernel density estimate wins. Weights are normalised in log space so that a
    seed far from every point still moves (no 0/0).
    """
    m, g = points.shape
    h2 = 2.0 * jnp.asarray(bandwidth, points.dtype) ** 2
    idx = jnp.linspace(0, m - 1, max(num_seeds - 1, 0)).round().astype(jnp.int32)
    seeds = jnp.concatenate([jnp.mean(points, 0, keepdims=True), points[idx]], axis=0)
    cols = points.T  # (g, M)

    def sq_dist(ys):  # (S, M) squared distances of seeds ys (S, g) to the points
        # Coordinate by coordinate: no trailing axis of size g in the (S, M, g) broadcast (4x faster
        # on the CPU for g = 2 than the vmapped form).
        return sum((cols[i][None, :] - ys[:, i, None]) ** 2 for i in range(g))

    def shift(_, ys):
        w = jax.nn.softmax(-sq_dist(ys) / h2, axis=-1)
        return jnp.stack([jnp.sum(w * cols[i][None, :], axis=-1) for i in range(g)], axis=-1)

    modes = jax.lax.fori_loop(0, iterations, shift, seeds)
    density = jnp.mean(jnp.exp(-sq_dist(modes) / h2), axis=-1)
    best = jnp.argmax(density)
    return modes[best], density[best]


Distance = Callable[[jax.Array, jax.Array], jax.Array]
"""``distance(x (n,), center (g,)) -> ()``: a state's distance to a goal centre (``Env.goal_distance``)."""


def _euclidean(goal_dim: int) -> Distance:
    return lambda x, c: jnp.sqrt(jnp.sum((x[:goal_dim] - c) ** 2))


def goal_fraction(particles: jax.Array, goal: Goal, goal_dim: int | None = None, *,
                  distance: Distance | None = None) -> jax.Array:
    """Fraction of particles (M, n) inside the goal region ``distance(x, center) <= radius``.

    ``distance`` defaults to the Euclidean distance on the first ``goal_dim`` coordinates (all of
    them when None); the planner passes the env's ``goal_distance``.
    """
    g = goal_dim or particles.shape[-1]
    d = jax.vmap(lambda x: (distance or _euclidean(g))(x, goal.center))(particles)
    return jnp.mean((d <= goal.radius).astype(jnp.float32))


def goal_overlap(particles: jax.Array, radius: float | jax.Array, *, goal_dim: int | None = None,
                 bandwidth: float | jax.Array | None = None, iterations: int = 20,
                 num_seeds: int = 8, distance: Distance | None = None) -> jax.Array:
    """``p_success`` of a belief (Fig. 2 right, Alg. 2 line 15): the goal region of ``radius`` moved
    to the densest particle cluster (mean-shift on the first ``goal_dim`` coordinates), and the
    fraction of particles (M, n) inside it, measured with ``distance`` (default Euclidean).

    ``bandwidth`` of the Gaussian kernel defaults to ``radius``.
    """
    g = goal_dim or particles.shape[-1]
    mode, _ = mean_shift_mode(particles[:, :g], bandwidth=radius if bandwidth is None else bandwidth,
                              iterations=iterations, num_seeds=num_seeds)
    return goal_fraction(particles, Goal(mode, jnp.asarray(radius)), g, distance=distance)

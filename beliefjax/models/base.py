"""The one model interface every transition model implements, learned or analytic.

A model object is a frozen dataclass of static configuration (sizes, k, number of members); its
numbers (training data, weights, hyperparameters, normalisation) travel as a separate ``params``
pytree. Models are written for one particle; ``sample_particles`` is the named boundary where the
particle axis is vmapped. The planner sees models only through this interface. A transition model
declares its state and action widths (``state_dim``, ``action_dim``; ``models.common.ModelDims``
reads them from the fields ``n``, ``m``), as may a validity model; they are checked against the env's
where model and env meet (``beliefjax.pipeline.build_model``, ``check_model``).
"""

from __future__ import annotations

import abc
from typing import Any

import jax
import jax.numpy as jnp
from flax import struct

Params = Any


class TransitionModel(abc.ABC):
    """A stochastic transition model p(x_next | x, u)."""

    @property
    @abc.abstractmethod
    def state_dim(self) -> int: ...

    @property
    @abc.abstractmethod
    def action_dim(self) -> int: ...

    @abc.abstractmethod
    def predict(self, params: Params, x: jax.Array, u: jax.Array) -> tuple[jax.Array, jax.Array]:
        """Predictive ``(mean, var)`` of x_next, each (n,), for one state x (n,) and action u (m,)."""

    @abc.abstractmethod
    def sample_next(self, params: Params, x: jax.Array, u: jax.Array, *, key: jax.Array,
                    particle: jax.Array | int = 0) -> jax.Array:
        """One draw of x_next (n,). ``particle`` is the particle's index in its belief (an ensemble
        uses member ``particle % E``; other models ignore it)."""

    def guide_mean(self, params: Params, x: jax.Array, u: jax.Array) -> jax.Array:
        """An estimate of the predictive mean of x_next (n,) for search guidance (the planner's action
        ordering); never used to propagate. By default ``predict``'s mean; a model may answer cheaper
        (the local GP reads its nearest anchor's solved GP)."""
        return self.predict(params, x, u)[0]

    def sample_particles(self, params: Params, particles: jax.Array, u: jax.Array, *, key: jax.Array) -> jax.Array:
        """Eq. (4), Gamma(B_t, u): propagate every particle (M, n) through the model -> (M, n)."""
        m = particles.shape[0]
        keys = jax.random.split(key, m)
        return jax.vmap(lambda x, k, i: self.sample_next(params, x, u, key=k, particle=i))(
            particles, keys, jnp.arange(m))

    def predict_particles(self, params: Params, particles: jax.Array, u: jax.Array) -> tuple[jax.Array, jax.Array]:
        """``predict`` for every particle: (M, n) means and variances."""
        return jax.vmap(lambda x: self.predict(params, x, u))(particles)


class ValidityModel(abc.ABC):
    """p_s(x, u): the probability that the transition from x under u stays valid (Sec. 4)."""

    @abc.abstractmethod
    def p_success(self, params: Params, x: jax.Array, u: jax.Array) -> jax.Array:
        """Scalar probability in [0, 1] for one state x (n,) and action u (m,)."""

    def p_success_particles(self, params: Params, particles: jax.Array, u: jax.Array) -> jax.Array:
        """(M,) ``p_success`` of every particle."""
        return jax.vmap(lambda x: self.p_success(params, x, u))(particles)


@struct.dataclass
class BeliefModel:
    """What the planner consumes: a transition model, a validity model and their params."""

    transition: TransitionModel = struct.field(pytree_node=False)
    validity: ValidityModel = struct.field(pytree_node=False)
    transition_params: Any = None
    validity_params: Any = None

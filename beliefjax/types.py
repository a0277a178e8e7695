"""Core pytree types shared by every layer: beliefs and transition batches."""

from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import struct


@struct.dataclass
class Belief:
    """A belief as a particle set (Sec. 5.1).

    particles: (M, n) states, one row per particle.
    """

    particles: jax.Array

    @property
    def num_particles(self) -> int:
        return self.particles.shape[-2]

    @property
    def state_dim(self) -> int:
        return self.particles.shape[-1]

    def mean(self) -> jax.Array:
        """(n,) particle mean."""
        return jnp.mean(self.particles, axis=-2)

    def cov(self) -> jax.Array:
        """(n, n) particle covariance (biased)."""
        d = self.particles - self.mean()[..., None, :]
        return jnp.einsum("...mi,...mj->...ij", d, d) / self.num_particles


@struct.dataclass
class TransitionBatch:
    """Recorded transitions, as collected and as used for training.

    x: (N, n) state; u: (N, m) action; x_next: (N, n) next state;
    failed: (N,) bool, the transition ended in failure (x_next is then the state at failure);
    episode: (N,) int64 episode id; step: (N,) int32 step index within the episode.
    """

    x: jax.Array
    u: jax.Array
    x_next: jax.Array
    failed: jax.Array
    episode: jax.Array
    step: jax.Array

    def __len__(self) -> int:
        return int(self.x.shape[0])

    @property
    def inputs(self) -> jax.Array:
        """(N, n + m) model inputs, the concatenated state-action pair x-bar (Sec. 4)."""
        return jnp.concatenate([self.x, self.u], axis=-1)

    @property
    def delta(self) -> jax.Array:
        """(N, n) state change, the regression target of the learned models."""
        return self.x_next - self.x

"""Minibatch training with optax for the network models: held-out loss, early stopping, progress bar.

One jitted function runs a chunk of optimiser steps as a ``lax.scan``; the host draws the minibatch
order, evaluates the held-out loss once per epoch and keeps the best parameters. An ensemble trains
all its members in the same step: the parameters are stacked along a leading member axis, each member
draws its own minibatches, and the loss is ``vmap``-ed over members.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
import optax
from flax import linen as nn


def _fmix32(h: jax.Array) -> jax.Array:
    """MurmurHash3's 32-bit finaliser: a cheap bijective integer mix with full avalanche."""
    h = h ^ (h >> 16)
    h = h * jnp.uint32(0x85EBCA6B)
    h = h ^ (h >> 13)
    h = h * jnp.uint32(0xC2B2AE35)
    return h ^ (h >> 16)


def dropout_keep(seed: jax.Array, layer: int, width: int, rate: float) -> jax.Array:
    """Keep-mask (..., width) of one layer for per-row 64-bit seeds (..., 2) uint32.

    The bits are a hash of (seed, layer, unit) rather than ``jax.random`` bits: a mask per particle
    needs hundreds of bits per particle, and threefry bits cost about 40x more on a CPU, where they
    dominated MC-dropout propagation. Dropout masks need independence, not cryptographic strength.
    """
    unit = jnp.arange(width, dtype=jnp.uint32) + jnp.uint32(layer * 0x10000)
    h = _fmix32(seed[..., :1] ^ (unit * jnp.uint32(0x9E3779B9)))
    h = _fmix32(h ^ seed[..., 1:2])
    return h >= jnp.uint32(min(int(rate * 2**32), 2**32 - 1))


def dropout_seed(key: jax.Array, shape: tuple[int, ...] = ()) -> jax.Array:
    """Per-row dropout seeds (*shape, 2) uint32 from a key."""
    return jax.random.bits(key, shape + (2,), jnp.uint32)


class MLP(nn.Module):
    """ReLU multilayer perceptron, optional dropout after every hidden layer (on when ``seed`` is given)."""

    hidden: tuple[int, ...]
    out: int
    dropout: float = 0.0

    @nn.compact
    def __call__(self, z: jax.Array, seed: jax.Array | None = None) -> jax.Array:
        for layer, width in enumerate(self.hidden):
            z = nn.relu(nn.Dense(width)(z))
            if self.dropout > 0 and seed is not None:
                keep = dropout_keep(seed, layer, width, self.dropout)
                z = jnp.where(keep, z / (1.0 - self.dropout), 0.0)
        return nn.Dense(self.out)(z)


@dataclasses.dataclass(frozen=True)
class TrainConfig:
    """Optimiser and schedule: Adam(learning_rate) with decoupled weight decay; ``max_epochs`` passes of
    ``steps_per_epoch`` minibatches (0: one pass over the training rows); stop after ``patience`` epochs
    without a better held-out loss; ``val_fraction`` of the training episodes is held out for that."""

    batch_size: int = 512
    learning_rate: float = 1e-3
    weight_decay: float = 1e-5
    max_epochs: int = 30
    steps_per_epoch: int = 0
    patience: int = 4
    val_fraction: float = 0.05
    val_max: int = 20_000

    def __post_init__(self):
        for name in ("batch_size", "max_epochs", "patience", "val_max"):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or v <= 0:
                raise ValueError(f"train: {name} = {v!r} must be a positive integer")
        if not isinstance(self.steps_per_epoch, int) or self.steps_per_epoch < 0:
            raise ValueError(f"train: steps_per_epoch = {self.steps_per_epoch!r} must be a non-negative integer")
        if not 0.0 < self.val_fraction < 1.0:
            raise ValueError(f"train: val_fraction = {self.val_fraction} must lie in (0, 1)")
        if not self.learning_rate > 0:
            raise ValueError(f"train: learning_rate = {self.learning_rate} must be positive")


def fit(params: Any, loss_fn: Callable, train: dict[str, np.ndarray], val: dict[str, np.ndarray],
        cfg: TrainConfig, *, key: jax.Array, members: int | None = None, desc: str = "train",
        progress: bool = True) -> tuple[Any, dict[str, Any]]:
    """Minimise ``loss_fn(params, batch, key) -> scalar`` (mean over the batch rows).

    train, val: dicts of (N, ...) arrays; ``members``: train stacked parameters (E, ...) with the loss
    vmapped over the member axis, each member on its own minibatches. Returns the parameters with the
    best held-out loss and a history dict (per-epoch train/val loss, best epoch, seconds).
    """
    from tqdm.auto import tqdm

    n = len(next(iter(train.values())))
    bs = min(cfg.batch_size, n)
    steps = cfg.steps_per_epoch or max(1, n // bs)
    chunk = max(1, min(steps, 200))
    opt = optax.adamw(cfg.learning_rate, weight_decay=cfg.weight_decay)
    opt_state = opt.init(params)
    data = {k: jnp.asarray(v) for k, v in train.items()}
    vdata = {k: jnp.asarray(v[: cfg.val_max]) for k, v in val.items()}

    def total_loss(p, batch, k):
        if members is None:
            return loss_fn(p, batch, k)
        ks = jax.random.split(k, members)
        return jnp.sum(jax.vmap(loss_fn)(p, batch, ks))

    def gather(idx):
        return {k: v[idx] for k, v in data.items()}

    @jax.jit
    def run_chunk(p, s, idx, k):
        def step(carry, xs):
            p, s = carry
            i, kk = xs
            loss, g = jax.value_and_grad(total_loss)(p, gather(i), kk)
            upd, s = opt.update(g, s, p)
            return (optax.apply_updates(p, upd), s), loss

        (p, s), losses = jax.lax.scan(step, (p, s), (idx, jax.random.split(k, idx.shape[0])))
        return p, s, jnp.mean(losses)

    @jax.jit
    def val_loss(p):
        if members is None:
            return loss_fn(p, vdata, jax.random.key(0))
        return jnp.mean(jax.vmap(lambda q: loss_fn(q, vdata, jax.random.key(0)))(p))

    rng = np.random.default_rng(int(jax.random.randint(key, (), 0, 2**31 - 1)))
    best, best_loss, best_epoch, bad = params, float(val_loss(params)), 0, 0
    history: dict[str, Any] = dict(train_loss=[], val_loss=[], val_loss_init=best_loss, steps_per_epoch=steps,
                                   batch_size=bs)
    t0 = time.monotonic()
    bar = tqdm(total=cfg.max_epochs * steps, desc=desc, unit="step", disable=not progress, dynamic_ncols=True)
    key = jax.random.fold_in(key, 1)
    try:
        for epoch in range(1, cfg.max_epochs + 1):
            shape = (steps, bs) if members is None else (steps, members, bs)
            flat = np.prod(shape)
            perm = np.concatenate([rng.permutation(n) for _ in range(-(-flat // n))])[:flat].reshape(shape)
            losses = []
            for c in range(0, steps, chunk):
                key, sub = jax.random.split(key)
                params, opt_state, loss = run_chunk(params, opt_state, jnp.asarray(perm[c:c + chunk]), sub)
                losses.append(float(loss) * (min(chunk, steps - c)))
                bar.update(min(chunk, steps - c))
                bar.set_postfix(epoch=epoch, loss=f"{float(loss) / (members or 1):.4f}", val=f"{best_loss:.4f}")
            train_loss = sum(losses) / steps / (members or 1)
            vl = float(val_loss(params))
            history["train_loss"].append(train_loss)
            history["val_loss"].append(vl)
            if np.isfinite(vl) and vl < best_loss:
                best, best_loss, best_epoch, bad = params, vl, epoch, 0
            else:
                bad += 1
                if bad >= cfg.patience:
                    break
    finally:
        bar.close()
    history.update(best_epoch=best_epoch, best_val_loss=best_loss, epochs=len(history["val_loss"]),
                   train_s=round(time.monotonic() - t0, 3))
    return best, history

"""The local (nearest-neighbour) Gaussian process transition model of Sec. 4.1.1, batched.

As in the authors' code: one GP per output dimension on the state *change*, inputs (x, u) and
targets normalised, regression on the k = 100 nearest training inputs of each query. The kernel is the
squared exponential with one length scale per input (ARD), a signal variance and a noise variance:

    k(a, b) = sf2 * exp(-0.5 * sum_d ((a_d - b_d) / ls_d)^2),    y = f(x) + N(0, sn2).

Predictive mean and variance are eqs. (1)-(2), through a Cholesky factor of K + (sn2 + jitter) I; the
variance returned (and sampled from) is that of the next state, eq. (2) plus the noise variance.

Hyperparameters are fitted by maximising the log marginal likelihood with optax (Adam, in log space)
on random local neighbourhoods of the training set, either one set for the whole space ("global") or
one per anchor point ("anchors", the authors precomputed them at 10,000 anchors), in which case a
query uses the hyperparameters of its nearest anchor.

Two neighbour modes for a belief (``sample_particles``): "particle", every particle its own k nearest
neighbours and its own GP solve; "mean", the authors' shortcut, the neighbour set, hyperparameters and
Cholesky factors found once at the particles' mean and shared by all particles (batch particle
propagation, BPP). Both vmap over beliefs; the per-particle work is flattened across beliefs and done
in bounded chunks.
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import functools
import math
import time
from typing import Any, ClassVar

import jax
import jax.numpy as jnp
import numpy as np
import optax
from flax import struct

from beliefjax.models.base import TransitionModel
from beliefjax.models.common import ModelDims, ModelInputError, Normalizer, as_config, check_batch, row_map
from beliefjax.models.knn import KINDS, IndexSpec, NeighborIndex, build_index, knn
from beliefjax.types import TransitionBatch

HYPER_MODES = ("global", "anchors")
# Trailing diagonal of the augmented matrix of a per-query solve: above y^T K^-1 y <= |y|^2 / min_noise_var
# for any neighbourhood (normalised targets), far below float32's range.
_AUGMENT = 1e20
NEIGHBOR_MODES = ("particle", "mean")
SOLVERS = ("cholesky", "blocked")


@dataclasses.dataclass(frozen=True)
class GPConfig:
    """Settings of the local GP and of its hyperparameter fit.

    k: neighbours per query; hyper_mode: "global" or "anchors"; num_anchors: anchors for "anchors";
    neighbor_mode: "particle" or "mean" (see the module docstring); search: "grid" (a k-d partition where
    the inputs are too clustered for a grid), "partition" or "brute" (``knn.build_index``);
    fit_neighborhoods / fit_steps: random neighbourhoods and Adam steps of the global fit;
    anchor_steps / anchor_learning_rate: Adam steps and step size per anchor (started from the global
    fit, with the noise set to the local spread of the targets); anchor_prior_std: std in log
    space of a Gaussian prior centred on the global fit that regularises each anchor's fit (0: none);
    jitter: added to the diagonal besides the noise; min_noise_var: lower bound of the noise
    variance (normalised units; keeps float32 factorisations stable where the data is noiseless);
    chunk: queries per bounded batch of per-particle GP solves; solver: how a per-query GP solve is done,
    "cholesky" (LAPACK / cuSOLVER; 2.0x the other on the 2-core CPU) or "blocked" (``inv_quad_form``,
    matrix products only, meant for GPUs: docs/BENCHMARKS.md has its GPU figure), the same numbers to float32 rounding;
    query_block: queries
    per bounded batch of the neighbour search (larger on a GPU); local_mean: the prior mean of each local
    GP is its neighbours' mean target (a constant per output), not the training set's (zero after
    normalisation): the posterior mean then shrinks towards the local motion rather than towards no
    motion where the signal is weak against the noise (eq. (1) on ``y - mean(y)``, plus that mean; the
    variance is unchanged); use_failed: train on the transitions
    that ended in failure too (their x_next is a draw of the same dynamics).
    """

    k: int = 100
    hyper_mode: str = "anchors"
    num_anchors: int = 10_000
    neighbor_mode: str = "particle"
    search: str = "grid"
    fit_neighborhoods: int = 256
    fit_steps: int = 100
    anchor_steps: int = 10
    anchor_chunk: int = 500
    learning_rate: float = 0.05
    anchor_learning_rate: float = 0.1
    anchor_prior_std: float = 2.0
    init_lengthscale: float = 1.0
    init_signal_var: float = 1.0
    init_noise_var: float = 0.1
    jitter: float = 1e-6
    min_noise_var: float = 1e-4
    chunk: int = 1024
    solver: str = "cholesky"
    query_block: int = 2048
    use_failed: bool = True
    cell_quantile: float = 0.9
    local_mean: bool = False

    def __post_init__(self):
        if self.hyper_mode not in HYPER_MODES:
            raise ModelInputError(f"gp: hyper_mode = {self.hyper_mode!r} is not one of {HYPER_MODES}")
        if self.neighbor_mode not in NEIGHBOR_MODES:
            raise ModelInputError(f"gp: neighbor_mode = {self.neighbor_mode!r} is not one of {NEIGHBOR_MODES}")
        if self.solver not in SOLVERS:
            raise ModelInputError(f"gp: solver = {self.solver!r} is not one of {SOLVERS}")
        if self.search not in KINDS:
            raise ModelInputError(f"gp: search = {self.search!r} is not one of {KINDS}")
        for name in ("k", "num_anchors", "fit_neighborhoods", "chunk", "anchor_chunk", "query_block"):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or v <= 0:
                raise ModelInputError(f"gp: {name} = {v!r} must be a positive integer")
        for name in ("fit_steps", "anchor_steps"):
            v = getattr(self, name)
            if not isinstance(v, int) or v < 0:
                raise ModelInputError(f"gp: {name} = {v!r} must be a non-negative integer")
        for name in ("init_lengthscale", "init_signal_var", "init_noise_var", "min_noise_var", "learning_rate",
                     "anchor_learning_rate"):
            if not getattr(self, name) > 0:
                raise ModelInputError(f"gp: {name} = {getattr(self, name)!r} must be positive")


@struct.dataclass
class GPHyper:
    """Log hyperparameters, one set per output dimension (leading anchor axis A in "anchors" mode).

    log_ls: (..., n, d); log_sf2: (..., n); log_sn2: (..., n).
    """

    log_ls: jax.Array
    log_sf2: jax.Array
    log_sn2: jax.Array

    @staticmethod
    def template() -> GPHyper:
        return GPHyper(None, None, None)


@struct.dataclass
class GPParams:
    """Everything numeric of a local GP.

    norm: normalisation; index: neighbour index over the (N, d) normalised inputs (``index.points``);
    targets: (N, n) normalised state changes in index order; hyper: ``GPHyper`` ((n, d) global or
    (A, n, d) per anchor, in anchor-index order); anchor_index: index over the (A, d) anchors.
    """

    norm: Normalizer
    index: NeighborIndex
    targets: jax.Array
    hyper: GPHyper
    anchor_index: NeighborIndex | None = None
    guide: GuideCache | None = None

    @staticmethod
    def template(anchors: bool, guide: bool = False) -> GPParams:
        idx = NeighborIndex(None, None, None, None)
        return GPParams(Normalizer.template(), idx, None, GPHyper.template(),
                        NeighborIndex(None, None, None, None) if anchors else None,
                        GuideCache(None, None) if guide else None)


@struct.dataclass
class GuideCache:
    """Each anchor's own local GP, solved once: what ``LocalGP.guide_mean`` reads.

    pos: (A, k) int32 index positions of the anchor's k nearest training inputs; alpha: (A, n, k)
    ``(K + sn2 I)^-1 y`` on them with the anchor's hyperparameters, one row per output (anchor-index
    order, as ``GPParams.hyper``).
    """

    pos: jax.Array
    alpha: jax.Array


# --------------------------------------------------------------------------------------------------
# The GP algebra for one output dimension (eqs. (1)-(2)).
# --------------------------------------------------------------------------------------------------
def se_kernel(log_ls: jax.Array, log_sf2: jax.Array, a: jax.Array, b: jax.Array) -> jax.Array:
    """ARD squared-exponential kernel matrix (P, Q) between a (P, d) and b (Q, d).

    Squared distances by |a|^2 + |b|^2 - 2 a.b (a matrix product), with both sides first centred on
    b's mean so that the cancellation error stays at the scale of a neighbourhood, not of the data.
    """
    c = jnp.mean(b, axis=0)
    inv_ls = jnp.exp(-log_ls)
    A, B = (a - c) * inv_ls, (b - c) * inv_ls
    d2 = jnp.sum(A * A, axis=-1)[:, None] + jnp.sum(B * B, axis=-1)[None, :] - 2.0 * (A @ B.T)
    return jnp.exp(log_sf2 - 0.5 * jnp.maximum(d2, 0.0))


def tri_inv(L: jax.Array, leaf: int = 7) -> jax.Array:
    """Inverse of a lower-triangular L (..., k, k) by 2x2 block recursion (matrix products only).

    XLA's CPU triangular solve is slow with many right-hand sides (about 10x a Cholesky for k = 100);
    the block recursion runs at matrix-product speed, on the CPU and on the GPU. Blocks of at most
    ``leaf`` rows are inverted by forward substitution written out row by row (elementwise work that
    XLA fuses), which keeps the program small: compiling the fit's optimiser took twice as long with
    the recursion carried down to single entries.
    """
    n = L.shape[-1]
    if n <= leaf:
        rows: list[jax.Array] = []
        for i in range(n):
            r = jnp.zeros(L.shape[:-1], L.dtype).at[..., i].set(1.0)
            for j in range(i):
                r = r - L[..., i, j, None] * rows[j]
            rows.append(r / L[..., i, i, None])
        return jnp.stack(rows, axis=-2)
    h = n // 2
    a_inv, d_inv = tri_inv(L[..., :h, :h], leaf), tri_inv(L[..., h:, h:], leaf)
    low = -(d_inv @ L[..., h:, :h]) @ a_inv
    top = jnp.concatenate([a_inv, jnp.zeros(a_inv.shape[:-1] + (n - h,), L.dtype)], axis=-1)
    return jnp.concatenate([top, jnp.concatenate([low, d_inv], axis=-1)], axis=-2)


# Full-precision matrix products for the elimination: at JAX's default precision a GPU multiplies
# float32 matrices in TF32 (10-bit mantissa), and the Schur complements of a well-conditioned 102 x 102
# kernel matrix then lose positivity (NaN pivots: every particle non-finite on an H100, 2026-12-21).
_EXACT = jax.lax.Precision.HIGHEST


def inv_quad_form(A: jax.Array, b: jax.Array, block: int = 16) -> jax.Array:
    """b^T A^-1 b (..., r, r) for A (..., n, n) positive definite and b (..., n, r), without a factor.

    Block Cholesky elimination of [A | b]: ``block`` rows at a time are factored by substitution
    written out row by row (elementwise work over the batch), and the rest of the matrix is updated
    by one matrix product; after the last block the accumulated products of the eliminated right-hand
    sides are b^T A^-1 b. Only batched matrix products and fused elementwise work, no LAPACK or
    cuSOLVER call. On an H100 the per-particle GP runs at the same rate with it as with cuSOLVER's
    batched Cholesky (1.25e6 against 1.26e6 particle-steps/s, docs/BENCHMARKS.md). On the CPU LAPACK's
    Cholesky is 2.0x faster (21,693 against 10,728 matrices 102 x 102 per second, ``benchmarks/bench_gp_bounds.py``).
    """
    n, r = A.shape[-1], b.shape[-1]
    M = jnp.concatenate([A, b], axis=-1)
    acc = jnp.zeros(b.shape[:-2] + (r, r), A.dtype)
    while n > 0:
        s = min(block, n)
        rows: list[jax.Array] = []  # row p of the block's factor, from column p on
        for i in range(s):
            row = M[..., i, i:]
            for p in range(i):
                row = row - rows[p][..., i - p, None] * rows[p][..., i - p:]
            rows.append(row * jax.lax.rsqrt(row[..., :1]))
        W = jnp.stack([w[..., s - p:] for p, w in enumerate(rows)], axis=-2)  # L11^-1 [A12 | b1]
        Wk, Wb = W[..., : n - s], W[..., n - s:]
        acc = acc + jnp.matmul(jnp.swapaxes(Wb, -1, -2), Wb, precision=_EXACT)
        if n == s:
            break
        M = M[..., s:, s:] - jnp.matmul(jnp.swapaxes(Wk, -1, -2), W, precision=_EXACT)  # the Schur complement
        n -= s
    return acc


def factor(log_ls, log_sf2, log_sn2, X: jax.Array, jitter: float) -> jax.Array:
    """Lower Cholesky factor of K(X, X) + (sn2 + jitter) I, X (k, d)."""
    K = se_kernel(log_ls, log_sf2, X, X)
    return jnp.linalg.cholesky(K + (jnp.exp(log_sn2) + jitter) * jnp.eye(X.shape[0], dtype=X.dtype))


def solve(L: jax.Array, y: jax.Array) -> tuple[jax.Array, jax.Array]:
    """``(L^-1, beta)`` with beta = (K + sn2 I)^-1 y of eq. (1), from the Cholesky factor L."""
    Li = tri_inv(L)
    return Li, Li.T @ (Li @ y)


def posterior(log_ls, log_sf2, log_sn2, X, Li, beta, xs) -> tuple[jax.Array, jax.Array]:
    """Predictive mean (P,) and next-state variance (P,) at xs (P, d): eqs. (1)-(2) plus the noise."""
    ks = se_kernel(log_ls, log_sf2, xs, X)  # (P, k)
    mean = ks @ beta
    v = ks @ Li.T  # rows are L^-1 k(x*)
    latent = jnp.maximum(jnp.exp(log_sf2) - jnp.sum(v * v, axis=-1), 0.0)
    return mean, latent + jnp.exp(log_sn2)


@jax.custom_vjp
def gaussian_loglik(K: jax.Array, y: jax.Array) -> jax.Array:
    """log N(y; 0, K) for K (k, k) positive definite, y (k,)."""
    L = jnp.linalg.cholesky(K)
    _, beta = solve(L, y)
    return -0.5 * y @ beta - jnp.sum(jnp.log(jnp.diagonal(L))) - 0.5 * y.shape[0] * math.log(2 * math.pi)


def _loglik_fwd(K, y):
    L = jnp.linalg.cholesky(K)
    Li, beta = solve(L, y)
    val = -0.5 * y @ beta - jnp.sum(jnp.log(jnp.diagonal(L))) - 0.5 * y.shape[0] * math.log(2 * math.pi)
    return val, (Li, beta)


def _loglik_bwd(res, g):
    # d/dK log N(y; 0, K) = (beta beta^T - K^-1) / 2, d/dy = -beta (Rasmussen & Williams eq. 5.9);
    # written out so that the gradient costs matrix products, not solves with k right-hand sides.
    Li, beta = res
    k_inv = Li.T @ Li
    return g * 0.5 * (jnp.outer(beta, beta) - k_inv), -g * beta


gaussian_loglik.defvjp(_loglik_fwd, _loglik_bwd)


def log_marginal_likelihood(log_ls, log_sf2, log_sn2, X, y, jitter: float) -> jax.Array:
    """log p(y | X, theta) of a zero-mean GP on one neighbourhood X (k, d), y (k,)."""
    K = se_kernel(log_ls, log_sf2, X, X) + (jnp.exp(log_sn2) + jitter) * jnp.eye(X.shape[0], dtype=X.dtype)
    return gaussian_loglik(K, y)


def neighborhood_lml(h: GPHyper, X: jax.Array, Y: jax.Array, jitter: float) -> jax.Array:
    """Sum over output dimensions of the LML of one neighbourhood: h (n, d) hyper, X (k, d), Y (k, n)."""
    lml = jax.vmap(lambda ls, sf, sn, y: log_marginal_likelihood(ls, sf, sn, X, y, jitter))(
        h.log_ls, h.log_sf2, h.log_sn2, Y.T)
    return jnp.sum(lml)


# --------------------------------------------------------------------------------------------------
# The model.
# --------------------------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class LocalGP(ModelDims, TransitionModel):
    """Local GP transition model; numbers in ``GPParams``. Built by ``fit_gp``."""

    n: int
    m: int
    index_spec: IndexSpec
    anchor_spec: IndexSpec | None = None
    k: int = 100
    hyper_mode: str = "anchors"
    neighbor_mode: str = "particle"
    jitter: float = 1e-6
    chunk: int = 1024
    # per-query solves of the "particle" mode (and single queries): "cholesky" (LAPACK / cuSOLVER) or
    # "blocked" (inv_quad_form, matrix products only, meant for GPUs)
    solver: str = "cholesky"
    # params hold a ``GuideCache`` (built by ``fit_gp`` in "anchors" mode, or by ``with_guide``)
    guide: bool = False
    # each local GP's prior mean is its neighbours' mean target (``GPConfig.local_mean``)
    local_mean: bool = False

    model_type: ClassVar[str] = "gp"

    def with_neighbor_mode(self, mode: str) -> LocalGP:
        if mode not in NEIGHBOR_MODES:
            raise ModelInputError(f"gp: neighbor_mode = {mode!r} is not one of {NEIGHBOR_MODES}")
        return dataclasses.replace(self, neighbor_mode=mode)

    def with_solver(self, solver: str) -> LocalGP:
        if solver not in SOLVERS:
            raise ModelInputError(f"gp: solver = {solver!r} is not one of {SOLVERS}")
        return dataclasses.replace(self, solver=solver)

    # -- static config for checkpoints -----------------------------------------------------------
    def static_config(self) -> dict[str, Any]:
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        d["index_spec"] = self.index_spec.to_dict()
        d["anchor_spec"] = None if self.anchor_spec is None else self.anchor_spec.to_dict()
        return d

    @classmethod
    def from_static_config(cls, d: dict[str, Any]) -> LocalGP:
        d = dict(d)
        d["index_spec"] = IndexSpec.from_dict(d["index_spec"])
        d["anchor_spec"] = None if d.get("anchor_spec") is None else IndexSpec.from_dict(d["anchor_spec"])
        return cls(**d)

    def params_template(self) -> GPParams:
        return GPParams.template(self.hyper_mode == "anchors", self.guide)

    # -- one query --------------------------------------------------------------------------------
    def hyper_at(self, params: GPParams, z: jax.Array) -> GPHyper:
        """Hyperparameters (n, d) for a normalised query z (d,): global, or of the nearest anchor."""
        if self.hyper_mode == "global":
            return params.hyper
        _, apos = knn(self.anchor_spec, params.anchor_index, z, 1)
        return jax.tree.map(lambda a: a[apos[0]], params.hyper)

    def neighbors(self, params: GPParams, z: jax.Array) -> tuple[jax.Array, jax.Array]:
        """The k nearest training inputs (k, d) of z (d,) and their normalised targets (k, n)."""
        _, pos = knn(self.index_spec, params.index, z, self.k)
        return params.index.points[pos], params.targets[pos]

    def centered(self, Y: jax.Array) -> tuple[jax.Array, jax.Array]:
        """Neighbour targets Y (k, n) less the local GP's prior mean, and that mean (n,): their mean with
        ``local_mean``; else Y itself and zeros (the normalised training set's mean)."""
        if not self.local_mean:
            return Y, jnp.zeros(Y.shape[-1], Y.dtype)
        mu = jnp.mean(Y, axis=0)
        return Y - mu, mu

    def _predict_z(self, params: GPParams, z: jax.Array) -> tuple[jax.Array, jax.Array]:
        X, Y = self.neighbors(params, z)
        Y, mu = self.centered(Y)
        h = self.hyper_at(params, z)

        def one(ls, sf, sn, y):
            # One query, one factorisation: the Cholesky factor of [[K, b], [b^T, c I]] with
            # b = [k(x*), y] holds L^-1 k(x*) and L^-1 y in its last two rows (the factor of K itself is
            # its leading block), so no triangular solve is needed (they cost as much as the
            # factorisation on the CPU). c only has to keep the trailing 2 x 2 block positive.
            k = X.shape[0]
            ks = se_kernel(ls, sf, z[None], X)[0]
            b = jnp.stack([ks, y], axis=1)
            K = se_kernel(ls, sf, X, X) + (jnp.exp(sn) + self.jitter) * jnp.eye(k, dtype=X.dtype)
            if self.solver == "blocked":
                q = inv_quad_form(K, b)  # [[ks K^-1 ks, ks K^-1 y], ...]
                vv, vw = q[0, 0], q[0, 1]
            else:
                A = jnp.block([[K, b], [b.T, _AUGMENT * jnp.eye(2, dtype=X.dtype)]])
                L = jnp.linalg.cholesky(A)
                v, w = L[k, :k], L[k + 1, :k]
                vv, vw = v @ v, v @ w
            return vw, jnp.maximum(jnp.exp(sf) - vv, 0.0) + jnp.exp(sn)

        mean, var = jax.vmap(one)(h.log_ls, h.log_sf2, h.log_sn2, Y.T)
        return mean + mu, var

    def predict(self, params: GPParams, x: jax.Array, u: jax.Array) -> tuple[jax.Array, jax.Array]:
        """(mean, var) of x_next, each (n,), for x (n,), u (m,); this query's own neighbours."""
        mean, var = self._predict_z(params, params.norm.inputs(x, u))
        return params.norm.next_state(x, mean, var)

    def guide_mean(self, params: GPParams, x: jax.Array, u: jax.Array) -> jax.Array:
        """A cheap estimate of the predictive mean of x_next (n,), for search guidance only.

        The posterior mean of the nearest anchor's local GP (its neighbours, hyperparameters and
        ``(K + sn2 I)^-1 y``, solved once in ``GuideCache``) at this query: no neighbour search over the
        data and no factorisation, about 20x cheaper than ``predict`` on the CPU. Equal to ``predict``'s
        mean at an anchor; elsewhere the query's own neighbourhood differs a little from its anchor's.
        The planner orders candidate actions with it; propagation never uses it. Without a cache (a
        "global" fit, or a checkpoint written before it existed) this is ``predict``'s mean.
        """
        if params.guide is None or self.hyper_mode != "anchors":
            return self.predict(params, x, u)[0]
        z = params.norm.inputs(x, u)
        a = knn(self.anchor_spec, params.anchor_index, z, 1)[1][0]
        X = params.index.points[params.guide.pos[a]]
        h = jax.tree.map(lambda v: v[a], params.hyper)
        mean = jax.vmap(lambda ls, sf, al: se_kernel(ls, sf, z[None], X)[0] @ al)(
            h.log_ls, h.log_sf2, params.guide.alpha[a]) + self.centered(params.targets[params.guide.pos[a]])[1]
        return params.norm.next_state(x, mean, jnp.zeros_like(mean))[0]

    def sample_next(self, params: GPParams, x, u, *, key, particle=0):
        mean, var = self.predict(params, x, u)
        return mean + jnp.sqrt(var) * jax.random.normal(key, mean.shape, mean.dtype)

    # -- a belief's particles ----------------------------------------------------------------------
    def predict_particles(self, params: GPParams, particles: jax.Array, u: jax.Array):
        """(M, n) means and variances of x_next for particles (M, n) under one action u (m,)."""
        if self.neighbor_mode == "mean":
            return self._predict_shared(params, particles, u)
        uu = jnp.broadcast_to(u, particles.shape[:-1] + u.shape[-1:])
        return row_map(lambda p, x, a: self.predict(p, x, a), self.chunk)(params, particles, uu)

    def sample_particles(self, params: GPParams, particles: jax.Array, u: jax.Array, *, key: jax.Array):
        """Eq. (4): x_next for every particle (M, n) under action u (m,), one call (BPP)."""
        mean, var = self.predict_particles(params, particles, u)
        return mean + jnp.sqrt(var) * jax.random.normal(key, mean.shape, mean.dtype)

    def _predict_shared(self, params: GPParams, particles: jax.Array, u: jax.Array):
        """The authors' shortcut: neighbours, hyperparameters and factors at the particles' mean."""
        zs = params.norm.inputs(particles, jnp.broadcast_to(u, particles.shape[:-1] + u.shape[-1:]))
        zbar = params.norm.inputs(jnp.mean(particles, axis=0), u)
        X, Y = self.neighbors(params, zbar)
        Y, mu = self.centered(Y)
        h = self.hyper_at(params, zbar)

        def one(ls, sf, sn, y):
            Li, beta = solve(factor(ls, sf, sn, X, self.jitter), y)
            return posterior(ls, sf, sn, X, Li, beta, zs)

        mean, var = jax.vmap(one)(h.log_ls, h.log_sf2, h.log_sn2, Y.T)  # (n, M)
        return params.norm.next_state(particles, mean.T + mu, var.T)


# --------------------------------------------------------------------------------------------------
# Fitting.
# --------------------------------------------------------------------------------------------------
def _bounds(min_noise_var: float):
    lo = GPHyper(jnp.log(1e-3), jnp.log(1e-4), jnp.log(min_noise_var))
    hi = GPHyper(jnp.log(1e3), jnp.log(1e2), jnp.log(1e1))
    return lo, hi


def optimize_hyper(h0: GPHyper, X: jax.Array, Y: jax.Array, *, steps: int, learning_rate: float, jitter: float,
                   min_noise_var: float, prior_std: float = 0.0, prior_mean: GPHyper | None = None):
    """Maximise the mean LML over neighbourhoods X (R, k, d), Y (R, k, n) from h0 (n, d) with Adam.

    Returns ``(h, lml_start, lml_end)``, the LMLs averaged per neighbourhood. A Gaussian prior of std
    ``prior_std`` (log space) around ``prior_mean`` is added when ``prior_std > 0``.
    """
    lo, hi = _bounds(min_noise_var)
    opt = optax.adam(learning_rate)

    def mean_lml(h):
        return jnp.mean(jax.vmap(lambda x, y: neighborhood_lml(h, x, y, jitter))(X, Y))

    def loss(h):
        val = -mean_lml(h)
        if prior_std > 0:
            sq = jax.tree.map(lambda a, b: jnp.sum((a - b) ** 2), h, prior_mean)
            val = val + 0.5 * sum(jax.tree.leaves(sq)) / prior_std**2
        return val / X.shape[1]

    def step(carry, _):
        h, s = carry
        g = jax.grad(loss)(h)
        g = jax.tree.map(lambda a: jnp.where(jnp.isfinite(a), a, 0.0), g)
        upd, s = opt.update(g, s, h)
        h = jax.tree.map(lambda a, l, u: jnp.clip(a, l, u), optax.apply_updates(h, upd), lo, hi)
        return (h, s), None

    start = mean_lml(h0)
    (h, _), _ = jax.lax.scan(step, (h0, opt.init(h0)), None, length=steps)
    return h, start, mean_lml(h)


_optimize = jax.jit(optimize_hyper, static_argnames=("steps", "learning_rate", "jitter", "min_noise_var",
                                                       "prior_std"))


def _optimize_anchor_chunk(h0, X, Y, prior, *, steps, learning_rate, jitter, min_noise_var, prior_std):
    """Per-anchor fits of one chunk: ``(h, lml_start, lml_end, lml_at_h0)``, one entry per anchor."""

    def one(x, y):
        # Start each anchor from the global fit with its noise set to the spread of its neighbours'
        # targets (the mean is nearly constant over a neighbourhood): far fewer steps are needed.
        start = h0.replace(log_sn2=jnp.log(jnp.clip(jnp.var(y, axis=0), min_noise_var, 10.0)))
        h, l0, l1 = optimize_hyper(start, x[None], y[None], steps=steps, learning_rate=learning_rate, jitter=jitter,
                                   min_noise_var=min_noise_var, prior_std=prior_std, prior_mean=prior)
        return h, l0, l1, neighborhood_lml(h0, x, y, jitter)

    return jax.vmap(one)(X, Y)


_optimize_anchors = jax.jit(_optimize_anchor_chunk, static_argnames=("steps", "learning_rate", "jitter",
                                                                      "min_noise_var", "prior_std"))


@functools.partial(jax.jit, static_argnums=(0, 1))
def _gather_neighbors(spec: IndexSpec, k: int, index: NeighborIndex, targets: jax.Array, z: jax.Array):
    pos = knn(spec, index, z, k)[1]
    return index.points[pos], targets[pos]


def _neighborhoods(model: LocalGP, params: GPParams, centers: np.ndarray, chunk: int = 2048):
    """(R, k, d) inputs and (R, k, n) targets of the k nearest neighbours of each centre (less
    their local prior mean, ``LocalGP.centered``).

    One jitted search (cached on the index's static spec and k) for every call of a fit.
    """
    Xs, Ys = [], []
    for i in range(0, len(centers), chunk):
        X, Y = _gather_neighbors(model.index_spec, model.k, params.index, params.targets,
                                 jnp.asarray(centers[i:i + chunk]))
        Xs.append(X)
        Ys.append(jax.vmap(model.centered)(Y)[0])  # the fit sees what prediction does
    return jnp.concatenate(Xs), jnp.concatenate(Ys)


@functools.partial(jax.jit, static_argnums=(0, 2))
def _solve_anchors(model: LocalGP, params: GPParams, chunk: int) -> GuideCache:
    """Each anchor's k neighbour positions (A, k) and ``(K + sn2 I)^-1 y`` (A, n, k) with its hyper."""

    def one(p: GPParams, z, log_ls, log_sf2, log_sn2):
        pos = knn(model.index_spec, p.index, z, model.k)[1]
        X, Y = p.index.points[pos], p.targets[pos]
        Y = model.centered(Y)[0]
        alpha = jax.vmap(lambda ls, sf, sn, y: jax.scipy.linalg.cho_solve(
            (factor(ls, sf, sn, X, model.jitter), True), y))(log_ls, log_sf2, log_sn2, Y.T)
        return pos.astype(jnp.int32), alpha

    h = params.hyper
    return GuideCache(*row_map(one, chunk)(params, params.anchor_index.points, h.log_ls, h.log_sf2, h.log_sn2))


def with_guide(model: LocalGP, params: GPParams, chunk: int = 1024) -> tuple[LocalGP, GPParams]:
    """``(model, params)`` with each anchor's local GP solved once (``GuideCache``), for
    ``LocalGP.guide_mean``. "anchors" mode only; other models are returned unchanged."""
    if model.hyper_mode != "anchors":
        return model, params
    cache = _solve_anchors(model, params.replace(guide=None), chunk)
    return dataclasses.replace(model, guide=True), params.replace(guide=cache)


def fit_gp(batch: TransitionBatch, cfg: GPConfig | dict | None = None, *, key: jax.Array,
           progress: bool = True) -> tuple[LocalGP, GPParams, dict[str, Any]]:
    """Build a local GP from transitions and fit its hyperparameters.

    batch: a ``TransitionBatch`` (numpy or jax arrays) of N >= k transitions. Returns
    ``(model, params, info)``; info holds the marginal likelihoods before and after fitting and timings.
    """
    cfg = as_config(cfg, GPConfig, "gp")
    b = check_batch(batch, "gp")
    if not cfg.use_failed:
        keep = ~b.failed
        b = type(b)(**{f.name: getattr(b, f.name)[keep] for f in dataclasses.fields(b)})
    n_rows, n = b.x.shape
    m = b.u.shape[1]
    if cfg.k > n_rows:
        raise ModelInputError(f"gp: k = {cfg.k} neighbours requested but the training set has only "
                              f"N = {n_rows} transitions")
    t0 = time.monotonic()
    norm = Normalizer.fit(b.x, b.u, b.x_next - b.x)
    dtype = norm.in_mean.dtype
    z = np.asarray((np.concatenate([b.x, b.u], 1) - np.asarray(norm.in_mean)) / np.asarray(norm.in_std), dtype)
    y = np.asarray((b.x_next - b.x - np.asarray(norm.out_mean)) / np.asarray(norm.out_std), dtype)
    spec, index = build_index(z, cfg.k, kind=cfg.search, cell_quantile=cfg.cell_quantile,
                              query_block=cfg.query_block)
    targets = jnp.asarray(y[np.asarray(index.order)])
    d = n + m
    h0 = GPHyper(jnp.full((n, d), math.log(cfg.init_lengthscale), dtype),
                 jnp.full((n,), math.log(cfg.init_signal_var), dtype),
                 jnp.full((n,), math.log(cfg.init_noise_var), dtype))
    model = LocalGP(n=n, m=m, index_spec=spec, k=cfg.k, hyper_mode="global", neighbor_mode=cfg.neighbor_mode,
                    jitter=cfg.jitter, chunk=cfg.chunk, solver=cfg.solver, local_mean=cfg.local_mean)
    params = GPParams(norm, index, targets, h0)
    info: dict[str, Any] = dict(n_train=n_rows, index=spec.to_dict(), build_s=round(time.monotonic() - t0, 3))

    k_fit, k_anchor = jax.random.split(key)
    rng = np.random.default_rng(int(jax.random.randint(k_fit, (), 0, 2**31 - 1)))
    centers = z[rng.choice(n_rows, size=min(cfg.fit_neighborhoods, n_rows), replace=False)]
    t1 = time.monotonic()
    if cfg.hyper_mode == "anchors":
        # Compile the per-anchor program on a second thread while the global fit compiles and runs:
        # XLA compiles on one core, and the two programs are about a third of the fit on a 2-core CPU.
        chunk = min(cfg.anchor_chunk, n_rows, cfg.num_anchors)
        pool = concurrent.futures.ThreadPoolExecutor(1)
        shapes = (jax.ShapeDtypeStruct((chunk, cfg.k, d), dtype), jax.ShapeDtypeStruct((chunk, cfg.k, n), dtype))
        anchor_program = pool.submit(
            lambda: _optimize_anchors.lower(h0, *shapes, h0, steps=cfg.anchor_steps,
                                            learning_rate=cfg.anchor_learning_rate, jitter=cfg.jitter,
                                            min_noise_var=cfg.min_noise_var,
                                            prior_std=cfg.anchor_prior_std).compile())
    X, Y = _neighborhoods(model, params, centers)
    hg, lml0, lml1 = _optimize(h0, X, Y, steps=cfg.fit_steps, learning_rate=cfg.learning_rate, jitter=cfg.jitter,
                               min_noise_var=cfg.min_noise_var, prior_std=0.0)
    params = params.replace(hyper=hg)
    info["global"] = dict(neighborhoods=len(centers), steps=cfg.fit_steps, lml_start=float(lml0),
                          lml_end=float(lml1), fit_s=round(time.monotonic() - t1, 3),
                          lengthscale=np.exp(np.asarray(hg.log_ls)).tolist(),
                          signal_var=np.exp(np.asarray(hg.log_sf2)).tolist(),
                          noise_var=np.exp(np.asarray(hg.log_sn2)).tolist())
    if cfg.hyper_mode == "anchors":
        t2 = time.monotonic()
        rng_a = np.random.default_rng(int(jax.random.randint(k_anchor, (), 0, 2**31 - 1)))
        a_rows = rng_a.choice(n_rows, size=min(cfg.num_anchors, n_rows), replace=False)
        a_spec, a_index = build_index(z[a_rows], 1, kind=cfg.search, cell_quantile=0.99,
                                      query_block=cfg.query_block)
        a_z = np.asarray(a_index.points)
        compiled = anchor_program.result()
        hs, before, after, at_global = [], [], [], []
        from tqdm.auto import tqdm

        bar = tqdm(total=len(a_z), desc="gp anchors", unit="anchor", disable=not progress, dynamic_ncols=True)
        for i in range(0, len(a_z), chunk):
            rows = a_z[i:i + chunk]
            n_real = len(rows)
            if n_real < chunk:  # pad the last chunk: one compiled program for every chunk
                rows = np.concatenate([rows, np.repeat(rows[:1], chunk - n_real, axis=0)])
            Xa, Ya = _neighborhoods(model, params, rows)
            h, l0, l1, lg = compiled(hg, Xa, Ya, hg)
            hs.append(jax.tree.map(lambda a, n=n_real: a[:n], h))
            before.append(np.asarray(l0)[:n_real])
            at_global.append(np.asarray(lg)[:n_real])
            after.append(np.asarray(l1)[:n_real])
            bar.update(n_real)
            bar.set_postfix(lml=f"{np.mean(np.concatenate(after)):.3f}")
        bar.close()
        pool.shutdown()
        h_all = jax.tree.map(lambda *a: jnp.concatenate(a), *hs)
        params = params.replace(hyper=h_all, anchor_index=a_index)
        model = dataclasses.replace(model, hyper_mode="anchors", anchor_spec=a_spec)
        t3 = time.monotonic()
        model, params = with_guide(model, params)
        info["guide_s"] = round(time.monotonic() - t3, 3)
        before, after = np.concatenate(before), np.concatenate(after)
        info["anchors"] = dict(anchors=len(a_z), steps=cfg.anchor_steps, lml_start=float(before.mean()),
                               lml_global=float(np.concatenate(at_global).mean()),
                               lml_end=float(after.mean()), fit_s=round(time.monotonic() - t2, 3),
                               noise_var_quantiles=np.quantile(np.exp(np.asarray(h_all.log_sn2)), [0.05, 0.5, 0.95],
                                                               axis=0).tolist())
    info["fit_s"] = round(time.monotonic() - t0, 3)
    return model, params, info

"""Bayesian neural network transition models (Sec. 4.1.2): MC-dropout and a deep ensemble, in flax.

Both are ReLU MLPs (default 2 x 200) on normalised inputs (x, u) predicting the normalised state
change with a heteroscedastic Gaussian head (mean and log-variance, the log-variance softly bounded),
trained by Gaussian negative log likelihood with optax.

- ``DropoutBNN``: dropout stays on at prediction. ``sampling="step"`` (the default): every particle
  draws a fresh mask at every step; ``"trajectory"``: particle i keeps one mask for the whole plan
  (PETS's trajectory sampling), so that a particle is one sampled network rather than a fresh one per step;
  ``"mean"``: no mask (the network's deterministic weight-scaled output), only the noise head's noise.
- ``EnsembleBNN``: E members stored as stacked parameters (leading member axis) and trained in one
  vmapped step; ``sampling="trajectory"`` (the default): particle i uses member i mod E throughout
  (PETS); ``"step"``: a member drawn afresh per particle and step; ``"mean"``: the members' mean with
  the noise of their mean variance.

Multi-step beliefs of the two sampling schemes are measured against the true hand by
``experiments/hand/belief_spread.py`` (docs/hand.md); ``with_sampling`` switches a loaded model.

``predict`` returns the total predictive moments of the mixture over masks or members:
mean = E[mu], var = E[sigma^2] + Var[mu].
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from beliefjax.models.base import TransitionModel
from beliefjax.models.common import ModelDims, ModelInputError, Normalizer, as_config, check_batch, holdout_split
from beliefjax.models.training import MLP, TrainConfig, dropout_seed
from beliefjax.models.training import fit as train_fit
from beliefjax.types import TransitionBatch

MIN_LOGVAR, MAX_LOGVAR = -16.0, 3.0
SAMPLING = ("step", "trajectory", "mean")
TRAJECTORY_MASK_SEED = 0x7A5  # particle i's fixed dropout mask under sampling="trajectory": fold_in(key(seed), i)


@dataclasses.dataclass(frozen=True)
class BNNConfig:
    """hidden: layer widths; dropout: rate (MC-dropout only); members: E of an ensemble;
    num_moment_samples: dropout masks averaged by ``predict``; calibrate: fit the noise-variance factor
    on the validation rows (``fit_var_scale``); None: for MC-dropout only, whose noise head is trained
    under dropout (ensemble members are not, and need no correction); horizon: H > 0 also fits the
    factor on the noise that particle propagation samples so that H-step particle predictions of the
    validation episodes score best (``fit_horizon_scale``; 0: off); train: optimiser schedule."""

    hidden: tuple[int, ...] = (200, 200)
    dropout: float = 0.05
    members: int = 5
    num_moment_samples: int = 64
    use_failed: bool = True
    calibrate: bool | None = None
    horizon: int = 0
    train: TrainConfig = TrainConfig()

    def __post_init__(self):
        object.__setattr__(self, "hidden", tuple(int(h) for h in self.hidden))
        if isinstance(self.train, dict):
            object.__setattr__(self, "train", as_config(self.train, TrainConfig, "bnn.train"))
        if not 0.0 <= self.dropout < 1.0:
            raise ModelInputError(f"bnn: dropout = {self.dropout} must lie in [0, 1)")
        for name in ("members", "num_moment_samples"):
            v = getattr(self, name)
            if not isinstance(v, int) or v <= 0:
                raise ModelInputError(f"bnn: {name} = {v!r} must be a positive integer")
        if not isinstance(self.horizon, int) or isinstance(self.horizon, bool) or self.horizon < 0:
            raise ModelInputError(f"bnn: horizon = {self.horizon!r} must be an integer >= 0 (0: off)")


@struct.dataclass
class BNNParams:
    """norm: normalisation; net: flax MLP parameters (stacked along a leading member axis for an ensemble);
    log_var_scale: (n,) log factor on the noise head's variance, fitted on validation data (0: none);
    sample_log_scale: (n,) a further log factor on the variance of the noise that ``sample_next`` /
    ``sample_particles`` draw (particle propagation), fitted over a horizon (``fit_horizon_scale``);
    None: none (``predict``, the one-step moments, never uses it)."""

    norm: Normalizer
    net: Any
    log_var_scale: jax.Array
    sample_log_scale: jax.Array | None = None

    def sample_logvar(self, lv: jax.Array) -> jax.Array:
        """The log-variance of the noise a sample draws, from the noise head's ``lv``."""
        lv = lv + self.log_var_scale
        return lv if self.sample_log_scale is None else lv + self.sample_log_scale


def bounded_logvar(raw: jax.Array) -> jax.Array:
    """Soft bounds on the predicted log-variance (as PETS), so that the NLL cannot run away."""
    lv = MAX_LOGVAR - jax.nn.softplus(MAX_LOGVAR - raw)
    return MIN_LOGVAR + jax.nn.softplus(lv - MIN_LOGVAR)


def gaussian_nll(mean: jax.Array, logvar: jax.Array, y: jax.Array) -> jax.Array:
    """Mean over rows of the Gaussian NLL summed over output dimensions (constant dropped)."""
    return jnp.mean(jnp.sum(0.5 * (logvar + (y - mean) ** 2 * jnp.exp(-logvar)), axis=-1))


class _NetModel(ModelDims, TransitionModel):
    """Shared plumbing of the two network models."""

    n: int
    m: int
    hidden: tuple[int, ...]

    def net(self) -> MLP:
        return MLP(self.hidden, 2 * self.n, getattr(self, "dropout", 0.0))

    def head(self, net_params: Any, z: jax.Array, key: jax.Array | None) -> tuple[jax.Array, jax.Array]:
        """Normalised (mean, logvar) of the state change at z (..., d); dropout on iff ``key`` is given
        (a fresh mask for every row of z)."""
        seed = None if key is None else dropout_seed(key, z.shape[:-1])
        out = self.net().apply(net_params, z, seed)
        return out[..., : self.n], bounded_logvar(out[..., self.n:])

    def static_config(self) -> dict[str, Any]:
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        d["hidden"] = list(self.hidden)
        return d

    def with_sampling(self, sampling: str):
        """This model with particle sampling ``"step"`` (a fresh dropout mask or ensemble member per
        particle and step) or ``"trajectory"`` (one per particle for the whole plan)."""
        if sampling not in SAMPLING:
            raise ModelInputError(f"{self.model_type}: sampling = {sampling!r} is not one of {SAMPLING}")
        return dataclasses.replace(self, sampling=sampling)

    @classmethod
    def from_static_config(cls, d: dict[str, Any]):
        d = dict(d)
        d["hidden"] = tuple(d["hidden"])
        return cls(**d)

    def params_template(self) -> BNNParams:
        return BNNParams(Normalizer.template(), None, None, None)


@dataclasses.dataclass(frozen=True)
class DropoutBNN(_NetModel):
    n: int
    m: int
    hidden: tuple[int, ...] = (200, 200)
    dropout: float = 0.05
    num_moment_samples: int = 64
    sampling: str = "step"

    model_type: ClassVar[str] = "bnn"

    def predict(self, params: BNNParams, x, u):
        """Mixture moments over ``num_moment_samples`` dropout masks (fixed keys: deterministic)."""
        z = params.norm.inputs(x, u)
        keys = jax.random.split(jax.random.key(0), self.num_moment_samples)
        mu, lv = jax.vmap(lambda k: self.head(params.net, z, k))(keys)
        lv = lv + params.log_var_scale
        mean = jnp.mean(mu, 0)
        var = jnp.mean(jnp.exp(lv), 0) + jnp.var(mu, 0)
        return params.norm.next_state(x, mean, var)

    def sample_next(self, params: BNNParams, x, u, *, key, particle=0):
        k_mask, k_noise = jax.random.split(key)
        if self.sampling == "trajectory":
            k_mask = jax.random.fold_in(jax.random.key(TRAJECTORY_MASK_SEED), jnp.asarray(particle, jnp.uint32))
        elif self.sampling == "mean":
            k_mask = None
        mu, lv = self.head(params.net, params.norm.inputs(x, u), k_mask)
        lv = params.sample_logvar(lv)
        delta = mu + jnp.exp(0.5 * lv) * jax.random.normal(k_noise, mu.shape, mu.dtype)
        return params.norm.next_state(x, delta, jnp.zeros_like(delta))[0]


@dataclasses.dataclass(frozen=True)
class EnsembleBNN(_NetModel):
    n: int
    m: int
    hidden: tuple[int, ...] = (200, 200)
    members: int = 5
    sampling: str = "trajectory"

    model_type: ClassVar[str] = "ensemble"

    def member_heads(self, params: BNNParams, z: jax.Array):
        """(E, ..., n) means and (calibrated) noise log-variances of every member at z (..., d)."""
        mu, lv = jax.vmap(lambda p: self.head(p, z, None))(params.net)
        return mu, lv + params.log_var_scale

    def predict(self, params: BNNParams, x, u):
        mu, lv = self.member_heads(params, params.norm.inputs(x, u))
        mean = jnp.mean(mu, 0)
        var = jnp.mean(jnp.exp(lv), 0) + jnp.var(mu, 0)
        return params.norm.next_state(x, mean, var)

    def sample_next(self, params: BNNParams, x, u, *, key, particle=0):
        if self.sampling == "mean":
            mu, lv = jax.vmap(lambda p: self.head(p, params.norm.inputs(x, u), None))(params.net)
            mu, lv = jnp.mean(mu, 0), params.sample_logvar(jnp.log(jnp.mean(jnp.exp(lv), 0)))
            delta = mu + jnp.exp(0.5 * lv) * jax.random.normal(key, mu.shape, mu.dtype)
            return params.norm.next_state(x, delta, jnp.zeros_like(delta))[0]
        if self.sampling == "step":
            key, k_member = jax.random.split(key)
            member = jax.random.randint(k_member, (), 0, self.members)
        else:
            member = jnp.asarray(particle) % self.members
        net = jax.tree.map(lambda a: a[member], params.net)
        mu, lv = self.head(net, params.norm.inputs(x, u), None)
        lv = params.sample_logvar(lv)
        delta = mu + jnp.exp(0.5 * lv) * jax.random.normal(key, mu.shape, mu.dtype)
        return params.norm.next_state(x, delta, jnp.zeros_like(delta))[0]

    def sample_particles(self, params: BNNParams, particles: jax.Array, u: jax.Array, *, key: jax.Array):
        """Particle i through member i mod E, without copying member weights per particle: the
        particles are grouped by member and each member runs once on its group. (``sampling="step"``:
        every member on every particle, one member's output taken per particle at random.)"""
        m_count, e = particles.shape[0], self.members
        if self.sampling == "mean":
            return super().sample_particles(params, particles, u, key=key)
        if self.sampling == "step":
            k_noise, k_member = jax.random.split(key)
            z = params.norm.inputs(particles, jnp.broadcast_to(u, particles.shape[:-1] + u.shape[-1:]))
            mu, lv = jax.vmap(lambda p: self.head(p, z, None))(params.net)  # (E, M, n)
            pick = jax.random.randint(k_member, (m_count,), 0, e)
            mu, lv = mu[pick, jnp.arange(m_count)], params.sample_logvar(lv[pick, jnp.arange(m_count)])
            delta = mu + jnp.exp(0.5 * lv) * jax.random.normal(k_noise, mu.shape, mu.dtype)
            return params.norm.next_state(particles, delta, jnp.zeros_like(delta))[0]
        groups = -(-m_count // e)
        pad = groups * e - m_count
        xs = jnp.concatenate([particles, jnp.broadcast_to(particles[:1], (pad, self.n))]) if pad else particles
        xs = xs.reshape(groups, e, self.n).swapaxes(0, 1)  # (E, G, n): row i*E + j -> member j
        z = params.norm.inputs(xs, jnp.broadcast_to(u, xs.shape[:-1] + u.shape[-1:]))
        mu, lv = jax.vmap(lambda p, zz: self.head(p, zz, None))(params.net, z)
        lv = params.sample_logvar(lv)
        eps = jax.random.normal(key, (groups * e, self.n), mu.dtype).reshape(groups, e, self.n).swapaxes(0, 1)
        delta = mu + jnp.exp(0.5 * lv) * eps
        out = params.norm.next_state(xs, delta, jnp.zeros_like(delta))[0]
        return out.swapaxes(0, 1).reshape(groups * e, self.n)[:m_count]


def fit_var_scale(mu: np.ndarray, logvar: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Log factor c (n,) on the noise variance minimising the validation NLL of the mixture predictive
    N(E[mu], c E[sigma^2] + Var[mu]); mu, logvar: (S, N, n) per mask or member, y: (N, n).

    MC-dropout's noise head is trained under dropout, so its variance already absorbs part of the
    spread of the masked means; adding Var[mu] again at prediction counts it twice. This one number
    per output (temperature-style recalibration on held-out validation rows) undoes that.
    """
    mu, logvar, y = (np.asarray(a, np.float64) for a in (mu, logvar, y))
    a, b = np.exp(logvar).mean(0), mu.var(0)
    r2 = (y - mu.mean(0)) ** 2
    grid = np.linspace(-4.0, 4.0, 801)
    out = np.zeros(y.shape[1])
    for j in range(y.shape[1]):
        v = np.exp(grid)[:, None] * a[None, :, j] + b[None, :, j]
        out[j] = grid[np.argmin(np.mean(np.log(v) + r2[None, :, j] / v, axis=1))]
    return out


HORIZON_GRID = (1.5, 1.0, 0.7, 0.5, 0.35, 0.25, 0.18, 0.12, 0.08, 0.05)  # noise sd factors searched


def horizon_segments(batch: TransitionBatch, horizon: int, count: int, seed: int = 0):
    """Up to ``count`` windows of ``horizon`` consecutive steps of one episode with no failure:
    ``(x0 (S, n), u (S, H, m), x_next (S, H, n))``, as numpy arrays (S = 0 when none exists)."""
    b = batch
    order = np.lexsort((np.asarray(b.step), np.asarray(b.episode)))
    ep, st = np.asarray(b.episode)[order], np.asarray(b.step)[order]
    failed = np.asarray(b.failed)[order].astype(np.int64)
    idx = np.arange(max(len(order) - horizon + 1, 0))
    ok = (ep[idx + horizon - 1] == ep[idx]) & (st[idx + horizon - 1] - st[idx] == horizon - 1)
    cf = np.concatenate([[0], np.cumsum(failed)])
    ok &= (cf[idx + horizon] - cf[idx]) == 0
    good = idx[ok]
    starts = np.random.default_rng(seed).choice(good, size=min(count, len(good)), replace=False)
    rows = order[np.sort(starts)[:, None] + np.arange(horizon)]
    x, u, xn = (np.asarray(a) for a in (b.x, b.u, b.x_next))
    return x[rows[:, 0]], u[rows], xn[rows]


def fit_horizon_scale(model: TransitionModel, params: BNNParams, batch: TransitionBatch, horizon: int, *,
                      key: jax.Array, segments: int = 256, particles: int = 64,
                      grid: tuple[float, ...] = HORIZON_GRID) -> tuple[BNNParams, dict[str, Any]]:
    """``params`` with ``sample_log_scale`` set to the noise factor of ``grid`` whose particle predictions
    of ``segments`` windows of ``horizon`` steps of ``batch`` (validation episodes) score best, and a report.

    Each window starts ``particles`` particles at its first recorded state and propagates them with
    ``sample_particles`` through the recorded actions; the score is the Gaussian negative log likelihood
    of the recorded states under the particles' mean and variance, per dimension in the units of the
    state change's spread, averaged over windows, steps 1..H and dimensions. One-step noise that is
    calibrated can still make beliefs spread far faster than the system does over many steps (a hand's
    fingers hold the object where a model's independent per-step noise lets particles wander); this
    factor calibrates the propagated belief instead, at the horizon plans need. ``predict`` is unchanged.
    """
    x0, u, y = horizon_segments(batch, horizon, segments)
    if len(x0) == 0:
        raise ModelInputError(f"horizon calibration: no window of {horizon} steps without a failure in the "
                              f"{len(batch)} validation rows; lower horizon")
    scale2 = jnp.square(params.norm.out_std) * 1e-6  # a floor on the particles' variance
    x0, u, y = (jnp.asarray(a, params.norm.in_mean.dtype) for a in (x0, u, y))

    @jax.jit
    def score(log_scale):
        p = params.replace(sample_log_scale=jnp.full((model.n,), log_scale, params.norm.in_mean.dtype))
        start = jnp.broadcast_to(x0[:, None, :], (x0.shape[0], particles, model.n))

        def body(x, inp):
            uk, yk, k = inp
            keys = jax.random.split(k, x.shape[0])
            x = jax.vmap(lambda xs, us, kk: model.sample_particles(p, xs, us, key=kk))(x, uk, keys)
            mean, var = jnp.mean(x, 1), jnp.var(x, 1) + scale2
            nll = 0.5 * (jnp.log(var / jnp.square(params.norm.out_std)) + jnp.square(yk - mean) / var)
            return x, jnp.mean(jnp.where(jnp.isfinite(nll), nll, 1e6))

        _, per_step = jax.lax.scan(body, start, (u.swapaxes(0, 1), y.swapaxes(0, 1), jax.random.split(key, horizon)))
        return jnp.mean(per_step)

    scores = [float(score(2.0 * np.log(g))) for g in grid]
    best = int(np.argmin(scores))
    out = params.replace(sample_log_scale=jnp.full((model.n,), 2.0 * np.log(grid[best]), params.norm.in_mean.dtype))
    return out, dict(horizon=horizon, segments=int(len(x0)), particles=particles, noise_sd_factor=grid[best],
                     scores={str(g): round(sc, 4) for g, sc in zip(grid, scores)})


def _prepare(batch: TransitionBatch, cfg: BNNConfig, what: str):
    b = check_batch(batch, what, min_rows=2)
    if not cfg.use_failed:
        b = b.replace(**{f.name: getattr(b, f.name)[~b.failed] for f in dataclasses.fields(b)})
    tr, va = holdout_split(b, cfg.train.val_fraction, seed=1)
    norm = Normalizer.fit(tr.x, tr.u, tr.x_next - tr.x)

    def arrays(t):
        return dict(z=np.asarray(norm.inputs(t.x, t.u)), y=np.asarray(norm.targets(t.x, t.x_next)))

    return b, norm, arrays(tr), arrays(va), va


def fit_bnn(batch: TransitionBatch, cfg: BNNConfig | dict | None = None, *, key: jax.Array,
            progress: bool = True) -> tuple[DropoutBNN, BNNParams, dict[str, Any]]:
    """Train an MC-dropout BNN; returns ``(model, params, info)``."""
    cfg = as_config(cfg, BNNConfig, "bnn")
    b, norm, tr, va, va_batch = _prepare(batch, cfg, "bnn")
    model = DropoutBNN(n=b.x.shape[1], m=b.u.shape[1], hidden=cfg.hidden, dropout=cfg.dropout,
                       num_moment_samples=cfg.num_moment_samples)
    k_init, k_train = jax.random.split(key)
    net = model.net().init(k_init, jnp.zeros((1, model.n + model.m), norm.in_mean.dtype))

    def loss_fn(p, batch, k):
        mu, lv = model.head(p, batch["z"], k)
        return gaussian_nll(mu, lv, batch["y"])

    best, history = train_fit(net, loss_fn, tr, va, cfg.train, key=k_train, desc="bnn", progress=progress)
    scale = np.zeros(model.n)
    if cfg.calibrate or cfg.calibrate is None:
        zv = jnp.asarray(va["z"][: cfg.train.val_max])
        keys = jax.random.split(jax.random.fold_in(key, 7), 32)
        mu, lv = jax.jit(jax.vmap(lambda k: model.head(best, zv, k)))(keys)
        scale = fit_var_scale(mu, lv, va["y"][: cfg.train.val_max])
    params = BNNParams(norm, best, jnp.asarray(scale, norm.in_mean.dtype))
    return model, *_horizon(model, params, va_batch, cfg, key, dict(n_train=len(tr["z"]), n_val=len(va["z"]),
                                                                    history=history, var_scale=np.exp(scale).tolist()))


def _horizon(model, params, va_batch, cfg: BNNConfig, key, info: dict) -> tuple[BNNParams, dict[str, Any]]:
    if not cfg.horizon:
        return params, info
    params, rep = fit_horizon_scale(model, params, va_batch, cfg.horizon, key=jax.random.fold_in(key, 11))
    return params, dict(info, horizon_calibration=rep)


def fit_ensemble(batch: TransitionBatch, cfg: BNNConfig | dict | None = None, *, key: jax.Array,
                 progress: bool = True) -> tuple[EnsembleBNN, BNNParams, dict[str, Any]]:
    """Train a deep ensemble of ``cfg.members`` networks in one vmapped step; ``(model, params, info)``."""
    cfg = as_config(cfg, BNNConfig, "ensemble")
    b, norm, tr, va, va_batch = _prepare(batch, cfg, "ensemble")
    model = EnsembleBNN(n=b.x.shape[1], m=b.u.shape[1], hidden=cfg.hidden, members=cfg.members)
    k_init, k_train = jax.random.split(key)
    dummy = jnp.zeros((1, model.n + model.m), norm.in_mean.dtype)
    net = jax.vmap(lambda k: model.net().init(k, dummy))(jax.random.split(k_init, cfg.members))

    def loss_fn(p, batch, _k):
        mu, lv = model.head(p, batch["z"], None)
        return gaussian_nll(mu, lv, batch["y"])

    best, history = train_fit(net, loss_fn, tr, va, cfg.train, key=k_train, members=cfg.members, desc="ensemble",
                              progress=progress)
    scale = np.zeros(model.n)
    if cfg.calibrate:
        zv = jnp.asarray(va["z"][: cfg.train.val_max])
        mu, lv = jax.jit(jax.vmap(lambda p: model.head(p, zv, None)))(best)
        scale = fit_var_scale(mu, lv, va["y"][: cfg.train.val_max])
    params = BNNParams(norm, best, jnp.asarray(scale, norm.in_mean.dtype))
    return model, *_horizon(model, params, va_batch, cfg, key, dict(n_train=len(tr["z"]), n_val=len(va["z"]),
                                                                    history=history, var_scale=np.exp(scale).tolist()))


def finetune_multistep(model: DropoutBNN | EnsembleBNN, params: BNNParams, batch: TransitionBatch, *, horizon: int,
                       train: TrainConfig | dict | None = None, weight: float = 1.0, windows: int = 200_000,
                       key: jax.Array, progress: bool = True) -> tuple[BNNParams, dict[str, Any]]:
    """``params`` fine-tuned so that the network's deterministic multi-step predictions follow recorded
    episodes, and a report.

    The loss on windows of ``horizon`` steps without a failure (``horizon_segments``; the training episodes
    of the split the fit used, ``holdout_split(..., seed=1)``): the one-step Gaussian NLL of every step
    of the window (dropout on, teacher-forced, as the fit), plus ``weight`` times the mean squared error of
    the rollout of the deterministic mean (no dropout; the ensemble: each member its own) against the
    recorded states, in units of the states' spread. A model whose one-step errors are calibrated can still
    drift over many steps (docs/hand.md, "The belief against the true hand"); this trains against the
    drift. Early stopping on the same loss over the validation episodes' windows.
    """
    cfg = as_config(train, TrainConfig, "multistep.train")
    if not isinstance(horizon, int) or horizon < 2:
        raise ModelInputError(f"multistep: horizon = {horizon!r} must be an integer >= 2")
    b = check_batch(batch, "multistep", state_dim=model.n, action_dim=model.m, min_rows=2)
    tr, va = holdout_split(b, cfg.val_fraction, seed=1)

    def windows_of(part, count, seed):
        x0, u, y = horizon_segments(part, horizon, count, seed)
        if len(x0) == 0:
            raise ModelInputError(f"multistep: no window of {horizon} steps without a failure in {len(part)} rows")
        return dict(x0=x0.astype(np.float32), u=u.astype(np.float32), y=y.astype(np.float32))

    dtr, dva = windows_of(tr, windows, 0), windows_of(va, cfg.val_max, 1)
    norm = params.norm
    x_scale = norm.in_std[: model.n]
    ensemble = isinstance(model, EnsembleBNN)

    def rollout(net, w):  # (S, H, n): the deterministic mean's states along each window (one member's net)
        def step(x, u):
            m, _ = model.head(net, norm.inputs(x, u), None)
            x = norm.next_state(x, m, m)[0]
            return x, x

        return jax.lax.scan(step, w["x0"], w["u"].swapaxes(0, 1))[1].swapaxes(0, 1)

    def loss_fn(net, w, k):
        prev = jnp.concatenate([w["x0"][:, None], w["y"][:, :-1]], axis=1)  # recorded x_t of each step
        mu, lv = model.head(net, norm.inputs(prev, w["u"]), None if ensemble else k)
        nll = gaussian_nll(mu.reshape(-1, model.n), lv.reshape(-1, model.n),
                           norm.targets(prev, w["y"]).reshape(-1, model.n))
        return nll + weight * jnp.mean(jnp.square((rollout(net, w) - w["y"]) / x_scale))

    def rollout_error(net, w):  # (n,) the deterministic rollout's RMS error at the windows' last step
        def one(n_):
            return jnp.sqrt(jnp.mean(jnp.square(rollout(n_, w)[:, -1] - w["y"][:, -1]), axis=0))

        return jnp.mean(jax.vmap(one)(net), 0) if ensemble else one(net)

    vw = {k: jnp.asarray(v[: cfg.val_max]) for k, v in dva.items()}
    before = np.asarray(jax.jit(rollout_error)(params.net, vw))
    net, history = train_fit(params.net, loss_fn, dtr, dva, cfg, key=key, members=model.members if ensemble else None,
                             desc="multistep", progress=progress)
    after = np.asarray(jax.jit(rollout_error)(net, vw))
    return params.replace(net=net), dict(horizon=horizon, weight=weight, windows=len(dtr["x0"]),
                                         val_windows=len(dva["x0"]), history=history,
                                         val_final_rms_before=before.tolist(), val_final_rms_after=after.tolist())

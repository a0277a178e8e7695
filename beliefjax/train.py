"""Train a learned model on a collected dataset and write its checkpoint and held-out report.

    python -m beliefjax.train model=gp data=/work/data/point2d out=/work/runs/models/gp [seed=0]
    python -m beliefjax.train model=bnn|ensemble|classifier data=... out=... [model.train.max_epochs=10]

Writes into ``out``: ``model.msgpack`` (checkpoint, ``beliefjax.models.load``), ``report.json`` (held-out
RMSE, NLL and 1/2-sigma coverage per output dimension, or AUC and Brier score), ``report.png`` and
``config.json`` (the resolved config). The held-out set is a random ``holdout`` fraction of whole
episodes, never seen in training. ``train_model`` and ``evaluate`` are the library entry points.
"""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from beliefjax import data
from beliefjax.io import jsonable
from beliefjax.models import checkpoint
from beliefjax.models.common import ModelInputError, holdout_split, take
from beliefjax.models.metrics import classifier_report, gaussian_report
from beliefjax.types import TransitionBatch

MODEL_TYPES = ("gp", "bnn", "ensemble", "classifier")


def _fitter(model_type: str):
    from beliefjax.models import fit_bnn, fit_classifier, fit_ensemble, fit_gp

    return dict(gp=fit_gp, bnn=fit_bnn, ensemble=fit_ensemble, classifier=fit_classifier)[model_type]


def predict_rows(model, params, x: np.ndarray, u: np.ndarray, chunk: int = 4096) -> tuple[np.ndarray, np.ndarray]:
    """``model.predict`` for every row (x_i, u_i), (N, n) means and variances, in jitted chunks."""
    f = jax.jit(jax.vmap(model.predict, in_axes=(None, 0, 0)))
    means, variances = [], []
    for i in range(0, len(x), chunk):
        xs, us = x[i:i + chunk], u[i:i + chunk]
        pad = chunk - len(xs) if len(x) > chunk else 0
        if pad:
            xs, us = np.concatenate([xs, np.repeat(xs[:1], pad, 0)]), np.concatenate([us, np.repeat(us[:1], pad, 0)])
        mu, var = f(params, jnp.asarray(xs), jnp.asarray(us))
        means.append(np.asarray(mu)[: chunk - pad])
        variances.append(np.asarray(var)[: chunk - pad])
    return np.concatenate(means), np.concatenate(variances)


def _reference_env(manifest: dict):
    """The dataset's own environment, when its simulator state is its observation (analytic reference)."""
    try:
        from beliefjax.config import env_from_config
        from beliefjax.env import Env

        env = env_from_config(dict(manifest["collect"]["env_config"], name=manifest["env"]))
        if type(env).observe is not Env.observe or not env.simulated:  # no simulator: nothing to compare with
            return None
        return env
    except Exception:  # noqa: BLE001 - the reference is optional; any problem means "no reference"
        return None


def evaluate(model, params, held: TransitionBatch, *, env=None, max_rows: int = 20_000, seed: int = 0) -> dict:
    """Held-out report of a transition or validity model on (up to ``max_rows`` of) ``held``.

    Transition models: RMSE, NLL and the fraction of next states inside the predicted 1- and 2-sigma
    intervals, overall and per output dimension. When ``env`` (the true system) is given, the report
    repeats them on the held-out transitions whose true next state is random (zero-noise regions make
    any Gaussian's coverage 100% there, the true model's included) and gives the true model's own figures.
    Validity models: AUC and Brier score of the failure probability.
    """
    from beliefjax.models.base import ValidityModel

    rng = np.random.default_rng(seed)
    n = len(held.x)
    sel = np.sort(rng.choice(n, size=min(n, max_rows), replace=False))
    h = take(held, sel)
    t0 = time.monotonic()
    if isinstance(model, ValidityModel):
        f = jax.jit(jax.vmap(model.p_success, in_axes=(None, 0, 0)))
        p_fail = 1.0 - np.asarray(f(params, jnp.asarray(h.x), jnp.asarray(h.u)))
        rep = dict(heldout=classifier_report(h.failed, p_fail))
        if env is not None and env.has_success_probability:
            p = env.default_params()
            g = jax.jit(jax.vmap(lambda i, x, u: _true_fail(env, p, i, x, u)))
            p_true = np.asarray(g(jnp.arange(len(h.x)), jnp.asarray(h.x), jnp.asarray(h.u)))
            rep["reference_env_model"] = classifier_report(h.failed, p_true)
        rep["eval_s"] = round(time.monotonic() - t0, 3)
        rep["_plot"] = dict(failed=h.failed, p_fail=p_fail)
        return rep
    mean, var = predict_rows(model, params, h.x, h.u)
    rep = dict(heldout=gaussian_report(h.x_next, mean, var))
    plot: dict[str, Any] = dict(y=h.x_next, mean=mean, var=var, x=h.x)
    if env is not None:
        rmean, rvar = env_moments(env, h.x, h.u)
        # Zero-noise regions give a sample variance of rounding size only.
        scale = np.std(h.x_next - h.x, axis=0) + 1e-30
        stochastic = np.all(np.sqrt(rvar) > 1e-4 * scale, axis=1)
        rep["stochastic_fraction"] = float(stochastic.mean())
        if stochastic.any():
            rep["heldout_stochastic"] = gaussian_report(h.x_next[stochastic], mean[stochastic], var[stochastic])
            rep["reference_env_model_stochastic"] = gaussian_report(h.x_next[stochastic], rmean[stochastic],
                                                                    rvar[stochastic])
        plot["stochastic"] = stochastic
    rep["eval_s"] = round(time.monotonic() - t0, 3)
    rep["_plot"] = plot
    return rep


def env_moments(env, x: np.ndarray, u: np.ndarray, samples: int = 2048, chunk: int = 1024):
    """Monte Carlo mean and variance of the true next state for every row (x_i, u_i), (N, n) each.

    Every row draws its own samples (independent keys), so that the sampling error of these moments
    does not shift the reference's coverage the same way for all rows.
    """
    p = env.default_params()

    def one(i, xi, ui):
        keys = jax.random.split(jax.random.fold_in(jax.random.key(12345), i), samples)
        xs = jax.vmap(lambda k: env.observe(p, env.step(p, xi, ui, key=k)[0]))(keys)
        return jnp.mean(xs, 0), jnp.var(xs, 0)

    f = jax.jit(jax.vmap(one))
    out = [f(jnp.arange(i, i + len(x[i:i + chunk])), jnp.asarray(x[i:i + chunk]), jnp.asarray(u[i:i + chunk]))
           for i in range(0, len(x), chunk)]
    return np.concatenate([np.asarray(o[0]) for o in out]), np.concatenate([np.asarray(o[1]) for o in out])


def _true_fail(env, p, i, x, u, samples: int = 1024):
    """Monte Carlo probability that the true system fails on (x, u) (own keys per row)."""
    keys = jax.random.split(jax.random.fold_in(jax.random.key(54321), i), samples)
    return jnp.mean(jax.vmap(lambda k: env.step(p, x, u, key=k)[1].astype(jnp.float32))(keys))


def train_model(model_type: str, data_dir: str | Path, out: str | Path, model_cfg: dict, *, seed: int = 0,
                holdout: float = 0.1, eval_max: int = 20_000, progress: bool = True, plot: bool = True,
                resolved_config: dict | None = None) -> dict:
    """Fit ``model_type`` on the dataset at ``data_dir``, evaluate on held-out episodes, write ``out``."""
    if model_type not in MODEL_TYPES:
        raise ModelInputError(f"train: model type {model_type!r} is not one of {MODEL_TYPES}")
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ModelInputError(f"train: out = {str(out)!r} is a file, not a directory")
    manifest = data.read_manifest(Path(data_dir))
    batch = data.load(data_dir)
    mid = data.manifest_id(data_dir)
    train, held = holdout_split(batch, holdout, seed)
    t0 = time.monotonic()
    model, params, info = _fitter(model_type)(train, model_cfg, key=jax.random.key(seed), progress=progress)
    fit_s = time.monotonic() - t0
    env = _reference_env(manifest)
    report = evaluate(model, params, held, env=env, max_rows=eval_max, seed=seed)
    plot_data = report.pop("_plot")
    report = dict(model_type=model_type, dataset=dict(path=str(data_dir), manifest_id=mid, env=manifest.get("env"),
                                                      transitions=len(batch)),
                  n_train=len(train), n_heldout=len(held), fit_s=round(fit_s, 3), fit_info=info,
                  device=str(jax.devices()[0]), **report)
    out.mkdir(parents=True, exist_ok=True)
    checkpoint.save(out / "model.msgpack", model, params, config=resolved_config or dict(model=model_cfg),
                    dataset=mid, dataset_env=manifest.get("env"), extra=dict(report=_summary(report)))
    data.write_json(out / "report.json", jsonable(report))
    data.write_json(out / "config.json", jsonable(resolved_config or dict(model=model_cfg)))
    if plot:
        from beliefjax.viz import plot_fit_report

        plot_fit_report(report, plot_data, out / "report.png")
    return report


def _summary(rep: dict) -> dict:
    h = rep["heldout"]
    keys = ("auc", "brier") if "auc" in h else ("rmse", "nll", "within_1sigma", "within_2sigma")
    return {k: h[k] for k in keys}


def main(argv: Sequence[str] | None = None) -> int:
    from beliefjax.config import compose, to_container

    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        cfg = compose("train", argv)
        c = to_container(cfg)
        for name in ("data", "out"):
            if c.get(name) in (None, "???"):
                raise ValueError(f"train: {name}=<directory> is required")
        mcfg = dict(c["model"])
        mtype = mcfg.pop("type", None)
        report = train_model(mtype, c["data"], c["out"], mcfg, seed=int(c["seed"]), holdout=float(c["holdout"]),
                             eval_max=int(c["eval_max"]), progress=bool(c["progress"]), plot=bool(c["plot"]),
                             resolved_config=c)
    except (ValueError, data.DatasetError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"trained {mtype} on {report['n_train']} transitions in {report['fit_s']:.1f} s; "
          f"held-out ({report['heldout']['n']}): {json.dumps(_summary(report))}")
    for key in ("heldout_stochastic", "reference_env_model_stochastic"):
        if key in report:
            print(f"  {key} ({report[key]['n']}): " + json.dumps({k: round(report[key][k], 4) for k in
                                                               ("rmse", "within_1sigma", "within_2sigma")}))
    print(f"wrote {Path(c['out']) / 'model.msgpack'}, report.json, report.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())

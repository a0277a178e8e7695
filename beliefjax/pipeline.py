"""The one pipeline behind every face (``demo``, ``plan``, ``experiments/``, ``benchmarks/``, notebooks):
build the planner's belief model from a ``ModelSpec``, then plan and roll the plan out.

    model, info = build_model(ModelSpec(transition="runs/models/gp/model.msgpack",
                                        validity="runs/models/classifier/model.msgpack"), env)
    result, ro = plan_and_rollout(model, env, PlannerConfig.preset("robust"), rollouts=100)

A model meets an env here, so this is where their widths are checked (``ModelDims``).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import time
from pathlib import Path
from typing import Any, NamedTuple

import jax

from beliefjax.env import Env
from beliefjax.models.base import BeliefModel
from beliefjax.models.common import ModelDims, ModelInputError, check_dims
from beliefjax.planner.config import PlannerConfig
from beliefjax.planner.loop import PlanResult, plan, start_belief
from beliefjax.rollout import RolloutResult, rollout
from beliefjax.types import TransitionBatch

ANALYTIC = "analytic"  # the env's own dynamics / per-step success
FIT_GP = "gp"          # fit a local GP on the spec's data
FIT_CLASSIFIER = "classifier"  # fit the failure classifier on the spec's data


@dataclasses.dataclass(frozen=True)
class ModelSpec:
    """Where the planner's two models come from.

    ``transition``: a checkpoint path (``python -m beliefjax.train``), ``"analytic"`` (the env's own
    stochastic dynamics) or ``"gp"`` (a local GP fitted here on ``data``); ``validity``: a checkpoint
    path, ``"analytic"`` (the env's true per-step success) or ``"classifier"`` (fitted here).
    """

    transition: str = ANALYTIC
    validity: str = ANALYTIC
    neighbor_mode: str | None = None      # for a local GP: neighbours at the belief mean or per particle
    gp_solver: str | None = None          # for a local GP: its per-query solver, "cholesky" or "blocked"
    sampling: str | None = None           # for a BNN or ensemble: "step" or "trajectory" (models.bnn)
    noise_scale: float | None = None      # for a BNN or ensemble: a factor on the sd of the noise particles draw
    num_moment_samples: int = 256         # the analytic transition model's draws behind its predictive mean
    data: str | None = None               # the dataset to fit on (when fitting and no batch is given)
    transitions: int | None = None        # fit on the first this many transitions (None: all)
    gp: dict[str, Any] = dataclasses.field(default_factory=dict)          # GPConfig fields, when fitting
    classifier: dict[str, Any] = dataclasses.field(default_factory=dict)  # ClassifierConfig fields, when fitting
    seed: int = 0                         # the fits' key: (gp, classifier) = split(key(seed))
    # A checkpoint records the env its data came from; planning it on an env of another name is refused
    # unless this is false (a deliberate model-mismatch study). Checkpoints older than the record pass.
    check_env: bool = True

    @property
    def fits(self) -> bool:
        return self.transition == FIT_GP or self.validity == FIT_CLASSIFIER


def build_model(spec: ModelSpec, env: Env, params: Any = None, *, batch: TransitionBatch | None = None,
                cache_dir: str | Path | None = None, config: Any = None,
                progress: bool = True) -> tuple[BeliefModel, dict[str, Any]]:
    """``(BeliefModel, info)`` as ``spec`` says, checked against ``env``'s state and action widths.

    A model to fit is fitted on ``batch``, else on the first ``spec.transitions`` of ``spec.data``. With
    ``cache_dir`` fitted models are saved there and reloaded by a later call whose ``config`` (default:
    the spec) and dataset are the same. ``info`` says where each model came from (``checkpoint``,
    ``cached``, ``classifier_checkpoint``, ``classifier_cached``, ``gp_fit`` and ``classifier_fit`` (the
    fits' reports), ``model_s``; ``data``, ``dataset_id`` and ``transitions`` when fitting on ``spec.data``).
    """
    from beliefjax import models

    params = env.default_params() if params is None else params
    t0 = time.monotonic()
    info: dict[str, Any] = {}
    if spec.fits and batch is None:
        from beliefjax import data as bdata

        if spec.data is None:
            raise ModelInputError(f"model spec: transition={spec.transition!r}, validity={spec.validity!r} fit a "
                                  f"model, but the spec names no data")
        batch = bdata.load(spec.data, env=env.name)
        n = len(batch) if spec.transitions is None else min(int(spec.transitions), len(batch))
        batch = TransitionBatch(**{f.name: getattr(batch, f.name)[:n] for f in dataclasses.fields(batch)})
        info.update(data=str(spec.data), dataset_id=bdata.manifest_id(spec.data), transitions=n)
    config = dataclasses.asdict(spec) if config is None else config
    digest = config_digest(dict(mcfg=config, dataset=info.get("dataset_id")))  # the key Table 2's caches carry
    cached = {name: Path(cache_dir) / f"{name}.msgpack" for name in ("gp", "classifier")} if cache_dir else {}
    k_gp, k_clf = jax.random.split(jax.random.key(int(spec.seed)))

    def fitted(name: str, fit, cfg: dict[str, Any] | None, key: jax.Array, cls: type):
        # Fitted models are cached (keyed by the config and the dataset), so that a resumed run does
        # not refit them.
        if cached and _cache_ok(cached[name], digest):
            info[f"{name}_cached" if name != "gp" else "cached"] = str(cached[name])
            return _load(cached[name], cls)
        model, model_params, fit_info = fit(batch, cfg, key=key, progress=progress)
        info[f"{name}_fit"] = fit_info
        if cached:
            models.save(cached[name], model, model_params, config=config, dataset=info.get("dataset_id"),
                        dataset_env=env.name, extra=dict(digest=digest))
        return model, model_params

    if spec.transition == ANALYTIC:
        tm, tp = models.EnvTransitionModel(env, num_moment_samples=int(spec.num_moment_samples)), params
    elif spec.transition == FIT_GP:
        tm, tp = fitted("gp", models.fit_gp, dict(spec.gp or {}), k_gp, models.TransitionModel)
    else:
        tm, tp = _load(spec.transition, models.TransitionModel, env, spec.check_env)
        info["checkpoint"] = str(spec.transition)
    if isinstance(tm, models.LocalGP) and not tm.guide:
        tm, tp = models.gp.with_guide(tm, tp)  # a checkpoint written before the guide cache existed
    if spec.neighbor_mode and isinstance(tm, models.LocalGP):
        tm = tm.with_neighbor_mode(spec.neighbor_mode)
    if spec.gp_solver and isinstance(tm, models.LocalGP):
        tm = tm.with_solver(spec.gp_solver)
    tm, tp = _network_sampling(spec, tm, tp)
    if spec.validity == ANALYTIC:
        vm, vp = models.EnvValidityModel(env), params
    elif spec.validity == FIT_CLASSIFIER:
        vm, vp = fitted("classifier", models.fit_classifier, dict(spec.classifier or {}) or None, k_clf,
                         models.ValidityModel)
    else:
        vm, vp = _load(spec.validity, models.ValidityModel, env, spec.check_env)
        info["classifier_checkpoint"] = str(spec.validity)
    if (spec.transition, spec.validity) != (ANALYTIC, ANALYTIC):
        info["model_s"] = round(time.monotonic() - t0, 2)
    model = BeliefModel(tm, vm, tp, vp)
    check_model(model, env, params)
    return model, info


def _network_sampling(spec: ModelSpec, tm, tp):
    """The spec's ``sampling`` and ``noise_scale`` applied to a network model (an error for another)."""
    from beliefjax import models

    if spec.sampling is None and spec.noise_scale is None:
        return tm, tp
    if not isinstance(tm, (models.DropoutBNN, models.EnsembleBNN)):
        raise ModelInputError(f"model spec: sampling={spec.sampling!r} / noise_scale={spec.noise_scale!r} apply to "
                              f"a BNN or an ensemble, not to a {type(tm).__name__}")
    if spec.sampling is not None:
        tm = tm.with_sampling(spec.sampling)
    if spec.noise_scale is not None:
        f = float(spec.noise_scale)
        if not f >= 0.0:
            raise ModelInputError(f"model spec: noise_scale = {spec.noise_scale!r} must be a number >= 0")
        extra = jax.numpy.full((tm.n,), 2.0 * math.log(f) if f > 0 else -math.inf, tp.log_var_scale.dtype)
        tp = tp.replace(sample_log_scale=extra if tp.sample_log_scale is None else tp.sample_log_scale + extra)
    return tm, tp


def check_model(model: BeliefModel, env: Env, params: Any = None) -> None:
    """Raise ``ModelInputError`` when the transition model (every one declares its widths) or a validity
    model that declares them (``ModelDims``) was built for other state or action widths than ``env``'s;
    the error names both shapes."""
    params = env.default_params() if params is None else params
    n, m = env.state_dim, env.action_space(params).dim
    check_dims(model.transition, n, m, f"transition model for env {env.name!r}")
    if isinstance(model.validity, ModelDims):
        check_dims(model.validity, n, m, f"validity model for env {env.name!r}")


class PlanRollout(NamedTuple):
    """One plan and its rollouts in the true env (None when the plan found no solution)."""

    plan: PlanResult
    rollout: RolloutResult | None

    @property
    def algorithm(self) -> str:
        return self.plan.config["algorithm"]


def plan_and_rollout(model: BeliefModel, env: Env, config: PlannerConfig, *, params: Any = None, rollouts: int = 100,
                     reach_radius: float = 0.1, progress: bool = False) -> PlanRollout:
    """Plan from the start belief with ``config`` and roll a found plan out ``rollouts`` times. The
    plan's predicted reach (``PlanResult.outcome``) uses the rollouts' ``reach_radius``. An env without
    a true system (``env.simulated`` false: a real hand known from recordings) is not rolled out.

    The keys come from ``config.seed``: ``(start belief, rollouts) = split(key(seed))``; the planner's
    own key is ``key(seed)``.
    """
    params = env.default_params() if params is None else params
    k_b, k_r = jax.random.split(jax.random.key(config.seed))
    res = plan(model, env, start_belief(env, params, config, key=k_b), config, env_params=params,
               reach_radius=reach_radius, progress=progress)
    ro = rollout(env, res.step_actions, key=k_r, num_rollouts=rollouts, reach_radius=reach_radius,
                 params=params) if res.solved and env.simulated else None
    return PlanRollout(res, ro)


def config_digest(obj: Any) -> str:
    """A short stable hash of a JSON-able config (keys sorted), naming the results it made."""
    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=str).encode()).hexdigest()[:16]


def _cache_ok(path: Path, digest: str) -> bool:
    from beliefjax import models

    return path.is_file() and models.read_header(path).get("extra", {}).get("digest") == digest


def _load(path, cls, env: Env | None = None, check_env: bool = False):
    from beliefjax import models

    if check_env:
        trained_on = models.read_header(path).get("dataset_env")
        if trained_on is not None and trained_on != env.name:
            raise ModelInputError(f"model spec: checkpoint {path} was fitted on data of env {trained_on!r}, not "
                                  f"{env.name!r}; fit one on that env's data (python -m beliefjax.collect "
                                  f"env={env.name} ...), or set check_env=false to plan with it anyway")
    return models.load(path, cls)

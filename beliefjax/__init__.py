"""beliefjax: belief-space planning with learned stochastic models, in JAX.

The names a user needs, in the order of the job::

    env = beliefjax.make("point2d")                                     # a system from the registry
    collect(env, "data/point2d", beliefjax.CollectConfig())             # from beliefjax.collect import collect
    batch = beliefjax.load_data("data/point2d")
    gp, gp_params, info = beliefjax.fit_gp(batch, key=key)              # or load_model("model.msgpack")
    model, info = beliefjax.build_model(beliefjax.ModelSpec(...), env)  # the planner's belief model
    cfg = beliefjax.PlannerConfig.preset("robust")
    res = beliefjax.planner.plan(model, env, beliefjax.start_belief(env, params, cfg, key=key), cfg)
    res, ro = beliefjax.plan_and_rollout(model, env, cfg)               # or plan, then roll out

``beliefjax.plan`` and ``beliefjax.collect`` are the modules of the ``python -m beliefjax.plan`` and
``python -m beliefjax.collect`` commands, so the functions ``plan`` and ``collect`` are reached through
``beliefjax.planner`` and ``beliefjax.collect``. Everything else lives in the subpackages
(``beliefjax.models``, ``beliefjax.planner``, ``beliefjax.viz``, ...). Names beyond the env interface
and the data types are imported on first use, so ``import beliefjax`` pulls in neither MuJoCo,
matplotlib nor Hydra.
"""

from __future__ import annotations

import importlib
import os
from typing import TYPE_CHECKING, Any

# XLA's CPU runtime (JAX 0.10) can deadlock, every thread idle, while it runs a program whose `scan`
# body holds LAPACK calls or loops, as the GP fit's optimiser does; reproducibly in a test of a
# `fori_loop` inside the Adam scan, intermittently in the fit itself. The concurrency-optimised HLO
# scheduler is what does it (the same program runs with it off). Set before any backend exists;
# a value the user put in XLA_FLAGS wins. CPU only: GPU backends ignore the flag.
_NO_CONCURRENT_SCHEDULER = "--xla_cpu_enable_concurrency_optimized_scheduler"
if _NO_CONCURRENT_SCHEDULER not in os.environ.get("XLA_FLAGS", ""):
    os.environ["XLA_FLAGS"] = f"{os.environ.get('XLA_FLAGS', '')} {_NO_CONCURRENT_SCHEDULER}=false".strip()
from beliefjax.env import ActionSpace, Env, Goal  # noqa: E402  (after the flag above)
from beliefjax.envs import available, make, register  # noqa: E402
from beliefjax.types import Belief, TransitionBatch  # noqa: E402

__version__ = "0.1.0"

# name: (module, attribute), imported on first access (PEP 562).
_LAZY = {
    "propagate": ("beliefjax.belief", "propagate"),
    "CollectConfig": ("beliefjax.collect", "CollectConfig"),
    "load_data": ("beliefjax.data", "load"),
    "BeliefModel": ("beliefjax.models", "BeliefModel"),
    "fit_gp": ("beliefjax.models", "fit_gp"),
    "fit_bnn": ("beliefjax.models", "fit_bnn"),
    "fit_ensemble": ("beliefjax.models", "fit_ensemble"),
    "fit_classifier": ("beliefjax.models", "fit_classifier"),
    "load_model": ("beliefjax.models", "load"),
    "save_model": ("beliefjax.models", "save"),
    "PlannerConfig": ("beliefjax.planner", "PlannerConfig"),
    "PlanResult": ("beliefjax.planner", "PlanResult"),
    "start_belief": ("beliefjax.planner", "start_belief"),
    "rollout": ("beliefjax.rollout", "rollout"),
    "ModelSpec": ("beliefjax.pipeline", "ModelSpec"),
    "build_model": ("beliefjax.pipeline", "build_model"),
    "plan_and_rollout": ("beliefjax.pipeline", "plan_and_rollout"),
}

__all__ = [
    "ActionSpace", "Belief", "BeliefModel", "CollectConfig", "Env", "Goal", "ModelSpec", "PlanResult", "PlannerConfig",
    "TransitionBatch", "available", "build_model", "fit_bnn", "fit_classifier", "fit_ensemble", "fit_gp", "load_data",
    "load_model", "make", "plan_and_rollout", "propagate", "register", "rollout", "save_model", "start_belief",
]

if TYPE_CHECKING:
    from beliefjax.belief import propagate
    from beliefjax.collect import CollectConfig
    from beliefjax.data import load as load_data
    from beliefjax.models import BeliefModel, fit_bnn, fit_classifier, fit_ensemble, fit_gp
    from beliefjax.models import load as load_model
    from beliefjax.models import save as save_model
    from beliefjax.pipeline import ModelSpec, build_model, plan_and_rollout
    from beliefjax.planner import PlannerConfig, PlanResult, start_belief
    from beliefjax.rollout import rollout


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        module, attr = _LAZY[name]
        value = getattr(importlib.import_module(module), attr)
        globals()[name] = value
        return value
    try:  # a subpackage or module: beliefjax.planner, beliefjax.viz, ...
        return importlib.import_module(f"{__name__}.{name}")
    except ModuleNotFoundError as e:
        if e.name != f"{__name__}.{name}":
            raise
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))

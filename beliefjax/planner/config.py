"""The planner's typed configuration, and the three algorithms of Sec. 6.1 as presets of it.

ROBUST, MEAN-ONLY and STANDARD are one planner: they differ only in these fields.

- ROBUST: ``particles = 420`` stochastic particles, classifier draws per particle (Alg. 1).
- MEAN-ONLY: as ROBUST, but after every step the particles are collapsed to their mean
  (``mean_only = True``), so the belief never spreads.
- STANDARD: one particle propagated with the model's predictive mean (``deterministic = True``),
  the classifier thresholded at 0.5 (``validity_threshold = 0.5``), so ``p_valid`` is 0 or 1.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import jax.numpy as jnp
from flax import struct

from beliefjax.dataclass_config import build

ALGORITHMS = ("robust", "mean_only", "standard")
CANDIDATE_MEANS = ("guide", "model")
ALGORITHM_NAMES = {"robust": "ROBUST", "mean_only": "MEAN-ONLY", "standard": "STANDARD"}  # as the paper writes them


def _static(default: Any) -> Any:
    """A field of ``StepStatic``: hashable, it fixes shapes or traced branches (a change recompiles)."""
    return dataclasses.field(default=default, metadata={"static": True})


def _device(default: Any, name: str | None = None) -> Any:
    """A field of ``StepParams`` (a float32 device scalar, named ``name`` there): sweeping it does not recompile."""
    return dataclasses.field(default=default, metadata={"device": name or True})


@dataclasses.dataclass(frozen=True)
class PlannerConfig:
    """Every setting of ``plan``. Fields marked ``_static`` form ``StepStatic`` (changing them
    recompiles the step); fields marked ``_device`` form ``StepParams``, device arguments of the step;
    the others (the goal radius, time and iteration limits, host checks, seed) are read by the loop."""

    algorithm: str = "robust"  # a label saved with results; the flags below define it
    particles: int = _static(420)  # M, particles per belief
    delta: float = _device(0.99)  # minimum bottleneck p_valid along the path (Alg. 2 line 17)
    kappa: float = _device(0.9)  # minimum bottleneck p_success, and the final goal fraction
    goal_radius: float | None = None  # planning goal radius; None: the env's goal radius
    mean_only: bool = _static(False)  # MEAN-ONLY: particles collapsed to their mean after every step
    deterministic: bool = _static(False)  # STANDARD: the model's predictive mean instead of a sample
    validity_threshold: float | None = _static(None)  # STANDARD: a particle survives iff p_s >= this (0.5)
    check_env_validity: bool = _static(True)  # propagated particles outside env.is_valid fail too
    filter_candidates: bool = _static(True)  # drop candidate actions whose expected p_valid < delta ...
    filter_particles: int = _static(32)  # ... estimated from this many of the particles
    time_limit: float = 60.0  # seconds of planning (compilation excluded)
    max_iterations: int | None = None  # stop after this many steps (None: time limit only)
    capacity: int = _static(20_000)  # preallocated tree nodes
    batch: int = _static(1)  # K, (node, action) pairs expanded per step in one vmapped call
    iterations_per_call: int = _static(1)  # steps run inside one compiled call (a lax.fori_loop)
    sync_every: int = 8  # compiled calls between host checks of (solved, best cost)
    num_candidates: int = _static(8)  # candidate actions per node for a continuous action space
    action_repeats: tuple[int, ...] = _static((1,))  # macro-actions: every candidate action held for each of these
    # numbers of steps (one tree edge; Alg. 1 applied that many times); (1,): one step per edge, as the paper
    candidate_means: str = _static("guide")  # predicted child means that order candidates: "guide" (the
    # model's cheap guide_mean) or "model" (its predictive mean); propagation always uses the model
    dominance_radius: float = _device(0.05)  # prune nodes dominated within this radius (0: off); see search.py
    dominance_slack: float = _device(0.005)  # ... allowing this much lower p_valid / p_success (sampling noise)
    dominance_spread_slack: float = _device(0.05)  # ... and this much (relative) larger spread
    predict_dominance: bool = _static(True)  # drop candidates whose predicted child is already dominated
    selection_temperature: float = _device(0.5, "temperature")  # SearchSelection: p ~ exp(-(cost + h) / T) ...
    selection_uniform: float = _device(0.05, "uniform")  # ... mixed with this weight of uniform, so never zero
    selection_cost_weight: float = _device(1.0, "cost_weight")  # ... the cost-to-come enters as weight * cost + h
    selection_voronoi: float = _device(0.0, "voronoi")  # a slot takes the node nearest a random state (RRT's bias)
    mean_shift_bandwidth: float | None = _device(None, "bandwidth")  # Gaussian kernel bandwidth; None: goal radius
    mean_shift_iterations: int = _static(20)
    mean_shift_seeds: int = _static(8)
    stop_at_first_solution: bool = False
    seed: int = 0

    def __post_init__(self):
        def bad(field: str, why: str):
            raise ValueError(f"planner config: {field} = {getattr(self, field)!r} {why}")

        if self.algorithm not in ALGORITHMS:
            bad("algorithm", f"is not one of {ALGORITHMS}")
        for f in ("delta", "kappa"):
            v = getattr(self, f)
            if not isinstance(v, (int, float)) or isinstance(v, bool) or not (0.0 < v <= 1.0):
                bad(f, "must lie in (0, 1]")
        for f in ("particles", "capacity", "batch", "iterations_per_call", "sync_every", "num_candidates",
                  "filter_particles",
                  "mean_shift_iterations", "mean_shift_seeds"):
            v = getattr(self, f)
            if not isinstance(v, int) or isinstance(v, bool) or v < 1:
                bad(f, "must be an integer >= 1")
        reps = self.action_repeats
        if isinstance(reps, (list, tuple)):
            object.__setattr__(self, "action_repeats", reps := tuple(reps))
        if not (isinstance(reps, tuple) and reps and all(isinstance(r, int) and not isinstance(r, bool) and r >= 1
                                                         for r in reps) and len(set(reps)) == len(reps)):
            bad("action_repeats", "must be a non-empty list of distinct integers >= 1 (steps an action is held)")
        if self.candidate_means not in CANDIDATE_MEANS:
            bad("candidate_means", f"is not one of {CANDIDATE_MEANS}")
        if self.capacity < 2:
            bad("capacity", "must be at least 2 (the root and one child)")
        if self.batch > self.capacity:
            bad("batch", f"exceeds the tree capacity {self.capacity}")
        if self.max_iterations is not None and (not isinstance(self.max_iterations, int) or self.max_iterations < 1):
            bad("max_iterations", "must be None or an integer >= 1")
        if not (isinstance(self.time_limit, (int, float)) and self.time_limit > 0 and math.isfinite(self.time_limit)):
            bad("time_limit", "must be a positive number of seconds")
        for f in ("goal_radius", "mean_shift_bandwidth"):
            v = getattr(self, f)
            if v is not None and not (isinstance(v, (int, float)) and v > 0):
                bad(f, "must be None or positive")
        if self.validity_threshold is not None and not (0.0 <= self.validity_threshold <= 1.0):
            bad("validity_threshold", "must be None or lie in [0, 1]")
        if not (isinstance(self.dominance_radius, (int, float)) and self.dominance_radius >= 0):
            bad("dominance_radius", "must be a number >= 0 (0 turns dominance pruning off)")
        for f in ("dominance_slack", "dominance_spread_slack"):
            v = getattr(self, f)
            if not (isinstance(v, (int, float)) and 0 <= v < 1):
                bad(f, "must lie in [0, 1)")
        if not (self.selection_temperature > 0):
            bad("selection_temperature", "must be positive")
        if not (isinstance(self.selection_cost_weight, (int, float)) and self.selection_cost_weight >= 0):
            bad("selection_cost_weight", "must be a number >= 0 (0: the heuristic alone)")
        if not (isinstance(self.selection_voronoi, (int, float)) and 0.0 <= self.selection_voronoi <= 1.0):
            bad("selection_voronoi", "must lie in [0, 1]")
        if not (0.0 < self.selection_uniform <= 1.0):
            bad("selection_uniform", "must lie in (0, 1] (it keeps every node's selection probability above 0)")

    # -- presets ----------------------------------------------------------------------------------
    @staticmethod
    def preset(algorithm: str, **overrides: Any) -> PlannerConfig:
        """``robust``, ``mean_only`` or ``standard`` with ``overrides``; unknown fields raise.

        ``PRESETS`` holds what each algorithm changes from the defaults, as conf/planner/*.yaml do.
        """
        if algorithm not in PRESETS:
            raise ValueError(f"planner config: unknown algorithm {algorithm!r}; available: {', '.join(ALGORITHMS)}")
        return from_dict({**PRESETS[algorithm], **overrides, "algorithm": algorithm})

    # -- split into what the compiled step needs ---------------------------------------------------
    def static(self) -> StepStatic:
        return StepStatic(**{f.name: getattr(self, f.name) for f in _marked("static")})

    def step_params(self, goal_radius: float) -> StepParams:
        r = float(self.goal_radius if self.goal_radius is not None else goal_radius)
        values = {_device_name(f): getattr(self, f.name) for f in _marked("device")}
        if values["bandwidth"] is None:
            values["bandwidth"] = r
        return StepParams(**{k: jnp.asarray(v, jnp.float32) for k, v in values.items()})


# What ROBUST's relatives change (conf/planner/mean_only.yaml and standard.yaml say the same).
PRESETS: dict[str, dict[str, Any]] = {
    "robust": {},
    "mean_only": dict(mean_only=True),
    "standard": dict(particles=1, deterministic=True, validity_threshold=0.5),
}


def _marked(kind: str) -> list[dataclasses.Field]:
    return [f for f in dataclasses.fields(PlannerConfig) if kind in f.metadata]


def _device_name(f: dataclasses.Field) -> str:
    return f.name if f.metadata["device"] is True else f.metadata["device"]


# The two parts of a config that the compiled step takes, made from the fields marked above, so that a
# new planner setting is written once.
def _step_class(name: str, doc: str, fields: dict[str, Any]) -> type:
    return type(name, (), {"__annotations__": fields, "__module__": __name__, "__doc__": doc})


StepStatic = dataclasses.dataclass(frozen=True)(_step_class(
    "StepStatic", "The hashable, shape- and trace-determining part of a config.",
    {f.name: f.type for f in _marked("static")}))
StepParams = struct.dataclass(_step_class(
    "StepParams", "Device scalars of a config: sweeping them does not recompile.",
    {_device_name(f): Any for f in _marked("device")}))


def from_dict(d: dict[str, Any]) -> PlannerConfig:
    """A ``PlannerConfig`` from plain data (a resolved Hydra node); unknown fields raise ValueError."""
    return build(PlannerConfig, d, what="planner")

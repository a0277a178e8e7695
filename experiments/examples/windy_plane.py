"""A worked example of extending beliefjax: a new system and a new learned model (docs/extending.md).

The system: a point in the unit square pushed by eight unit actions, with a wind whose noise grows
from left to right and a round rock in the middle. The model: a linear-Gaussian transition
``x_next = x + A [x, u, 1] + N(0, diag(s^2))`` whose noise variance is itself linear in x, fitted by
least squares to collected transitions. The script registers the system, collects data with the
library's collector, fits the model, plans with ROBUST on it and rolls the plan out in the system.

    python experiments/examples/windy_plane.py --transitions 20000 --time-limit 10
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

import beliefjax
from beliefjax.collect import CollectConfig, collect
from beliefjax.dataclass_config import build
from beliefjax.env import ActionSpace, Env, Goal, Obstacles
from beliefjax.models import BeliefModel, EnvValidityModel, ModelDims, TransitionModel
from beliefjax.planner import PlannerConfig, plan, start_belief
from beliefjax.rollout import rollout


# --------------------------------------------------------------------------------------------------
# 1. The system: a frozen dataclass of static configuration, numbers in a params pytree.
# --------------------------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class WindyConfig:
    step: float = 0.08          # length of one action
    wind_low: float = 0.002     # noise std at the left edge
    wind_high: float = 0.012    # ... and at the right edge
    rock: tuple[float, float, float] = (0.5, 0.5, 0.15)  # (x, y, r)
    start: tuple[float, float] = (0.1, 0.5)
    goal: tuple[float, float] = (0.9, 0.5)
    goal_radius: float = 0.08


@struct.dataclass
class WindyParams:
    step: jax.Array
    wind: jax.Array      # (2,) noise std at x = 0 and x = 1
    start: jax.Array     # (2,)
    goal: Goal
    rocks: Obstacles


@dataclasses.dataclass(frozen=True)
class WindyPlane(Env):
    config: WindyConfig = WindyConfig()
    name: str = "windy_plane"

    @property
    def state_dim(self) -> int:
        return 2

    def default_params(self) -> WindyParams:
        c = self.config
        f = lambda v: jnp.asarray(v, jnp.float32)  # noqa: E731
        z = jnp.zeros((0, 2), jnp.float32)
        return WindyParams(step=f(c.step), wind=f([c.wind_low, c.wind_high]), start=f(c.start),
                           goal=Goal(f(c.goal), f(c.goal_radius)),
                           rocks=Obstacles(z, z, f([c.rock[:2]]), f([c.rock[2]])))

    def action_space(self, params: WindyParams) -> ActionSpace:
        grid = [(i, j) for i in (-1, 0, 1) for j in (-1, 0, 1) if (i, j) != (0, 0)]
        a = jnp.asarray(grid, jnp.float32)
        return ActionSpace(jnp.min(a, 0), jnp.max(a, 0), a)

    def goal(self, params: WindyParams) -> Goal:
        return params.goal

    def obstacles(self, params: WindyParams) -> Obstacles:
        return params.rocks

    def in_workspace(self, params: WindyParams, p: jax.Array) -> jax.Array:
        return jnp.all((p >= 0.0) & (p <= 1.0))

    def is_valid(self, params: WindyParams, x: jax.Array) -> jax.Array:
        return self.in_workspace(params, x) & ~params.rocks.contains(x)

    def init_state(self, params: WindyParams, *, key: jax.Array) -> jax.Array:
        return params.start + 0.01 * jax.random.normal(key, (2,))

    def sample_state(self, params: WindyParams, *, key: jax.Array) -> jax.Array:
        return jax.random.uniform(key, (2,))

    def step(self, params: WindyParams, s: jax.Array, u: jax.Array, *, key: jax.Array):
        std = params.wind[0] + (params.wind[1] - params.wind[0]) * jnp.clip(s[0], 0.0, 1.0)
        s_next = s + params.step * u + std * jax.random.normal(key, (2,))
        return s_next, ~self.is_valid(params, s_next)

    def success_probability(self, params: WindyParams, x: jax.Array, u: jax.Array) -> jax.Array:
        # Failure is geometric only (checked on the propagated particles), so every step "succeeds"
        # as far as a classifier is concerned.
        return jnp.ones((), jnp.float32)


def make_windy_plane(**overrides: Any) -> WindyPlane:
    return WindyPlane(build(WindyConfig, overrides, what="windy_plane"))


# --------------------------------------------------------------------------------------------------
# 2. The model: written for one particle; its numbers are a params pytree.
# --------------------------------------------------------------------------------------------------
@struct.dataclass
class LinearGaussianParams:
    mean_coef: jax.Array   # (n + m + 1, n): displacement = [x, u, 1] @ mean_coef
    var_coef: jax.Array    # (n + 1, n): noise variance = max([x, 1] @ var_coef, floor)


@dataclasses.dataclass(frozen=True)
class LinearGaussian(ModelDims, TransitionModel):
    n: int
    m: int
    var_floor: float = 1e-8

    def predict(self, params: LinearGaussianParams, x, u):
        mean = x + jnp.concatenate([x, u, jnp.ones(1)]) @ params.mean_coef
        var = jnp.maximum(jnp.concatenate([x, jnp.ones(1)]) @ params.var_coef, self.var_floor)
        return mean, var

    def sample_next(self, params: LinearGaussianParams, x, u, *, key, particle=0):
        mean, var = self.predict(params, x, u)
        return mean + jnp.sqrt(var) * jax.random.normal(key, mean.shape)


def fit_linear_gaussian(x: np.ndarray, u: np.ndarray, x_next: np.ndarray) -> tuple[LinearGaussian, Any]:
    """Least squares for the mean, then for the squared residuals (the variance's trend in x)."""
    feats = np.concatenate([x, u, np.ones((len(x), 1))], 1)
    coef, *_ = np.linalg.lstsq(feats, x_next - x, rcond=None)
    r2 = (x_next - x - feats @ coef) ** 2
    vcoef, *_ = np.linalg.lstsq(np.concatenate([x, np.ones((len(x), 1))], 1), r2, rcond=None)
    model = LinearGaussian(x.shape[1], u.shape[1])
    return model, LinearGaussianParams(jnp.asarray(coef, jnp.float32), jnp.asarray(vcoef, jnp.float32))


# --------------------------------------------------------------------------------------------------
# 3. Register, collect, fit, plan, roll out.
# --------------------------------------------------------------------------------------------------
def run(transitions: int = 20_000, time_limit: float = 10.0, seed: int = 0, out: str | None = None) -> dict:
    beliefjax.register("windy_plane", make_windy_plane)
    env = beliefjax.make("windy_plane")
    params = env.default_params()
    with tempfile.TemporaryDirectory() as tmp:
        collect(env, out or f"{tmp}/windy", CollectConfig(transitions=transitions, seed=seed, episode_length=30,
                                                          episodes_per_shard=256), progress=False)
        data = beliefjax.data.load(out or f"{tmp}/windy")
    ok = ~np.asarray(data.failed)
    tm, tp = fit_linear_gaussian(np.asarray(data.x)[ok], np.asarray(data.u)[ok], np.asarray(data.x_next)[ok])
    model = BeliefModel(tm, EnvValidityModel(env), tp, params)
    cfg = PlannerConfig.preset("robust", particles=100, delta=0.9, kappa=0.8, time_limit=time_limit, batch=8,
                               dominance_radius=0.02, stop_at_first_solution=True, seed=seed)
    k_b, k_r = jax.random.split(jax.random.key(seed))
    res = plan(model, env, start_belief(env, params, cfg, key=k_b), cfg, env_params=params)
    ro = (rollout(env, res.step_actions, key=k_r, num_rollouts=50, reach_radius=0.08, params=params)
          if res.solved else None)
    return dict(solved=res.solved, stop_reason=res.stop_reason, steps=len(res.step_actions),
                first_solution_time=res.first_solution_time,
                predicted_valid=float(res.p_path[-1]) if res.solved else None,
                rollout=ro.stats() if ro else None, noise_slope=float(tp.var_coef[0, 1]), means=res.means)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--transitions", type=int, default=20_000)
    ap.add_argument("--time-limit", type=float, default=10.0)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    r = run(a.transitions, a.time_limit, a.seed)
    r.pop("means")
    print(r)
    return 0 if r["solved"] else 1


if __name__ == "__main__":
    raise SystemExit(main())

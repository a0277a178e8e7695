"""Closed-loop execution: plan, execute a few actions in the true system, update the belief from what
is observed with a particle filter, and replan from the posterior.

The paper's plans are open loop (a NOMDP, Sec. 3): a plan's whole action sequence is executed blind.
Here the same planner runs in a receding-horizon loop:

1. plan from the current belief (ROBUST, MEAN-ONLY or STANDARD, ``PlannerConfig``);
2. execute the first ``execute`` actions of the plan in the true system (``env.step``);
3. after every executed action, predict the belief through the learned model (Alg. 1, ``propagate``,
   stochastic) and update it with the observation ``z = x + N(0, diag(sd^2))`` of the true state:
   weights ``w_i ~ N(z; x_i, sd^2)``, systematic resampling (``filter_update``). ROBUST plans from
   the filtered particles; STANDARD and MEAN-ONLY, whose beliefs are points, from their mean (the
   filter keeps ``filter_particles`` of its own for them);
4. replan after every ``execute`` executed actions, or sooner when the plan's actions ran out;
   with ``execute >= max_steps`` never after the first plan: open-loop execution, the baseline;
5. stop when the true state lies in the goal's reaching ball, a step failed, ``max_steps`` actions
   were executed, or no plan is left (a replan that finds none keeps the rest of the previous plan).

Pure functions on device arrays for the belief; the loop itself runs on the host (it talks to the
true system between steps). Keys are explicit: one run is deterministic given its key.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from beliefjax.belief import propagate
from beliefjax.env import Env, Goal
from beliefjax.models.base import BeliefModel
from beliefjax.planner.config import PlannerConfig
from beliefjax.planner.loop import plan, planning_goal, start_belief
from beliefjax.types import Belief


@dataclasses.dataclass(frozen=True)
class ClosedLoopConfig:
    """execute: actions executed between two plans; max_steps: executed actions at most per run;
    observation_sd: standard deviation of the observation noise, one number or one per state
    coordinate (the env's units); replan_time_limit: seconds for every plan after the first (None:
    the planner config's ``time_limit``); filter_particles: the filter's particles for planners whose
    belief is a point (STANDARD, MEAN-ONLY: they plan from the filtered mean); ROBUST filters its own
    ``particles``."""

    execute: int = 5
    max_steps: int = 200
    observation_sd: float | tuple[float, ...] = 0.01
    replan_time_limit: float | None = None
    filter_particles: int = 420

    def __post_init__(self):
        for f in ("execute", "max_steps", "filter_particles"):
            v = getattr(self, f)
            if not isinstance(v, int) or isinstance(v, bool) or v < 1:
                raise ValueError(f"closed loop: {f} = {v!r} must be an integer >= 1")
        sd = np.atleast_1d(np.asarray(self.observation_sd, float))
        if sd.ndim != 1 or not np.all(np.isfinite(sd)) or np.any(sd <= 0):
            raise ValueError(f"closed loop: observation_sd = {self.observation_sd!r} must be positive (one number "
                             f"or one per state coordinate)")
        t = self.replan_time_limit
        if t is not None and not (isinstance(t, (int, float)) and t > 0 and math.isfinite(t)):
            raise ValueError(f"closed loop: replan_time_limit = {t!r} must be None or a positive number of seconds")


@dataclasses.dataclass
class ClosedLoopResult:
    """One closed-loop run, host data. states (T + 1, n): the true states (T executed actions);
    observations (T, n); actions (T, m); beliefs (T + 1, M, n): the filter's particles; ess (T,): the
    filter's effective sample size before resampling; plans: one dict per plan (time, solved,
    actions, step it started at); planning_time: the plans' seconds (compilation excluded);
    outcome: 'reached', 'failed', 'max_steps', 'plan_ended' (every planned action executed without
    reaching) or 'unsolved' (the first plan found nothing)."""

    outcome: str
    reached: bool
    valid: bool
    states: np.ndarray
    observations: np.ndarray
    actions: np.ndarray
    beliefs: np.ndarray
    ess: np.ndarray
    plans: list[dict[str, Any]]
    planning_time: float


def filter_update(particles: jax.Array, observation: jax.Array, sd: jax.Array, *,
                  key: jax.Array) -> tuple[Belief, jax.Array]:
    """The particle filter's measurement update: ``(posterior belief (M, n), effective sample size)``.

    Weights ``w_i`` proportional to ``N(observation; x_i, diag(sd^2))`` (computed in log space, so
    that far-off particles cannot underflow every weight), then systematic resampling: one uniform
    offset, M evenly spaced positions in the weights' cumulative sum. Non-finite particles get no
    weight. When no particle has weight (all non-finite), the particles are returned unchanged.
    """
    m = particles.shape[0]
    logw = -0.5 * jnp.sum(jnp.square((observation - particles) / sd), axis=-1)
    logw = jnp.where(jnp.all(jnp.isfinite(particles), axis=-1), logw, -jnp.inf)
    w = jax.nn.softmax(logw)
    ok = jnp.any(jnp.isfinite(logw))
    ess = jnp.where(ok, 1.0 / jnp.sum(jnp.square(w)), 0.0)
    positions = (jax.random.uniform(key, ()) + jnp.arange(m)) / m
    idx = jnp.clip(jnp.searchsorted(jnp.cumsum(w), positions, side="right"), 0, m - 1)
    return Belief(jnp.where(ok, particles[idx], particles)), ess


class JaxSystem:
    """The env's own stochastic ``step`` as the true system (jitted), from a state drawn by
    ``init_state``; keys are folded from the seed of ``reset``, so a run is replayed exactly."""

    def __init__(self, env: Env, params: Any):
        self.env, self.params = env, params

        @jax.jit
        def step(s, u, key):
            s_next, failed = env.step(params, s, u, key=key)
            return s_next, failed, env.observe(params, s_next)

        self._step = step

    def reset(self, seed: int) -> np.ndarray:
        self._key, self._t = jax.random.key(seed), 0
        self._s = self.env.init_state(self.params, key=jax.random.fold_in(self._key, 2**31 - 1))
        return np.asarray(self.env.observe(self.params, self._s))

    def step(self, u: np.ndarray) -> tuple[np.ndarray, bool]:
        self._s, failed, x = self._step(self._s, jnp.asarray(u, jnp.float32), jax.random.fold_in(self._key, self._t))
        self._t += 1
        return np.asarray(x), bool(failed)


@jax.jit
def _belief_step(model: BeliefModel, particles, u, z, sd, key):
    """The filter's predict (Alg. 1, stochastic) and update step (one compile per model structure)."""
    k_p, k_f = jax.random.split(key)
    b, _ = propagate(model, Belief(particles), u, key=k_p)
    b, ess = filter_update(b.particles, z, sd, key=k_f)
    return b.particles, ess


def _planning_belief(config: PlannerConfig, filtered: jax.Array) -> Belief:
    """The belief a planner starts from: the filtered particles, or their mean for point beliefs."""
    if config.deterministic or config.mean_only:
        return Belief(jnp.broadcast_to(jnp.mean(filtered, 0), (config.particles, filtered.shape[-1])))
    return Belief(filtered)


def run(model: BeliefModel, env: Env, config: PlannerConfig, loop: ClosedLoopConfig, *, key: jax.Array,
        params: Any = None, system: Any = None, goal: Goal | None = None,
        reach_radius: float | None = None) -> ClosedLoopResult:
    """One closed-loop execution from a true start state drawn from the start distribution.

    ``params``: the planner's env parameters (its goal, obstacles, workspace); ``system``: the true
    system, an object with ``reset(seed) -> x`` and ``step(u) -> (x, failed)`` (default:
    ``JaxSystem(env, params)``; the hand offers native MuJoCo, ``Hand.native_system``).
    ``reach_radius``: the radius of the goal ball the true state must enter (default: the planning
    radius). ``key`` gives the true system's seed, the start belief, every plan, the observation noise
    and the filter (split once each).
    """
    params = env.default_params() if params is None else params
    goal = planning_goal(env, params, config, goal)
    r_reach = float(goal.radius) if reach_radius is None else float(reach_radius)
    sd = jnp.broadcast_to(jnp.asarray(loop.observation_sd, jnp.float32), (env.state_dim,))
    k_sys, k_b0, k_plan, k_obs, k_filt = jax.random.split(key, 5)
    system = JaxSystem(env, params) if system is None else system
    x = np.asarray(system.reset(int(jax.random.randint(k_sys, (), 0, 2**31 - 1))))
    belief = start_belief(env, params, config, key=k_b0)
    point = config.deterministic or config.mean_only  # the filter keeps particles of its own for them
    filtered = env.initial_belief(params, loop.filter_particles, key=k_b0).particles if point else belief.particles
    later = config if loop.replan_time_limit is None else dataclasses.replace(config,
                                                                              time_limit=loop.replan_time_limit)
    states, obs, acts, beliefs, ess, plans = [x], [], [], [np.asarray(filtered)], [], []
    queue: list[np.ndarray] = []
    planning_time, outcome, valid = 0.0, "max_steps", True
    t = 0

    def in_goal(xx: np.ndarray) -> bool:
        return bool(env.goal_distance(params, jnp.asarray(xx), goal.center) <= r_reach)

    while t < loop.max_steps:
        if in_goal(x):
            outcome = "reached"
            break
        if t % loop.execute == 0 or (not queue and loop.execute < loop.max_steps):
            try:
                res = plan(model, env, belief, config if not plans else later, key=jax.random.fold_in(k_plan, t),
                           env_params=params, goal=goal, reach_radius=r_reach)
            except ValueError as e:  # a filtered belief the planner refuses (its mean in an inflated obstacle)
                if not plans:
                    raise
                plans.append(dict(step=t, solved=False, time=0.0, actions=0, stop_reason=f"refused: {e}"))
                res = None
            if res is not None:
                planning_time += res.wall_time  # compilation excluded, as in every table
                plans.append(dict(step=t, solved=bool(res.solved), time=round(res.wall_time, 3),
                                  actions=int(len(res.actions)), stop_reason=res.stop_reason))
            if res is not None and res.solved and len(res.actions):
                queue = [np.asarray(a) for a in res.step_actions]
            elif not plans[:-1]:
                outcome = "unsolved"
                break
        if not queue:
            outcome = "plan_ended"
            break
        u = jnp.asarray(queue.pop(0), jnp.float32)
        x, failed = system.step(np.asarray(u))
        x_true = jnp.asarray(x, jnp.float32)
        z = x_true + sd * jax.random.normal(jax.random.fold_in(k_obs, t), x_true.shape, x_true.dtype)
        filtered, e = _belief_step(model, filtered, u, z, sd, jax.random.fold_in(k_filt, t))
        belief = _planning_belief(config, filtered)
        states.append(x)
        obs.append(np.asarray(z))
        acts.append(np.asarray(u))
        beliefs.append(np.asarray(filtered))
        ess.append(float(e))
        t += 1
        if failed:
            outcome, valid = "failed", False
            break
    else:
        if in_goal(x):
            outcome = "reached"
    n, m = env.state_dim, env.action_space(params).dim
    return ClosedLoopResult(outcome=outcome, reached=outcome == "reached", valid=valid, states=np.array(states),
                            observations=np.array(obs).reshape(-1, n), actions=np.array(acts).reshape(-1, m),
                            beliefs=np.array(beliefs), ess=np.array(ess), plans=plans,
                            planning_time=round(planning_time, 3))

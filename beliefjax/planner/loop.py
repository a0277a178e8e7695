"""The anytime loop of ROBUST (Alg. 2 line 4): a thin Python ``while`` around one compiled step.

Host/device traffic: the models, the env params and the tree go to the device once; each loop turn
dispatches one compiled call (``iterations_per_call`` steps) without waiting for it. Every
``sync_every`` calls the host pulls one 6-float summary (iteration, tree size, best cost,
exhausted/full, solutions, expansions); that is the only read during planning, and it also bounds how
far dispatch runs ahead of the device, so the deadline is honoured to within ``sync_every`` calls.
A solution's time is the time of the check that first saw it (an upper bound, finer with a smaller
``sync_every``). At the end the best path is read back once.
"""

from __future__ import annotations

import dataclasses
import functools
import time
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from beliefjax.belief import goal_fraction
from beliefjax.env import Env, Goal
from beliefjax.models.base import BeliefModel
from beliefjax.planner.config import PlannerConfig
from beliefjax.planner.outcome import Outcome
from beliefjax.planner.search import Problem, init_tree, run_steps
from beliefjax.planner.tree import Tree, summary
from beliefjax.types import Belief

_run_steps = jax.jit(run_steps, static_argnames=("static", "env"), donate_argnames=("tree",))
_init_tree = jax.jit(init_tree, static_argnames=("static", "env"))
_summary = jax.jit(summary)


class _Layout:
    """The pytree structure of a step's ``(problem, step params)``, a static argument of ``_run_flat``
    hashed by identity: interned per structure (``_layout``), so that a call hashes no model or env
    metadata and equal structures share one compiled step."""

    __slots__ = ("treedef",)

    def __init__(self, treedef):
        self.treedef = treedef


_LAYOUTS: dict[Any, _Layout] = {}


def _layout(treedef) -> _Layout:
    if treedef not in _LAYOUTS:
        _LAYOUTS[treedef] = _Layout(treedef)
    return _LAYOUTS[treedef]


def _steps_flat(tree: Tree, leaves: list, *, static, env: Env, layout: _Layout) -> Tree:
    problem, sp = jax.tree.unflatten(layout.treedef, leaves)
    return run_steps(tree, problem, sp, static=static, env=env)


# What ``plan`` calls: ``run_steps`` with the problem and the step params passed as the flat list of
# their leaves, flattened once per plan. Flattening them at every call costs milliseconds on the hand
# (its env params hold the MJX model, about 150 leaves flattened in Python), as much as a step's work.
_run_flat = jax.jit(_steps_flat, static_argnames=("static", "env", "layout"), donate_argnames=("tree",))


def compile_count() -> int:
    """How many versions of the planner step this process has compiled (read from the jitted
    functions' caches: one per distinct static config, env and argument shapes)."""
    return _run_flat._cache_size() + _run_steps._cache_size()


@dataclasses.dataclass
class PlanResult:
    """What ``plan`` returns, as host (numpy) data. T = number of actions of the best path.

    actions (T, m), each held for repeats (T,) steps (all 1 unless ``action_repeats`` makes macro-actions;
    ``step_actions`` is the sequence to execute, one row per step); means (T + 1, n), particles
    (T + 1, M, n), p_valid / p_success / goal_fraction
    (T + 1,) of the path's nodes (bottleneck values); p_path (T + 1,) the product of the per-step
    survival fractions up to each node (the predicted probability that an execution stays valid);
    solutions: every improvement as ``{time, iteration, cost}``; times in seconds from the start of
    planning (compilation excluded, reported as ``compile_time``). outcome: the predicted probability
    that an execution stays valid and that it ends in the goal, with 95 % intervals
    (``beliefjax.planner.outcome``); None when unsolved.
    """

    solved: bool
    actions: np.ndarray
    repeats: np.ndarray
    means: np.ndarray
    particles: np.ndarray
    p_valid: np.ndarray
    p_success: np.ndarray
    goal_fraction: np.ndarray
    p_path: np.ndarray
    cost: float
    solutions: list[dict[str, float]]
    iterations: int
    expansions: int
    tree_size: int
    wall_time: float
    compile_time: float
    stop_reason: str
    pruned: dict[str, int]
    config: dict[str, Any]
    device: str
    outcome: Outcome | None = None
    tree_means: np.ndarray = dataclasses.field(repr=False, default_factory=lambda: np.zeros((0, 0)))
    tree_parents: np.ndarray = dataclasses.field(repr=False, default_factory=lambda: np.zeros((0,), np.int32))

    @property
    def first_solution_time(self) -> float | None:
        return self.solutions[0]["time"] if self.solutions else None

    @property
    def final_solution_time(self) -> float | None:
        return self.solutions[-1]["time"] if self.solutions else None

    @property
    def first_solution_cost(self) -> float | None:
        return self.solutions[0]["cost"] if self.solutions else None

    @property
    def step_actions(self) -> np.ndarray:
        """(sum of repeats, m): the plan as executed, each edge's action repeated for its steps."""
        return np.repeat(self.actions, self.repeats, axis=0)

    def stats(self) -> dict[str, Any]:
        """The scalar statistics, JSON-ready (``num_actions``: steps executed; ``num_edges``: tree edges)."""
        return dict(
            solved=self.solved, path_length=self.cost if self.solved else None,
            num_actions=int(np.sum(self.repeats)), num_edges=len(self.actions),
            initial_solution_time=self.first_solution_time, final_solution_time=self.final_solution_time,
            initial_path_length=self.first_solution_cost, final_path_length=self.cost if self.solved else None,
            solutions=self.solutions, iterations=self.iterations, expansions=self.expansions,
            tree_size=self.tree_size, wall_time=self.wall_time, compile_time=self.compile_time,
            stop_reason=self.stop_reason, pruned=self.pruned, device=self.device,
            path_p_valid=float(self.p_valid[-1]) if self.solved else None,
            path_p_success=float(self.p_success[-1]) if self.solved else None,
            path_goal_fraction=float(self.goal_fraction[-1]) if self.solved else None,
            **(self.outcome.stats() if self.outcome is not None else Outcome.empty_stats()),
        )


def make_problem(model: BeliefModel, env: Env, env_params: Any, goal: Goal) -> Problem:
    scale = tuple(float(w) for w in env.dominance_scale)
    if len(scale) != env.state_dim or not all(np.isfinite(w) and w >= 0 for w in scale) or not any(scale):
        raise ValueError(f"env {env.name!r}: dominance_scale {scale} must be {env.state_dim} finite weights >= 0, "
                         "not all 0 (one per state coordinate)")
    return Problem(model=model, env_params=env_params, goal=goal, space=env.action_space(env_params),
                   goal_dim=env.goal_dim, dominance_scale=scale)


def planning_goal(env: Env, env_params: Any, config: PlannerConfig, goal: Goal | None = None) -> Goal:
    """The env's goal (or ``goal``) with the planning radius of ``config``; checked to be valid."""
    goal = env.goal(env_params) if goal is None else goal
    radius = config.goal_radius if config.goal_radius is not None else float(goal.radius)
    center = np.asarray(goal.center, np.float32)
    if center.shape != (env.goal_dim,) or not np.all(np.isfinite(center)):
        raise ValueError(f"planner: goal center {center.tolist()} must be {env.goal_dim} finite numbers")
    if not bool(env.in_workspace(env_params, jnp.asarray(center))):
        raise ValueError(f"planner: goal center {center.tolist()} lies outside the workspace of env {env.name!r}")
    return Goal(jnp.asarray(center), jnp.asarray(radius, jnp.float32))


def _check_start(env: Env, env_params: Any, particles: np.ndarray) -> None:
    """Refuse a start belief (M, n) that is not finite or whose mean is not a valid state."""
    if not np.all(np.isfinite(particles)):
        raise ValueError("planner: the start belief has non-finite particles")
    mean = particles.mean(axis=0)
    where = f"the start belief's mean {np.round(mean, 4).tolist()}"
    if not bool(env.in_workspace(env_params, jnp.asarray(mean[: env.goal_dim]))):
        raise ValueError(f"planner: {where} lies outside the workspace of env {env.name!r}")
    if not bool(env.is_valid(env_params, jnp.asarray(mean))):
        raise ValueError(f"planner: {where} is not a valid state of env {env.name!r} (inside an obstacle)")


def start_belief(env: Env, env_params: Any, config: PlannerConfig, *, key: jax.Array) -> Belief:
    """b_0 with ``config.particles`` particles; collapsed to the mean of 1024 draws for configs that
    never spread it (STANDARD, MEAN-ONLY), so that their start is the start distribution's mean."""
    if config.deterministic or config.mean_only:
        b = env.initial_belief(env_params, 1024, key=key)
        return Belief(jnp.broadcast_to(b.mean(), (config.particles, env.state_dim)))
    return env.initial_belief(env_params, config.particles, key=key)


def plan(model: BeliefModel, env: Env, belief: Belief, config: PlannerConfig, *, key: jax.Array | None = None,
         env_params: Any = None, goal: Goal | None = None, reach_radius: float | None = None,
         progress: bool = False) -> PlanResult:
    """Run ROBUST / MEAN-ONLY / STANDARD from belief b_0 (particles (M, n)) until the time limit,
    the iteration budget, a full tree, or no node left to expand. Returns the best action sequence
    and its predicted outcome; ``reach_radius`` is the radius of the goal region an execution must
    end in for that prediction (the rollouts' reaching radius; default: the planning radius)."""
    t_c = time.monotonic()  # set-up (checks, compilation, warm-up) runs before the clock starts
    if not isinstance(config, PlannerConfig):
        raise TypeError(f"planner: config must be a PlannerConfig, not {type(config).__name__}")
    env_params = env.default_params() if env_params is None else env_params
    goal = planning_goal(env, env_params, config, goal)
    particles = jnp.asarray(belief.particles, jnp.float32)
    if particles.shape != (config.particles, env.state_dim):
        raise ValueError(f"planner: the start belief has particles of shape {tuple(particles.shape)}, the config "
                         f"asks for ({config.particles}, {env.state_dim}) (particles, state_dim)")
    _check_start(env, env_params, np.asarray(particles))
    space = env.action_space(env_params)
    if space.discrete and space.num_actions == 0:
        raise ValueError(f"planner: the action space of env {env.name!r} has no actions")
    key = jax.random.key(config.seed) if key is None else key
    static, sp = config.static(), config.step_params(float(goal.radius))
    problem = make_problem(model, env, env_params, goal)
    leaves, treedef = jax.tree.flatten((problem, sp))  # once per plan; each call passes the leaves
    layout = _layout(treedef)

    def run(t: Tree) -> Tree:
        return _run_flat(t, leaves, static=static, env=env, layout=layout)
    r_reach = float(goal.radius) if reach_radius is None else float(reach_radius)
    reach = Goal(goal.center, jnp.asarray(r_reach, jnp.float32))

    # Compile (or fetch from the cache) everything the clocked part calls, on a throwaway tree: the
    # step, the summary, the path gathers of the shortest buckets and the reach fraction.
    warm = run(_init_tree(problem, Belief(particles), sp, static=static, env=env, key=key))
    _summary(warm).block_until_ready()
    for bucket in _PATH_BUCKETS[:2]:
        jax.block_until_ready(_gather(warm.nodes, jnp.zeros((bucket,), jnp.int32)))
    _reach_fraction(env, env_params, particles, reach).block_until_ready()
    _result(warm, np.asarray(_summary(warm)), [], config, 0.0, "", best=0)  # the extraction's first-call costs
    del warm
    tree = _init_tree(problem, Belief(particles), sp, static=static, env=env, key=key)
    jax.block_until_ready(tree)
    compile_time = time.monotonic() - t_c

    t0 = time.monotonic()
    deadline = t0 + config.time_limit
    solutions: list[dict[str, float]] = []
    seen_solutions, calls, stop_reason = 0, 0, "time_limit"
    bar = _progress(config, progress)

    def check(now: float) -> np.ndarray:
        nonlocal seen_solutions
        s = np.asarray(_summary(tree))
        n_sol = int(s[4])
        if n_sol > seen_solutions:
            sol_it = np.asarray(tree.sols.iteration)
            sol_cost = np.asarray(tree.sols.cost)
            for i in range(seen_solutions, min(n_sol, len(sol_it))):
                solutions.append(dict(time=now - t0, iteration=int(sol_it[i]), cost=float(sol_cost[i])))
            seen_solutions = n_sol
        bar.update(int(s[0]) - bar.n)
        bar.set_postfix(nodes=int(s[1]), best=f"{s[2]:.3f}", refresh=False)
        return s

    # The root itself may already satisfy the goal test. ``s`` is the last summary read from the
    # device; between reads the loop decides on it as it was. Dispatch runs ahead of the device by
    # up to ``sync_every`` calls; near the deadline the loop reads after every call instead (when
    # the calls in flight, at the last measured time per call, would reach the deadline) and does
    # not start a call that would end past it.
    s = check(t0)
    synced_at, synced_calls, per_call = time.monotonic(), 0, 0.0
    while True:
        if s[3]:
            stop_reason = "tree_full" if s[1] >= config.capacity else "exhausted"
            break
        if config.stop_at_first_solution and s[4] > 0:
            stop_reason = "first_solution"
            break
        if config.max_iterations is not None and calls * config.iterations_per_call >= config.max_iterations:
            stop_reason = "max_iterations"
            break
        now = time.monotonic()
        # Stop at the deadline, or just before it when nothing is in flight and one more call (at
        # the last measured time per call) would end past it.
        if now >= deadline or (calls == synced_calls and calls > 0 and now + per_call >= deadline):
            stop_reason = "time_limit"
            break
        tree = run(tree)
        calls += 1
        in_flight = calls - synced_calls
        if in_flight >= config.sync_every or calls == 1 or now + (in_flight + 1) * per_call >= deadline:
            s = check(time.monotonic())
            t = time.monotonic()
            per_call = (t - synced_at) / in_flight
            synced_at, synced_calls = t, calls
    s = check(time.monotonic())
    res = _result(tree, s, solutions, config, compile_time, stop_reason)
    if res.solved:
        frac = float(_reach_fraction(env, env_params, jnp.asarray(res.particles[-1]), reach))
        res.outcome = Outcome.of(float(res.p_path[-1]), frac, config.particles, r_reach)
    res.wall_time = time.monotonic() - t0
    bar.close()
    return res


_PATH_BUCKETS = (32, 128, 512, 2048, 8192, 32768)  # path gathers are padded to these lengths (one compile each)


@jax.jit
def _gather(nodes, idx: jax.Array):
    return jax.tree.map(lambda a: a[idx], nodes)


@functools.partial(jax.jit, static_argnames=("env",))
def _reach_fraction(env: Env, env_params: Any, particles: jax.Array, goal: Goal) -> jax.Array:
    return goal_fraction(particles, goal, env.goal_dim, distance=lambda x, c: env.goal_distance(env_params, x, c))


def _result(tree: Tree, s: np.ndarray, solutions, config: PlannerConfig, compile_time: float,
            stop_reason: str, best: int | None = None) -> PlanResult:
    """The best path (or the path to node ``best``) and the counters, as host data."""
    # Whole arrays to the host, sliced there: a device slice of a new length would compile.
    size, nd, st = int(s[1]), tree.nodes, jax.device_get(tree.stats)
    best = int(np.asarray(tree.sols.best_node)) if best is None else best
    parents = np.asarray(nd.parent)[:size]
    path = []
    node = best
    while node >= 0:
        path.append(node)
        node = int(parents[node])
    path = path[::-1]
    m = nd.action.shape[-1]
    if path:
        # One gather of the path's rows, padded to a bucket length so that it rarely compiles.
        bucket = next((b for b in _PATH_BUCKETS if b >= len(path)), len(path))
        idx = np.full((bucket,), path[-1], np.int32)
        idx[: len(path)] = path
        rows = jax.device_get(_gather(nd, jnp.asarray(idx)))
        get = lambda a: np.asarray(a)[: len(path)]  # noqa: E731
        actions, repeats = get(rows.action)[1:], get(rows.repeat)[1:].astype(np.int64)
        means, particles = get(rows.mean), get(rows.particles)
        p_valid, p_success, frac, p_path = (get(rows.p_valid), get(rows.p_success), get(rows.goal_fraction),
                                            get(rows.p_path))
        cost = float(get(rows.cost)[-1])
    else:
        n, mp = nd.mean.shape[-1], nd.particles.shape[1]
        actions, means, particles = np.zeros((0, m)), np.zeros((0, n)), np.zeros((0, mp, n))
        repeats = np.zeros((0,), np.int64)
        p_valid = p_success = frac = p_path = np.zeros((0,))
        cost = float("nan")
    count = lambda a: int(np.asarray(a))  # noqa: E731
    return PlanResult(
        solved=bool(path), actions=actions, repeats=repeats, means=means, particles=particles, p_valid=p_valid,
        p_success=p_success, goal_fraction=frac, p_path=p_path, cost=cost, solutions=solutions,
        iterations=count(st.iteration), expansions=count(st.expansions),
        tree_size=size, wall_time=float("nan"), compile_time=compile_time, stop_reason=stop_reason,
        pruned=dict(validity=count(st.pruned_validity), success=count(st.pruned_success), cost=count(st.pruned_cost),
                    dominated=count(st.pruned_dominated), skipped_dominated=count(st.skipped_dominated),
                    tree_full=count(st.dropped_full), nonfinite=count(st.nonfinite)),
        config=dataclasses.asdict(config), device=str(jax.devices()[0].device_kind),
        tree_means=np.asarray(nd.mean)[:size], tree_parents=parents,
    )


def _progress(config: PlannerConfig, enabled: bool):
    from tqdm.auto import tqdm

    return tqdm(total=config.max_iterations, disable=not enabled, unit="it", desc=f"plan {config.algorithm}",
                dynamic_ncols=True, leave=False)

"""One step of ROBUST (Alg. 2): selection, candidate actions, propagation, pruning, insertion.

``step`` is a pure function ``Tree -> Tree`` of fixed shapes; ``plan`` jits it once (the tree
donated, so it is updated in place) and calls it from a thin Python loop. With ``batch = K`` a step
selects K (node, action) pairs, a node drawn j times expanding its j best remaining actions, all K
propagations in one vmapped call; K = 1 is Alg. 2 exactly.
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from beliefjax.belief import expected_p_valid, goal_fraction, goal_overlap, propagate
from beliefjax.env import ActionSpace, Env, Goal
from beliefjax.models.base import BeliefModel
from beliefjax.planner.config import StepParams, StepStatic
from beliefjax.planner.tree import MAX_SOLUTIONS, Tree
from beliefjax.types import Belief

_TRACES = [0]


def trace_count() -> int:
    """How many times the planner step has been traced (compiled) in this process."""
    return _TRACES[0]


@struct.dataclass
class Problem:
    """What a step needs besides the tree: the models, the env's params, the planning goal
    (``radius`` is the planning goal radius) and the action space."""

    model: BeliefModel
    env_params: Any
    goal: Goal
    space: ActionSpace
    goal_dim: int = struct.field(pytree_node=False, default=0)


def heuristic(mean: jax.Array, goal: Goal, goal_dim: int) -> jax.Array:
    """h(b): Euclidean distance of the belief mean to the goal centre (Sec. 5.2)."""
    return jnp.linalg.norm(mean[..., :goal_dim] - goal.center, axis=-1)


def spread(particles: jax.Array, goal_dim: int) -> jax.Array:
    """RMS distance of particles (M, n) to their mean, in the goal coordinates."""
    p = particles[..., :goal_dim]
    return jnp.sqrt(jnp.mean(jnp.sum((p - jnp.mean(p, -2, keepdims=True)) ** 2, -1), -1))


def dominance(a: dict[str, jax.Array], b: dict[str, jax.Array], radius: jax.Array, goal_dim: int,
              slack: jax.Array | float = 0.0, spread_slack: jax.Array | float = 0.0) -> tuple[jax.Array, jax.Array]:
    """``(a dominates b, b dominates a)``, broadcasting over the leading axes of a and b.

    a and b hold ``mean``, ``cost``, ``p_valid``, ``p_success`` and ``spread``. A node dominates
    another when its belief mean lies within ``radius`` of the other's and it is no worse in any of
    cost-to-come, bottleneck p_valid, bottleneck p_success and spread: every continuation of the other
    is then at least as good from it. This is the pruning of the sparse tree planners (SST, DIRT)
    that Alg. 2 builds on, carried over to beliefs; without it a tree over a grid of actions fills up
    with copies of the same states. ``radius = 0`` turns it off.

    The probabilities are estimates from M particles (steps of 1 / M), so "no worse" allows ``slack``
    on p_valid and p_success and a relative ``spread_slack`` on the spread; otherwise sampling noise
    alone keeps near-copies of a state apart.
    """
    # Summed coordinate by coordinate: no trailing axis of size g in the (.., C) broadcast (faster on CPU).
    d2 = sum((a["mean"][..., d] - b["mean"][..., d]) ** 2 for d in range(goal_dim))
    close = (radius > 0) & (d2 <= radius**2)

    def no_worse(x, y):
        return ((x["cost"] <= y["cost"]) & (x["p_valid"] >= y["p_valid"] - slack)
                & (x["p_success"] >= y["p_success"] - slack) & (x["spread"] <= y["spread"] * (1.0 + spread_slack)))

    return close & no_worse(a, b), close & no_worse(b, a)


def num_candidates(space: ActionSpace, static: StepStatic) -> int:
    return space.num_actions if space.discrete else static.num_candidates


# --------------------------------------------------------------------------------------------------
def init_tree(problem: Problem, belief: Belief, sp: StepParams, *, static: StepStatic, key: jax.Array) -> Tree:
    """A tree holding only the root b_0 (Alg. 2 lines 1-3): p_valid = p_success = 1."""
    c, (m_p, n) = static.capacity, belief.particles.shape
    a, m = num_candidates(problem.space, static), problem.space.dim
    g = problem.goal_dim
    mean0 = belief.mean()
    frac0 = goal_fraction(belief.particles, problem.goal, g)
    root_goal = frac0 >= sp.kappa
    f32, i32 = jnp.float32, jnp.int32
    return Tree(
        particles=jnp.zeros((c, m_p, n), f32).at[0].set(belief.particles),
        mean=jnp.zeros((c, n), f32).at[0].set(mean0),
        parent=jnp.full((c,), -1, i32),
        action=jnp.zeros((c, m), f32),
        depth=jnp.zeros((c,), i32),
        cost=jnp.full((c,), jnp.inf, f32).at[0].set(0.0),
        h=jnp.full((c,), jnp.inf, f32).at[0].set(heuristic(mean0, problem.goal, g)),
        p_valid=jnp.zeros((c,), f32).at[0].set(1.0),
        p_success=jnp.zeros((c,), f32).at[0].set(1.0),
        goal_fraction=jnp.zeros((c,), f32).at[0].set(frac0),
        is_goal=jnp.zeros((c,), bool).at[0].set(root_goal),
        spread=jnp.full((c,), jnp.inf, f32).at[0].set(spread(belief.particles, g)),
        active=jnp.zeros((c,), bool).at[0].set(True),
        cand_u=jnp.zeros((c, a, m), f32),
        cand_pred=jnp.zeros((c, a, n), f32),
        cand_h=jnp.full((c, a), jnp.inf, f32),
        cand_ready=jnp.zeros((c,), bool),
        has_actions=jnp.ones((c,), bool),
        last=jnp.full((static.batch,), -1, i32),
        size=jnp.asarray(1, i32),
        best_cost=jnp.where(root_goal, 0.0, jnp.inf).astype(f32),
        best_node=jnp.where(root_goal, 0, -1).astype(i32),
        iteration=jnp.asarray(0, i32),
        expansions=jnp.asarray(0, i32),
        exhausted=jnp.asarray(False),
        pruned_validity=jnp.asarray(0, i32),
        pruned_success=jnp.asarray(0, i32),
        pruned_cost=jnp.asarray(0, i32),
        pruned_dominated=jnp.asarray(0, i32),
        skipped_dominated=jnp.asarray(0, i32),
        dropped_full=jnp.asarray(0, i32),
        num_solutions=root_goal.astype(i32),
        sol_iteration=jnp.zeros((MAX_SOLUTIONS,), i32),
        sol_cost=jnp.full((MAX_SOLUTIONS,), jnp.inf, f32).at[0].set(jnp.where(root_goal, 0.0, jnp.inf)),
        key=key,
    )


# --------------------------------------------------------------------------------------------------
def select(tree: Tree, problem: Problem, sp: StepParams, *, batch: int, key: jax.Array):
    """Alg. 2 lines 5-8 for ``batch`` = K pairs: ``(nodes (K,), occurrence (K,), valid (K,), n_selectable)``.

    Nodes added in the previous step that improved the heuristic over their parent come first
    (lines 5-6). The other slots are filled by SearchSelection: node i is drawn with probability
    ``(1 - w) softmax(-(cost + h) / T)_i + w / N`` over the N selectable nodes, decreasing in
    cost-to-come plus heuristic and never zero; the K draws are systematic (one uniform, K evenly
    spaced points of the cumulative distribution: O(C) work, one random number per step). A node
    drawn j times expands its j best remaining actions: ``occurrence`` numbers its slots 0, 1, ...
    A node is selectable when it is in the tree, not dominated, not a goal node, has candidate actions
    left, and its optimistic total ``cost + max(h - r, 0)`` is below the best solution's cost.
    """
    c = tree.capacity
    in_tree = jnp.arange(c) < tree.size
    remaining = tree.has_actions
    bound = tree.cost + jnp.maximum(tree.h - problem.goal.radius, 0.0)
    selectable = in_tree & tree.active & ~tree.is_goal & remaining & (bound < tree.best_cost)
    n_sel = jnp.sum(selectable)

    forced_ok = (tree.last >= 0) & selectable[jnp.maximum(tree.last, 0)]
    forced = jnp.zeros((c,), bool).at[jnp.where(forced_ok, tree.last, c)].set(True, mode="drop")

    f = tree.cost + tree.h
    z = jnp.where(selectable, -f / sp.temperature, -jnp.inf)
    p_soft = jax.nn.softmax(jnp.where(n_sel > 0, z, 0.0))
    p = (1.0 - sp.uniform) * p_soft + sp.uniform / jnp.maximum(n_sel, 1)
    p = jnp.where(selectable & ~forced, p, 0.0)
    cdf = jnp.cumsum(p)
    total = cdf[-1]
    points = (jax.random.uniform(key) + jnp.arange(batch)) / batch * total
    drawn = jnp.clip(jnp.searchsorted(cdf, points, side="right"), 0, c - 1).astype(jnp.int32)
    drawn_ok = (total > 0) & selectable[drawn] & ~forced[drawn]

    cand = jnp.concatenate([tree.last, drawn])
    ok = jnp.concatenate([forced_ok, drawn_ok])
    order = jnp.argsort(~ok, stable=True)[:batch]  # the forced nodes first, then the draws
    nodes, valid = cand[order], ok[order]
    earlier = jnp.tril(jnp.ones((batch, batch), bool), -1)
    occurrence = jnp.sum(earlier & (nodes[:, None] == nodes[None, :]) & valid[None, :], axis=1)
    return jnp.where(valid, nodes, 0).astype(jnp.int32), occurrence.astype(jnp.int32), valid, n_sel


def candidate_actions(problem: Problem, particles: jax.Array, mean: jax.Array, sp: StepParams, *,
                      static: StepStatic, key: jax.Array) -> tuple[jax.Array, jax.Array, jax.Array]:
    """GenerateCandidateActions(b, delta) for one node: ``(U (A, m), h (A,), predicted means (A, n))``.

    U is the discrete action set, or ``num_candidates`` actions sampled in the box. Each candidate is
    scored by the heuristic of its predicted next mean (the model's predictive mean at the belief
    mean), so that it is consumed best first (Alg. 2 line 10). With ``filter_candidates``, actions
    whose expected p_valid (the mean classifier probability over ``filter_particles`` of the
    particles) is below delta get
    an infinite score: their child would be pruned by line 17 anyway, and propagating it is the
    expensive part.
    """
    space, model = problem.space, problem.model
    if space.discrete:
        u = space.actions.astype(jnp.float32)
    else:
        u = jax.vmap(lambda k: space.sample(key=k))(jax.random.split(key, static.num_candidates))
    pred = jax.vmap(lambda ui: model.transition.predict(model.transition_params, mean, ui)[0])(u)
    h = heuristic(pred, problem.goal, problem.goal_dim)
    if static.filter_candidates:
        # The expectation over a fixed subset of the particles: the classifier over all M particles
        # for every candidate costs more than the propagation itself.
        sub = particles[np.linspace(0, particles.shape[0] - 1, min(static.filter_particles, particles.shape[0]))
                        .round().astype(np.int32)]
        ev = jax.vmap(lambda ui: expected_p_valid(model, Belief(sub), ui, static.validity_threshold))(u)
        h = jnp.where(ev >= sp.delta, h, jnp.inf)
    return u, jnp.where(jnp.isnan(h), jnp.inf, h), pred


def belief_step(problem: Problem, particles: jax.Array, u: jax.Array, sp: StepParams, *, static: StepStatic,
                env: Env, key: jax.Array):
    """One (belief, action) pair: Alg. 1, the MEAN-ONLY collapse, and the goal overlap (line 15).

    Returns ``(particles_next (M, n), p_valid, p_success, goal_fraction)``.
    """
    nxt, p_valid = propagate(problem.model, Belief(particles), u, key=key,
                             env=env if static.check_env_validity else None, env_params=problem.env_params,
                             deterministic=static.deterministic, validity_threshold=static.validity_threshold)
    x = nxt.particles
    if static.mean_only:
        x = jnp.broadcast_to(jnp.mean(x, 0, keepdims=True), x.shape)
    g = problem.goal_dim
    p_success = goal_overlap(x, problem.goal.radius, goal_dim=g, bandwidth=sp.bandwidth,
                             iterations=static.mean_shift_iterations, num_seeds=static.mean_shift_seeds)
    return x, p_valid, p_success, goal_fraction(x, problem.goal, g)


def step(tree: Tree, problem: Problem, sp: StepParams, *, static: StepStatic, env: Env) -> Tree:
    """One iteration of Alg. 2 (K = ``static.batch`` expansions)."""
    c, k = tree.capacity, static.batch
    key, k_sel, k_cand, k_prop = jax.random.split(tree.key, 4)

    # -- lines 5-8: selection --------------------------------------------------------------------
    nodes, occurrence, valid, n_sel = select(tree, problem, sp, batch=k, key=k_sel)
    node_particles = tree.particles[nodes]
    node_mean = tree.mean[nodes]

    # -- line 9: candidates, generated once per node (a node's first selection) -------------------
    need = valid & ~tree.cand_ready[nodes]

    def generate(args):
        cand_u, cand_h, cand_pred, ready = args
        # Keyed by node, so that a node drawn twice generates the same candidates twice.
        keys = jax.vmap(lambda i: jax.random.fold_in(k_cand, i))(nodes)
        u, h, pred = jax.vmap(lambda p, mu, kk: candidate_actions(problem, p, mu, sp, static=static, key=kk))(
            node_particles, node_mean, keys)
        tgt = jnp.where(need, nodes, c)
        return (cand_u.at[tgt].set(u, mode="drop"), cand_h.at[tgt].set(h, mode="drop"),
                cand_pred.at[tgt].set(pred, mode="drop"), ready.at[tgt].set(True, mode="drop"))

    # Only the small candidate arrays pass through the cond, never the particle store.
    cand_u, cand_h, cand_pred, cand_ready = jax.lax.cond(
        jnp.any(need), generate, lambda a: a, (tree.cand_u, tree.cand_h, tree.cand_pred, tree.cand_ready))
    g = problem.goal_dim
    in_tree = (jnp.arange(c) < tree.size)[None, :]
    nodes_d = dict(mean=tree.mean[None], cost=tree.cost[None], p_valid=tree.p_valid[None],
                   p_success=tree.p_success[None], spread=tree.spread[None])

    skipped = jnp.zeros((), jnp.int32)
    if static.predict_dominance:
        # A candidate whose child is already dominated before it is propagated is dropped: a child's
        # bottleneck p_valid and p_success can only fall below its parent's and its spread rarely
        # shrinks, so a tree node near the predicted mean that beats the parent's values at the
        # predicted cost dominates the child too (up to the model noise in the mean and cost).
        pred = cand_pred[nodes]  # (K, A, n)
        col = lambda v: v[nodes][:, None, None]  # noqa: E731
        bound = dict(mean=pred[:, :, None, :],
                     cost=(tree.cost[nodes][:, None] + jnp.linalg.norm(pred[..., :g] - node_mean[:, None, :g],
                                                                       axis=-1))[..., None],
                     p_valid=col(tree.p_valid), p_success=col(tree.p_success), spread=col(tree.spread))
        dom = jnp.any(in_tree[:, None] & dominance(jax.tree.map(lambda v: v[:, None], nodes_d), bound,
                                                   sp.dominance_radius, g, sp.dominance_slack,
                                                   sp.dominance_spread_slack)[0], axis=-1)  # (K, A)
        row = cand_h[nodes]
        skip = valid[:, None] & dom & jnp.isfinite(row)
        skipped = jnp.sum(skip & (occurrence == 0)[:, None], dtype=jnp.int32)  # each node counted once
        cand_h = cand_h.at[jnp.where(valid, nodes, c)].set(jnp.where(skip, jnp.inf, row), mode="drop")

    # -- lines 10-11: the best remaining action of each node (its j-th best for its j-th slot),
    # removed from its set ----------------------------------------------------------------------
    node_h = cand_h[nodes]
    n_cand = node_h.shape[-1]
    rank = jnp.minimum(occurrence, n_cand - 1)[:, None]
    a = jnp.take_along_axis(jnp.argsort(node_h, axis=-1), rank, -1)[:, 0]
    pair = valid & (occurrence < n_cand) & jnp.isfinite(jnp.take_along_axis(node_h, a[:, None], -1)[:, 0])
    cand_h = cand_h.at[jnp.where(pair, nodes, c), a].set(jnp.inf, mode="drop")
    u = cand_u[nodes, a]
    has_actions = tree.has_actions.at[jnp.where(valid, nodes, c)].set(
        jnp.any(jnp.isfinite(cand_h[nodes]), axis=-1), mode="drop")

    # -- lines 12-16: propagation, cost, bottleneck probabilities, overlap -----------------------
    x, pv_step, ps_step, frac = jax.vmap(
        lambda p, ui, kk: belief_step(problem, p, ui, sp, static=static, env=env, key=kk))(
        node_particles, u, jax.random.split(k_prop, k))
    mean = jnp.mean(x, axis=1)
    cost = tree.cost[nodes] + jnp.linalg.norm(mean[:, :g] - node_mean[:, :g], axis=-1)
    h = heuristic(mean, problem.goal, g)
    p_valid = jnp.minimum(tree.p_valid[nodes], pv_step)
    p_success = jnp.minimum(tree.p_success[nodes], ps_step)

    # -- line 17: pruning ---------------------------------------------------------------------------
    ok_valid = p_valid >= sp.delta
    ok_success = p_success >= sp.kappa
    ok_cost = cost + jnp.maximum(h - problem.goal.radius, 0.0) < tree.best_cost
    # Dominance (see ``dominance``): a child dominated by a node of the tree is pruned; tree nodes
    # dominated by a kept child are no longer selected.
    child = dict(mean=mean[:, None], cost=cost[:, None], p_valid=p_valid[:, None], p_success=p_success[:, None],
                 spread=spread(x, g)[:, None])
    node_dom, child_dom = dominance(nodes_d, child, sp.dominance_radius, g, sp.dominance_slack,
                                    sp.dominance_spread_slack)  # (K, C) each
    ok_dom = ~jnp.any(in_tree & node_dom, axis=1)
    keep = pair & ok_valid & ok_success & ok_cost & ok_dom
    slot = tree.size + jnp.cumsum(keep) - 1
    fits = slot < c
    add = keep & fits
    tgt = jnp.where(add, slot, c)
    is_goal = add & (frac >= sp.kappa)

    # -- lines 19-21: add edges; record a better solution ----------------------------------------
    put = lambda arr, val: arr.at[tgt].set(val, mode="drop")  # noqa: E731
    goal_cost = jnp.where(is_goal, cost, jnp.inf)
    j = jnp.argmin(goal_cost)
    improved = goal_cost[j] < tree.best_cost
    log_at = jnp.where(improved, jnp.minimum(tree.num_solutions, MAX_SOLUTIONS - 1), MAX_SOLUTIONS)
    it = tree.iteration + 1

    return tree.replace(
        particles=put(tree.particles, x),
        mean=put(tree.mean, mean),
        parent=put(tree.parent, nodes),
        action=put(tree.action, u),
        depth=put(tree.depth, tree.depth[nodes] + 1),
        cost=put(tree.cost, cost),
        h=put(tree.h, h),
        p_valid=put(tree.p_valid, p_valid),
        p_success=put(tree.p_success, p_success),
        goal_fraction=put(tree.goal_fraction, frac),
        is_goal=put(tree.is_goal, is_goal),
        spread=put(tree.spread, child["spread"][:, 0]),
        active=put(tree.active & ~jnp.any(in_tree & add[:, None] & child_dom & (jnp.arange(c) > 0)[None, :], axis=0),
                   True),
        cand_u=cand_u,
        cand_pred=cand_pred,
        cand_h=put(cand_h, jnp.full(cand_h.shape[1:], jnp.inf)),
        cand_ready=put(cand_ready, False),
        has_actions=put(has_actions, True),
        # line 5: the next step starts from the new nodes that improved the heuristic
        last=jnp.where(add & (h < tree.h[nodes]) & ~is_goal, slot, -1).astype(jnp.int32),
        size=tree.size + jnp.sum(add),
        best_cost=jnp.where(improved, goal_cost[j], tree.best_cost),
        best_node=jnp.where(improved, slot[j], tree.best_node),
        iteration=it,
        expansions=tree.expansions + jnp.sum(pair),
        exhausted=n_sel == 0,
        pruned_validity=tree.pruned_validity + jnp.sum(pair & ~ok_valid),
        pruned_success=tree.pruned_success + jnp.sum(pair & ok_valid & ~ok_success),
        pruned_cost=tree.pruned_cost + jnp.sum(pair & ok_valid & ok_success & ~ok_cost),
        pruned_dominated=tree.pruned_dominated + jnp.sum(pair & ok_valid & ok_success & ok_cost & ~ok_dom),
        skipped_dominated=tree.skipped_dominated + skipped,
        dropped_full=tree.dropped_full + jnp.sum(keep & ~fits),
        num_solutions=tree.num_solutions + improved.astype(jnp.int32),
        sol_iteration=tree.sol_iteration.at[log_at].set(it, mode="drop"),
        sol_cost=tree.sol_cost.at[log_at].set(goal_cost[j], mode="drop"),
        key=key,
    )


def run_steps(tree: Tree, problem: Problem, sp: StepParams, *, static: StepStatic, env: Env) -> Tree:
    """``static.iterations_per_call`` steps in one compiled call: the function ``plan`` jits."""
    _TRACES[0] += 1  # runs only while tracing: counts compilations of the step
    if static.iterations_per_call == 1:
        return step(tree, problem, sp, static=static, env=env)
    return jax.lax.fori_loop(0, static.iterations_per_call,
                             lambda _, t: step(t, problem, sp, static=static, env=env), tree)

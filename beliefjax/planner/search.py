"""One step of ROBUST (Alg. 2) as a composition of named stages.

    step = select -> candidates -> skip_predicted_dominated -> pick_actions -> expand -> prune -> insert

``step`` is a pure function ``Tree -> Tree`` of fixed shapes; ``plan`` jits it once (the tree
donated, so it is updated in place) and calls it from a thin Python loop. With ``batch = K`` a step
selects K (node, action) pairs, a node drawn j times expanding its j best remaining actions, all K
propagations in one vmapped call; K = 1 is Alg. 2 exactly.

Goals are the env's: the goal fraction, the moved goal region of the overlap and the pruning bound
use ``env.goal_distance``, node selection and action ordering ``env.heuristic`` (the planner has no
case for any system).
"""

from __future__ import annotations

import functools
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from beliefjax.belief import expected_p_valid, goal_fraction, goal_overlap, propagate
from beliefjax.env import ActionSpace, Env, Goal
from beliefjax.models.base import BeliefModel
from beliefjax.planner.config import StepParams, StepStatic
from beliefjax.planner.tree import Candidates, Nodes, Tree, insert
from beliefjax.types import Belief


@struct.dataclass
class Problem:
    """What a step needs besides the tree: the models, the env's params, the planning goal
    (``radius`` is the planning goal radius) and the action space."""

    model: BeliefModel
    env_params: Any
    goal: Goal
    space: ActionSpace
    # weights of the state coordinates in dominance's distance (``Env.dominance_scale``), one per coordinate
    dominance_scale: tuple[float, ...] = struct.field(pytree_node=False)
    goal_dim: int = struct.field(pytree_node=False, default=0)


@struct.dataclass
class Footprint:
    """What dominance compares: belief mean, cost-to-come, bottleneck probabilities, spread."""

    mean: jax.Array
    cost: jax.Array
    p_valid: jax.Array
    p_success: jax.Array
    spread: jax.Array

    @staticmethod
    def of(n: Nodes) -> Footprint:
        return Footprint(n.mean, n.cost, n.p_valid, n.p_success, n.spread)


@struct.dataclass
class Selection:
    """The K (node, slot) pairs of a step: ``nodes`` (K,), ``occurrence`` (K,) (the j-th draw of a
    node expands its j-th best action), ``valid`` (K,), ``num_selectable`` ()."""

    nodes: jax.Array
    occurrence: jax.Array
    valid: jax.Array
    num_selectable: jax.Array


def heuristic(env: Env, problem: Problem, x: jax.Array) -> jax.Array:
    """h(b) of belief means x (..., n): the env's heuristic (Sec. 5.2; Euclidean by default)."""
    f = lambda xi: env.heuristic(problem.env_params, xi, problem.goal)  # noqa: E731
    return _over_leading(f, x)


def goal_dist(env: Env, problem: Problem, x: jax.Array) -> jax.Array:
    """The env's goal distance of belief means x (..., n)."""
    f = lambda xi: env.goal_distance(problem.env_params, xi, problem.goal.center)  # noqa: E731
    return _over_leading(f, x)


def _over_leading(f, x: jax.Array) -> jax.Array:
    lead = x.shape[:-1]
    return jax.vmap(f)(x.reshape(-1, x.shape[-1])).reshape(lead)


def _distance(env: Env, problem: Problem):
    return lambda x, c: env.goal_distance(problem.env_params, x, c)


def spread(particles: jax.Array, goal_dim: int) -> jax.Array:
    """RMS distance of particles (M, n) to their mean, in the goal coordinates."""
    p = particles[..., :goal_dim]
    return jnp.sqrt(jnp.mean(jnp.sum((p - jnp.mean(p, -2, keepdims=True)) ** 2, -1), -1))


def dominance(a: Footprint, b: Footprint, radius: jax.Array, scale: tuple[float, ...],
              slack: jax.Array | float = 0.0, spread_slack: jax.Array | float = 0.0) -> tuple[jax.Array, jax.Array]:
    """``(a dominates b, b dominates a)``, broadcasting over the leading axes of a and b.

    A node dominates another when its belief mean lies within ``radius`` of the other's, in the
    distance that weights state coordinate d by ``scale[d]`` (``Env.dominance_scale``: the goal's
    coordinates by default; a hand's loads too, since two beliefs at one position but different
    loads have different futures), and it is no
    worse in any of cost-to-come, bottleneck p_valid, bottleneck p_success and spread: every
    continuation of the other is then at least as good from it. This is the pruning of the sparse tree
    planners (SST, DIRT) that Alg. 2 builds on, carried over to beliefs; without it a tree over a grid
    of actions fills up with copies of the same states. ``radius = 0`` turns it off.

    The probabilities are estimates from M particles (steps of 1 / M), so "no worse" allows ``slack``
    on p_valid and p_success and a relative ``spread_slack`` on the spread; otherwise sampling noise
    alone keeps near-copies of a state apart.
    """
    # Summed coordinate by coordinate: no trailing axis of size g in the (.., C) broadcast (faster on CPU).
    d2 = sum((w * (a.mean[..., d] - b.mean[..., d])) ** 2 for d, w in enumerate(scale) if w)
    close = (radius > 0) & (d2 <= radius**2)

    def no_worse(x: Footprint, y: Footprint):
        return ((x.cost <= y.cost) & (x.p_valid >= y.p_valid - slack)
                & (x.p_success >= y.p_success - slack) & (x.spread <= y.spread * (1.0 + spread_slack)))

    return close & no_worse(a, b), close & no_worse(b, a)


def num_candidates(space: ActionSpace, static: StepStatic) -> int:
    """A (node's candidates): the base actions times the number of ``action_repeats``."""
    return (space.num_actions if space.discrete else static.num_candidates) * len(static.action_repeats)


# --------------------------------------------------------------------------------------------------
def init_tree(problem: Problem, belief: Belief, sp: StepParams, *, static: StepStatic, env: Env,
              key: jax.Array) -> Tree:
    """A tree holding only the root b_0 (Alg. 2 lines 1-3): p_valid = p_success = 1."""
    (m_p, n), g = belief.particles.shape, problem.goal_dim
    tree = Tree.empty(capacity=static.capacity, num_particles=m_p, state_dim=n, action_dim=problem.space.dim,
                      num_candidates=num_candidates(problem.space, static), batch=static.batch, key=key)
    mean0 = belief.mean()
    frac0 = goal_fraction(belief.particles, problem.goal, g, distance=_distance(env, problem))
    root_goal = frac0 >= sp.kappa
    one = jnp.ones((1,), jnp.float32)
    root = Nodes(particles=belief.particles[None], mean=mean0[None], parent=jnp.full((1,), -1, jnp.int32),
                 action=jnp.zeros((1, problem.space.dim), jnp.float32), repeat=jnp.zeros((1,), jnp.int32),
                 depth=jnp.zeros((1,), jnp.int32),
                 cost=jnp.zeros((1,), jnp.float32), h=heuristic(env, problem, mean0[None]),
                 dist=goal_dist(env, problem, mean0[None]), p_valid=one, p_success=one, p_path=one,
                 goal_fraction=frac0[None], is_goal=root_goal[None], spread=spread(belief.particles, g)[None],
                 active=jnp.ones((1,), bool))
    tree, _ = insert(tree, root, jnp.ones((1,), bool))
    return tree.replace(sols=tree.sols.record(jnp.asarray(0, jnp.int32), jnp.where(root_goal, 0.0, jnp.inf),
                                              jnp.asarray(0, jnp.int32)))


# --------------------------------------------------------------------------------------------------
# Stages
# --------------------------------------------------------------------------------------------------
def select(tree: Tree, problem: Problem, sp: StepParams, *, batch: int, key: jax.Array) -> Selection:
    """Alg. 2 lines 5-8 for ``batch`` = K pairs.

    Nodes added in the previous step that improved the heuristic over their parent come first
    (lines 5-6). The other slots are filled by SearchSelection: node i is drawn with probability
    ``(1 - w) softmax(-(c cost + h) / T)_i + w / N`` (c = ``selection_cost_weight``, 1 by default)
    over the N selectable nodes, decreasing in cost-to-come plus heuristic and never zero (with
    ``selection_voronoi`` > 0 a slot may take the node nearest to a random state instead: RRT's
    Voronoi bias, below); the K draws are systematic (one uniform, K evenly spaced points of the
    cumulative distribution: O(C) work, one random number per step). A node drawn j times expands
    its j best remaining actions: ``occurrence`` numbers its slots 0, 1, ...
    A node is selectable when it is in the tree, not dominated, not a goal node, has candidate actions
    left, and its optimistic total ``cost + max(dist - r, 0)`` is below the best solution's cost.
    """
    c, nd = tree.capacity, tree.nodes
    bound = nd.cost + jnp.maximum(nd.dist - problem.goal.radius, 0.0)
    selectable = tree.in_tree() & nd.active & ~nd.is_goal & tree.cand.left & (bound < tree.sols.best_cost)
    n_sel = jnp.sum(selectable)

    forced_ok = (tree.last >= 0) & selectable[jnp.maximum(tree.last, 0)]
    forced = jnp.zeros((c,), bool).at[jnp.where(forced_ok, tree.last, c)].set(True, mode="drop")

    f = sp.cost_weight * nd.cost + nd.h
    z = jnp.where(selectable, -f / sp.temperature, -jnp.inf)
    p_soft = jax.nn.softmax(jnp.where(n_sel > 0, z, 0.0))
    p = (1.0 - sp.uniform) * p_soft + sp.uniform / jnp.maximum(n_sel, 1)
    p = jnp.where(selectable & ~forced, p, 0.0)
    cdf = jnp.cumsum(p)
    total = cdf[-1]
    points = (jax.random.uniform(key) + jnp.arange(batch)) / batch * total
    drawn = jnp.clip(jnp.searchsorted(cdf, points, side="right"), 0, c - 1).astype(jnp.int32)
    drawn_ok = (total > 0) & selectable[drawn] & ~forced[drawn]

    # Voronoi bias (RRT's): a slot with probability ``voronoi`` takes instead the selectable node whose
    # mean is nearest to a state drawn uniformly in the bounding box of the tree's means, widened by
    # half its extent on each side; nodes on the frontier of the explored region are drawn most.
    # Separate random numbers (fold_in), so that voronoi = 0 draws exactly as before.
    # With voronoi = 0 no slot takes it (a uniform is never below 0): the branch that skips the work
    # returns the draws unchanged, bit for bit. The bounding box and the nearest node are read over
    # the tree's prefix (``over_prefix``): min, max and argmin over the free slots change nothing.
    k_vor, k_pt = jax.random.split(jax.random.fold_in(key, 1))
    open_ = selectable & ~forced

    def voronoi(drawn, drawn_ok):
        def nearest(p: int):
            mean, in_tree, op = nd.mean[:p], tree.in_tree()[:p], open_[:p]
            lo = jnp.min(jnp.where(in_tree[:, None], mean, jnp.inf), axis=0)
            hi = jnp.max(jnp.where(in_tree[:, None], mean, -jnp.inf), axis=0)
            ext = 0.5 * (hi - lo)
            target = jax.random.uniform(k_pt, (batch, mean.shape[-1]), minval=lo - ext, maxval=hi + ext)
            d2 = sum((mean[None, :, i] - target[:, i, None]) ** 2 for i in range(mean.shape[-1]))  # (K, p)
            return jnp.argmin(jnp.where(op[None], d2, jnp.inf), axis=1).astype(jnp.int32)

        near = over_prefix(tree, nearest)
        use_vor = (jax.random.uniform(k_vor, (batch,)) < sp.voronoi) & jnp.any(open_)
        return jnp.where(use_vor, near, drawn), jnp.where(use_vor, open_[near], drawn_ok)

    drawn, drawn_ok = jax.lax.cond(sp.voronoi > 0, voronoi, lambda d, o: (d, o), drawn, drawn_ok)

    cand = jnp.concatenate([tree.last, drawn])
    ok = jnp.concatenate([forced_ok, drawn_ok])
    order = jnp.argsort(~ok, stable=True)[:batch]  # the forced nodes first, then the draws
    nodes, valid = cand[order], ok[order]
    earlier = jnp.tril(jnp.ones((batch, batch), bool), -1)
    occurrence = jnp.sum(earlier & (nodes[:, None] == nodes[None, :]) & valid[None, :], axis=1)
    return Selection(jnp.where(valid, nodes, 0).astype(jnp.int32), occurrence.astype(jnp.int32), valid, n_sel)


def candidate_actions(problem: Problem, particles: jax.Array, mean: jax.Array, sp: StepParams, *,
                      static: StepStatic, env: Env, key: jax.Array
                      ) -> tuple[jax.Array, jax.Array, jax.Array, jax.Array]:
    """GenerateCandidateActions(b, delta) for one node: ``(U (A, m), reps (A,), h (A,), predicted means (A, n))``.

    U is the discrete action set, or ``num_candidates`` actions drawn by ``env.sample_action`` (by
    default uniform in the box). Each candidate is scored by the heuristic of its predicted next
    mean at the belief mean, so that it is consumed best first (Alg. 2 line 10): the model's
    ``guide_mean`` (``candidate_means = "guide"``; for the local GP its nearest anchor's solved GP,
    about 20x cheaper than a query with its own neighbours) or its predictive mean ("model").
    With ``filter_candidates``, actions whose expected p_valid (the mean classifier probability over
    ``filter_particles`` of the particles) is below delta get an infinite score: their child would be
    pruned by line 17 anyway, and propagating it is the expensive part.

    Macro-actions (``action_repeats`` R > (1,)): every base action is a candidate once per repeat count r,
    predicted by ``r`` guide steps from the mean, its expected p_valid taken as the one-step value to the
    power r. A = base actions x len(R), ordered action-major.
    """
    space, model = problem.space, problem.model
    if space.discrete:
        u = space.actions.astype(jnp.float32)
    else:
        u = jax.vmap(lambda k: env.sample_action(problem.env_params, key=k))(
            jax.random.split(key, static.num_candidates))
    tm, tp = model.transition, model.transition_params
    if static.candidate_means == "guide":
        one = lambda x, ui: tm.guide_mean(tp, x, ui)  # noqa: E731
    else:
        one = lambda x, ui: tm.predict(tp, x, ui)[0]  # noqa: E731
    repeats, base = static.action_repeats, u  # base: the distinct actions
    if repeats == (1,):
        pred = jax.vmap(lambda ui: one(mean, ui))(u)
        reps = jnp.ones((u.shape[0],), jnp.int32)
    else:
        r_max, at = max(repeats), jnp.asarray([r - 1 for r in repeats])

        def roll(ui):  # the guide's means after 1..r_max steps of ui, taken at each repeat count (R, n)
            def guide_step(x, _):
                nxt = one(x, ui)
                return nxt, nxt

            return jax.lax.scan(guide_step, mean, None, length=r_max)[1][at]

        pred = jax.vmap(roll)(u).reshape(-1, mean.shape[-1])
        reps = jnp.tile(jnp.asarray(repeats, jnp.int32), u.shape[0])
        u = jnp.repeat(u, len(repeats), axis=0)  # a macro candidate: its action once per repeat count
    h = heuristic(env, problem, pred)
    if static.filter_candidates:
        # The expectation over a fixed subset of the particles: the classifier over all M particles
        # for every candidate costs more than the propagation itself.
        sub = particles[np.linspace(0, particles.shape[0] - 1, min(static.filter_particles, particles.shape[0]))
                        .round().astype(np.int32)]
        ev = jax.vmap(lambda ui: expected_p_valid(model, Belief(sub), ui, static.validity_threshold))(base)
        if repeats != (1,):
            ev = jnp.repeat(ev, len(repeats)) ** reps
        h = jnp.where(ev >= sp.delta, h, jnp.inf)
    return u, reps, jnp.where(jnp.isnan(h), jnp.inf, h), pred


def candidates(tree: Tree, sel: Selection, problem: Problem, sp: StepParams, *, static: StepStatic, env: Env,
               key: jax.Array) -> Candidates:
    """Alg. 2 line 9: candidates for the selected nodes that have none yet (a node's first selection).

    Only those nodes are scored (about 5 of K = 8 on point2d; a node drawn twice once): they are
    moved to the front and the first ``b`` rows are generated, b the smallest of 1, 2, 4, ..., K that
    holds them (one branch of a ``lax.switch`` per size), so a step pays for the nodes it needs.
    """
    c, cand, batch = tree.capacity, tree.cand, sel.nodes.shape[0]
    need = sel.valid & ~cand.ready[sel.nodes] & (sel.occurrence == 0)
    n_need = jnp.sum(need, dtype=jnp.int32)
    order = jnp.argsort(~need, stable=True)  # the nodes that need candidates first
    sizes = sorted({min(2**i, batch) for i in range(batch.bit_length() + 1)})

    def generate(size: int) -> tuple[jax.Array, jax.Array, jax.Array, jax.Array, jax.Array]:
        """(slots (K,), u (K, A, m), reps (K, A), h (K, A), pred (K, A, n)): the first ``size`` rows
        generated, the rest padding with slot C (dropped by the scatter)."""
        pad = lambda a: jnp.concatenate([a, jnp.zeros((batch - size,) + a.shape[1:], a.dtype)])  # noqa: E731
        if size == 0:
            return (jnp.full((batch,), c, jnp.int32),
                    *(jnp.zeros((batch,) + a.shape[1:], a.dtype) for a in (cand.u, cand.reps, cand.h, cand.pred)))
        nodes = sel.nodes[order[:size]]
        # Keyed by node, so that a node's candidates do not depend on the slot it was drawn in.
        keys = jax.vmap(lambda i: jax.random.fold_in(key, i))(nodes)
        u, reps, h, pred = jax.vmap(lambda p, mu, kk: candidate_actions(problem, p, mu, sp, static=static, env=env,
                                                                        key=kk))(
            tree.nodes.particles[nodes], tree.nodes.mean[nodes], keys)
        tgt = jnp.where(jnp.arange(size) < n_need, nodes, c).astype(jnp.int32)
        return jnp.concatenate([tgt, jnp.full((batch - size,), c, jnp.int32)]), pad(u), pad(reps), pad(h), pad(pred)

    # Only the K generated rows leave the switch; the scatter into the (C, A) arrays is outside it, so
    # that the conditional neither carries nor copies them (nor the particle store).
    tgt, u, reps, h, pred = by_size(n_need, [0] + sizes, generate)
    return cand.replace(u=cand.u.at[tgt].set(u, mode="drop"), reps=cand.reps.at[tgt].set(reps, mode="drop"),
                        h=cand.h.at[tgt].set(h, mode="drop"),
                        pred=cand.pred.at[tgt].set(pred, mode="drop"), ready=cand.ready.at[tgt].set(True, mode="drop"))


def skip_predicted_dominated(tree: Tree, cand: Candidates, sel: Selection, sp: StepParams, *,
                             goal_dim: int, scale: tuple[float, ...]) -> tuple[Candidates, jax.Array]:
    """Drop candidates whose child is already dominated before it is propagated: ``(cand, skipped)``.

    A child's bottleneck p_valid and p_success can only fall below its parent's and its spread rarely
    shrinks, so a tree node near the predicted mean that beats the parent's values at the predicted
    cost dominates the child too (up to the model noise in the mean and cost).
    """
    c, nd, nodes, g = tree.capacity, tree.nodes, sel.nodes, goal_dim
    pred = cand.pred[nodes]  # (K, A, n)
    col = lambda v: v[nodes][:, None, None]  # noqa: E731
    bound = Footprint(mean=pred[:, :, None, :],
                      cost=(nd.cost[nodes][:, None]
                            + jnp.linalg.norm(pred[..., :g] - nd.mean[nodes][:, None, :g], axis=-1))[..., None],
                      p_valid=col(nd.p_valid), p_success=col(nd.p_success), spread=col(nd.spread))
    def dominated(p: int) -> jax.Array:  # (K, A): a node among the first p slots dominates the child
        everyone = jax.tree.map(lambda v: v[None, None, :p], Footprint.of(nd))
        return jnp.any((jnp.arange(p) < tree.size)[None, None] & dominance(
            everyone, bound, sp.dominance_radius, scale, sp.dominance_slack, sp.dominance_spread_slack)[0], axis=-1)

    dom = over_prefix(tree, dominated)
    row = cand.h[nodes]
    skip = sel.valid[:, None] & dom & jnp.isfinite(row)
    skipped = jnp.sum(skip & (sel.occurrence == 0)[:, None], dtype=jnp.int32)  # each node counted once
    h = cand.h.at[jnp.where(sel.valid, nodes, c)].set(jnp.where(skip, jnp.inf, row), mode="drop")
    return cand.replace(h=h), skipped


def by_size(n: jax.Array, sizes: list[int], fn, *operands):
    """``fn(p, *operands)`` for the smallest p of the ascending static ``sizes`` with p >= n (the last
    when none is): one ``lax.switch`` branch per size, so fixed-shape work scales with a traced count."""
    if len(sizes) == 1:
        return fn(sizes[0], *operands)
    branch = jnp.minimum(jnp.searchsorted(jnp.asarray(sizes, jnp.int32), n), len(sizes) - 1)
    return jax.lax.switch(branch, [functools.partial(fn, p) for p in sizes], *operands)


def over_prefix(tree: Tree, fn):
    """``fn(p)`` for the smallest p of 1024, 4096, 16384, ..., capacity that holds the tree's nodes.

    Nodes fill the slots from 0 (``tree.size``), so work over every node need not read the empty
    slots (``fn`` must return the same shapes for every p).
    """
    c = tree.capacity
    return by_size(tree.size, [p for p in (1024, 4096, 16384, 65536) if p < c] + [c], fn)


def pick_actions(tree: Tree, cand: Candidates, sel: Selection
                 ) -> tuple[Candidates, jax.Array, jax.Array, jax.Array]:
    """Alg. 2 lines 10-11: each pair's action (a node's j-th best for its j-th slot), removed from its
    set. Returns ``(cand, u (K, m), reps (K,), pair (K,))``; ``pair`` is False where no action was left."""
    c, nodes = tree.capacity, sel.nodes
    node_h = cand.h[nodes]
    n_cand = node_h.shape[-1]
    rank = jnp.minimum(sel.occurrence, n_cand - 1)[:, None]
    a = jnp.take_along_axis(jnp.argsort(node_h, axis=-1), rank, -1)[:, 0]
    pair = sel.valid & (sel.occurrence < n_cand) & jnp.isfinite(jnp.take_along_axis(node_h, a[:, None], -1)[:, 0])
    h = cand.h.at[jnp.where(pair, nodes, c), a].set(jnp.inf, mode="drop")
    left = cand.left.at[jnp.where(sel.valid, nodes, c)].set(jnp.any(jnp.isfinite(h[nodes]), axis=-1), mode="drop")
    return cand.replace(h=h, left=left), cand.u[nodes, a], cand.reps[nodes, a], pair


def _one_step(problem: Problem, particles: jax.Array, u: jax.Array, *, static: StepStatic, env: Env,
              key: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Alg. 1 and the MEAN-ONLY collapse for one step: ``(particles_next, p_valid)``."""
    nxt, p_valid = propagate(problem.model, Belief(particles), u, key=key,
                             env=env if static.check_env_validity else None, env_params=problem.env_params,
                             deterministic=static.deterministic, validity_threshold=static.validity_threshold)
    x = nxt.particles
    if static.mean_only:
        x = jnp.broadcast_to(jnp.mean(x, 0, keepdims=True), x.shape)
    return x, p_valid


def belief_step(problem: Problem, particles: jax.Array, u: jax.Array, sp: StepParams, *, static: StepStatic,
                env: Env, key: jax.Array, repeat: jax.Array | int = 1):
    """One (belief, action) pair: Alg. 1, the MEAN-ONLY collapse, and the goal overlap (line 15); with
    ``action_repeats`` other than (1,), the action held for ``repeat`` steps (a ``while_loop``; p_valid the
    product of the steps', the path length the sum of the mean's moves).

    Returns ``(particles_next (M, n), p_valid, p_success, goal_fraction, path length)`` (the length only
    for macro-actions; 0 otherwise).
    """
    g = problem.goal_dim
    if static.action_repeats == (1,):
        x, p_valid = _one_step(problem, particles, u, static=static, env=env, key=key)
        length = jnp.zeros((), jnp.float32)  # expand measures a one-step edge from the stored means
    else:
        def body(carry):
            i, xi, pv, ln = carry
            xn, p = _one_step(problem, xi, u, static=static, env=env, key=jax.random.fold_in(key, i))
            return i + 1, xn, pv * p, ln + jnp.linalg.norm(jnp.mean(xn, 0)[:g] - jnp.mean(xi, 0)[:g])

        carry = (jnp.asarray(0, jnp.int32), particles, jnp.ones((), jnp.float32), jnp.zeros((), jnp.float32))
        _, x, p_valid, length = jax.lax.while_loop(lambda c: (c[0] < repeat) & (c[2] > 0), body, carry)
    dist = _distance(env, problem)
    p_success = goal_overlap(x, problem.goal.radius, goal_dim=g, bandwidth=sp.bandwidth,
                             iterations=static.mean_shift_iterations, num_seeds=static.mean_shift_seeds,
                             distance=dist)
    return x, p_valid, p_success, goal_fraction(x, problem.goal, g, distance=dist), length


def expand(tree: Tree, sel: Selection, u: jax.Array, reps: jax.Array, problem: Problem, sp: StepParams, *,
           static: StepStatic, env: Env, key: jax.Array) -> Nodes:
    """Alg. 2 lines 12-16 for the K pairs (action u (K, m) held for reps (K,) steps): the children as
    K rows of ``Nodes``."""
    nd, nodes, g = tree.nodes, sel.nodes, problem.goal_dim
    x, pv_step, ps_step, frac, length = jax.vmap(
        lambda p, ui, r, kk: belief_step(problem, p, ui, sp, static=static, env=env, key=kk, repeat=r))(
        nd.particles[nodes], u, reps, jax.random.split(key, sel.nodes.shape[0]))
    mean = jnp.mean(x, axis=1)
    if static.action_repeats == (1,):
        length = jnp.linalg.norm(mean[:, :g] - nd.mean[nodes][:, :g], axis=-1)
    return Nodes(
        particles=x, mean=mean, parent=nodes, action=u, repeat=reps, depth=nd.depth[nodes] + reps,
        cost=nd.cost[nodes] + length,
        h=heuristic(env, problem, mean), dist=goal_dist(env, problem, mean),
        p_valid=jnp.minimum(nd.p_valid[nodes], pv_step), p_success=jnp.minimum(nd.p_success[nodes], ps_step),
        p_path=nd.p_path[nodes] * pv_step, goal_fraction=frac, is_goal=frac >= sp.kappa,
        spread=spread(x, g), active=jnp.ones_like(pv_step, bool))


@struct.dataclass
class Verdict:
    """Line 17 for each child: which test it passed; ``keep`` passed all of them."""

    finite: jax.Array
    valid: jax.Array
    success: jax.Array
    cost: jax.Array
    undominated: jax.Array
    keep: jax.Array
    dominates: jax.Array  # (K, C): the child dominates tree node j


def prune(tree: Tree, children: Nodes, pair: jax.Array, problem: Problem, sp: StepParams) -> Verdict:
    """Alg. 2 line 17, and dominance: a child dominated by a node of the tree is pruned. Children whose
    particles are not finite (a model that returned NaN / inf) are pruned and counted apart."""
    finite = jnp.all(jnp.isfinite(children.particles), axis=(1, 2)) & jnp.isfinite(children.cost)
    ok_valid = finite & (children.p_valid >= sp.delta)
    ok_success = children.p_success >= sp.kappa
    ok_cost = children.cost + jnp.maximum(children.dist - problem.goal.radius, 0.0) < tree.sols.best_cost
    kids = jax.tree.map(lambda v: v[:, None], Footprint.of(children))

    def dominated(p: int):  # over the first p slots; the child's dominance padded to (K, C)
        everyone = jax.tree.map(lambda v: v[None, :p], Footprint.of(tree.nodes))
        node_dom, child_dom = dominance(everyone, kids, sp.dominance_radius, problem.dominance_scale,
                                        sp.dominance_slack, sp.dominance_spread_slack)  # (K, p) each
        in_tree = (jnp.arange(p) < tree.size)[None]
        return ~jnp.any(in_tree & node_dom, axis=1), jnp.pad(child_dom, ((0, 0), (0, tree.capacity - p)))

    ok_dom, child_dom = over_prefix(tree, dominated)
    keep = pair & ok_valid & ok_success & ok_cost & ok_dom
    return Verdict(finite, ok_valid, ok_success, ok_cost, ok_dom, keep, child_dom)


def record(tree: Tree, children: Nodes, verdict: Verdict, pair: jax.Array, sel: Selection, skipped: jax.Array
           ) -> Tree:
    """Alg. 2 lines 19-21: add the kept children, retire the nodes they dominate, log a better
    solution, and update the counters."""
    c = tree.capacity
    fits = tree.size + jnp.cumsum(verdict.keep) - 1 < c
    add = verdict.keep & fits
    children = children.replace(is_goal=children.is_goal & add)
    parent_h = tree.nodes.h[sel.nodes]
    retired = jnp.any(tree.in_tree()[None] & add[:, None] & verdict.dominates & (jnp.arange(c) > 0)[None], axis=0)
    tree = tree.replace(nodes=tree.nodes.replace(active=tree.nodes.active & ~retired))
    tree, slot = insert(tree, children, add)

    goal_cost = jnp.where(children.is_goal, children.cost, jnp.inf)
    j = jnp.argmin(goal_cost)
    it = tree.stats.iteration + 1
    tree = tree.replace(sols=tree.sols.record(slot[j], goal_cost[j], it))
    v, st = verdict, tree.stats
    n = lambda m: jnp.sum(m, dtype=jnp.int32)  # noqa: E731
    stats = st.replace(
        iteration=it, expansions=st.expansions + n(pair), exhausted=sel.num_selectable == 0,
        nonfinite=st.nonfinite + n(pair & ~v.finite),
        pruned_validity=st.pruned_validity + n(pair & v.finite & ~v.valid),
        pruned_success=st.pruned_success + n(pair & v.valid & ~v.success),
        pruned_cost=st.pruned_cost + n(pair & v.valid & v.success & ~v.cost),
        pruned_dominated=st.pruned_dominated + n(pair & v.valid & v.success & v.cost & ~v.undominated),
        skipped_dominated=st.skipped_dominated + skipped, dropped_full=st.dropped_full + n(verdict.keep & ~fits))
    # line 5: the next step starts from the new nodes that improved the heuristic
    last = jnp.where(add & (children.h < parent_h) & ~children.is_goal, slot, -1).astype(jnp.int32)
    return tree.replace(stats=stats, last=last)


def step(tree: Tree, problem: Problem, sp: StepParams, *, static: StepStatic, env: Env) -> Tree:
    """One iteration of Alg. 2 (K = ``static.batch`` expansions)."""
    key, k_sel, k_cand, k_prop = jax.random.split(tree.key, 4)
    sel = select(tree, problem, sp, batch=static.batch, key=k_sel)
    cand = candidates(tree, sel, problem, sp, static=static, env=env, key=k_cand)
    skipped = jnp.zeros((), jnp.int32)
    if static.predict_dominance:
        cand, skipped = skip_predicted_dominated(tree, cand, sel, sp, goal_dim=problem.goal_dim,
                                                   scale=problem.dominance_scale)
    cand, u, reps, pair = pick_actions(tree, cand, sel)
    tree = tree.replace(cand=cand, key=key)
    children = expand(tree, sel, u, reps, problem, sp, static=static, env=env, key=k_prop)
    verdict = prune(tree, children, pair, problem, sp)
    return record(tree, children, verdict, pair, sel, skipped)


def run_steps(tree: Tree, problem: Problem, sp: StepParams, *, static: StepStatic, env: Env) -> Tree:
    """``static.iterations_per_call`` steps in one compiled call: the function ``plan`` jits."""
    if static.iterations_per_call == 1:
        return step(tree, problem, sp, static=static, env=env)
    return jax.lax.fori_loop(0, static.iterations_per_call,
                             lambda _, t: step(t, problem, sp, static=static, env=env), tree)

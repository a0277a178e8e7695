"""The belief-space search tree as preallocated device arrays, in four parts.

``Nodes`` holds one row per tree node (leading axis: the tree ``capacity`` C), ``Candidates`` the
candidate actions of every node (C, A), ``Stats`` the search's counters and ``Solutions`` the best
solution and the log of improvements. Unused node slots sit past ``size``; ``parent`` holds -1 for
the root and for free slots. Growing the tree writes rows into these arrays, so their shapes, and
the compiled step, never change.

A new per-node quantity is one field of ``Nodes`` (with its empty value in ``Nodes.empty``) and one
entry where the step builds its children; ``insert`` writes every field.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import struct

MAX_SOLUTIONS = 64  # improvements logged on the device (iteration, cost); later ones overwrite the last


@struct.dataclass
class Nodes:
    """Per-node arrays; leading axis C in the tree, K for a batch of children.

    particles (M, n), mean (n,): the belief; parent (i32, -1: root or free), action (m,) that led to
    the node, held for ``repeat`` steps (i32; 0 at the root), depth (steps from the root);
    cost: cost-to-come (cumulative distance of the belief mean); h: the env's
    heuristic; dist: the env's goal distance of the mean (bounds the remaining cost); p_valid,
    p_success: bottleneck (minimum) probabilities along the path (Alg. 2 lines 14-16); p_path: the
    product of the per-step survival fractions along the path (the predicted probability that an
    execution stays valid); goal_fraction: fraction of particles inside the goal; is_goal: passes the
    final test; spread: RMS distance of the particles to their mean (goal coordinates); active:
    False once another node dominates it (never selected again).
    """

    particles: jax.Array
    mean: jax.Array
    parent: jax.Array
    action: jax.Array
    repeat: jax.Array
    depth: jax.Array
    cost: jax.Array
    h: jax.Array
    dist: jax.Array
    p_valid: jax.Array
    p_success: jax.Array
    p_path: jax.Array
    goal_fraction: jax.Array
    is_goal: jax.Array
    spread: jax.Array
    active: jax.Array

    @staticmethod
    def empty(capacity: int, num_particles: int, state_dim: int, action_dim: int) -> Nodes:
        c, f32, i32 = capacity, jnp.float32, jnp.int32
        inf = jnp.full((c,), jnp.inf, f32)
        zero = jnp.zeros((c,), f32)
        return Nodes(particles=jnp.zeros((c, num_particles, state_dim), f32), mean=jnp.zeros((c, state_dim), f32),
                     parent=jnp.full((c,), -1, i32), action=jnp.zeros((c, action_dim), f32),
                     repeat=jnp.zeros((c,), i32), depth=jnp.zeros((c,), i32), cost=inf, h=inf, dist=inf,
                     p_valid=zero, p_success=zero,
                     p_path=zero, goal_fraction=zero, is_goal=jnp.zeros((c,), bool), spread=inf,
                     active=jnp.zeros((c,), bool))


@struct.dataclass
class Candidates:
    """GenerateCandidateActions' output of every node (Alg. 2 line 9 runs once per node).

    u (C, A, m) actions; reps (C, A) the steps each is held (PlannerConfig.action_repeats);
    h (C, A) predicted heuristic (inf: used or dropped); pred (C, A, n) the
    predicted next mean; ready (C,) generated; left (C,) not generated yet, or some left.
    """

    u: jax.Array
    reps: jax.Array
    h: jax.Array
    pred: jax.Array
    ready: jax.Array
    left: jax.Array

    @staticmethod
    def empty(capacity: int, num_candidates: int, state_dim: int, action_dim: int) -> Candidates:
        c, a = capacity, num_candidates
        return Candidates(u=jnp.zeros((c, a, action_dim), jnp.float32), reps=jnp.ones((c, a), jnp.int32),
                          h=jnp.full((c, a), jnp.inf, jnp.float32),
                          pred=jnp.zeros((c, a, state_dim), jnp.float32), ready=jnp.zeros((c,), bool),
                          left=jnp.ones((c,), bool))

    def reset(self, tgt: jax.Array) -> Candidates:
        """Fresh (not generated) candidate rows at slots ``tgt`` (out-of-range slots are dropped)."""
        return self.replace(h=self.h.at[tgt].set(jnp.inf, mode="drop"),
                            ready=self.ready.at[tgt].set(False, mode="drop"),
                            left=self.left.at[tgt].set(True, mode="drop"))


@struct.dataclass
class Stats:
    """Counters of the search (scalars, int32 unless said)."""

    iteration: jax.Array
    expansions: jax.Array
    exhausted: jax.Array          # bool: no node could be selected in the last step
    pruned_validity: jax.Array    # children pruned by delta
    pruned_success: jax.Array     # ... by kappa
    pruned_cost: jax.Array        # ... by the best solution's cost
    pruned_dominated: jax.Array   # ... by a dominating node nearby
    skipped_dominated: jax.Array  # candidates dropped unpropagated: their predicted child is dominated
    dropped_full: jax.Array       # children lost because the tree was full
    nonfinite: jax.Array          # children whose particles the model returned as NaN / inf (pruned)

    @staticmethod
    def empty() -> Stats:
        z = jnp.asarray(0, jnp.int32)
        return Stats(iteration=z, expansions=z, exhausted=jnp.asarray(False), pruned_validity=z, pruned_success=z,
                     pruned_cost=z, pruned_dominated=z, skipped_dominated=z, dropped_full=z, nonfinite=z)


@struct.dataclass
class Solutions:
    """The best solution (node, cost) and the log of improvements (MAX_SOLUTIONS,)."""

    best_cost: jax.Array
    best_node: jax.Array
    count: jax.Array
    iteration: jax.Array
    cost: jax.Array

    @staticmethod
    def empty() -> Solutions:
        return Solutions(best_cost=jnp.asarray(jnp.inf, jnp.float32), best_node=jnp.asarray(-1, jnp.int32),
                         count=jnp.asarray(0, jnp.int32), iteration=jnp.zeros((MAX_SOLUTIONS,), jnp.int32),
                         cost=jnp.full((MAX_SOLUTIONS,), jnp.inf, jnp.float32))

    def record(self, node: jax.Array, cost: jax.Array, iteration: jax.Array) -> Solutions:
        """Log ``(iteration, cost)`` and make ``node`` the best if ``cost`` beats the best."""
        improved = cost < self.best_cost
        at = jnp.where(improved, jnp.minimum(self.count, MAX_SOLUTIONS - 1), MAX_SOLUTIONS)
        return Solutions(best_cost=jnp.where(improved, cost, self.best_cost),
                         best_node=jnp.where(improved, node, self.best_node),
                         count=self.count + improved.astype(jnp.int32),
                         iteration=self.iteration.at[at].set(iteration, mode="drop"),
                         cost=self.cost.at[at].set(cost, mode="drop"))


@struct.dataclass
class Tree:
    """C nodes of M particles of dimension n, A candidate actions of dimension m, K pairs per step.

    last (K,): nodes added in the previous step that improved the heuristic over their parent (-1: none);
    size: nodes in use; key: the search's PRNG key.
    """

    nodes: Nodes
    cand: Candidates
    stats: Stats
    sols: Solutions
    last: jax.Array
    size: jax.Array
    key: jax.Array

    @property
    def capacity(self) -> int:
        return self.nodes.parent.shape[0]

    @staticmethod
    def empty(*, capacity: int, num_particles: int, state_dim: int, action_dim: int, num_candidates: int,
              batch: int, key: jax.Array) -> Tree:
        """A tree with no node (``insert`` the root next)."""
        return Tree(nodes=Nodes.empty(capacity, num_particles, state_dim, action_dim),
                    cand=Candidates.empty(capacity, num_candidates, state_dim, action_dim),
                    stats=Stats.empty(), sols=Solutions.empty(), last=jnp.full((batch,), -1, jnp.int32),
                    size=jnp.asarray(0, jnp.int32), key=key)

    def in_tree(self) -> jax.Array:
        """(C,) bool: slots holding a node."""
        return jnp.arange(self.capacity) < self.size


def insert(tree: Tree, children: Nodes, add: jax.Array) -> tuple[Tree, jax.Array]:
    """Append the children (K rows) where ``add`` (K,) holds, in order, into the free slots.

    Returns the tree and each child's slot (K,) (meaningless where not added). ``add`` must already
    exclude children that do not fit (``slot >= capacity``).
    """
    slot = tree.size + jnp.cumsum(add) - 1
    tgt = jnp.where(add, slot, tree.capacity)
    nodes = jax.tree.map(lambda arr, val: arr.at[tgt].set(val, mode="drop"), tree.nodes, children)
    return tree.replace(nodes=nodes, cand=tree.cand.reset(tgt), size=tree.size + jnp.sum(add, dtype=jnp.int32)), slot


def summary(tree: Tree) -> jax.Array:
    """(6,) float32: iteration, size, best_cost, exhausted or full, num_solutions, expansions.

    The one small array the host pulls to check progress.
    """
    full = tree.size >= tree.capacity
    return jnp.stack([tree.stats.iteration.astype(jnp.float32), tree.size.astype(jnp.float32), tree.sols.best_cost,
                      (tree.stats.exhausted | full).astype(jnp.float32), tree.sols.count.astype(jnp.float32),
                      tree.stats.expansions.astype(jnp.float32)])

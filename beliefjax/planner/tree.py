"""The belief-space search tree as preallocated device arrays.

Every array has the tree ``capacity`` C as its leading axis; unused slots sit past ``size`` and
``parent`` holds -1 for the root and for free slots. Growing the tree writes into these arrays, so
their shapes, and the compiled step, never change.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import struct

MAX_SOLUTIONS = 64  # improvements logged on the device (iteration, cost); later ones overwrite the last


@struct.dataclass
class Tree:
    """C nodes, M particles of dimension n, A candidate actions of dimension m, K pairs per step.

    particles (C, M, n), mean (C, n): the belief of each node;
    parent (C,) i32 (-1: root or free), action (C, m): the action that led to the node, depth (C,);
    cost (C,): cost-to-come (cumulative distance of the belief mean), h (C,): Euclidean heuristic;
    p_valid, p_success (C,): bottleneck (minimum) probabilities along the path (Alg. 2 lines 14-16);
    goal_fraction (C,): fraction of particles inside the goal ball; is_goal (C,): passes the final test;
    spread, active (C,): belief spread and dominance flag (see ``search.dominance``);
    cand_u (C, A, m), cand_h (C, A): candidate actions and their predicted heuristic (inf: used or
    dropped); cand_ready (C,): candidates generated (Alg. 2 line 9 runs once per node);
    last (K,): nodes added in the previous step that improved the heuristic over their parent (-1: none).
    """

    particles: jax.Array
    mean: jax.Array
    parent: jax.Array
    action: jax.Array
    depth: jax.Array
    cost: jax.Array
    h: jax.Array
    p_valid: jax.Array
    p_success: jax.Array
    goal_fraction: jax.Array
    is_goal: jax.Array
    spread: jax.Array             # (C,) RMS distance of the particles to their mean (goal coordinates)
    active: jax.Array             # (C,) False once another node dominates it (never selected again)
    cand_u: jax.Array
    cand_h: jax.Array
    cand_pred: jax.Array          # (C, A, n) predicted next mean of each candidate
    cand_ready: jax.Array
    has_actions: jax.Array        # (C,) candidates not generated yet, or some left
    last: jax.Array
    size: jax.Array
    best_cost: jax.Array
    best_node: jax.Array
    iteration: jax.Array
    expansions: jax.Array
    exhausted: jax.Array          # no node could be selected in the last step
    pruned_validity: jax.Array    # children pruned by delta
    pruned_success: jax.Array     # ... by kappa
    pruned_cost: jax.Array        # ... by the best solution's cost
    pruned_dominated: jax.Array   # ... by a dominating node nearby
    skipped_dominated: jax.Array  # candidates dropped unpropagated: their predicted child is dominated
    dropped_full: jax.Array       # children lost because the tree was full
    num_solutions: jax.Array
    sol_iteration: jax.Array      # (MAX_SOLUTIONS,) iteration of each improvement
    sol_cost: jax.Array           # (MAX_SOLUTIONS,)
    key: jax.Array

    @property
    def capacity(self) -> int:
        return self.parent.shape[0]


def summary(tree: Tree) -> jax.Array:
    """(6,) float32: iteration, size, best_cost, exhausted or full, num_solutions, expansions.

    The one small array the host pulls to check progress.
    """
    full = tree.size >= tree.capacity
    return jnp.stack([tree.iteration.astype(jnp.float32), tree.size.astype(jnp.float32), tree.best_cost,
                      (tree.exhausted | full).astype(jnp.float32), tree.num_solutions.astype(jnp.float32),
                      tree.expansions.astype(jnp.float32)])

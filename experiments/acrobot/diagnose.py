"""Why ROBUST does not solve the Table 1 acrobot: the search's state over time (docs/acrobot.md).

Runs the planner's compiled step from the Table 1 start belief (the table1 config plus overrides) and
prints, every ``--every`` seconds: steps, expansions, tree size, the pruning counters, and over the
tree's nodes the best goal fraction, the closest belief mean to the goal, p_valid / p_success / spread
of the nodes near the goal.

    python -m experiments.acrobot.diagnose --seeds 0 1 --seconds 60 -- \
        experiment.by_algorithm.robust.planner.particles=50
"""

from __future__ import annotations

import argparse
import functools
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np

from beliefjax.config import env_from_config
from beliefjax.pipeline import build_model
from beliefjax.planner.loop import _init_tree, _run_steps, make_problem, planning_goal, start_belief
from beliefjax.types import Belief
from experiments.table1 import algorithm_env_node, algorithm_models_node, load_config, model_spec


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, nargs="+", default=[0])
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--every", type=float, default=10.0)
    ap.add_argument("--algorithm", default="robust")
    ap.add_argument("overrides", nargs="*")
    a = ap.parse_args(argv)
    c, _, planners = load_config(a.overrides)
    env = env_from_config(algorithm_env_node(c, a.algorithm))  # the algorithm's env and models, as Table 1's
    params = env.default_params()
    model, _ = build_model(model_spec(algorithm_models_node(c, a.algorithm)), env, params, progress=False)
    base = planners[a.algorithm]
    print({k: getattr(base, k) for k in ("particles", "filter_particles", "num_candidates", "batch", "delta",
                                         "kappa", "dominance_radius", "selection_uniform")}, flush=True)
    for seed in a.seeds:
        cfg = type(base)(**{**base.__dict__, "seed": seed})
        k_b, _ = jax.random.split(jax.random.key(seed))
        b0 = start_belief(env, params, cfg, key=k_b)
        goal = planning_goal(env, params, cfg)
        static, sp = cfg.static(), cfg.step_params(float(goal.radius))
        problem = make_problem(model, env, params, goal)
        run = functools.partial(_run_steps, static=static, env=env)
        tree = _init_tree(problem, Belief(jnp.asarray(b0.particles)), sp, static=static, env=env,
                          key=jax.random.key(seed))
        tree = run(tree, problem, sp)
        jax.block_until_ready(tree)
        t0, nxt = time.monotonic(), a.every
        while True:
            tree = run(tree, problem, sp)
            el = time.monotonic() - t0
            solved = int(tree.sols.count) > 0
            if el >= nxt or el >= a.seconds or solved or bool(tree.stats.exhausted):
                report(seed, el, tree, float(goal.radius), env, params)
                nxt += a.every
                if el >= a.seconds or solved or bool(tree.stats.exhausted):
                    break
    return 0


def report(seed, el, tree, r, env, params):
    st = jax.device_get(tree.stats)
    nd = jax.device_get(tree.nodes)
    size = int(np.asarray(tree.size))
    gf, dist, pv, ps, spr, h = (np.asarray(getattr(nd, f))[:size] for f in
                                ("goal_fraction", "dist", "p_valid", "p_success", "spread", "h"))
    near = dist <= r
    tip_y = np.asarray(jax.vmap(lambda x: env.joint_positions(params, x)[1][1])(jnp.asarray(nd.mean[:size])))
    i = int(np.argmax(gf))
    j = int(np.argmin(dist))
    print(f"seed {seed} t {el:5.1f}s steps {int(st.iteration)} exp {int(st.expansions)} nodes {size} "
          f"pruned v/s/c/dom/skip {int(st.pruned_validity)}/{int(st.pruned_success)}/{int(st.pruned_cost)}/"
          f"{int(st.pruned_dominated)}/{int(st.skipped_dominated)} | best goal_frac {gf[i]:.2f} (dist {dist[i]:.2f} "
          f"pv {pv[i]:.2f} ps {ps[i]:.2f} spread {spr[i]:.2f}) | min dist {dist[j]:.2f} (gf {gf[j]:.2f} spread "
          f"{spr[j]:.2f}) min h {h.min():.2f} max tip y {tip_y.max():.2f} | means in goal {int(near.sum())} solved "
          f"{bool(np.isfinite(np.asarray(tree.sols.best_cost)))}", flush=True)


if __name__ == "__main__":
    sys.exit(main())

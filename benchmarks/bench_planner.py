"""ROBUST on point2d: time to first solution, iterations/s and expansions/s, with baselines in the same run.

    python benchmarks/bench_planner.py                       # analytic model, K = 1 vs K = 8, 32
    python benchmarks/bench_planner.py --batches 1 16 64 256 --seeds 5
    python benchmarks/bench_planner.py --model gp --checkpoint runs/models/gp/model.msgpack \
        --classifier runs/models/classifier/model.msgpack --batches 1 8 32 128
    python benchmarks/bench_planner.py --model gp --data data/point2d    # collect (if missing) and fit here
    python benchmarks/bench_planner.py --model gp --checkpoint ... --classifier ... --batches 8 \
        --candidate-means model guide     # candidates ordered by the GP's own mean, then by its guide

Two comparisons, both measured in this run on this device:
1. the planner expanding K = 1 (node, action) pair per step (Alg. 2 as written) against K pairs in
   one vmapped call (same planner, same settings, stop at the first solution);
2. one Alg. 1 propagation of a 420-particle belief: the vmapped, jitted ``propagate`` against a
   Python loop over the particles calling a jitted one-particle step (the per-particle way).
Prints the device, JAX version and a JSON line per measurement.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np

import beliefjax
from beliefjax import pipeline
from beliefjax.belief import propagate
from beliefjax.models import BeliefModel
from beliefjax.planner import PlannerConfig, plan, start_belief


def build_model(args, env, params) -> BeliefModel:
    """The analytic model, or the local GP + classifier: loaded from checkpoints, or fitted in this run
    on ``--data`` (collected there first when missing), with the Table 2 settings."""
    if args.model == "analytic":
        return pipeline.build_model(pipeline.ModelSpec(), env, params)[0]
    if args.checkpoint and args.classifier:
        spec = pipeline.ModelSpec(transition=args.checkpoint, validity=args.classifier,
                                  neighbor_mode=args.neighbor_mode, gp_solver=args.gp_solver)
        return pipeline.build_model(spec, env, params)[0]
    from pathlib import Path

    from beliefjax import data as bdata

    if not (Path(args.data) / bdata.MANIFEST).exists():
        from beliefjax.collect import CollectConfig, collect

        collect(env, args.data, CollectConfig(transitions=args.transitions), progress=False)
    spec = pipeline.ModelSpec(transition=pipeline.FIT_GP, validity=pipeline.FIT_CLASSIFIER,
                              neighbor_mode=args.neighbor_mode, gp_solver=args.gp_solver, data=args.data,
                              gp=dict(k=args.gp_k, hyper_mode="anchors", num_anchors=args.gp_anchors),
                              classifier=dict(hidden=(256, 256, 256), train=dict(max_epochs=60, patience=6)))
    t = time.perf_counter()
    model, info = pipeline.build_model(spec, env, params, progress=False)
    print(json.dumps(dict(what="fit_models", transitions=info["transitions"],
                          seconds=round(time.perf_counter() - t, 1))))
    return model


def bench_planner(model, env, params, args) -> list[dict]:
    rows = []
    for cm in args.candidate_means:
        for k in args.batches:
            times, its, exps, iters_s, exps_s, solved = [], [], [], [], [], 0
            for seed in range(args.seeds):
                cfg = PlannerConfig.preset("robust", delta=args.delta, kappa=0.9, goal_radius=0.08,
                                           particles=args.particles, batch=k, capacity=args.capacity,
                                           time_limit=args.time_limit, candidate_means=cm,
                                           stop_at_first_solution=True, seed=seed, sync_every=args.sync_every)
                b0 = start_belief(env, params, cfg, key=jax.random.key(seed))
                r = plan(model, env, b0, cfg, key=jax.random.key(seed))
                if r.solved:
                    solved += 1
                    times.append(r.first_solution_time)
                its.append(r.iterations)
                exps.append(r.expansions)
                iters_s.append(r.iterations / r.wall_time)
                exps_s.append(r.expansions / r.wall_time)
            row = dict(what="planner_first_solution", batch=k, candidate_means=cm, particles=args.particles,
                       seeds=args.seeds, solved=solved,
                       first_solution_s_median=statistics.median(times) if times else None,
                       first_solution_s_all=[round(t, 3) for t in times], iterations_median=statistics.median(its),
                       expansions_median=statistics.median(exps), iterations_per_s=statistics.median(iters_s),
                       expansions_per_s=statistics.median(exps_s), compile_s=round(r.compile_time, 2))
            rows.append(row)
            print(json.dumps(row), flush=True)

    def med(cm, k):
        return next((r["first_solution_s_median"] for r in rows if r["candidate_means"] == cm and r["batch"] == k),
                    None)

    for row in rows:
        cm, k, t = row["candidate_means"], row["batch"], row["first_solution_s_median"]
        bases = []
        if k != args.batches[0]:
            bases.append((f"K={args.batches[0]}", med(cm, args.batches[0])))
        if cm != args.candidate_means[0]:
            bases.append((f"candidate_means={args.candidate_means[0]}", med(args.candidate_means[0], k)))
        for what, base in bases:
            if base and t:
                print(f"K={k}, candidate_means={cm}: first solution {t:.2f} s vs {what} {base:.2f} s -> "
                      f"{base / t:.2f}x")
    return rows


def bench_propagation(model, env, params, args) -> dict:
    m = args.particles
    b = env.initial_belief(params, m, key=jax.random.key(0))
    u = jnp.array([1.0, 0.0])
    batched = jax.jit(lambda bb, k: propagate(model, bb, u, key=k, env=env, env_params=params))
    jax.block_until_ready(batched(b, jax.random.key(0)))
    reps = args.prop_reps
    t = time.perf_counter()
    for i in range(reps):
        out = batched(b, jax.random.key(i))
    jax.block_until_ready(out)
    t_batched = (time.perf_counter() - t) / reps

    # The per-particle way: for each particle a validity draw and a model step, one call each.
    @jax.jit
    def one(x, k):
        k_v, k_m = jax.random.split(k)
        p_s = model.validity.p_success(model.validity_params, x, u)
        alive = jax.random.uniform(k_v) <= p_s
        return model.transition.sample_next(model.transition_params, x, u, key=k_m), alive

    xs = list(b.particles)
    one(xs[0], jax.random.key(0))[0].block_until_ready()
    loops = max(1, reps // 20)
    t = time.perf_counter()
    for r in range(loops):
        keys = jax.random.split(jax.random.key(r), m)
        res = [one(x, k) for x, k in zip(xs, keys)]
        nxt = np.stack([np.asarray(a) for a, _ in res])
        alive = np.array([bool(a) for _, a in res])
        if alive.any():  # duplicate survivors, as Alg. 1 does
            nxt[~alive] = nxt[np.random.default_rng(r).choice(np.flatnonzero(alive), (~alive).sum())]
    t_loop = (time.perf_counter() - t) / loops
    row = dict(what="propagate_one_belief", particles=m, batched_ms=round(t_batched * 1e3, 3),
               per_particle_loop_ms=round(t_loop * 1e3, 3), speedup=round(t_loop / t_batched, 1))
    print(json.dumps(row), flush=True)
    return row


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--env", default="point2d")
    ap.add_argument("--model", choices=("analytic", "gp"), default="analytic")
    ap.add_argument("--checkpoint", default=None, help="--model gp: a local GP checkpoint (python -m beliefjax.train)")
    ap.add_argument("--classifier", default=None, help="--model gp: a classifier checkpoint")
    ap.add_argument("--data", default="data/point2d", help="--model gp without checkpoints: the dataset to fit on "
                    "(collected there first if missing)")
    ap.add_argument("--transitions", type=int, default=500_000)
    ap.add_argument("--gp-k", type=int, default=100)
    ap.add_argument("--gp-anchors", type=int, default=10_000)
    ap.add_argument("--neighbor-mode", default="mean", choices=("mean", "particle"))
    ap.add_argument("--gp-solver", default="cholesky", choices=("cholesky", "blocked"),
                    help="the GP's per-query solver (candidate means; per-particle propagation)")
    ap.add_argument("--batches", type=int, nargs="+", default=[1, 8, 32])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--particles", type=int, default=420)
    ap.add_argument("--capacity", type=int, default=20_000)
    ap.add_argument("--delta", type=float, default=None, help="default 0.99 on point2d, 0.95 on point2d_authors")
    ap.add_argument("--time-limit", type=float, default=300.0)
    ap.add_argument("--sync-every", type=int, default=4)
    ap.add_argument("--prop-reps", type=int, default=200)
    ap.add_argument("--skip-propagation", action="store_true")
    ap.add_argument("--candidate-means", nargs="+", default=["guide"], choices=("guide", "model"),
                    help="how candidates are ordered: the model's guide_mean (default) and / or its predictive "
                         "mean; the first is the baseline of the others")
    args = ap.parse_args(argv)
    if args.delta is None:
        args.delta = 0.95 if args.env == "point2d_authors" else 0.99
    dev = jax.devices()[0]
    print(f"device: {dev.platform} {dev.device_kind} (x{jax.device_count()}), jax {jax.__version__}, "
          f"python {platform.python_version()}, model {args.model}", flush=True)
    env = beliefjax.make(args.env)
    params = env.default_params()
    model = build_model(args, env, params)
    if not args.skip_propagation:
        bench_propagation(model, env, params, args)
    bench_planner(model, env, params, args)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The hand's Table 3 ROBUST search: expansions per second at a fixed iteration budget, a per-stage
profile of the planner step, and the same measurements at a baseline commit in the same invocation.

    python benchmarks/bench_hand_planner.py --goal 1 --iterations 400                 # this tree only
    python benchmarks/bench_hand_planner.py --goal 1 --iterations 400 --baseline HEAD  # and HEAD's planner
    python benchmarks/bench_hand_planner.py --model gp --iterations 100 --baseline HEAD

The problem is Table 3's (``experiments/table3.py``): the hand env, the planning preset
``beliefjax/conf/planning/hand.yaml`` on top of the ROBUST planner node (420 particles, K = 1), the
goal's obstacles (inflated) and the workspace fitted to ``data/hand_2m4``, the models from
``experiments/conf/models/hand_<model>.yaml``; the seed is Table 3's (``seed + 100 g``, run 0). The
planner runs ``plan`` with ``max_iterations`` = ``--iterations`` (no time limit in reach), so every
run does the same work; expansions / s = expansions / plan's wall time (compilation excluded).

Per stage (each its own jitted function on the tree state after the run, ``--reps`` calls, median):
select, candidates (the model's guide mean of every action and the classifier filter, for one node
with no candidates yet), skip_predicted_dominated, pick_actions, and the expansion split into the
classifier on the particles, the transition model, the env's workspace / obstacle check, the
mean-shift goal overlap and the goal fraction; prune (dominance over the tree prefix) and record
(insert, with the tree donated). ``step`` is the whole compiled step (tree donated); ``host`` is the
wall per iteration in ``plan`` minus ``step``: dispatch, the loop's checks and syncs.

``--baseline REV`` checks REV out in a git worktree (``/tmp/bench-hand-planner-<rev>``) and runs this
script there (``PYTHONPATH`` pointing at it) in a subprocess, then compares: expansions / s, each
stage, and the search's results at the fixed seed (tree means and parents, path, particles, counters:
equal bit for bit or not). Prints the device, ``uptime`` and a JSON line per measurement.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.append(str(ROOT))  # experiments/ (after PYTHONPATH, so that a baseline's worktree comes first)


def uptime() -> str:
    return subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()


def setup(args):
    """(model, env, plan_params, cfg, belief) of Table 3's ROBUST trial for goal ``args.goal`` (1-based)."""
    from beliefjax.config import CONF_DIR as PACKAGE_CONF_DIR
    from beliefjax.config import compose, env_from_config, to_container
    from beliefjax.pipeline import build_model
    from beliefjax.planner import PlannerConfig
    from beliefjax.planner.loop import start_belief
    from experiments.table3 import CONF_DIR, goal_list, hand_workspace, model_spec, planner_config, trial_params

    over = [f"models={'hand_' + args.model}", f"experiment.goal_indices=[{args.goal - 1}]",
            f"hydra.searchpath=[file://{PACKAGE_CONF_DIR}]"]
    if args.experiment != "table3":
        over.append(f"experiment={args.experiment}")
    cfg = compose("table3", over, config_dir=CONF_DIR)
    c = to_container(cfg)
    exp = c["experiment"]
    env = env_from_config(cfg.env)
    params = env.default_params()
    (g, center, circles), = goal_list(exp)
    ws = exp["workspace"]
    # the data's held positions, or the .npz of them saved by --save-held-positions (a machine without the data)
    workspace, held = hand_workspace(args.held_positions or c["models"]["data"], float(ws["cell"]),
                                     int(ws["min_count"]), int(ws.get("grow", 0)))
    if args.save_held_positions:
        np.savez_compressed(args.save_held_positions, xy=held.astype(np.float32))
    model, _ = build_model(model_spec(c["models"]), env, params, progress=False)
    plan_params, _ = trial_params(env, params, center, circles, exp, workspace)
    pc = planner_config(c["planners"]["robust"], "robust", exp)
    seed = int(exp["seed"]) + 100 * g
    pc = PlannerConfig(**{**pc.__dict__, "seed": seed, "time_limit": 1e6, "max_iterations": args.iterations,
                          "stop_at_first_solution": False, **json.loads(args.overrides)})
    k_b, _ = jax.random.split(jax.random.key(seed))
    return model, env, plan_params, pc, start_belief(env, plan_params, pc, key=k_b)


def fingerprint(res) -> dict:
    """Digests of what a search produced (bitwise), and the counters."""
    def digest(*arrays) -> str:
        h = hashlib.sha256()
        for a in arrays:
            h.update(np.ascontiguousarray(a).tobytes())
        return h.hexdigest()[:16]

    return dict(tree=digest(res.tree_means, res.tree_parents), path=digest(res.actions, res.means, res.particles),
                path_probs=digest(res.p_valid, res.p_success, res.goal_fraction, res.p_path),
                stats=dict(iterations=res.iterations, expansions=res.expansions, tree_size=res.tree_size,
                           solved=res.solved, cost=res.cost, num_solutions=len(res.solutions), pruned=res.pruned))


def bench_plan(model, env, params, cfg, belief, repeats: int) -> dict:
    from beliefjax.planner import plan

    walls, res, cpu = [], None, 0.0
    for _ in range(repeats):
        c = time.process_time()
        res = plan(model, env, belief, cfg, env_params=params)
        cpu = time.process_time() - c  # of the last run (its compilation a cache hit): both cores' seconds
        walls.append(res.wall_time)
    wall = statistics.median(walls)
    return dict(expansions=res.expansions, iterations=res.iterations, wall_s=[round(w, 3) for w in walls],
                expansions_per_s=res.expansions / wall, ms_per_iteration=1e3 * wall / res.iterations,
                cpu_ms_per_iteration=1e3 * cpu / res.iterations,
                compile_s=round(res.compile_time, 1), fingerprint=fingerprint(res))


def _time(fn, *a, reps: int) -> float:
    """The least ms of ``reps`` calls of ``fn(*a)`` (compiled first): on a loaded machine the median
    measures the other jobs more than the stage."""
    jax.block_until_ready(fn(*a))
    ts = []
    for _ in range(reps):
        t = time.perf_counter()
        jax.block_until_ready(fn(*a))
        ts.append(time.perf_counter() - t)
    return 1e3 * min(ts)


def profile(model, env, params, cfg, belief, reps: int) -> dict:
    """Milliseconds per call of each stage of the step on the tree state after ``cfg.max_iterations``."""
    from beliefjax.belief import goal_fraction, goal_overlap
    from beliefjax.planner import search as S
    from beliefjax.planner.loop import make_problem, planning_goal
    from beliefjax.types import Belief

    static, goal = cfg.static(), planning_goal(env, params, cfg)
    sp = cfg.step_params(float(goal.radius))
    problem = make_problem(model, env, params, goal)
    # The step with the problem passed as flat leaves (flattened once): its compiled work and a call's
    # least dispatch cost, whichever planner is imported.
    leaves, treedef = jax.tree.flatten((problem, sp))
    flat = jax.jit(lambda t, lv: S.run_steps(t, *jax.tree.unflatten(treedef, lv), static=static, env=env),
                   donate_argnums=0)
    run = lambda t, *_a, **_k: flat(t, leaves)  # noqa: E731
    tree = jax.jit(S.init_tree, static_argnames=("static", "env"))(problem, Belief(belief.particles), sp,
                                                                   static=static, env=env, key=jax.random.key(cfg.seed))
    for _ in range(-(-cfg.max_iterations // static.iterations_per_call)):
        tree = run(tree, problem, sp, static=static, env=env)
    jax.block_until_ready(tree)
    h = hashlib.sha256()
    for a in jax.tree.leaves(jax.device_get(tree.replace(key=jax.random.key_data(tree.key)))):
        h.update(np.ascontiguousarray(a).tobytes())
    out = dict(tree_size=int(tree.size), state=h.hexdigest()[:16])  # every array of the tree, bitwise
    key = jax.random.key(1)
    k_sel, k_cand, k_prop = jax.random.split(key, 3)
    K = static.batch

    # The selection of the next step, as the step would draw it.
    sel = jax.jit(lambda t: S.select(t, problem, sp, batch=K, key=k_sel))(tree)
    out["select"] = _time(jax.jit(lambda t: S.select(t, problem, sp, batch=K, key=k_sel)), tree, reps=reps)
    # Candidates for selected nodes that need them: time them as if none had any yet.
    fresh = tree.replace(cand=tree.cand.replace(ready=jnp.zeros_like(tree.cand.ready)))
    cand_fn = jax.jit(lambda t, s: S.candidates(t, s, problem, sp, static=static, env=env, key=k_cand))
    out["candidates"] = _time(cand_fn, fresh, sel, reps=reps)
    cand = cand_fn(tree, sel)
    if static.predict_dominance:
        out["skip_predicted_dominated"] = _time(jax.jit(lambda t, c, s: S.skip_predicted_dominated(
            t, c, s, sp, goal_dim=problem.goal_dim, scale=problem.dominance_scale)), tree, cand, sel, reps=reps)
    out["pick_actions"] = _time(jax.jit(lambda t, c, s: S.pick_actions(t, c, s)), tree, cand, sel, reps=reps)
    _, u, r, pair = S.pick_actions(tree, cand, sel)
    u = jnp.where(pair[:, None], u, problem.space.actions[0].astype(jnp.float32))
    r = jnp.where(pair, r, 1)

    # The expansion, whole and in parts (one belief of M particles per pair, vmapped as the step does).
    x = tree.nodes.particles[sel.nodes]
    keys = jax.random.split(k_prop, K)
    vm = lambda f: jax.jit(jax.vmap(f))  # noqa: E731
    out["expand"] = _time(jax.jit(lambda t, s, uu, rr: S.expand(t, s, uu, rr, problem, sp, static=static, env=env,
                                                                    key=k_prop)), tree, sel, u, r, reps=reps)
    out["expand.classifier"] = _time(vm(lambda p, uu: model.validity.p_success_particles(
        model.validity_params, p, uu)), x, u, reps=reps)
    out["expand.transition"] = _time(vm(lambda p, uu, k: model.transition.sample_particles(
        model.transition_params, p, uu, key=k)), x, u, keys, reps=reps)
    out["expand.workspace_obstacles"] = _time(vm(lambda p: jax.vmap(lambda xi: env.is_valid(params, xi))(p)), x,
                                              reps=reps)
    dist = lambda xx, cc: env.goal_distance(params, xx, cc)  # noqa: E731
    out["expand.mean_shift_overlap"] = _time(vm(lambda p: goal_overlap(
        p, goal.radius, goal_dim=problem.goal_dim, bandwidth=sp.bandwidth, iterations=static.mean_shift_iterations,
        num_seeds=static.mean_shift_seeds, distance=dist)), x, reps=reps)
    out["expand.goal_fraction"] = _time(vm(lambda p: goal_fraction(p, goal, problem.goal_dim, distance=dist)), x,
                                        reps=reps)
    children = jax.jit(lambda t, s, uu, rr: S.expand(t, s, uu, rr, problem, sp, static=static, env=env,
                                                     key=k_prop))(tree, sel, u, r)
    out["prune"] = _time(jax.jit(lambda t, ch, pr: S.prune(t, ch, pr, problem, sp)), tree, children, pair, reps=reps)
    verdict = S.prune(tree, children, pair, problem, sp)
    skipped = jnp.zeros((), jnp.int32)

    # record writes the tree: donated, each call's output is the next call's input.
    rec = jax.jit(lambda t, ch, v, pr, s: S.record(t, ch, v, pr, s, skipped), donate_argnums=0)
    tree = rec(tree, children, verdict, pair, sel)
    jax.block_until_ready(tree)
    ts = []
    for _ in range(reps):
        t = time.perf_counter()
        tree = rec(tree, children, verdict, pair, sel)
        jax.block_until_ready(tree)
        ts.append(time.perf_counter() - t)
    out["record"] = 1e3 * min(ts)
    # The whole step, donated (its own output is the next input, the tree growing by K a call at most).
    tree = run(tree, problem, sp, static=static, env=env)
    jax.block_until_ready(tree)
    ts = []
    for _ in range(reps):
        t = time.perf_counter()
        tree = run(tree, problem, sp, static=static, env=env)
        jax.block_until_ready(tree)
        ts.append(time.perf_counter() - t)
    out["step"] = 1e3 * min(ts) / static.iterations_per_call
    out["step_median"] = 1e3 * statistics.median(ts) / static.iterations_per_call
    return {k: (round(v, 4) if isinstance(v, float) else v) for k, v in out.items()}


STAGES = ("select", "candidates", "skip_predicted_dominated", "pick_actions", "expand", "expand.classifier",
          "expand.transition", "expand.workspace_obstacles", "expand.mean_shift_overlap", "expand.goal_fraction",
          "prune", "record", "step", "step_median", "host")


def measure(args) -> dict:
    import beliefjax

    dev = jax.devices()[0]
    model, env, params, cfg, belief = setup(args)
    row = dict(beliefjax=str(Path(beliefjax.__file__).parent), device=f"{dev.platform} {dev.device_kind}",
               jax=jax.__version__, model=args.model, goal=args.goal, iterations=args.iterations,
               config=dict(batch=cfg.batch, iterations_per_call=cfg.iterations_per_call, sync_every=cfg.sync_every,
                           particles=cfg.particles, seed=cfg.seed), uptime_before=uptime())
    row["plan"] = bench_plan(model, env, params, cfg, belief, args.repeats)
    if not args.skip_profile:
        prof = profile(model, env, params, cfg, belief, args.reps)
        prof["host"] = round(row["plan"]["ms_per_iteration"] - prof["step"], 4)
        row["profile_ms"] = prof
    row["uptime_after"] = uptime()
    return row


def baseline(args, rev: str) -> dict:
    """This script's measurement with the planner of commit ``rev`` (a git worktree), in a subprocess."""
    sha = subprocess.run(["git", "rev-parse", "--short", rev], cwd=ROOT, capture_output=True, text=True,
                         check=True).stdout.strip()
    wt = Path(f"/tmp/bench-hand-planner-{sha}")
    if not wt.exists():
        subprocess.run(["git", "worktree", "add", "--detach", str(wt), sha], cwd=ROOT, check=True,
                       capture_output=True)
    argv = [sys.executable, str(Path(__file__).resolve()), "--json-only", *sys.argv[1:]]
    i = argv.index("--baseline")
    del argv[i:i + 2]
    if "--overrides" in argv:  # the baseline runs with --baseline-overrides
        i = argv.index("--overrides")
        del argv[i:i + 2]
    if "--baseline-overrides" in argv:
        argv[argv.index("--baseline-overrides")] = "--overrides"
    env = {**os.environ, "PYTHONPATH": f"{wt}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    out = subprocess.run(argv, cwd=ROOT, env=env, capture_output=True, text=True)
    if out.returncode:
        sys.stderr.write(out.stderr)
        raise SystemExit(f"baseline run at {sha} failed")
    row = json.loads(out.stdout.strip().splitlines()[-1])
    row.pop("what", None)
    if not row["beliefjax"].startswith(str(wt)):
        raise SystemExit(f"baseline imported beliefjax from {row['beliefjax']}, not from {wt}")
    row["rev"] = sha
    return row


def table(base: dict | None, new: dict) -> str:
    pn = new.get("profile_ms", {})
    pb = (base or {}).get("profile_ms", {})
    head = ("| stage | " + (f"baseline {base['rev']} ms | " if base else "") + "this tree ms |"
            + (" speedup |" if base else ""))
    lines = [head, "|---" * (head.count("|") - 1) + "|"]
    for s in STAGES:
        if s not in pn and s not in pb:
            continue
        cells = [s] + ([f"{pb.get(s, float('nan')):.3f}"] if base else []) + [f"{pn.get(s, float('nan')):.3f}"]
        if base and s in pb and s in pn and pn[s] > 0:
            cells.append(f"{pb[s] / pn[s]:.2f}x")
        elif base:
            cells.append("-")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", choices=("bnn", "gp", "bnn_long"), default="bnn",
                    help="experiments/conf/models/hand_<model>.yaml")
    ap.add_argument("--experiment", choices=("table3", "table3_arch"), default="table3",
                    help="experiments/conf/experiment/<name>.yaml: geometry (a) or (b)")
    ap.add_argument("--goal", type=int, default=1, help="Table 3's goal, 1-based")
    ap.add_argument("--iterations", type=int, default=400, help="PlannerConfig.max_iterations of every run")
    ap.add_argument("--repeats", type=int, default=2, help="plan runs; the median wall time counts")
    ap.add_argument("--reps", type=int, default=30, help="calls per stage in the profile")
    ap.add_argument("--overrides", default="{}", help='PlannerConfig fields as JSON, e.g. \'{"sync_every": 32}\'')
    ap.add_argument("--baseline-overrides", default="{}", help="--overrides of the baseline run (default: none)")
    ap.add_argument("--baseline", default=None, help="a git revision whose planner runs as the same-run baseline")
    ap.add_argument("--skip-profile", action="store_true")
    ap.add_argument("--held-positions", default=None, help="an .npz of held positions (key xy) for the workspace "
                    "instead of the data directory (written by --save-held-positions)")
    ap.add_argument("--save-held-positions", default=None, help="write the data's held positions to this .npz")
    ap.add_argument("--json-only", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if not args.json_only:
        dev = jax.devices()[0]
        print(f"device: {dev.platform} {dev.device_kind} (x{jax.device_count()}), jax {jax.__version__}, python "
              f"{platform.python_version()}, {os.cpu_count()} cpus; {uptime()}", flush=True)
    base = baseline(args, args.baseline) if args.baseline else None
    if base is not None:
        print(json.dumps(dict(what="baseline", **base)), flush=True)
    new = measure(args)
    print(json.dumps(dict(what="this_tree", **new)), flush=True)
    if args.json_only:
        return 0
    if base is not None:
        eb, en = base["plan"]["expansions_per_s"], new["plan"]["expansions_per_s"]
        same = (json.dumps(base["plan"]["fingerprint"]) == json.dumps(new["plan"]["fingerprint"])
                and base.get("profile_ms", {}).get("state") == new.get("profile_ms", {}).get("state"))
        print(f"expansions/s: baseline {base['rev']} {eb:.1f}, this tree {en:.1f} -> {en / eb:.2f}x; results at the "
              f"fixed seed {'identical (bitwise)' if same else 'DIFFER'}")
        if not same:
            print(json.dumps(dict(baseline=base["plan"]["fingerprint"], this_tree=new["plan"]["fingerprint"])))
    else:
        print(f"expansions/s: {new['plan']['expansions_per_s']:.1f}")
    if "profile_ms" in new:
        print(table(base, new))
    return 0


if __name__ == "__main__":
    sys.exit(main())

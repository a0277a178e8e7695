"""Each plan on the real T42 judged by every real-data model: there is no real hand to roll it out on,
so the only check of a plan is how other models, trained on the same recordings, predict it.

    python experiments/real_hand/evaluate_plans.py --plans runs/t42/plan_robust_bnn.json \\
        runs/t42/plan_standard_bnn.json --models runs/t42/h2/gp runs/t42/h2/bnn runs/t42/h2/ensemble \\
        --classifier runs/t42/h2/classifier --json docs/real_hand_plans.json

For every plan (``python -m beliefjax.plan env=t42 ... out=<plan>.json``): its action sequence (actions
times repeats) is propagated from the plan's own b_0 (``--particles`` draws of the env config the plan
recorded) through each model with Alg. 1 (classifier draws, the env's validity with the workspace the plan
was made in), and the plan's predicted validity (the product of the steps' p_valid) and reach (validity
times the fraction of the final particles within ``reach_radius`` of the goal) are printed per model.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from beliefjax.belief import propagate_sequence
from beliefjax.config import env_from_config
from beliefjax.pipeline import ModelSpec, build_model
from beliefjax.plan import fit_workspace
from beliefjax.types import Belief


def final_belief(model, env, params, b0, actions, key):
    """(final particles (M, n), p_valid product) of b0 pushed through ``actions`` (T, m) by Alg. 1."""

    @jax.jit
    def run(x0, us, key):
        xs, pvs = propagate_sequence(model, Belief(x0), us, key=key, env=env, env_params=params)
        return xs[-1], pvs[-1]

    return run(b0, jnp.asarray(actions), key)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--plans", nargs="+", required=True)
    ap.add_argument("--models", nargs="+", required=True)
    ap.add_argument("--classifier", required=True)
    ap.add_argument("--particles", type=int, default=420)
    ap.add_argument("--neighbor-mode", default="mean", choices=("particle", "mean"))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    ckpt = lambda p: str(Path(p) / "model.msgpack") if Path(p).is_dir() else str(p)  # noqa: E731
    out = {}
    for plan_file in args.plans:
        doc = json.loads(Path(plan_file).read_text())
        cfg = doc["config"]
        env = env_from_config(cfg["env"])
        params = env.default_params()
        if cfg.get("workspace"):
            params = fit_workspace(env, params, dict(cfg["workspace"]))
        acts = np.repeat(np.asarray(doc["path"]["actions"], np.float32), doc["path"]["repeats"], axis=0)
        b0 = env.initial_belief(params, args.particles, key=jax.random.key(args.seed)).particles
        goal = np.asarray(env.goal(params).center)
        radius = float(cfg["reach_radius"])
        row = dict(algorithm=cfg["planner"]["algorithm"], steps=int(len(acts)), planned_with=cfg["transition"],
                   plan_predicted=dict(valid=doc["plan"]["predicted_valid"], reach=doc["plan"]["predicted_reach"]),
                   models={})
        for mdir in args.models:
            spec = ModelSpec(transition=ckpt(mdir), validity=ckpt(args.classifier), neighbor_mode=args.neighbor_mode)
            model, _ = build_model(spec, env, params)
            x, pv = final_belief(model, env, params, b0, acts, jax.random.key(args.seed + 1))
            x, p_valid = np.asarray(x, np.float64), float(pv)
            in_goal = np.linalg.norm(x[:, :2] - goal, axis=1) <= radius
            key = f"{Path(mdir).parent.name}/{Path(mdir).name}"  # runs/t42/h2/bnn -> h2/bnn
            row["models"][key] = dict(valid=p_valid, reach=p_valid * float(in_goal.mean()),
                                      final_mean=x[:, :2].mean(0).tolist(), final_sd=x[:, :2].std(0).tolist(),
                                      mean_to_goal=float(np.linalg.norm(x[:, :2].mean(0) - goal)))
        out[plan_file] = row
        print(f"{plan_file}: {row['algorithm']}, {row['steps']} steps; its own prediction: valid "
              f"{row['plan_predicted']['valid']:.3f}, reach {row['plan_predicted']['reach']:.3f}")
        for name, r in row["models"].items():
            print(f"  {name:<12} valid {r['valid']:.3f}  reach {r['reach']:.3f}  final mean "
                  f"({r['final_mean'][0]:.1f}, {r['final_mean'][1]:.1f}) sd ({r['final_sd'][0]:.1f}, "
                  f"{r['final_sd'][1]:.1f}) mm, {r['mean_to_goal']:.1f} mm from the goal")
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())

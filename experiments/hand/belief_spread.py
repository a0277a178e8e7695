"""How wide a learned model's belief grows along an action sequence, against the true hand's spread.

    python experiments/hand/belief_spread.py --model runs/hand2m4/bnn/model.msgpack \\
        --classifier runs/hand2m4/classifier/model.msgpack --out docs/hand_belief_spread.png

For each action sequence (right along the arch, left, right then a squeeze, a random held sequence)
the start belief b_0 (``particles`` draws) is propagated through the model as the planner does (Alg. 1,
classifier draws, no workspace or obstacles), and the same actions are executed ``rollouts`` times in
native MuJoCo from fresh grasps (``Hand.rollouts_native``, the true system of Table 3's rollouts). Per
step: the particles' and the surviving rollouts' mean and standard deviation of the object position,
and the model's p_valid product against the rollouts' survival. A model whose spread grows faster than
the true spread makes ROBUST refuse paths the true hand follows (its goal and validity tests are on
the particles). Prints a table at a few steps and writes a figure.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
from beliefjax.envs.hand import make_hand

from beliefjax.belief import propagate
from beliefjax.pipeline import ModelSpec, build_model
from beliefjax.types import Belief


def sequences(seed: int = 0) -> dict[str, np.ndarray]:
    """The action sequences (T, 2) measured."""
    rng = np.random.default_rng(seed)
    grid = np.array([(i, j) for i in (-1, 0, 1) for j in (-1, 0, 1) if (i, j) != (0, 0)], float)
    held = []
    while len(held) < 80:
        held += [grid[rng.integers(len(grid))]] * int(rng.integers(1, 21))
    right, left = np.tile([1.0, -1.0], (40, 1)), np.tile([-1.0, 1.0], (40, 1))
    return {"right x40": right, "left x40": left,
            "right x30, squeeze x40": np.concatenate([right[:30], np.tile([1.0, 1.0], (40, 1))]),
            "random held x80": np.array(held[:80])}


def model_spread(model, env, params, actions: np.ndarray, particles: int, seed: int) -> dict[str, np.ndarray]:
    """Particle mean, std (T + 1, 2) of the position and the p_valid product (T + 1,) along ``actions``."""
    b0 = env.initial_belief(params, particles, key=jax.random.key(seed))

    @jax.jit
    def run(x0, us, key):
        def body(carry, inp):
            x, pv = carry
            u, k = inp
            b, p = propagate(model, Belief(x), u, key=k)
            return (b.particles, pv * p), (b.particles[:, :2], pv * p)

        keys = jax.random.split(key, us.shape[0])
        _, (xs, pvs) = jax.lax.scan(body, (x0, jnp.ones(())), (us, keys))
        return xs, pvs

    xs, pvs = run(b0.particles, jnp.asarray(actions, jnp.float32), jax.random.key(seed + 1))
    xs = np.concatenate([np.asarray(b0.particles[None, :, :2]), np.asarray(xs)])
    return dict(mean=xs.mean(1), std=xs.std(1), p_valid=np.concatenate([[1.0], np.asarray(pvs)]))


def true_spread(env, params, actions: np.ndarray, rollouts: int, seed: int) -> dict[str, np.ndarray]:
    """The surviving rollouts' mean, std (T + 1, 2) of the position and the survival fraction (T + 1,)."""
    ro = env.rollouts_native(params, actions, rollouts, seed)
    x, alive = ro["x"][..., :2], ro["alive"]
    mean = np.array([x[alive[:, t], t].mean(0) if alive[:, t].any() else [np.nan] * 2 for t in range(x.shape[1])])
    std = np.array([x[alive[:, t], t].std(0) if alive[:, t].sum() > 1 else [np.nan] * 2 for t in range(x.shape[1])])
    return dict(mean=mean, std=std, alive=alive.mean(0))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--model", required=True, help="transition checkpoint (python -m beliefjax.train)")
    ap.add_argument("--classifier", required=True, help="failure classifier checkpoint")
    ap.add_argument("--particles", type=int, default=420)
    ap.add_argument("--rollouts", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--steps", type=int, nargs="+", default=[10, 20, 40, 70])
    ap.add_argument("--out", default=None, help="figure path (PNG); the numbers go to <out>.json")
    args = ap.parse_args(argv)
    for p in (args.model, args.classifier):
        if not Path(p).is_file():
            print(f"error: {p} is not a checkpoint file", file=sys.stderr)
            return 2
    env = make_hand()
    params = env.default_params()
    model, _ = build_model(ModelSpec(transition=args.model, validity=args.classifier), env, params)
    res = {}
    print(f"model {args.model}; {args.particles} particles from b_0 vs {args.rollouts} native rollouts")
    print("sequence                 step   model mean (x, y) sd (x, y)      true mean (x, y) sd (x, y)   "
          "sd ratio (x, y)  p_valid / alive")
    for name, acts in sequences(args.seed).items():
        m = model_spread(model, env, params, acts, args.particles, args.seed)
        t = true_spread(env, params, acts, args.rollouts, args.seed)
        res[name] = dict(model={k: v.tolist() for k, v in m.items()}, true={k: v.tolist() for k, v in t.items()})
        for s in [0] + [s for s in args.steps if s <= len(acts)]:
            r = m["std"][s] / t["std"][s]
            print(f"{name:24s} {s:4d}   ({m['mean'][s][0]:6.1f}, {m['mean'][s][1]:6.1f}) ({m['std'][s][0]:4.2f}, "
                  f"{m['std'][s][1]:4.2f})   ({t['mean'][s][0]:6.1f}, {t['mean'][s][1]:6.1f}) ({t['std'][s][0]:4.2f}, "
                  f"{t['std'][s][1]:4.2f})   ({r[0]:4.2f}, {r[1]:4.2f})      "
                  f"{m['p_valid'][s]:.3f} / {t['alive'][s]:.2f}")
    if args.out:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(2, len(res), figsize=(4 * len(res), 6.5), squeeze=False)
        for j, (name, r) in enumerate(res.items()):
            for i, what in enumerate(("x", "y")):
                ax = axes[i, j]
                ax.plot(np.asarray(r["model"]["std"])[:, i], label="model particles")
                ax.plot(np.asarray(r["true"]["std"])[:, i], label="native rollouts")
                ax.set_title(f"{name}: sd of {what}", fontsize=9)
                ax.set_xlabel("step")
                ax.set_ylabel("mm")
        axes[0, 0].legend(fontsize=8)
        fig.suptitle(f"belief spread: {Path(args.model).parent.name} vs the true hand", fontsize=10)
        fig.tight_layout()
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(args.out, dpi=110)
        Path(args.out).with_suffix(".json").write_text(json.dumps(dict(model=args.model, runs=res)))
        print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

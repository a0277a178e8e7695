"""Validity and goal rates of two hand-written reference plans on both point2d presets, by simulation.

    python experiments/point2d_reference_paths.py [--rollouts 20000]

- straight: 19 steps right along y = -0.9 (through the {high noise, low p_valid} corridor);
- top: up to y = 0.8, across the {low noise, high p_valid} corridor, down to the goal.
These bound what a planner can reach on each map (docs/point2d.md).
"""

import argparse

import jax
import jax.numpy as jnp
import numpy as np

import beliefjax


def rollout(env, params, actions, n, *, key):
    def one(k):
        x0 = env.init_state(params, key=jax.random.fold_in(k, 0))

        def body(carry, inp):
            x, alive = carry
            u, i = inp
            x_next, failed = env.step(params, x, u, key=jax.random.fold_in(k, i + 1))
            return (x_next, alive & ~failed), None

        (x, alive), _ = jax.lax.scan(body, (x0, jnp.array(True)), (actions, jnp.arange(len(actions))))
        return x, alive

    return jax.jit(jax.vmap(one))(jax.random.split(key, n))


def plans():
    r, u, d = [1.0, 0.0], [0.0, 1.0], [0.0, -1.0]
    return {"straight": [r] * 19, "top": [u] * 17 + [r] * 19 + [d] * 17}


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--rollouts", type=int, default=20_000)
    ap.add_argument("--reach-radius", type=float, default=0.1)
    args = ap.parse_args(argv)
    print(f"{'env':16s} {'plan':9s} {'steps':>5s} {'valid':>6s} {'reached':>7s}")
    for name in ("point2d", "point2d_authors"):
        env = beliefjax.make(name)
        params = env.default_params()
        for plan, acts in plans().items():
            x, alive = rollout(env, params, jnp.asarray(acts, jnp.float32), args.rollouts, key=jax.random.key(0))
            x, alive = np.asarray(x), np.asarray(alive)
            inside = np.linalg.norm(x - np.asarray(env.config.goal_center), axis=1) <= args.reach_radius
            print(f"{name:16s} {plan:9s} {len(acts):5d} {alive.mean():6.3f} {(alive & inside).mean():7.3f}")
        print(f"{name:16s} ceiling of a 16-step crossing in the safest corridor: {env.config.validity_ceiling():.3f}")


if __name__ == "__main__":
    main()

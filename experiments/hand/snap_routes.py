"""Can an open-loop squeeze reach Table 3's goals on geometry (b)? The snap family measured in native MuJoCo.

    python -m experiments.hand.snap_routes --goals 1 2 3 --out docs/hand_snap_routes.png   # about 2 min a goal

The way below the arch's band that ROBUST uses (docs/hand.md, "Planning the lower arch"): k actions sideways
(towards the goal's side: (-1, 1) for x < 0, (1, -1) for x > 0), n squeezes (1, 1) until the object rolls
off the fingertips onto the lower arch, then ``tail`` sideways. Every sequence of the grid ``--ks`` x
``--ns`` x ``--tails`` runs ``--rollouts`` times from fresh grasps (the start distribution, the env's servo
noise) without obstacles; a rollout then counts as

- **valid** against a set of circles when the object stayed held and its centre never entered one (the
  env's own test, applied to the recorded trajectory: the same as rolling out among them, since a hit ends a
  rollout),
- **reached** when valid and its final centre lies within the reach radius (10 mm) of the goal,

against the true obstacles (the rollouts' test) and against the planner's inflated ones (x1.15: what ROBUST's
``delta`` constrains). The best sequence per goal is the one reaching most often against the inflated set.
A goal whose best route stays valid below ``delta`` against the inflated obstacles cannot be planned by
this family at that ``delta``, whatever the model. Deterministic given ``--seed``.
"""

from __future__ import annotations

import argparse
import itertools
import sys
import time
from pathlib import Path

import numpy as np

from beliefjax.io import jsonable, write_json


def family(side: np.ndarray, k: int, n: int, tail: int) -> np.ndarray:
    """(k + n + tail, 2): k x side, n x (1, 1), tail x side."""
    return np.concatenate([np.tile(side, (k, 1)), np.tile([1.0, 1.0], (n, 1)),
                           np.tile(side, (tail, 1))]).astype(np.float64)


def judge(x: np.ndarray, alive: np.ndarray, circles: np.ndarray, center: np.ndarray, reach: float):
    """(valid (R,), reached (R,)) of trajectories x (R, T + 1, >= 2) held while ``alive`` (R, T + 1),
    against circles (K, 3) (x, y, r): ``native.inside``, the rollouts' own obstacle test."""
    from beliefjax.envs.hand.native import inside

    r, t = alive.shape
    hit = np.any(inside(x[..., :2].reshape(r * t, -1), circles).reshape(r, t) & alive, axis=1)
    valid = alive[:, -1] & ~hit
    reached = valid & (np.linalg.norm(x[:, -1, :2] - center, axis=-1) <= reach)
    return valid, reached


def free_hand(overrides: list[str]):
    """(Table 3's config composed with ``overrides``, its hand env, default params without obstacles: the
    census judges obstacles on the recorded trajectories)."""
    from beliefjax.envs.hand import obstacles_of

    from beliefjax.config import CONF_DIR as PACKAGE_CONF_DIR
    from beliefjax.config import compose, env_from_config
    from experiments.table3 import CONF_DIR

    cfg = compose("table3", [*overrides, f"hydra.searchpath=[file://{PACKAGE_CONF_DIR}]"], config_dir=CONF_DIR)
    env = env_from_config(cfg.env)
    return cfg, env, env.default_params().replace(obstacles=obstacles_of(np.zeros((0, 3), np.float32)))


def census(env, params, sim, exp: dict, grid: list[tuple[int, int, int]], rollouts: int, seed: int,
           delta: float) -> list[dict]:
    """Every sequence of ``grid`` for each of ``exp``'s goals: its rates against the true and the inflated
    obstacles, and the goal's best sequence."""
    from tqdm.auto import tqdm

    from experiments.table3 import goal_list

    reach, inflation = float(exp["reach_radius"]), float(exp["obstacle_inflation"])
    results = []
    for g, center, circles in goal_list(exp):
        side = np.array([-1.0, 1.0]) if center[0] < 0 else np.array([1.0, -1.0])
        true_c = np.asarray(circles, np.float64)
        infl_c = true_c * np.array([1.0, 1.0, inflation])
        rows = []
        for k, n, tail in tqdm(grid, desc=f"goal {g + 1}", leave=False):
            r = env.rollouts_native(params, family(side, k, n, tail), rollouts, seed, sim=sim)
            x, alive = np.asarray(r["x"]), np.asarray(r["alive"])
            vt, rt = judge(x, alive, true_c, center, reach)
            vi, ri = judge(x, alive, infl_c, center, reach)
            rows.append(dict(k=k, n=n, tail=tail, held=float(alive[:, -1].mean()), valid_true=float(vt.mean()),
                             reached_true=float(rt.mean()), valid_inflated=float(vi.mean()),
                             reached_inflated=float(ri.mean())))
        best = max(rows, key=lambda rw: (rw["reached_inflated"], rw["valid_inflated"]))
        results.append(dict(goal=g + 1, center=center.tolist(), side=side.tolist(), obstacles=true_c.tolist(),
                            best=best, certifiable=best["valid_inflated"] >= delta, sequences=rows))
        print(f"goal {g + 1} {center.tolist()}: best k={best['k']} n={best['n']} tail={best['tail']}: "
              f"against the inflated obstacles valid {best['valid_inflated']:.2f} reached "
              f"{best['reached_inflated']:.2f}; true obstacles valid {best['valid_true']:.2f} reached "
              f"{best['reached_true']:.2f}; {len(rows)} sequences x {rollouts} rollouts", flush=True)
    return results


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--goals", type=int, nargs="+", default=[1, 2, 3], help="Table 3's goals, 1-based")
    ap.add_argument("--experiment", default="table3_arch", help="experiments/conf/experiment/<name>.yaml")
    ap.add_argument("--ks", type=int, nargs="+", default=[4, 8, 12, 16, 20])
    ap.add_argument("--ns", type=int, nargs="+", default=[100, 120, 140, 160])
    ap.add_argument("--tails", type=int, nargs="+", default=[0, 10, 20, 30])
    ap.add_argument("--rollouts", type=int, default=50)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--delta", type=float, default=0.8, help="the validity a plan must certify (for the verdict)")
    ap.add_argument("--out", default="docs/hand_snap_routes.png", help="figure; the JSON beside it")
    ap.add_argument("--replot", action="store_true", help="only the figure, from the JSON of --out")
    args = ap.parse_args(argv)
    if args.replot:
        return replot(Path(args.out))
    for name in ("ks", "ns", "tails"):
        if any(v < 0 for v in getattr(args, name)):
            ap.error(f"--{name} must be non-negative, got {getattr(args, name)}")
    if args.rollouts < 1:
        ap.error(f"--rollouts must be >= 1, got {args.rollouts}")

    from beliefjax.config import to_container

    cfg, env, params = free_hand([f"experiment={args.experiment}",
                                  f"experiment.goal_indices={[g - 1 for g in args.goals]}"])
    exp = to_container(cfg)["experiment"]
    reach, inflation = float(exp["reach_radius"]), float(exp["obstacle_inflation"])
    grid = list(itertools.product(args.ks, args.ns, args.tails))
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    with env.native_sim() as sim:
        results = census(env, params, sim, exp, grid, args.rollouts, args.seed, args.delta)
        write_figure(out, env, params, results, args.rollouts, args.seed, reach, inflation, sim=sim)
    seconds = time.monotonic() - t0
    cmd = "python -m experiments.hand.snap_routes " + " ".join(sys.argv[1:] if argv is None else argv)
    summary = dict(command=cmd, seconds=round(seconds, 1), rollouts=args.rollouts, seed=args.seed, delta=args.delta,
                   reach_radius=reach, obstacle_inflation=inflation,
                   grid=dict(ks=args.ks, ns=args.ns, tails=args.tails))
    write_json(out.with_suffix(".json"), jsonable(dict(**summary, goals=results)))
    print("| goal | best (k, n, tail) | valid / reached, inflated obstacles | valid / reached, true obstacles | "
          f"certifiable at delta {args.delta} |")
    print("|---|---|---|---|---|")
    for r in results:
        b = r["best"]
        print(f"| {r['goal']} | ({b['k']}, {b['n']}, {b['tail']}) | {b['valid_inflated']:.2f} / "
              f"{b['reached_inflated']:.2f} | {b['valid_true']:.2f} / {b['reached_true']:.2f} | "
              f"{'yes' if r['certifiable'] else 'no'} |")
    print(f"wrote {out} and {out.with_suffix('.json')} ({seconds:.0f} s)")
    return 0


def replot(out: Path) -> int:
    """The figure again from ``out``'s JSON: each goal's best sequence re-simulated (the same seed gives the
    same rollouts)."""
    import json

    path = out.with_suffix(".json")
    if not path.exists():
        raise SystemExit(f"snap_routes: {path} not found (run without --replot first)")
    res = json.loads(path.read_text())
    _, env, params = free_hand([])
    write_figure(out, env, params, res["goals"], res["rollouts"], res["seed"], res["reach_radius"],
                 res["obstacle_inflation"])
    print(f"wrote {out}")
    return 0


def write_figure(out: Path, env, params, results: list[dict], rollouts: int, seed: int, reach: float,
                 inflation: float, sim=None) -> None:
    """Each goal's best sequence, its rollouts (re-simulated: deterministic given the seed) blue where valid
    against the inflated obstacles, red where not, drawn while the object is held."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(results), figsize=(4.2 * len(results), 3.4), squeeze=False)
    for ax, r in zip(axes[0], results, strict=True):
        b, circles = r["best"], np.asarray(r["obstacles"], np.float64)
        ro = env.rollouts_native(params, family(np.asarray(r["side"]), b["k"], b["n"], b["tail"]), rollouts, seed,
                                 sim=sim)
        x, alive = np.asarray(ro["x"])[:, :, :2], np.asarray(ro["alive"])
        valid, _ = judge(x, alive, circles * np.array([1.0, 1.0, inflation]), np.asarray(r["center"]), reach)
        if abs(valid.mean() - b["valid_inflated"]) > 1e-9:  # the census's rollouts, reproduced
            raise RuntimeError(f"snap_routes: goal {r['goal']}'s best sequence re-simulated gives valid "
                               f"{valid.mean():.3f}, the census {b['valid_inflated']:.3f}")
        for i in range(len(x)):
            t = int(alive[i].sum()) - (0 if alive[i, -1] else 1)  # a drop's last held state is already falling
            ax.plot(x[i, :t, 0], x[i, :t, 1], color="tab:blue" if valid[i] else "tab:red", lw=0.6, alpha=0.6)
        for cx, cy, rad in circles:
            ax.add_patch(plt.Circle((cx, cy), rad, color="0.5"))
            ax.add_patch(plt.Circle((cx, cy), rad * inflation, fill=False, ls="--", color="0.3"))
        ax.add_patch(plt.Circle(r["center"], reach, fill=False, color="m", lw=1.5))
        ax.set_title(f"goal {r['goal']}: k={b['k']}, n={b['n']}, tail={b['tail']}\nvalid {b['valid_inflated']:.2f} "
                     f"(inflated) / {b['valid_true']:.2f} (true), reached {b['reached_inflated']:.2f}", fontsize=9)
        ax.set_aspect("equal")
        ax.set_xlim(-80, 80)
        ax.set_ylim(60, 125)
        ax.set_xlabel("x [mm]")
    axes[0, 0].set_ylabel("y [mm]")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())

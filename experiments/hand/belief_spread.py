"""Multi-step calibration of the hand's beliefs: a learned model's particles after H steps of an action
sequence against the true hand's executions of it.

    python experiments/hand/belief_spread.py --models runs/hand2m4/bnn runs/hand2m4/ensemble \\
        --classifier runs/hand2m4/classifier/model.msgpack --out docs/hand_belief_spread.png

For each action sequence (100 steps: right or left along the arch, right then a squeeze, left then a
squeeze, a random held sequence) the start belief b_0 (``--particles`` draws) is propagated through each
model variant as the planner does (Alg. 1, classifier draws, no workspace or obstacles), and the same
actions are executed ``--rollouts`` times in native MuJoCo from fresh grasps (``Hand.rollouts_native``,
Table 3's true system). A variant is a model with a particle sampling scheme (``--sampling``: ``step``,
a fresh dropout mask or ensemble member per particle and step; ``trajectory``, one per particle for the
whole sequence, as PETS) and a factor on the sd of the noise the particles draw (``--noise-scales``).

At each step H of ``--steps``, per variant and sequence:
- ``sd ratio`` (x, y): the particles' standard deviation of the object position over the surviving
  rollouts' (target 0.67-1.5);
- ``in 95 %``: the fraction of the surviving rollouts' positions inside the belief's 95 % region (the
  particles' mean and covariance, Mahalanobis distance squared <= 5.99; target 90-97 %);
- the model's p_valid product against the rollouts' survival.
Prints a table, a per-variant summary (how many of the (sequence, H) cells meet each target), and writes
a figure and ``<out>.json``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
from beliefjax.envs.hand import make_hand
from beliefjax.envs.hand.simulator import simulator_model

from beliefjax.belief import propagate_sequence
from beliefjax.pipeline import ModelSpec, build_model
from beliefjax.types import Belief

SIMULATOR = "simulator"
CHI2_2_95 = 5.991  # the 95 % quantile of chi-square with 2 degrees of freedom
SD_RATIO_TARGET, COVERAGE_TARGET = (0.67, 1.5), (0.90, 0.97)


def sequences(seed: int = 0, length: int = 100) -> dict[str, np.ndarray]:
    """The action sequences (T, 2) measured, each ``length`` steps."""
    rng = np.random.default_rng(seed)
    grid = np.array([(i, j) for i in (-1, 0, 1) for j in (-1, 0, 1) if (i, j) != (0, 0)], float)
    held = []
    while len(held) < length:
        held += [grid[rng.integers(len(grid))]] * int(rng.integers(1, 21))
    right, left, squeeze = (np.tile(a, (length, 1)) for a in ([1.0, -1.0], [-1.0, 1.0], [1.0, 1.0]))
    return {"right": right, "left": left,
            "right x30, squeeze": np.concatenate([right[:30], squeeze[: length - 30]]),
            "left x30, squeeze": np.concatenate([left[:30], squeeze[: length - 30]]),
            "random held": np.array(held[:length])}


def particle_runner(model, env, params, particles: int, seed: int):
    """``run(actions)``: particle positions (T + 1, M, 2) along ``actions`` (T, 2) and the p_valid product
    (T + 1,), from one b_0 and one compiled scan shared by every sequence."""
    b0 = env.initial_belief(params, particles, key=jax.random.key(seed))

    @jax.jit
    def scan(x0, us, key):
        xs, pvs = propagate_sequence(model, Belief(x0), us, key=key, env=env, env_params=params)
        return xs[..., :2], pvs

    def run(actions: np.ndarray):
        xs, pvs = scan(b0.particles, jnp.asarray(actions, jnp.float32), jax.random.key(seed + 1))
        xs = np.concatenate([np.asarray(b0.particles[None, :, :2]), np.asarray(xs)]).astype(np.float64)
        return xs, np.concatenate([[1.0], np.asarray(pvs)])

    return run


def step_stats(px: np.ndarray, tx: np.ndarray) -> dict[str, float]:
    """Particles px (M, 2) against true positions tx (R, 2): sd ratio per axis and the 95 % coverage."""
    mean, cov = px.mean(0), np.cov(px.T) + 1e-9 * np.eye(2)
    d = tx - mean
    m2 = np.einsum("ri,ij,rj->r", d, np.linalg.inv(cov), d)
    sd_t = tx.std(0) if len(tx) > 1 else np.full(2, np.nan)
    return dict(sd_model=px.std(0).tolist(), sd_true=sd_t.tolist(), sd_ratio=(px.std(0) / sd_t).tolist(),
                in95=float(np.mean(m2 <= CHI2_2_95)) if len(tx) else float("nan"),
                mean_error=float(np.linalg.norm(mean - tx.mean(0))) if len(tx) else float("nan"))


def meets(st: dict) -> tuple[bool, bool]:
    lo, hi = SD_RATIO_TARGET
    sd_ok = all(lo <= r <= hi for r in st["sd_ratio"])
    return sd_ok, COVERAGE_TARGET[0] <= st["in95"] <= COVERAGE_TARGET[1]


def variant_name(model_dir: str, sampling: str, scale: float) -> str:
    return f"{Path(model_dir).name}, {sampling}, noise x{scale:g}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--models", nargs="+", required=True,
                    help="transition checkpoints (model.msgpack) or their run folders (python -m beliefjax.train); "
                    "'simulator': the hand's own physics (envs/hand/simulator.py, the control)")
    ap.add_argument("--classifier", required=True, help="failure classifier checkpoint")
    ap.add_argument("--sampling", nargs="+", default=["step", "trajectory"], choices=("step", "trajectory", "mean"))
    ap.add_argument("--noise-scales", nargs="+", type=float, default=[1.0, 0.5, 0.25, 0.0],
                    help="factors on the sd of the noise particles draw (trajectory and mean; step runs x1 unless "
                    "--step-noise-scales)")
    ap.add_argument("--step-noise-scales", action="store_true", help="--noise-scales for --sampling step too")
    ap.add_argument("--particles", type=int, default=420)
    ap.add_argument("--rollouts", type=int, default=100)
    ap.add_argument("--length", type=int, default=100, help="steps of each action sequence")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--steps", type=int, nargs="+", default=[10, 40, 100])
    ap.add_argument("--out", default=None, help="figure path (PNG); the numbers go to <out>.json")
    args = ap.parse_args(argv)
    ckpts = [str(Path(p) / "model.msgpack") if Path(p).is_dir() else p for p in args.models]
    for p in [c for c in ckpts if c != SIMULATOR] + [args.classifier]:
        if not Path(p).is_file():
            print(f"error: {p} is not a checkpoint file", file=sys.stderr)
            return 2
    steps = [s for s in args.steps if s <= args.length]
    env = make_hand()
    params = env.default_params()
    seqs = sequences(args.seed, args.length)
    t0 = time.monotonic()
    truth = {}
    for name, acts in seqs.items():
        ro = env.rollouts_native(params, acts, args.rollouts, args.seed)
        truth[name] = dict(x=ro["x"][..., :2], alive=ro["alive"])
    print(f"{args.rollouts} native rollouts of {len(seqs)} sequences x {args.length} steps: "
          f"{time.monotonic() - t0:.1f} s")
    learned = [c for c in ckpts if c != SIMULATOR]
    variants = [(SIMULATOR, "true", 1.0)] if SIMULATOR in ckpts else []
    variants += [(c, s, 1.0) for c in learned for s in args.sampling if s in ("step", "mean")]
    variants += [(c, s, f) for c in learned for s in args.sampling for f in args.noise_scales
                 if (s, f) not in (("mean", 1.0), ("step", 1.0)) and (s != "step" or args.step_noise_scales)]
    res: dict[str, dict] = {}
    print(f"{args.particles} particles from b_0 per variant; targets: sd ratio {SD_RATIO_TARGET[0]}-"
          f"{SD_RATIO_TARGET[1]}, in 95 % {COVERAGE_TARGET[0]:.0%}-{COVERAGE_TARGET[1]:.0%}")
    print(f"{'variant':40s} {'sequence':20s} {'H':>4s}  {'sd model (x, y)':>16s}  {'sd true':>12s}  "
          f"{'ratio (x, y)':>12s}  {'in 95 %':>7s}  {'mean err':>8s}  p_valid / alive")
    for ck, sampling, scale in variants:
        if ck == SIMULATOR:
            model_env, model = simulator_model(env, params)
            vname = "simulator (native MuJoCo)"
        else:
            model_env = env
            model, _ = build_model(ModelSpec(transition=ck, validity=args.classifier, sampling=sampling,
                                             noise_scale=scale), env, params, progress=False)
            vname = variant_name(Path(ck).parent, sampling, scale)
        res[vname] = {}
        run = particle_runner(model, model_env, params, args.particles, args.seed)
        for name, acts in seqs.items():
            xs, pv = run(acts)
            tx, alive = truth[name]["x"], truth[name]["alive"]
            per = {}
            for h in range(args.length + 1):
                per[h] = step_stats(xs[h], tx[alive[:, h], h])
                per[h].update(p_valid=float(pv[h]), alive=float(alive[:, h].mean()))
            res[vname][name] = per
            for h in steps:
                st = per[h]
                print(f"{vname:40s} {name:20s} {h:4d}  ({st['sd_model'][0]:5.2f}, {st['sd_model'][1]:5.2f})  "
                      f"({st['sd_true'][0]:4.2f}, {st['sd_true'][1]:4.2f})  ({st['sd_ratio'][0]:4.2f}, "
                      f"{st['sd_ratio'][1]:4.2f})  {st['in95']:7.2f}  {st['mean_error']:8.2f}  "
                      f"{st['p_valid']:.3f} / {st['alive']:.2f}")
    print("\nsummary: cells (sequence x H) meeting each target")
    summary = {}
    for vname, r in res.items():
        cells = [meets(r[name][h]) for name in seqs for h in steps]
        summary[vname] = dict(sd=sum(a for a, _ in cells), in95=sum(b for _, b in cells),
                              both=sum(a and b for a, b in cells), cells=len(cells),
                              median_in95=float(np.median([r[name][h]["in95"] for name in seqs for h in steps])))
        s = summary[vname]
        print(f"{vname:40s} sd ratio {s['sd']:2d} / {s['cells']}, in 95 % {s['in95']:2d} / {s['cells']}, both "
              f"{s['both']:2d} / {s['cells']}; median in 95 % {s['median_in95']:.2f}")
    if args.out:
        write_figure(args, res, truth, seqs, summary)
    return 0


def write_figure(args, res, truth, seqs, summary) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, len(seqs), figsize=(3.6 * len(seqs) + 3.2, 8.5), squeeze=False)
    t = np.arange(args.length + 1)
    colours = plt.get_cmap("tab20")(np.linspace(0, 1, max(len(res), 2)))
    styles = {"step": "--", "trajectory": ":", "mean": "-"}
    for j, name in enumerate(seqs):
        for c, (vname, r) in zip(colours, res.items()):
            per = r[name]
            ls = next((v for k, v in styles.items() if f", {k}," in vname), "-")
            kw = dict(lw=2.0, c="tab:green") if vname.startswith("simulator") else dict(lw=1.0, c=c, ls=ls)
            for i in range(2):
                axes[i, j].plot(t, [per[h]["sd_model"][i] for h in t], label=vname if j == 0 and i == 0 else None,
                                **kw)
            axes[2, j].plot(t, [per[h]["in95"] for h in t], **kw)
        any_v = next(iter(res.values()))[name]
        for i, what in enumerate(("x", "y")):
            axes[i, j].plot(t, [any_v[h]["sd_true"][i] for h in t], "k", lw=2.2,
                            label="native rollouts" if j == 0 and i == 0 else None)
            axes[i, j].set_title(f"{name}: sd of {what} (mm)", fontsize=9)
            axes[i, j].set_yscale("log")
        axes[2, j].axhspan(*COVERAGE_TARGET, color="g", alpha=0.15)
        axes[2, j].set_title(f"{name}: true positions in the 95 % region", fontsize=9)
        axes[2, j].set_ylim(0, 1.02)
    axes[2, j].set_xlabel("step")
    fig.legend(loc="center right", fontsize=7, title="dashed: step, dotted: trajectory, solid: mean",
               title_fontsize=7)
    fig.suptitle("belief spread of the learned models against the true hand (black)", fontsize=10)
    fig.tight_layout(rect=(0, 0, 1 - 3.0 / (3.6 * len(seqs) + 3.2), 1))
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=100)
    slim = {v: {s: {h: r[s][h] for h in args.steps if h in r[s]} for s in r} for v, r in res.items()}
    Path(args.out).with_suffix(".json").write_text(json.dumps(dict(args=vars(args), summary=summary, runs=slim),
                                                              indent=1))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    sys.exit(main())

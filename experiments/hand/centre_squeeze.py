"""Why the arch is shallow at the centre: squeezing a centred grasp, measured on hand variants.

    python -m experiments.hand.centre_squeeze --out docs/hand_centre_squeeze.png     # about 20 s on 2 cores

From a grasp at (0, 118) mm, k actions (1, -1) offset the object (k = 0, 1, 3, 10), then both servos
close, (1, 1), 400 times, without servo noise: the trace shows whether the centred pinch holds as it
tightens (the object moves straight down, as the authors' arch does to y = 105 mm at x = 0) or loses
stability (a *snap*: the first action moving the object more than 1 mm in x; it lands on the lower arch
or leaves the hand). Then 32 grasps from the start distribution squeeze 300 times with the env's servo
noise: how many drop, and how deep the centre goes (the lowest y while |x| < 5 mm). Beside each variant
the two numbers it must keep: the grasp's spread (target sd ~1.4 mm) and x per step of (1, -1) (their
0.30 at their servo step).

Variants (``--variants``): ``default`` (the MJCF), ``no_spin`` (the object's spin joint removed: it can
slide on the pads but not roll), ``roll=R`` (rolling friction R metres on the object's contacts, condim 6:
a pad's contact patch resisting the object rolling on it), ``spin_damping=D``, ``pads`` or ``pads=R``
(models/adaptive_hand_pads.xml: each distal link two capsules of 6 mm, a flat-ended tip; R the distal
share, default the MJCF's 0.7).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np
from beliefjax.envs.hand import make_hand, native

from beliefjax import mjcf
from beliefjax.io import jsonable, write_json
from experiments.hand.fidelity import THEIR_LOWER, THEIR_STEP, THEIR_UPPER, apply

OFFSETS = (0, 1, 3, 10)


def variant(name: str, directory: Path) -> tuple[Path, dict]:
    """The MJCF of a variant (``MjSpec`` edits of models/adaptive_hand.xml or adaptive_hand_pads.xml),
    written to ``directory``, and the ``HandConfig`` overrides it needs."""
    key, _, value = name.partition("=")
    try:
        float(value or 0)
    except ValueError:
        raise SystemExit(f"centre_squeeze: variant {name!r}: {value!r} is not a number") from None
    spec = mujoco.MjSpec.from_file(str(mjcf.path("adaptive_hand_pads.xml" if key == "pads" else "adaptive_hand.xml")))
    overrides = {}
    if key == "no_spin":
        spec.delete(spec.joint("obj_spin"))
    elif key == "roll":
        for pair in spec.pairs:
            if "object" in (pair.geomname1, pair.geomname2):
                pair.condim = 6
                pair.friction[3:] = float(value)
    elif key == "spin_damping":
        spec.joint("obj_spin").damping[0] = float(value)
    elif key == "pads":
        overrides = dict(distal_tendon_ratio=float(value)) if value else {}
    elif key != "default":
        raise SystemExit(f"centre_squeeze: unknown variant {name!r} (default, no_spin, roll=R, spin_damping=D, pads=R)")
    path = directory / f"{key}_{value or 0}.xml"
    path.write_text(spec.to_xml())
    return path, overrides


def offset(env, task: dict, sim, state, k: int):
    """The (qpos, qvel, ctrl) after ``k`` noise-free actions (1, -1) from ``state`` (batched)."""
    return apply(env, task, sim, state, np.array([1.0, -1.0]), k, final_state=True)[2]


def measure(name: str, directory: Path, seed: int) -> dict:
    path, overrides = variant(name, directory)
    env = make_hand(model_file=str(path), **overrides)
    p = env.default_params()
    task = p.task(np)
    out = dict(variant=name, traces={})
    with env.native_sim() as sim:
        centred = native.grasp(sim, env.layout, env.config.grasp_steps, np.array([[0.0, 118.0]]),
                               np.array([[0.08, 0.08]]))
        for k in OFFSETS:
            state = offset(env, task, sim, centred, k)
            xs, fails = apply(env, task, sim, state, np.array([1.0, 1.0]), 400)
            tr = xs[:, 0, :2]
            alive = np.concatenate([[True], ~fails[:, 0]])
            jump = np.nonzero((np.abs(np.diff(tr[:, 0])) > 1.0) & alive[1:])[0]
            snap = int(jump[0]) if len(jump) else None
            land = min(snap + 10, len(tr) - 1) if snap is not None else 0
            centre = (np.abs(tr[:, 0]) < 5) & alive
            out["traces"][k] = dict(
                xy=tr[alive].tolist(), dropped=bool(fails[-1, 0]), snap_step=snap,
                y_before_snap=float(tr[snap, 1]) if snap is not None else None,
                landing=tr[land].tolist() if snap is not None and alive[land] else None,
                lowest_centre_y=float(tr[centre, 1].min()) if centre.any() else None)
        rng = np.random.default_rng(seed)
        (qpos, qvel, ctrl), x0 = env.grasps_native(p, 32, seed, sim)
        xs, fails = apply(env, task, sim, (qpos, qvel, ctrl), np.array([1.0, 1.0]), 300, task["servo_noise"], rng)
        alive = np.concatenate([np.ones((1, 32), bool), ~fails], 0)
        centre = (np.abs(xs[..., 0]) < 5) & alive
        low = np.where(centre, xs[..., 1], np.inf).min(0)
        out["noisy"] = dict(dropped=float(fails[-1].mean()), lowest_centre_y_median=float(np.median(low)),
                            below_their_edge=float(np.mean(low < 105.0)))
        held = np.all(np.abs(x0[:, :2] - np.array([0.0, 118.0])) < 20, axis=1)
        out["grasp_sd"] = np.std(x0[held, :2], axis=0).tolist()
        out["grasp_held"] = float(held.mean())
        xs, _ = apply(env, task, sim, centred, np.array([1.0, -1.0]), 20)
        out["dx_per_their_step"] = float((xs[-1, 0, 0] - xs[0, 0, 0]) / 20 * THEIR_STEP / env.config.lam)
    return out


def plot(results: list[dict], out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(results), figsize=(4 * len(results), 4), squeeze=False)
    for ax, r in zip(axes[0], results):
        ax.plot(*THEIR_UPPER.T, "k-", lw=1, label="their arch")
        ax.plot(*THEIR_LOWER.T, "k-", lw=1)
        for k, t in r["traces"].items():
            xy = np.array(t["xy"])
            label = f"{k} x (1,-1), then (1,1)" + (" - dropped" if t["dropped"] else "")
            ax.plot(xy[:, 0], xy[:, 1], "-", lw=1.2, label=label)
            ax.plot(*xy[-1], "o", ms=3, c=ax.lines[-1].get_color())
        ax.set_title(f"{r['variant']}: noisy drops {r['noisy']['dropped']:.0%}, grasp sd "
                     f"{r['grasp_sd'][0]:.1f} mm", fontsize=8)
        ax.set_xlim(-100, 100)
        ax.set_ylim(40, 150)
        ax.set_aspect("equal")
        ax.set_xlabel("x (mm)")
        ax.legend(fontsize=6, loc="lower center")
    axes[0][0].set_ylabel("y (mm)")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--variants", nargs="+", default=["default", "no_spin", "roll=0.001", "roll=0.003"])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="docs/hand_centre_squeeze.png")
    args = ap.parse_args(argv)
    t0 = time.time()
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        for v in args.variants:
            results.append(measure(v, Path(tmp), args.seed))
            r = results[-1]
            snaps = "; ".join(
                f"{t['snap_step']}, {t['y_before_snap'] and round(t['y_before_snap'], 1)}, "
                f"{t['landing'] and np.round(t['landing'], 1).tolist()}{' dropped' if t['dropped'] else ''}"
                for t in r["traces"].values())
            n = r["noisy"]
            print(f"{v:>14} | snap (step, y before, landing) for k = {OFFSETS}: {snaps}")
            print(f"{'':>14} | lowest centre y (noise-free, k = 0): {r['traces'][0]['lowest_centre_y']:.1f} mm; "
                  f"noisy: dropped {n['dropped']:.0%}, lowest centre y median {n['lowest_centre_y_median']:.1f}, "
                  f"below 105 mm {n['below_their_edge']:.0%}; grasp sd {np.round(r['grasp_sd'], 2).tolist()} "
                  f"(held {r['grasp_held']:.0%}); (1,-1) dx {r['dx_per_their_step']:.3f} mm per their step")
    print(f"# {time.time() - t0:.0f} s")
    plot(results, Path(args.out))
    numbers = [{**r, "traces": {k: {f: v for f, v in t.items() if f != "xy"} for k, t in r["traces"].items()}}
               for r in results]  # the traces are in the figure
    write_json(Path(args.out).with_suffix(".json"), jsonable(dict(results=numbers, command=" ".join(sys.argv))))
    print(f"figure: {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Multi-step prediction of a real T42's held-out test paths, beside the authors' own GP.

    python experiments/real_hand/predict_paths.py --executions data/t42/held_h2_exec \\
        --models runs/t42/h2/gp runs/t42/h2/bnn runs/t42/h2/ensemble --classifier runs/t42/h2/classifier \\
        --authors /tmp/t42_src/gpup_gp_node/src/for_paper/results --out docs/real_hand_predict_h2

Two protocols, on every held-out path (``python -m beliefjax.importer importing=t42 ... output=executions``):

1. **Belief propagation (ours, Alg. 1).** A narrow start belief at the recorded first state (``--particles``
   draws of N(x_0, diag(``--start-sd``^2))) is pushed through the path's recorded action sequence with
   ``beliefjax.belief.propagate`` (the model's particle sampling, the classifier's draws and its survivor
   copies, the env's validity; no goal). Per path: the distance (mm) between the belief's mean position and
   the recorded position after 10 and 50 steps and at the last recorded state, and the fraction of the
   recorded states (steps 1 .. T - 1) inside the belief's 95 % region: the Mahalanobis distance in (x, y)
   under the particles' mean and covariance, squared, at most 5.991 (chi-square, 2 dof).
2. **The authors' protocol** (their ``error_analysis.py``, re-implemented from the report of it): a random
   section of h samples of a path (h drawn uniformly in each horizon bin: 1-20, 40-60, 500 - (T - 1), and
   uniformly over 1 - (T - 1) for the curve; the start uniform over what fits), the recorded section smoothed
   by a running mean of 40 samples for x, y and 100 for the loads (the interior only: the first and last
   w/2 samples are left raw), one particle propagated with the model's predictive mean from the section's
   first state through its actions, and the RMSE (mm) of the position over the h samples, the start included.
   Their results files (``prediction_analysis_<obj>_gp.pkl``: [h, l, e] per trial) are binned the same way.
   They record neither path nor start of a trial, and their trials are spread over all six paths of each
   object (their GP was trained on other, unpublished recordings of that object), so only the distributions
   by horizon compare, not path by path.

Writes ``<out>.json`` (every number, the config) and ``<out>.png`` (a recorded path with our belief band and
mean, and the error-vs-horizon curves, ours beside theirs). Prints the tables.
"""

from __future__ import annotations

import argparse
import json
import pickle
import re
import sys
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
from tqdm import tqdm

from beliefjax import executions as bexec
from beliefjax import make
from beliefjax.belief import propagate
from beliefjax.io import jsonable
from beliefjax.pipeline import ModelSpec, build_model
from beliefjax.types import Belief

CHI2_2_95 = 5.991  # the 95 % quantile of chi-square with 2 degrees of freedom
BINS = {"h<=20": (1, 20), "40<=h<=60": (40, 60), "h>=500": (500, None)}
SMOOTH_XY, SMOOTH_LOADS = 40, 100  # their running-mean windows (samples)
# objects whose v0 test paths their prediction_analysis_<obj>_gp.pkl covers (cyl20 has none)
AUTHOR_FILE = "prediction_analysis_{}_gp.pkl"


# --------------------------------------------------------------------------------------------------
# Belief propagation along whole paths (Alg. 1)
# --------------------------------------------------------------------------------------------------
def belief_runner(model, env, params):
    """``run(x0 (P, M, n), actions (P, A, m), key) -> (mean (P, A + 1, n), cov_xy (P, A + 1, 2, 2),
    sd (P, A + 1, n), p_valid (P, A))``: every path's belief along its actions, one compiled scan."""

    def one_step(x, u, k):
        b, p = propagate(model, Belief(x), u, key=k, env=env, env_params=params)
        return b.particles, p

    def stats(x):
        xy = x[..., :2]
        mu = jnp.mean(xy, -2)
        d = xy - mu[..., None, :]
        cov = jnp.einsum("...mi,...mj->...ij", d, d) / (x.shape[-2] - 1)
        return jnp.mean(x, -2), cov, jnp.std(x, -2)

    @jax.jit
    def run(x0, actions, key):
        def body(x, inp):
            u, k = inp
            x, p = jax.vmap(one_step)(x, u, jax.random.split(k, x.shape[0]))
            return x, (*stats(x), p)

        keys = jax.random.split(key, actions.shape[1])
        _, (mean, cov, sd, pv) = jax.lax.scan(body, x0, (jnp.swapaxes(actions, 0, 1), keys))
        m0, c0, s0 = stats(x0)
        cat = lambda a, b: jnp.concatenate([a[None], b]).swapaxes(0, 1)  # noqa: E731
        return cat(m0, mean), cat(c0, cov), cat(s0, sd), pv.swapaxes(0, 1)

    return run


def belief_metrics(states: np.ndarray, mean: np.ndarray, cov: np.ndarray, pv: np.ndarray,
                   steps=(10, 50)) -> dict:
    """One path: recorded states (T, n) against the belief's mean (>= T, n), xy covariance and p_valid."""
    t = len(states)
    err = np.linalg.norm(mean[:t, :2] - states[:, :2], axis=1)
    d = states[1:, :2] - mean[1:t, :2]
    inv = np.linalg.inv(cov[1:t] + 1e-9 * np.eye(2))
    m2 = np.einsum("ti,tij,tj->t", d, inv, d)
    out = {f"err_{s}": float(err[s]) if s < t else None for s in steps}
    out.update(err_full=float(err[t - 1]), horizon=t - 1, in95=float(np.mean(m2 <= CHI2_2_95)),
               p_valid=float(np.prod(pv[:t - 1])), in95_curve=(m2 <= CHI2_2_95), err_curve=err)
    return out


# --------------------------------------------------------------------------------------------------
# The authors' protocol: random sections, smoothed, one mean particle, RMSE of position
# --------------------------------------------------------------------------------------------------
def smooth(section: np.ndarray) -> np.ndarray:
    """Running mean of ``SMOOTH_XY`` samples on x, y and ``SMOOTH_LOADS`` on the loads, interior only."""
    out = section.copy()
    h = len(section)
    for cols, w in (((0, 1), SMOOTH_XY), ((2, 3), SMOOTH_LOADS)):
        half = w // 2
        if h <= 2 * half:
            continue
        c = np.cumsum(np.r_[np.zeros((1, len(cols))), section[:, cols]], axis=0)
        i = np.arange(half, h - half)
        out[half:h - half, cols] = (c[i + half] - c[i - half]) / w
    return out


def sample_sections(lengths: np.ndarray, per_bin: int, uniform: int, rng) -> list[tuple[int, int, int, str]]:
    """(path, start, h, bin) of the trials: ``per_bin`` per horizon bin and ``uniform`` over all h, per path."""
    trials = []
    for p, t in enumerate(lengths):
        hmax = int(t) - 1
        for name, (lo, hi) in BINS.items():
            hi = hmax if hi is None else min(hi, hmax)
            if hi < lo:
                continue
            for h in rng.integers(lo, hi + 1, per_bin):
                trials.append((p, int(rng.integers(0, t - h + 1)), int(h), name))
        for h in rng.integers(1, hmax + 1, uniform):
            trials.append((p, int(rng.integers(0, t - h + 1)), int(h), "uniform"))
    return trials


def mean_runner(model):
    """``run(x0 (B, n), actions (B, H, m)) -> (B, H + 1, n)``: one particle, the predictive mean per step."""

    @jax.jit
    def run(x0, actions):
        def body(x, u):
            x = jax.vmap(lambda xi, ui: model.transition.predict(model.transition_params, xi, ui)[0])(x, u)
            return x, x

        _, xs = jax.lax.scan(body, x0, jnp.swapaxes(actions, 0, 1))
        return jnp.concatenate([x0[:, None], jnp.swapaxes(xs, 0, 1)], axis=1)

    return run


def section_errors(run, ex: bexec.Executions, trials, chunk: int) -> np.ndarray:
    """RMSE (mm) of every trial's mean prediction against its smoothed section, batched by horizon."""
    err = np.full(len(trials), np.nan)
    order = np.argsort([h for _, _, h, _ in trials])
    for lo in range(0, len(order), chunk):
        idx = order[lo:lo + chunk]
        hmax = max(trials[i][2] for i in idx)
        steps = max(1, int(np.ceil(hmax / 32.0)) * 32)  # bucketed: few compiles
        x0 = np.zeros((chunk, 4), np.float32)
        acts = np.zeros((chunk, steps, 2), np.float32)
        for j, i in enumerate(idx):
            p, st, h, _ = trials[i]
            x0[j] = ex.states[p, st]
            a = ex.actions[p, st:st + h - 1]
            acts[j, :len(a)] = a
        pred = np.asarray(run(jnp.asarray(x0), jnp.asarray(acts)))
        for j, i in enumerate(idx):
            p, st, h, _ = trials[i]
            rec = smooth(ex.states[p, st:st + h].astype(np.float64))
            d = np.linalg.norm(pred[j, :h, :2] - rec[:, :2], axis=1)
            err[i] = float(np.sqrt(np.mean(d ** 2)))
    return err


def file_objects(executions_dir: str, ex: bexec.Executions) -> list[str]:
    """Each execution's object as its source file names it (``testpaths_<obj>_d_v0.pkl``: the name their
    results files use; ``testpaths_cre55`` names its object 'cre50' inside), else the recorded name."""
    sources = bexec.read_manifest(Path(executions_dir))["imported"]["sources"]
    out = []
    for i, s in enumerate(ex.source.tolist()):
        stem = Path(sources[s]["file"]).stem
        m = re.fullmatch(r"testpaths_(.+)_[a-z]_v\d+", stem)
        out.append(m.group(1) if m else (ex.objects[i] or f"path{i}"))
    return out


def authors_trials(folder: Path, objects: list[str]) -> dict[str, np.ndarray]:
    """Their [h, l, e] trials (N, 3) per object, from ``prediction_analysis_<obj>_gp.pkl``."""
    out = {}
    for obj in objects:
        f = folder / AUTHOR_FILE.format(obj)
        if not f.is_file():
            continue
        with open(f, "rb") as fh:
            rows = pickle.load(fh, encoding="latin1")
        out[obj] = np.asarray([np.asarray(r, np.float64).ravel()[:3] for r in rows])
    return out


def in_bin(h: np.ndarray, name: str) -> np.ndarray:
    lo, hi = BINS[name]
    return (h >= lo) & (h <= (np.inf if hi is None else hi))


def binned_medians(h: np.ndarray, e: np.ndarray, groups: np.ndarray) -> dict:
    """Per horizon bin: the median over all trials, the median of the groups' (objects') medians, n."""
    out = {}
    for name in BINS:
        sel = in_bin(h, name)
        meds = [float(np.median(e[sel & (groups == g)])) for g in np.unique(groups[sel])]
        out[name] = dict(median=float(np.median(e[sel])) if sel.any() else None,
                         median_of_objects=float(np.median(meds)) if meds else None, n=int(sel.sum()),
                         objects=len(meds))
    return out


def curve(h: np.ndarray, e: np.ndarray, edges: np.ndarray) -> list:
    """(centre, median, n) of e in the horizon bins ``edges``."""
    rows = []
    for a, b in zip(edges[:-1], edges[1:]):
        sel = (h >= a) & (h < b)
        if sel.sum() >= 3:
            rows.append((float(np.median(h[sel])), float(np.median(e[sel])), int(sel.sum())))
    return rows


# --------------------------------------------------------------------------------------------------
def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--executions", required=True, help="held-out test paths (importer output=executions)")
    ap.add_argument("--models", nargs="+", required=True, help="transition checkpoints or their run folders")
    ap.add_argument("--classifier", required=True, help="failure classifier checkpoint or its run folder")
    ap.add_argument("--authors", default=None, help="their results folder (prediction_analysis_<obj>_gp.pkl)")
    ap.add_argument("--particles", type=int, default=420, help="M, as the planner's ROBUST config")
    ap.add_argument("--start-sd", type=float, nargs=4, default=[0.25, 0.25, 1.0, 1.0],
                    help="sd of the narrow start belief around the recorded first state (mm, mm, load units x2)")
    ap.add_argument("--neighbor-mode", default=None, choices=("particle", "mean"),
                    help="the local GP's neighbour mode for the belief (default: the checkpoint's)")
    ap.add_argument("--per-bin", type=int, default=20, help="their protocol: trials per horizon bin and path")
    ap.add_argument("--uniform", type=int, default=20, help="their protocol: trials of uniform h per path")
    ap.add_argument("--chunk", type=int, default=256, help="sections per compiled batch")
    ap.add_argument("--no-belief", action="store_true", help="their protocol only")
    ap.add_argument("--figure-path", type=int, default=0, help="the held-out path drawn in the figure (its index)")
    ap.add_argument("--figure-object", default="cyl35", help="... or the object whose held-out path is drawn")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", required=True, help="writes <out>.json and <out>.png")
    args = ap.parse_args(argv)
    t_start = time.monotonic()

    ex = bexec.load(args.executions)
    env = make("t42")
    params = env.default_params()
    objects = file_objects(args.executions, ex)
    if args.figure_object is not None:
        if args.figure_object not in objects:
            raise SystemExit(f"--figure-object {args.figure_object!r} is not one of {sorted(set(objects))}")
        args.figure_path = objects.index(args.figure_object)
    lengths = np.asarray(ex.num_states)
    ckpt = lambda p: str(Path(p) / "model.msgpack") if Path(p).is_dir() else str(p)  # noqa: E731
    rng = np.random.default_rng(args.seed)
    trials = sample_sections(lengths, args.per_bin, args.uniform, rng)
    th = np.array([h for _, _, h, _ in trials])
    tobj = np.array([objects[p] for p, _, _, _ in trials])

    # the recorded actions, padded with holds past each path's end (those steps are never compared)
    a_len = int(lengths.max()) - 1
    actions = np.zeros((len(ex), a_len, 2), np.float32)
    for e in range(len(ex)):
        a = ex.actions[e, :lengths[e] - 1]
        actions[e, :len(a)] = a
    k0 = jax.random.key(args.seed)
    z = np.asarray(jax.random.normal(k0, (len(ex), args.particles, 4)))
    x0 = (ex.start[:, None, :] + z * np.asarray(args.start_sd)).astype(np.float32)

    result = dict(config=vars(args), executions=str(args.executions), objects=objects,
                  lengths=lengths.tolist(), failed=ex.failed.tolist(), models={}, device=str(jax.devices()[0]))
    figure = {}
    for mdir in tqdm(args.models, desc="models", file=sys.stdout):
        name = Path(mdir).name if Path(mdir).is_dir() else Path(mdir).parent.name
        spec = ModelSpec(transition=ckpt(mdir), validity=ckpt(args.classifier), neighbor_mode=args.neighbor_mode)
        model, _ = build_model(spec, env, params)
        rec: dict = {}
        if not args.no_belief:
            t0 = time.monotonic()
            mean, cov, sd, pv = (np.asarray(a, np.float64) for a in
                                 belief_runner(model, env, params)(jnp.asarray(x0), jnp.asarray(actions),
                                                                   jax.random.fold_in(k0, 1)))
            per = []
            for e in range(len(ex)):
                m = belief_metrics(ex.states[e, :lengths[e]].astype(np.float64), mean[e], cov[e], pv[e])
                if e == args.figure_path:
                    figure[name] = dict(mean=mean[e, :lengths[e]], sd=sd[e, :lengths[e]])
                m.pop("in95_curve"), m.pop("err_curve")
                per.append(dict(object=objects[e], **m))
            rec["belief"] = dict(per_path=per, seconds=round(time.monotonic() - t0, 1),
                                 summary=_belief_summary(per))
        t0 = time.monotonic()
        err = section_errors(mean_runner(model), ex, trials, args.chunk)
        rec["sections"] = dict(h=th.tolist(), e=err.tolist(), object=tobj.tolist(),
                               bins=binned_medians(th, err, tobj), seconds=round(time.monotonic() - t0, 1))
        result["models"][name] = rec
    if args.authors:
        theirs = authors_trials(Path(args.authors), sorted(set(objects)))
        if theirs:
            h = np.concatenate([v[:, 0] for v in theirs.values()])
            e = np.concatenate([v[:, 2] for v in theirs.values()])
            g = np.concatenate([[k] * len(v) for k, v in theirs.items()])
            result["authors"] = dict(objects=sorted(theirs), bins=binned_medians(h, e, g), trials=int(len(h)),
                                     _h=h, _e=e)
            # ours on the same objects only (those with a file of theirs)
            keep = np.isin(tobj, sorted(theirs))
            for rec in result["models"].values():
                s = rec["sections"]
                s["bins_same_objects"] = binned_medians(th[keep], np.asarray(s["e"])[keep], tobj[keep])
    result["seconds"] = round(time.monotonic() - t_start, 1)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    _print_tables(result)
    _figure(result, ex, figure, args, out.with_suffix(".png"))
    authors = result.get("authors")
    if authors:
        authors["curve"] = curve(authors.pop("_h"), authors.pop("_e"), np.r_[1, 10, 20, 40, 60, 100, 200, 300, 500,
                                                                             700, 900, 1100, 1300, 1600])
    out.with_suffix(".json").write_text(json.dumps(jsonable(result), indent=1))
    print(f"wrote {out.with_suffix('.json')} and {out.with_suffix('.png')} ({result['seconds']} s)")
    return 0


def _belief_summary(per: list[dict]) -> dict:
    def med(key):
        v = [p[key] for p in per if p[key] is not None]
        return float(np.median(v)) if v else None

    return dict(err_10=med("err_10"), err_50=med("err_50"), err_full=med("err_full"), in95=med("in95"),
                in95_mean=float(np.mean([p["in95"] for p in per])), paths=len(per))


def _print_tables(result: dict) -> None:
    print("\nbelief propagation (Alg. 1), medians over held-out paths:")
    print(f"{'model':<12} {'err@10':>8} {'err@50':>8} {'err@T':>8} {'in 95 %':>8} {'paths':>6}")
    for name, rec in result["models"].items():
        if "belief" in rec:
            s = rec["belief"]["summary"]
            print(f"{name:<12} {s['err_10']:8.2f} {s['err_50']:8.2f} {s['err_full']:8.2f} {s['in95']:8.3f} "
                  f"{s['paths']:6d}")
    print("\ntheir protocol (RMSE mm of a mean prediction over smoothed sections), median by horizon:")
    print(f"{'model':<12} " + " ".join(f"{b:>18}" for b in BINS))
    for name, rec in result["models"].items():
        b = rec["sections"].get("bins_same_objects", rec["sections"]["bins"])
        print(f"{name:<12} " + " ".join(f"{b[k]['median']:10.2f} (n={b[k]['n']:3d})" for k in BINS))
    if "authors" in result:
        b = result["authors"]["bins"]
        print(f"{'theirs GP':<12} " + " ".join(f"{b[k]['median']:10.2f} (n={b[k]['n']:3d})" for k in BINS))


def _figure(result: dict, ex, figure: dict, args, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    e = args.figure_path
    t = int(ex.num_states[e])
    rec = ex.states[e, :t].astype(np.float64)
    fig, axes = plt.subplots(2, 2, figsize=(12, 8))
    colours = dict(zip(result["models"], plt.rcParams["axes.prop_cycle"].by_key()["color"]))
    steps = np.arange(t)
    for k, (ax, lab) in enumerate(zip(axes[0], ("x (mm)", "y (mm)"))):
        ax.plot(steps, rec[:, k], "k", lw=1.2, label="recorded")
        for name, f in figure.items():
            c = colours[name]
            ax.plot(steps, f["mean"][:, k], color=c, lw=1, label=f"{name}: belief mean")
            ax.fill_between(steps, f["mean"][:, k] - 2 * f["sd"][:, k], f["mean"][:, k] + 2 * f["sd"][:, k],
                            color=c, alpha=0.15, label=f"{name}: mean +- 2 sd")
        ax.set_xlabel("step (10 Hz)")
        ax.set_ylabel(lab)
    axes[0, 0].legend(fontsize=7)
    axes[0, 0].set_title(f"held-out path: {result['objects'][e]}, path {int(ex.index[e])} ({t - 1} steps)")
    ax = axes[1, 0]
    ax.plot(rec[:, 0], rec[:, 1], "k", lw=1.2, label="recorded")
    for name, f in figure.items():
        ax.plot(f["mean"][:, 0], f["mean"][:, 1], color=colours[name], lw=1, label=f"{name}: belief mean")
    ax.plot(*rec[0, :2], "ko")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=7)
    ax = axes[1, 1]
    edges = np.r_[1, 10, 20, 40, 60, 100, 200, 300, 500, 700, 900, 1100, 1300, 1600]
    for name, r in result["models"].items():
        s = r["sections"]
        cv = curve(np.asarray(s["h"]), np.asarray(s["e"]), edges)
        if cv:
            ax.plot(*np.asarray(cv)[:, :2].T, "o-", color=colours[name], ms=3, label=f"ours: {name}")
    if "authors" in result:
        cv = curve(result["authors"]["_h"], result["authors"]["_e"], edges)
        ax.plot(*np.asarray(cv)[:, :2].T, "ks--", ms=3, label="theirs: GP (prediction_analysis, 6 paths/object)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("section length h (steps)")
    ax.set_ylabel("median RMSE of position (mm)")
    ax.set_title("their protocol: smoothed sections, mean prediction")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())

"""Held-out report of the hand's learned models, overall and per part of the arch.

    python experiments/hand/model_report.py --data data/hand_s1 \\
        --models runs/hand/bnn runs/hand/ensemble runs/hand/gp --classifier runs/hand/classifier

``--data`` is a dataset of another seed than the models were trained on (``python -m beliefjax.collect
env=hand backend=native seed=1 ...``). Transition models: the fraction of next states inside the
predicted 1- and 2-sigma intervals per output dimension (x, y, load left, load right; nominal 68.3 %
and 95.4 %), overall and in each part of the arch: centre (|x| < 20 mm), left (x < -40 mm), right
(x > 40 mm), and near the edges where drops happen (states from which the episode fails within the
next ``--edge-steps`` steps). The classifier: AUC and Brier score of p_fail on all held-out rows.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from beliefjax import data
from beliefjax.models import load as load_model
from beliefjax.models.metrics import classifier_report, gaussian_report
from beliefjax.train import predict_rows

DIMS = ("x", "y", "load_l", "load_r")


def regions(batch, edge_steps: int) -> dict[str, np.ndarray]:
    """Boolean masks of the held-out rows per part of the arch."""
    x = np.asarray(batch.x)
    ep, step, failed = np.asarray(batch.episode), np.asarray(batch.step), np.asarray(batch.failed)
    # steps until the episode's failure (inf for episodes that end without one)
    last = {}
    for e, s in zip(ep[failed], step[failed]):
        last[int(e)] = int(s)
    fail_at = np.array([last.get(int(e), np.iinfo(np.int64).max) for e in ep])
    to_fail = fail_at - step
    return dict(all=np.ones(len(x), bool), centre=np.abs(x[:, 0]) < 20, left=x[:, 0] < -40, right=x[:, 0] > 40,
                near_drop=(to_fail >= 0) & (to_fail < edge_steps))


def report(data_dir: str, model_dirs: list[str], classifier_dir: str | None, max_rows: int, edge_steps: int,
           seed: int) -> dict:
    held = data.load(data_dir, env="hand")
    rng = np.random.default_rng(seed)
    n = len(held.x)
    masks = regions(held, edge_steps)
    out: dict = dict(data=data_dir, rows=n, regions={k: int(v.sum()) for k, v in masks.items()})
    # evaluate on a random subset, keeping every near-drop row (they are rare)
    keep = np.zeros(n, bool)
    keep[rng.choice(n, size=min(n, max_rows), replace=False)] = True
    keep |= masks["near_drop"]
    idx = np.nonzero(keep)[0]
    x, u, y = (np.asarray(a)[idx] for a in (held.x, held.u, held.x_next))
    ok = ~np.asarray(held.failed)[idx]  # next states of failed steps are not what the models predict
    names = [Path(d).name for d in model_dirs]
    for d, key in zip(model_dirs, names):  # keyed by folder name; by path where it is taken
        if names.count(key) > 1 or key in ("data", "rows", "regions", "classifier"):
            key = str(d)
        model, params = load_model(Path(d) / "model.msgpack")
        mean, var = predict_rows(model, params, x, u)
        rep = {}
        for name, m in masks.items():
            sel = m[idx] & ok
            if sel.sum() < 10:
                continue
            g = gaussian_report(y[sel], mean[sel], var[sel])
            rep[name] = dict(n=g["n"], within_1sigma=dict(zip(DIMS, g["per_dim"]["within_1sigma"])),
                             within_2sigma=dict(zip(DIMS, g["per_dim"]["within_2sigma"])),
                             rmse=dict(zip(DIMS, g["per_dim"]["rmse"])))
        out[key] = rep
    if classifier_dir:
        model, params = load_model(Path(classifier_dir) / "model.msgpack")
        f = jax.jit(jax.vmap(model.p_success, in_axes=(None, 0, 0)))
        xa, ua, fa = np.asarray(held.x), np.asarray(held.u), np.asarray(held.failed)
        p_fail = np.concatenate([1.0 - np.asarray(f(params, jnp.asarray(xa[i:i + 65536]), jnp.asarray(ua[i:i + 65536])))
                                 for i in range(0, n, 65536)])
        out["classifier"] = {name: classifier_report(fa[m], p_fail[m]) for name, m in masks.items() if m.any()}
    return out


def print_report(rep: dict) -> None:
    print(f"held-out: {rep['data']} ({rep['rows']} transitions; regions {rep['regions']})")
    for name, r in rep.items():
        if not isinstance(r, dict) or name in ("regions", "classifier"):
            continue
        print(f"\n{name}: within 1 sigma / 2 sigma (nominal 68.3 / 95.4 %), per output")
        print(f"  {'region':<10} {'n':>7}  " + "  ".join(f"{d:>13}" for d in DIMS))
        for reg, v in r.items():
            cells = "  ".join(f"{100 * v['within_1sigma'][d]:5.1f} / {100 * v['within_2sigma'][d]:5.1f}" for d in DIMS)
            print(f"  {reg:<10} {v['n']:>7}  {cells}")
    if "classifier" in rep:
        print("\nclassifier: AUC, Brier (constant-rate Brier), failure rate")
        for reg, v in rep["classifier"].items():
            print(f"  {reg:<10} n {v['n']:>7}  AUC {v['auc']:.3f}  Brier {v['brier']:.4f} ({v['brier_constant']:.4f})"
                  f"  rate {v['failure_rate']:.4f}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", required=True)
    ap.add_argument("--models", nargs="*", default=[])
    ap.add_argument("--classifier", default=None)
    ap.add_argument("--max-rows", type=int, default=40_000)
    ap.add_argument("--edge-steps", type=int, default=5)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", default=None, help="also write the report here")
    args = ap.parse_args(argv)
    rep = report(args.data, args.models, args.classifier, args.max_rows, args.edge_steps, args.seed)
    print_report(rep)
    if args.json:
        Path(args.json).write_text(json.dumps(rep, indent=1, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())

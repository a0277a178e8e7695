"""Where the local GP's fit spends its time, at the default config, with the previous defaults as baseline.

    python benchmarks/bench_gp_fit.py --data data/point2d            # default: k = 100, 10,000 anchors
    python benchmarks/bench_gp_fit.py --data data/point2d --baseline-anchors 0   # no baseline

Fits ``fit_gp`` on the training split of ``--data`` (the same split ``python -m beliefjax.train`` uses)
and prints one JSON line per measurement: the whole fit and its pieces (index build, the global fit
with its compilation, the per-anchor fits), the floating-point work of one anchor fit and the rate
reached. The baseline, in the same run: the previous defaults (50 Adam steps per anchor, 300 global
steps) on ``--baseline-anchors`` anchors, its per-anchor time extrapolated to the full count (the
output says so).

Floating-point work, counted per output dimension and neighbourhood of k points: a Cholesky k^3 / 3,
the factor's inverse k^3 / 3, K^-1 = L^-T L^-1 as a dense product 2 k^3 (the gradient's
(beta beta^T - K^-1) / 2); a marginal likelihood alone is the first two.
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import jax


def flops_per_anchor(k: int, outputs: int, steps: int) -> float:
    grad = k**3 / 3 + k**3 / 3 + 2 * k**3
    value = 2 * k**3 / 3
    return outputs * (steps * grad + 3 * value)  # steps gradients; LML at the start, the end, the global set


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default="data/point2d")
    ap.add_argument("--holdout", type=float, default=0.1)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--baseline-anchors", type=int, default=1000,
                    help="anchors fitted with the previous defaults (0: skip the baseline)")
    args = ap.parse_args(argv)

    from beliefjax import data
    from beliefjax.models.common import holdout_split
    from beliefjax.models.gp import GPConfig, fit_gp

    dev = jax.devices()[0]
    print(json.dumps(dict(what="device", platform=dev.platform, device=str(dev),
                          device_kind=getattr(dev, "device_kind", ""), jax=jax.__version__,
                          cpu=platform.processor() or platform.machine())), flush=True)
    batch = data.load(args.data)
    train, _ = holdout_split(batch, args.holdout, args.seed)

    def run(label: str, cfg: GPConfig, extrapolate_to: int | None = None) -> dict:
        t0 = time.perf_counter()
        _, _, info = fit_gp(train, cfg, key=jax.random.key(args.seed), progress=False)
        wall = time.perf_counter() - t0
        n_out = train.x_next.shape[1]
        a = info["anchors"]
        row = dict(what=label, n_train=info["n_train"], k=cfg.k, anchors=a["anchors"], anchor_steps=cfg.anchor_steps,
                   fit_steps=cfg.fit_steps, wall_s=round(wall, 2), build_s=info["build_s"],
                   global_s=info["global"]["fit_s"], anchors_s=a["fit_s"],
                   lml_global=round(a["lml_global"], 3), lml_anchor_start=round(a["lml_start"], 3),
                   lml_anchor_end=round(a["lml_end"], 3))
        work = flops_per_anchor(cfg.k, n_out, cfg.anchor_steps)
        row["gflop_per_anchor_fit"] = round(work / 1e9, 4)
        row["anchor_gflops_per_s"] = round(work * a["anchors"] / a["fit_s"] / 1e9, 2)
        if extrapolate_to:
            per = a["fit_s"] / a["anchors"]
            row["extrapolated"] = dict(anchors=extrapolate_to,
                                       fit_s=round(info["build_s"] + info["global"]["fit_s"] + per * extrapolate_to, 1),
                                       note="anchor time per anchor x anchors, plus the measured build and global fit")
        print(json.dumps(row), flush=True)
        return row

    default = GPConfig()
    new = run("gp_fit_default", default)
    if args.baseline_anchors:
        old = GPConfig(anchor_steps=50, fit_steps=300, num_anchors=args.baseline_anchors)
        base = run("gp_fit_previous_defaults", old, extrapolate_to=default.num_anchors)
        ratio = base["extrapolated"]["fit_s"] / new["wall_s"]
        print(json.dumps(dict(what="ratio", previous_over_default=round(ratio, 2))), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""The local GP's neighbour search on the hand's clustered inputs: brute force against the k-d partition.

    python benchmarks/bench_knn.py --data data/hand_2m4 --sizes 500000 0

For each size (the first N transitions of the dataset; 0: all of them) the inputs are normalised as
``fit_gp`` does (``Normalizer.fit`` on those transitions, failed ones included: ``use_failed``), and
every index kind named in ``--kinds`` is built over them and timed in this run on the same queries:
``--queries`` rows drawn from the first size's transitions (so they are in every set) plus
``--jitter`` Gaussian noise in normalised units, k = 100, one jitted ``knn`` call after a warm-up,
the median of ``--repeats`` (and the best). Every answer is checked against scipy's cKDTree. Prints
one JSON line per (size, kind) with the device and the load average before and after, then the
ratios: each kind's cost at the largest size over its cost at the smallest, and brute force over the
partition at each size. ``grid`` is ``build_index``'s default kind, which may return another kind
(it says which).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import jax
import jax.numpy as jnp
import numpy as np

from beliefjax import data
from beliefjax.models.common import Normalizer
from beliefjax.models.knn import build_index, knn


def load_avg() -> list[float]:
    return [round(v, 2) for v in os.getloadavg()]


def device() -> str:
    d = jax.devices()[0]
    return f"{d.platform}:{d.device_kind} ({os.cpu_count()} cores, {platform.machine()}), jax {jax.__version__}"


def timed(f, *a, repeats: int) -> tuple[list[float], object]:
    out = jax.block_until_ready(f(*a))
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = jax.block_until_ready(f(*a))
        ts.append(time.perf_counter() - t0)
    return ts, out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", default="data/hand_2m4")
    ap.add_argument("--sizes", type=int, nargs="+", default=[500_000, 0], help="first N transitions; 0: all")
    ap.add_argument("--kinds", nargs="+", default=["brute", "partition"], choices=("brute", "partition", "grid"))
    ap.add_argument("--queries", type=int, default=500)
    ap.add_argument("--batches", type=int, nargs="*", default=[1],
                    help="also time calls of this many queries (1: a single query, as at a belief's mean)")
    ap.add_argument("--k", type=int, default=100)
    ap.add_argument("--jitter", type=float, default=0.0)
    ap.add_argument("--leaf-size", type=int, default=256)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-check", action="store_true", help="skip the cKDTree check")
    args = ap.parse_args(argv)

    print(json.dumps(dict(what="device", device=device(), load_avg=load_avg())), flush=True)
    batch = data.load(args.data)
    total = len(batch.x)
    sizes = [s if 0 < s <= total else total for s in args.sizes]
    rng = np.random.default_rng(args.seed)
    rows = rng.choice(min(sizes), size=args.queries, replace=False)
    results: dict[tuple[int, str], float] = {}
    for n in sizes:
        x, u, xn = batch.x[:n], batch.u[:n], batch.x_next[:n]
        norm = Normalizer.fit(x, u, xn - x)
        mean, std = np.asarray(norm.in_mean), np.asarray(norm.in_std)
        z = np.asarray((np.concatenate([x, u], 1) - mean) / std, mean.dtype)
        q = z[rows] + args.jitter * rng.normal(size=(args.queries, z.shape[1])).astype(z.dtype)
        ref = None
        if not args.no_check:
            from scipy.spatial import cKDTree

            t0 = time.perf_counter()
            ref_d, ref_i = cKDTree(z.astype(np.float64)).query(q.astype(np.float64), k=args.k)
            ref = (ref_d, ref_i, time.perf_counter() - t0)
        for kind in args.kinds:
            t0 = time.perf_counter()
            spec, index = build_index(z, args.k, kind=kind, leaf_size=args.leaf_size, seed=args.seed)
            build_s = time.perf_counter() - t0
            f = jax.jit(lambda i, z, spec=spec: knn(spec, i, z, args.k))
            before = load_avg()
            ts, (d2, pos) = timed(f, index, jnp.asarray(q), repeats=args.repeats)
            per = 1e3 * float(np.median(ts)) / args.queries
            results[(n, kind)] = per
            line = dict(what="knn", n=n, d=z.shape[1], k=args.k, queries=args.queries, kind=kind,
                        built_as=spec.kind, build_s=round(build_s, 2), ms_per_query=round(per, 4),
                        best_ms_per_query=round(1e3 * min(ts) / args.queries, 4),
                        call_s=[round(t, 3) for t in ts], load_avg_before=before, load_avg_after=load_avg())
            if spec.kind == "partition":
                line.update(leaves=spec.shape[0], leaf_points=spec.caps[0], probes=list(spec.ring))
            if ref is not None:
                ref_d, ref_i, kd_s = ref
                got = np.asarray(index.order)[np.asarray(pos)]
                dist = np.sqrt(np.maximum(np.asarray(d2, np.float64), 0))
                line.update(same_sets=float(np.mean([set(a) == set(b) for a, b in zip(got, ref_i)])),
                            max_dist_err=float(np.max(np.abs(dist - ref_d))),
                            ckdtree_ms_per_query=round(1e3 * kd_s / args.queries, 4))
            for b in args.batches:
                tb, _ = timed(f, index, jnp.asarray(q[:b]), repeats=max(args.repeats, 5))
                line[f"ms_per_call_of_{b}"] = round(1e3 * float(np.median(tb)), 4)
            print(json.dumps(line), flush=True)
            del index
    lo, hi = min(sizes), max(sizes)
    summary = dict(what="ratios", sizes=[lo, hi], load_avg=load_avg())
    for kind in args.kinds:
        summary[f"{kind}_{hi}_over_{lo}"] = round(results[(hi, kind)] / results[(lo, kind)], 2)
    if "brute" in args.kinds and "partition" in args.kinds:
        for n in sizes:
            summary[f"brute_over_partition_at_{n}"] = round(results[(n, "brute")] / results[(n, "partition")], 1)
    print(json.dumps(summary), flush=True)


if __name__ == "__main__":
    main()

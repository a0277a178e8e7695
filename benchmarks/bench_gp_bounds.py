"""The per-particle GP's bounds on this machine: the factorisation rate and the exact reuse available.

    python benchmarks/bench_gp_bounds.py --checkpoint runs/models/gp/model.msgpack

Prints (one JSON line each, with the device): batched 102 x 102 float32 factorisations per second by
LAPACK's Cholesky (with its triangular solve, as a query needs) and by the GP's ``blocked`` solver
(``inv_quad_form``), on the same matrices in the same run; and, for the beliefs of
``bench_models.py`` (``make_beliefs``), how many distinct (anchor, neighbour set) pairs their particles
have (exact reuse can save at most the duplicates) and what share of a particle's neighbours the
belief mean's set holds. Two factorisations (one per output) per particle-step, so the rate / 2 bounds
the per-particle path where nothing is shared.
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

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_models import make_beliefs  # noqa: E402

from beliefjax import models  # noqa: E402
from beliefjax.models.gp import inv_quad_form  # noqa: E402
from beliefjax.models.knn import knn  # noqa: E402


def best(f, *a, repeats=5):
    jax.block_until_ready(f(*a))
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        jax.block_until_ready(f(*a))
        ts.append(time.perf_counter() - t0)
    return min(ts)


def factorisation_rates(batch: int, n: int, seed: int) -> dict:
    rng = np.random.default_rng(seed)
    X = rng.uniform(size=(batch, n, 4))
    d2 = (((X[:, :, None] - X[:, None]) / 0.3) ** 2).sum(-1)
    A = jnp.asarray(np.exp(-0.5 * d2) + 1e-3 * np.eye(n), jnp.float32)
    b = jnp.asarray(rng.normal(size=(batch, n, 2)), jnp.float32)

    def lapack(A, b):
        v = jax.scipy.linalg.solve_triangular(jnp.linalg.cholesky(A), b, lower=True)
        return jnp.swapaxes(v, -1, -2) @ v

    out = dict(what="factorisations_per_s", n=n, batch=batch)
    out["cholesky"] = round(batch / best(jax.jit(lapack), A, b))
    for blk in (8, 16):
        out[f"blocked_{blk}"] = round(batch / best(jax.jit(lambda A, b, blk=blk: inv_quad_form(A, b, blk)), A, b))
    out["per_particle_bound"] = out["cholesky"] // 2
    return out


def reuse(checkpoint: str, beliefs: int, particles: int, seed: int) -> dict:
    gp, p = models.load(checkpoint, expected="gp")
    parts, acts = make_beliefs(beliefs, particles, seed)
    distinct, anchors, shared = [], [], []
    for i in range(beliefs):
        x = jnp.asarray(parts[i])
        z = p.norm.inputs(x, jnp.broadcast_to(jnp.asarray(acts[i]), (particles, 2)))
        pos = np.sort(np.asarray(knn(gp.index_spec, p.index, z, gp.k)[1]), axis=1)
        apos = (np.asarray(knn(gp.anchor_spec, p.anchor_index, z, 1)[1])[:, 0] if gp.hyper_mode == "anchors"
                else np.zeros(particles, int))
        distinct.append(len({(int(a), r.tobytes()) for a, r in zip(apos, pos)}))
        anchors.append(len(set(apos.tolist())))
        at_mean = set(np.asarray(knn(gp.index_spec, p.index, p.norm.inputs(jnp.mean(x, 0), jnp.asarray(acts[i])),
                                     gp.k)[1]).tolist())
        shared.append(np.mean([len(at_mean & set(r.tolist())) for r in pos]) / gp.k)
    return dict(what="exact_reuse", beliefs=beliefs, particles=particles, k=gp.k,
                distinct_sets_median=float(np.median(distinct)), distinct_sets_min=int(min(distinct)),
                distinct_sets_max=int(max(distinct)), distinct_anchors_median=float(np.median(anchors)),
                share_of_neighbours_in_the_means_set=round(float(np.mean(shared)), 3),
                max_saving=round(1 - float(np.median(distinct)) / particles, 3))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--checkpoint", default="runs/models/gp/model.msgpack")
    ap.add_argument("--batch", type=int, default=2048)
    ap.add_argument("--n", type=int, default=102, help="matrix size (k = 100 neighbours + the augmentation)")
    ap.add_argument("--beliefs", type=int, default=20)
    ap.add_argument("--particles", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args(argv)
    dev = jax.devices()[0]
    print(json.dumps(dict(what="device", platform=dev.platform, kind=dev.device_kind, jax=jax.__version__)))
    print(json.dumps(factorisation_rates(args.batch, args.n, args.seed)), flush=True)
    if Path(args.checkpoint).exists():
        print(json.dumps(reuse(args.checkpoint, args.beliefs, args.particles, args.seed)))
    else:
        print(f"no checkpoint at {args.checkpoint}: reuse not measured (python -m beliefjax.train model=gp ...)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Throughput of batched particle propagation through the learned models, against the authors' way.

One jitted call propagates ``--particles`` particles for each of ``--beliefs`` beliefs (default
1,000 x 1,000 = 1e6 particle-steps) through: the local GP (``--n-train`` = 500,000 training points,
k = 100) with neighbours per particle and at the belief mean, the MC-dropout BNN and the ensemble.
The same work is then done as the authors' code does it, in the same run: a Python loop over
particles (GP per particle: scipy cKDTree query + numpy Cholesky solve per output dimension) or over
beliefs (GP at the belief mean: one query and factorisation per belief, all its particles in one
numpy batch; BNNs: one numpy forward pass per belief). Loops that would take too long run on a
subset (``--baseline-particles`` / ``--baseline-beliefs``) and are extrapolated per particle-step; the
output says so.

    python benchmarks/bench_models.py                        # full size
    python benchmarks/bench_models.py --n-train 50000 --beliefs 100 --particles 100   # quick
    python benchmarks/bench_models.py --gp-checkpoint /work/runs/models/gp/model.msgpack --out bench.json

Without checkpoints the models are built here: point2d transitions are simulated in memory, the GP's
hyperparameters are fitted briefly (their values do not change the work per step), and the networks
are freshly initialised with the default architecture (2 x 200; weights do not change the work).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import platform
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np


def simulate_point2d(n: int, seed: int):
    """n point2d transitions from uniform states and random discrete actions (one vmapped call)."""
    from beliefjax import make
    from beliefjax.types import TransitionBatch

    env = make("point2d")
    p = env.default_params()
    acts = env.action_space(p).actions
    k_x, k_u, k_s = jax.random.split(jax.random.key(seed), 3)
    x = jax.vmap(lambda k: env.sample_state(p, key=k))(jax.random.split(k_x, n))
    u = acts[jax.random.randint(k_u, (n,), 0, acts.shape[0])]
    x_next, failed = jax.jit(jax.vmap(lambda s, a, k: env.step(p, s, a, key=k)))(x, u, jax.random.split(k_s, n))
    return TransitionBatch(x=np.asarray(x), u=np.asarray(u), x_next=np.asarray(x_next), failed=np.asarray(failed),
                           episode=np.arange(n, dtype=np.int64), step=np.zeros(n, np.int32))


def make_beliefs(b: int, m: int, seed: int):
    rng = np.random.default_rng(seed)
    means = rng.uniform(-1.0, 1.0, (b, 2))
    parts = (means[:, None, :] + 0.02 * rng.normal(size=(b, m, 2))).astype(np.float32)
    acts = np.array([(i, j) for i in (-1, 0, 1) for j in (-1, 0, 1) if (i, j) != (0, 0)], np.float32)
    return parts, acts[rng.integers(0, 8, b)]


def time_jax(model, params, parts, acts, repeats: int):
    f = jax.jit(jax.vmap(lambda p, x, a, k: model.sample_particles(p, x, a, key=k), in_axes=(None, 0, 0, 0)))
    xs, us = jnp.asarray(parts), jnp.asarray(acts)
    keys = jax.random.split(jax.random.key(0), len(parts))
    t0 = time.perf_counter()
    f = f.lower(params, xs, us, keys).compile()  # compile ahead: no full-size warm-up call needed
    compile_s = time.perf_counter() - t0
    times = []
    for r in range(repeats):
        keys = jax.random.split(jax.random.key(r + 1), len(parts))
        t0 = time.perf_counter()
        out = f(params, xs, us, keys).block_until_ready()
        times.append(time.perf_counter() - t0)
    assert np.all(np.isfinite(np.asarray(out))), "non-finite particles"
    return min(times), compile_s, times


# --------------------------------------------------------------------------------------------------
# The authors' way: numpy / scipy, one particle or one belief at a time.
# --------------------------------------------------------------------------------------------------
class NumpyGP:
    def __init__(self, model, params):
        from scipy.spatial import cKDTree

        self.k, self.jitter = model.k, model.jitter
        self.norm = {f: np.asarray(getattr(params.norm, f), np.float64) for f in ("in_mean", "in_std", "out_mean",
                                                                                  "out_std")}
        self.points = np.asarray(params.index.points, np.float64)
        self.targets = np.asarray(params.targets, np.float64)
        self.tree = cKDTree(self.points)
        h = params.hyper
        self.ls, self.sf2, self.sn2 = (np.exp(np.asarray(a, np.float64)) for a in (h.log_ls, h.log_sf2, h.log_sn2))
        self.anchor_tree = cKDTree(np.asarray(params.anchor_index.points, np.float64)) \
            if model.hyper_mode == "anchors" else None

    def _hyper(self, z):
        if self.anchor_tree is None:
            return self.ls, self.sf2, self.sn2
        a = self.anchor_tree.query(z, k=1)[1]
        return self.ls[a], self.sf2[a], self.sn2[a]

    def _kern(self, ls, sf2, a, b):
        d = (a[:, None, :] - b[None, :, :]) / ls
        return sf2 * np.exp(-0.5 * np.sum(d * d, -1))

    def predict_shared(self, zq, zs):
        """GP at the neighbours of zq, evaluated at every row of zs: normalised (mean, var) (P, n)."""
        from scipy.linalg import cho_solve, solve_triangular

        nb = self.tree.query(zq, k=self.k)[1]
        X, Y = self.points[nb], self.targets[nb]
        ls, sf2, sn2 = self._hyper(zq)
        means, variances = [], []
        for j in range(Y.shape[1]):
            K = self._kern(ls[j], sf2[j], X, X) + (sn2[j] + self.jitter) * np.eye(len(X))
            L = np.linalg.cholesky(K)
            alpha = cho_solve((L, True), Y[:, j])
            ks = self._kern(ls[j], sf2[j], zs, X)
            v = solve_triangular(L, ks.T, lower=True)
            means.append(ks @ alpha)
            variances.append(np.maximum(sf2[j] - np.sum(v * v, 0), 0) + sn2[j])
        return np.stack(means, -1), np.stack(variances, -1)

    def next_state(self, x, mean, var, rng):
        mu = x + self.norm["out_mean"] + self.norm["out_std"] * mean
        return mu + np.sqrt(var) * self.norm["out_std"] * rng.normal(size=mu.shape)

    def z(self, x, u):
        return (np.concatenate([x, u], -1) - self.norm["in_mean"]) / self.norm["in_std"]


def baseline_gp_particle(gp: NumpyGP, parts, acts, limit: int):
    """Per particle: own kNN query and GP solve (Python loop over particles)."""
    rng = np.random.default_rng(0)
    m = parts.shape[1]
    done, t0 = 0, time.perf_counter()
    for b in range(len(parts)):
        for i in range(m):
            z = gp.z(parts[b, i], acts[b])
            mean, var = gp.predict_shared(z, z[None])
            gp.next_state(parts[b, i], mean[0], var[0], rng)
            done += 1
            if done >= limit:
                return (time.perf_counter() - t0) / done, done
    return (time.perf_counter() - t0) / done, done


def baseline_gp_mean(gp: NumpyGP, parts, acts, limit: int):
    """Per belief (BPP): kNN and factorisation at the mean, all particles in one numpy batch."""
    rng = np.random.default_rng(0)
    t0 = time.perf_counter()
    n = min(limit, len(parts))
    for b in range(n):
        zs = gp.z(parts[b], np.broadcast_to(acts[b], (parts.shape[1], acts.shape[1])))
        zq = gp.z(parts[b].mean(0), acts[b])
        mean, var = gp.predict_shared(zq, zs)
        gp.next_state(parts[b], mean, var, rng)
    return (time.perf_counter() - t0) / (n * parts.shape[1]), n * parts.shape[1]


def _numpy_layers(net):
    layers = net["params"]
    names = sorted(layers, key=lambda s: int(s.split("_")[-1]))
    return [(np.asarray(layers[k]["kernel"]), np.asarray(layers[k]["bias"])) for k in names]


def numpy_mlp(layers, z, rate, rng):
    for w, b in layers[:-1]:
        z = np.maximum(z @ w + b, 0)
        if rate > 0:
            z = z * (rng.random(z.shape) >= rate) / (1 - rate)
    w, b = layers[-1]
    return z @ w + b


def baseline_bnn(model, params, parts, acts, limit: int, ensemble: bool):
    """Per belief: one numpy forward pass of its particles (ensemble: one per member's particle group)."""
    from beliefjax.models.bnn import MAX_LOGVAR, MIN_LOGVAR

    def softplus(a):
        return np.logaddexp(a, 0)

    norm = {f: np.asarray(getattr(params.norm, f)) for f in ("in_mean", "in_std", "out_mean", "out_std")}
    members = [_numpy_layers(jax.tree.map(lambda a, e=e: np.asarray(a)[e], params.net)) for e in range(model.members)] \
        if ensemble else [_numpy_layers(params.net)]
    rate = 0.0 if ensemble else model.dropout
    scale = np.asarray(params.log_var_scale)
    rng = np.random.default_rng(0)
    n, m = min(limit, len(parts)), parts.shape[1]
    t0 = time.perf_counter()
    for b in range(n):
        z = (np.concatenate([parts[b], np.broadcast_to(acts[b], (m, acts.shape[1]))], -1) - norm["in_mean"]) \
            / norm["in_std"]
        out = np.empty((m, 2 * model.n), np.float32)
        for e, layers in enumerate(members):
            rows = slice(e, None, len(members))
            out[rows] = numpy_mlp(layers, z[rows], rate, rng)
        mu, raw = out[:, : model.n], out[:, model.n:]
        lv = MAX_LOGVAR - softplus(MAX_LOGVAR - raw)
        lv = MIN_LOGVAR + softplus(lv - MIN_LOGVAR) + scale
        _ = parts[b] + norm["out_mean"] + norm["out_std"] * (mu + np.exp(0.5 * lv) * rng.normal(size=mu.shape))
    return (time.perf_counter() - t0) / (n * m), n * m


def best_of(repeats: int, fn, *args, **kwargs):
    """The fastest of ``repeats`` runs (seconds per particle-step, particle-steps): on a shared machine
    the minimum is the least disturbed measurement, as for the jitted call."""
    runs = [fn(*args, **kwargs) for _ in range(max(1, repeats))]
    return min(runs, key=lambda r: r[0])


# --------------------------------------------------------------------------------------------------
def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n-train", type=int, default=500_000)
    ap.add_argument("--beliefs", type=int, default=1000)
    ap.add_argument("--particles", type=int, default=1000)
    ap.add_argument("--k", type=int, default=100)
    ap.add_argument("--models", default="gp-mean,gp-particle,dropout,ensemble",
                    help="comma-separated; gp-particle-blocked: the per-particle GP with solver 'blocked' "
                         "(matrix products only) instead of the Cholesky")
    ap.add_argument("--search", default="grid", choices=("grid", "brute"), help="GP neighbour search")
    ap.add_argument("--hyper-mode", default="anchors", choices=("anchors", "global"))
    ap.add_argument("--anchors", type=int, default=10_000)
    ap.add_argument("--gp-chunk", type=int, default=2048, help="per-particle GP solves per bounded batch "
                    "(GPU: try 32768)")
    ap.add_argument("--query-block", type=int, default=2048, help="kNN queries per bounded batch (GPU: try 65536)")
    ap.add_argument("--fallback-chunk", type=int, default=None,
                    help="queries re-searched at once by a grid-search fallback level (default: the index's, 512)")
    ap.add_argument("--data", default=None, help="dataset directory (default: simulate point2d in memory)")
    ap.add_argument("--gp-checkpoint", default=None)
    ap.add_argument("--bnn-checkpoint", default=None)
    ap.add_argument("--ensemble-checkpoint", default=None)
    ap.add_argument("--baseline-particles", type=int, default=2000, help="particle-steps of the per-particle loop")
    ap.add_argument("--baseline-beliefs", type=int, default=100, help="beliefs of the per-belief loops")
    ap.add_argument("--repeats", type=int, default=3, help="timed runs of each side; the fastest is reported")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=None, help="write the results as JSON here")
    args = ap.parse_args(argv)

    from beliefjax import models

    wanted = [m.strip() for m in args.models.split(",") if m.strip()]
    unknown = sorted(set(wanted) - {"gp-mean", "gp-particle", "gp-particle-blocked", "dropout", "ensemble"})
    if unknown:
        ap.error(f"unknown --models {unknown}")
    print(f"devices: {jax.devices()}  (jax {jax.__version__}, {platform.processor() or platform.machine()})")
    parts, acts = make_beliefs(args.beliefs, args.particles, args.seed + 1)
    steps = parts.shape[0] * parts.shape[1]
    print(f"work per call: {args.beliefs} beliefs x {args.particles} particles = {steps:,} particle-steps")
    results = dict(device=str(jax.devices()[0]), devices=[str(d) for d in jax.devices()], jax=jax.__version__,
                   beliefs=args.beliefs, particles=args.particles, particle_steps=steps, models={})

    batch = None
    if any(w.startswith("gp") for w in wanted) and args.gp_checkpoint is None:
        if args.data:
            from beliefjax import data

            full = data.load(args.data)
            batch = full.replace(**{f: getattr(full, f)[: args.n_train] for f in ("x", "u", "x_next", "failed",
                                                                                  "episode", "step")})
        else:
            batch = simulate_point2d(args.n_train, args.seed)

    def report(name, t_jax, compile_s, times, base_per_step, base_n, extra=None):
        rate = steps / t_jax
        base_total = base_per_step * steps
        row = dict(jax_s=t_jax, jax_times_s=times, compile_s=compile_s, particle_steps_per_s=rate,
                   baseline_s_per_particle_step=base_per_step, baseline_measured_particle_steps=base_n,
                   baseline_extrapolated=base_n < steps, baseline_total_s=base_total,
                   baseline_particle_steps_per_s=1 / base_per_step, speedup=base_total / t_jax, **(extra or {}))
        results["models"][name] = row
        how = f"measured on {base_n:,} particle-steps, extrapolated" if base_n < steps else "measured in full"
        print(f"{name:12s} jax {t_jax:8.3f} s/call = {rate:12,.0f} particle-steps/s (compile {compile_s:.1f} s) | "
              f"authors' way {base_total:9.2f} s ({1 / base_per_step:10,.0f} particle-steps/s; {how}) | "
              f"ratio {base_total / t_jax:7.1f}x", flush=True)

    if any(w.startswith("gp") for w in wanted):
        if args.gp_checkpoint:
            gp, gp_params = models.load(args.gp_checkpoint, expected="gp")
            n_train = int(gp_params.index.points.shape[0])
        else:
            t0 = time.perf_counter()
            cfg = dict(k=args.k, hyper_mode=args.hyper_mode, num_anchors=args.anchors, search=args.search,
                       fit_steps=50, anchor_steps=10, anchor_chunk=1000, chunk=args.gp_chunk,
                       query_block=args.query_block)
            gp, gp_params, _ = models.fit_gp(batch, cfg, key=jax.random.key(args.seed), progress=False)
            n_train = len(batch.x)
            print(f"GP built on {n_train:,} transitions in {time.perf_counter() - t0:.1f} s "
                  f"(index {gp.index_spec.kind} {gp.index_spec.shape}, hyper {gp.hyper_mode})")
        spec = dataclasses.replace(gp.index_spec, query_block=args.query_block)
        if args.fallback_chunk:
            spec = dataclasses.replace(spec, fallback_chunk=args.fallback_chunk)
        gp = dataclasses.replace(gp, chunk=args.gp_chunk, index_spec=spec)
        print(f"GP index: {spec.kind}, query_block {spec.query_block}, fallback_chunk {spec.fallback_chunk}")
        npgp = NumpyGP(gp, gp_params)
        # The numpy reference computes the same thing: check on a few particles.
        x0, u0 = parts[0, :4], np.broadcast_to(acts[0], (4, 2))
        jm, jv = jax.vmap(gp.predict, in_axes=(None, 0, 0))(gp_params, jnp.asarray(x0), jnp.asarray(u0))
        nm = [npgp.predict_shared(npgp.z(x0[i], u0[i]), npgp.z(x0[i], u0[i])[None]) for i in range(4)]
        om, os_ = npgp.norm["out_mean"], npgp.norm["out_std"]
        dm = max(np.max(np.abs(np.asarray(jm[i]) - (x0[i] + om + os_ * nm[i][0][0]))) for i in range(4))
        dv = max(np.max(np.abs(np.asarray(jv[i]) / (os_**2 * nm[i][1][0]) - 1)) for i in range(4))
        print(f"GP jax vs numpy on 4 particles: max |mean diff| {dm:.2e}, max var rel diff {dv:.2e}")
        particle_base = None
        for name, mode, solver in (("gp-mean", "mean", "cholesky"), ("gp-particle", "particle", "cholesky"),
                                   ("gp-particle-blocked", "particle", "blocked")):
            if name not in wanted:
                continue
            mdl = gp.with_neighbor_mode(mode).with_solver(solver)
            t, c, times = time_jax(mdl, gp_params, parts, acts, args.repeats)
            if mode == "mean":
                per, n = best_of(args.repeats, baseline_gp_mean, npgp, parts, acts, args.baseline_beliefs)
            else:  # one measurement of the authors' loop serves both solvers
                particle_base = particle_base or best_of(args.repeats, baseline_gp_particle, npgp, parts, acts,
                                                         args.baseline_particles)
                per, n = particle_base
            report(name, t, c, times, per, n, dict(n_train=n_train, k=gp.k, search=gp.index_spec.kind,
                                                   hyper_mode=gp.hyper_mode, solver=solver))
        if {"gp-particle", "gp-particle-blocked"} <= set(results["models"]):
            r = results["models"]
            ratio = r["gp-particle-blocked"]["particle_steps_per_s"] / r["gp-particle"]["particle_steps_per_s"]
            print(f"per-particle GP, solver blocked / cholesky in this run: {ratio:.2f}x")

    for name, ckpt, cls in (("dropout", args.bnn_checkpoint, models.DropoutBNN),
                            ("ensemble", args.ensemble_checkpoint, models.EnsembleBNN)):
        if name not in wanted:
            continue
        if ckpt:
            mdl, p = models.load(ckpt, expected=cls.model_type)
            source = ckpt
        else:
            mdl = cls(n=2, m=2)
            dummy = jnp.zeros((1, 4))
            if name == "ensemble":
                net = jax.vmap(lambda k, mdl=mdl, dummy=dummy: mdl.net().init(k, dummy))(
                    jax.random.split(jax.random.key(0), mdl.members))
            else:
                net = mdl.net().init(jax.random.key(0), dummy)
            norm = models.Normalizer(jnp.zeros(4), jnp.ones(4), jnp.zeros(2), 0.1 * jnp.ones(2))
            p = models.BNNParams(norm, net, jnp.zeros(2))
            source = "freshly initialised"
        t, c, times = time_jax(mdl, p, parts, acts, args.repeats)
        per, n = best_of(args.repeats, baseline_bnn, mdl, p, parts, acts, args.baseline_beliefs,
                         ensemble=name == "ensemble")
        report(name, t, c, times, per, n, dict(hidden=list(mdl.hidden), weights=source))

    if args.out:
        with open(args.out, "w") as f:
            json.dump(results, f, indent=2)
        print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Hand collect throughput: transitions/s of ``beliefjax.collect`` on a backend, with a baseline.

    python benchmarks/bench_hand_collect.py --backend native --transitions 30000
    python benchmarks/bench_hand_collect.py --backend mjx --transitions 200 --episodes-per-shard 16 \\
        --episode-length 10 --baseline-native 2000 --baseline-float32 200   # MJX on a CPU, tiny
    # the GPU run: 2,400,000 transitions on MJX, native MuJoCo on this host's CPUs as the baseline
    python benchmarks/bench_hand_collect.py --backend mjx --transitions 2400000 --episodes-per-shard 16384 \\
        --baseline-native 60000 --out data/hand_mjx

The dataset is written by the real ``collect`` (same code as the CLI). Reported: the device, the
wall time, the first shard's latency (it includes compilation), the steady rate over the later
shards, how many simulated episode-steps were recorded (episodes run to ``episode_length`` on MJX,
masked after their failure), and a check of the finished dataset. ``--baseline-native N`` also times
N transitions of the native backend in the same run (on this host's CPU cores).
One JSON line per measurement.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import sys
import tempfile
import time
from pathlib import Path

import jax
import mujoco
import numpy as np
from beliefjax.envs.hand import make_hand
from beliefjax.envs.hand.native import default_threads

from beliefjax import data
from beliefjax.collect import CollectConfig, collect


def device_info() -> dict:
    d = jax.devices()[0]
    return dict(jax=jax.__version__, mujoco=mujoco.__version__, platform=d.platform,
                devices=[str(x) for x in jax.devices()], device_kind=getattr(d, "device_kind", ""),
                cpu=platform.processor() or platform.machine(), cpu_threads=default_threads(),
                python=platform.python_version())


def run(backend: str, transitions: int, out: Path, args, native_threads: int = 0,
        precision: str | None = None) -> dict:
    """One real collect into ``out``, timing every shard as it is written (``precision``: MJX's; None:
    the hand's default, float64)."""
    env = make_hand(native_threads=native_threads)
    cfg = CollectConfig(transitions=transitions, seed=args.seed, episodes_per_shard=args.episodes_per_shard,
                        episode_length=args.episode_length, max_hold=args.max_hold, backend=backend,
                        chunk=args.chunk if backend == "mjx" else 0,
                        precision=precision if backend == "mjx" else None)
    if backend == "native":  # a native shard of the GPU's size would take minutes on a few cores
        cfg = CollectConfig(**{**cfg.__dict__, "episodes_per_shard": min(args.episodes_per_shard, 256)})
    stamps = []
    write = data.write_shard

    def timed_write(path, arrays):
        stamps.append((time.perf_counter(), len(arrays["x"])))
        return write(path, arrays)

    data.write_shard = timed_write
    devices = jax.local_devices()[: args.devices] if args.devices else None
    t0 = time.perf_counter()
    try:
        manifest = collect(env, out, cfg, progress=not args.quiet, devices=devices)
    finally:
        data.write_shard = write
    wall = time.perf_counter() - t0
    batch = data.load(out, env="hand")
    x, xn = np.asarray(batch.x), np.asarray(batch.x_next)
    times = np.array([s[0] for s in stamps]) - t0
    counts = np.array([s[1] for s in stamps])
    steady = None
    if len(stamps) >= 3:  # the last shard may be cut short; the first carries the compilation
        dt = np.diff(times)[:-1]
        steady = float(np.sum(counts[1:-1]) / np.sum(dt))
    simulated = len(stamps) * cfg.episodes_per_shard * cfg.episode_length
    row = dict(what="hand_collect", backend=backend, precision=manifest["collect"].get("precision"),
               transitions=int(manifest["counts"]["transitions"]),
               episodes=int(manifest["counts"]["episodes"]), failures=int(manifest["counts"]["failures"]),
               shards=len(stamps), episodes_per_shard=cfg.episodes_per_shard, episode_length=cfg.episode_length,
               chunk=cfg.chunk, devices_used=len(devices or jax.local_devices()) if backend == "mjx" else 0,
               native_threads=(native_threads or default_threads()) if backend == "native" else None,
               wall_s=round(wall, 3), transitions_per_s=round(manifest["counts"]["transitions"] / wall, 1),
               first_shard_s=round(float(times[0]), 3),
               steady_transitions_per_s=None if steady is None else round(steady, 1),
               recorded_fraction_of_simulated_steps=round(manifest["counts"]["transitions"] / simulated, 3),
               physics_steps_per_transition=env.config.substeps,
               finite=bool(np.isfinite(x).all() and np.isfinite(xn).all()),
               shard_sha256=[sh["sha256"][:16] for sh in manifest["shards"]],
               mean_step_mm=round(float(np.abs(xn[:, :2] - x[:, :2])[~np.asarray(batch.failed)].mean()), 3),
               **device_info())
    print(json.dumps(row), flush=True)
    return row


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="Hand collect throughput (transitions/s) for a backend.")
    ap.add_argument("--backend", choices=("mjx", "native"), default="native")
    ap.add_argument("--transitions", type=int, default=30_000)
    ap.add_argument("--episodes-per-shard", type=int, default=256)
    ap.add_argument("--episode-length", type=int, default=100)
    ap.add_argument("--max-hold", type=int, default=10)
    ap.add_argument("--chunk", type=int, default=0, help="mjx: episodes per device at once (0: all)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--devices", type=int, default=0, help="mjx: shard over the first N local devices (0: all)")
    ap.add_argument("--native-threads", type=int, default=0, help="0: one per available core")
    ap.add_argument("--baseline-native", type=int, default=0, metavar="N",
                    help="also time N native transitions in this run (0: no baseline)")
    ap.add_argument("--precision", choices=("float32", "float64"), default=None,
                    help="mjx: simulation precision (default: the hand's, float64)")
    ap.add_argument("--baseline-float32", type=int, default=0, metavar="N",
                    help="mjx: also time N MJX transitions in float32 in this run (what float64 costs)")
    ap.add_argument("--out", default=None, help="dataset directory (kept); default: a temporary one (removed)")
    ap.add_argument("--quiet", action="store_true")
    args = ap.parse_args(argv)
    print(json.dumps(dict(what="device", **device_info(), cwd=os.getcwd())), flush=True)

    tmp = Path(tempfile.mkdtemp(prefix="bench_hand_"))
    try:
        out = Path(args.out) if args.out else tmp / args.backend
        main_row = run(args.backend, args.transitions, out, args, args.native_threads, args.precision)
        if args.baseline_float32 and args.backend == "mjx":
            f32 = run("mjx", args.baseline_float32, tmp / "baseline_f32", args, precision="float32")
            rate = main_row["steady_transitions_per_s"] or main_row["transitions_per_s"]
            frate = f32["steady_transitions_per_s"] or f32["transitions_per_s"]
            print(f"mjx {main_row['precision']}: {rate:,.0f} transitions/s (steady) vs float32 {frate:,.0f} "
                  f"-> {rate / frate:.2f}x")
        if args.baseline_native:
            base = run("native", args.baseline_native, tmp / "baseline_native", args, args.native_threads)
            rate = main_row["steady_transitions_per_s"] or main_row["transitions_per_s"]
            brate = base["steady_transitions_per_s"] or base["transitions_per_s"]
            print(f"{args.backend} on {main_row['platform']}: {rate:,.0f} transitions/s (steady) vs native on "
                  f"{base['native_threads']} CPU threads {brate:,.0f} -> {rate / brate:.2f}x; "
                  f"{main_row['transitions']:,} transitions in {main_row['wall_s']:.1f} s wall")
        else:
            print(f"{args.backend} on {main_row['platform']}: {main_row['transitions']:,} transitions in "
                  f"{main_row['wall_s']:.1f} s wall, {main_row['transitions_per_s']:,.0f}/s "
                  f"(steady {main_row['steady_transitions_per_s']})")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Mass data generation: random-action episodes, many in parallel, written as a sharded dataset.

    python -m beliefjax.collect env=point2d transitions=500000 seed=0 out=data/point2d

Episodes are collected as the authors did: a random action held for a random number of steps, each
episode running until its first failure or ``episode_length`` steps. Each shard holds
``episodes_per_shard`` episodes simulated at once (``vmap`` over episodes, ``lax.scan`` over time),
with the episode axis sharded over every local device. Shard ``i`` depends only on (seed, i, config),
so an interrupted run resumes to the same bytes as an uninterrupted one, on any number of devices.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from beliefjax import data
from beliefjax.env import Env, Params

# Backends that run ``env.step`` through the generic vmapped path below ('mjx': the env's step is MJX).
JAX_BACKENDS = ("jax", "mjx")
PRECISIONS = ("float32", "float64")


@dataclasses.dataclass(frozen=True)
class CollectConfig:
    transitions: int = 500_000
    seed: int = 0
    episodes_per_shard: int = 2048
    episode_length: int = 100
    max_hold: int = 10
    backend: str = "jax"
    # Episodes each device simulates at once (0: its whole share of the shard). A fixed chunk makes the
    # per-device program the same for every device count, so float results that depend on the batch
    # shape (MJX's batched linear algebra does) come out bit-identical on 1, 2 or 8 devices.
    chunk: int = 0
    # Float precision of the jax and mjx backends: "float64" simulates under jax_enable_x64 (the
    # recorded arrays are float32 either way); None: the env's choice for the backend
    # (``Env.collect_precision``; the hand's MJX is float64, where it equals native MuJoCo).
    precision: str | None = None

    def __post_init__(self):
        for name in ("transitions", "episodes_per_shard", "episode_length", "max_hold"):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or v <= 0:
                raise ValueError(f"collect: {name} = {v!r} must be a positive integer")
        if not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"collect: seed = {self.seed!r} must be a non-negative integer")
        if not isinstance(self.chunk, int) or isinstance(self.chunk, bool) or self.chunk < 0:
            raise ValueError(f"collect: chunk = {self.chunk!r} must be a non-negative integer")
        if self.precision is not None and self.precision not in PRECISIONS:
            raise ValueError(f"collect: precision = {self.precision!r} must be null or one of {PRECISIONS}")


# --------------------------------------------------------------------------------------------------
# The device part: one episode, vmapped over episodes.
# --------------------------------------------------------------------------------------------------
def episode(env: Env, params: Params, key: jax.Array, episode_length: int, max_hold: int) -> dict[str, jax.Array]:
    """One random-action episode of ``episode_length`` steps; ``alive`` marks the recorded steps.

    Returns arrays with a leading time axis (T, ...): x, u, x_next, failed, alive.
    """
    k_start, k_run = jax.random.split(key)
    space = env.action_space(params)
    s0 = env.sample_state(params, key=k_start)

    def body(carry, k):
        s, u, hold, alive = carry
        k_act, k_hold, k_step = jax.random.split(k, 3)
        new = hold <= 0
        u = jnp.where(new, space.sample(key=k_act), u)
        hold = jnp.where(new, jax.random.randint(k_hold, (), 1, max_hold + 1, jnp.int32), hold) - 1
        s_next, failed = env.step(params, s, u, key=k_step)
        rec = dict(x=env.observe(params, s), u=u, x_next=env.observe(params, s_next), failed=failed, alive=alive)
        return (s_next, u, hold, alive & ~failed), rec

    u0 = jnp.zeros((space.dim,), jnp.float32)
    carry = (s0, u0, jnp.zeros((), jnp.int32), jnp.ones((), bool))
    _, rec = jax.lax.scan(body, carry, jax.random.split(k_run, episode_length))
    return rec


def episode_keys(seed: int, shard: int, num_episodes: int) -> jax.Array:
    """Per-episode keys: fold (seed, shard, episode) so that no shard or device layout shares one."""
    shard_key = jax.random.fold_in(jax.random.key(seed), shard)
    return jax.vmap(lambda i: jax.random.fold_in(shard_key, i))(jnp.arange(num_episodes))


def make_shard_fn(env: Env, params: Params, cfg: CollectConfig, devices: Sequence[jax.Device] | None = None):
    """A function ``shard -> dict of (E, T, ...) numpy arrays`` on the ``jax`` backend.

    The episode axis is sharded over ``devices`` (default: every device of every process) through a 1-D mesh;
    with ``cfg.chunk`` each device runs its share ``chunk`` episodes at a time (``lax.map``).
    """
    # All devices of all processes: under jax.distributed every process runs this same program on
    # its own devices and the shard is gathered to every host; process 0 writes it.
    devices = list(devices or jax.devices())
    if cfg.episodes_per_shard % len(devices):
        raise ValueError(f"collect: episodes_per_shard = {cfg.episodes_per_shard} must be a multiple of "
                         f"the {len(devices)} devices it is sharded over")
    mesh = jax.sharding.Mesh(np.array(devices), ("episodes",))
    spec = jax.sharding.PartitionSpec("episodes")
    sharding = jax.sharding.NamedSharding(mesh, spec)
    one_batch = jax.vmap(functools.partial(episode, env, params, episode_length=cfg.episode_length,
                                           max_hold=cfg.max_hold))
    if cfg.chunk:
        per_device = cfg.episodes_per_shard // len(devices)
        if per_device % cfg.chunk:
            raise ValueError(f"collect: chunk = {cfg.chunk} must divide the {per_device} episodes per device "
                             f"(episodes_per_shard = {cfg.episodes_per_shard} over {len(devices)} devices)")

        def local(keys):  # this device's share, chunk by chunk
            out = jax.lax.map(one_batch, keys.reshape(-1, cfg.chunk))
            return jax.tree.map(lambda a: a.reshape(-1, *a.shape[2:]), out)

        # check_vma off: the episode carries device-invariant initial values (zeros) through its scans
        run = jax.jit(jax.shard_map(local, mesh=mesh, in_specs=spec, out_specs=spec, check_vma=False))
    else:
        run = jax.jit(one_batch, in_shardings=sharding, out_shardings=sharding)
    make_keys = jax.jit(functools.partial(episode_keys, cfg.seed, num_episodes=cfg.episodes_per_shard),
                        out_shardings=sharding)

    def shard_fn(shard: int) -> dict[str, np.ndarray]:
        out = run(make_keys(shard))
        if jax.process_count() > 1:
            from jax.experimental import multihost_utils

            out = multihost_utils.process_allgather(out, tiled=True)
        return jax.tree.map(np.asarray, out)

    return shard_fn


def compact(rec: dict[str, np.ndarray], first_episode: int) -> dict[str, np.ndarray]:
    """Flatten (E, T, ...) episode records to the recorded transitions, episode-major."""
    alive = rec["alive"]
    e_idx, t_idx = np.nonzero(alive)
    return {
        "x": rec["x"][e_idx, t_idx],
        "u": rec["u"][e_idx, t_idx],
        "x_next": rec["x_next"][e_idx, t_idx],
        "failed": rec["failed"][e_idx, t_idx],
        "episode": (first_episode + e_idx).astype(np.int64),
        "step": t_idx.astype(np.int32),
    }


# --------------------------------------------------------------------------------------------------
# The host part: shards, manifest, resume.
# --------------------------------------------------------------------------------------------------
def _check_out(out: Path, record: dict[str, Any]) -> dict | None:
    """Validate ``out``; return the existing manifest when resuming, None for a fresh start."""
    manifest = data.existing_manifest(out, "collect")
    if manifest is None:
        return None
    old = manifest.get("collect")
    if old is not None and "precision" not in old:  # recorded before precision was: float32 on jax backends
        old = dict(old, precision="float32" if old.get("backend") in JAX_BACKENDS else None)
    if old != record:
        raise ValueError(f"collect: {out / data.MANIFEST} holds a dataset made with a different config "
                         f"(differs in {data.config_diff(old, record)}); use another out; nothing was changed")
    return manifest


def collect(env: Env, out: str | Path, cfg: CollectConfig, *, params: Params | None = None,
            env_config: dict[str, Any] | None = None, progress: bool = True,
            devices: Sequence[jax.Device] | None = None) -> dict:
    """Collect ``cfg.transitions`` transitions of ``env`` into the dataset directory ``out``.

    Resumes an interrupted run of the same config; returns the final manifest.
    """
    out = Path(out)
    if cfg.backend not in env.collect_backends():
        raise ValueError(f"collect: backend {cfg.backend!r} is not offered by env {env.name!r}; "
                         f"available: {', '.join(env.collect_backends())}")
    if cfg.backend not in JAX_BACKENDS:
        if cfg.precision is not None:
            raise ValueError(f"collect: precision = {cfg.precision!r} applies to the {JAX_BACKENDS} backends, "
                             f"not {cfg.backend!r} (leave it null)")
    elif cfg.precision is None:
        cfg = dataclasses.replace(cfg, precision=env.collect_precision(cfg.backend))
    with jax.enable_x64(cfg.precision == "float64"):
        params = env.default_params() if params is None else as_precision(params, cfg.precision)
        return _collect(env, out, cfg, params, env_config, progress, devices)


def as_precision(tree: Any, precision: str) -> Any:
    """``tree`` with its floating arrays in ``precision`` (its other leaves unchanged)."""
    dtype = jnp.dtype(precision)

    def cast(a):
        if isinstance(a, (jax.Array, np.ndarray)) and jnp.issubdtype(a.dtype, jnp.floating):
            return jnp.asarray(a, dtype)
        return a

    return jax.tree.map(cast, tree)


def _collect(env: Env, out: Path, cfg: CollectConfig, params: Params, env_config: dict[str, Any] | None,
             progress: bool, devices: Sequence[jax.Device] | None) -> dict:
    record = dict(dataclasses.asdict(cfg), env=env.name, env_config=env_config or _env_config(env))
    # Backends are equivalent in distribution, not bit for bit; resuming must not mix them, so the
    # backend stays part of the record that a resume compares.
    # Under jax.distributed only process 0 reads and writes ``out`` (other hosts need not share its
    # filesystem); every process continues from the manifest that process 0 found.
    manifest = _from_process_0(lambda: _start(out, record, env, params, cfg))
    if manifest.get("complete"):
        return manifest
    shards = manifest["shards"]
    if cfg.backend in JAX_BACKENDS:
        shard_fn = make_shard_fn(env, params, cfg, devices)
    else:
        shard_fn = functools.partial(env.collect_shard, params, cfg)

    done = sum(s["transitions"] for s in shards)
    # Under jax.distributed every process computes every shard (SPMD); only process 0 writes, the
    # others hash the same bytes in memory so that their manifests agree.
    writer = jax.process_index() == 0
    write_shard = data.write_shard if writer else (lambda _path, rows: data.shard_digest(rows))
    write_json = data.write_json if writer else (lambda _path, _obj: None)
    bar = _progress(cfg.transitions, done, progress and writer)
    t0 = time.monotonic()
    try:
        while done < cfg.transitions:
            index = len(shards)
            rows = compact(shard_fn(index), index * cfg.episodes_per_shard)
            n = min(len(rows["x"]), cfg.transitions - done)
            rows = {k: v[:n] for k, v in rows.items()}
            digest = write_shard(out / data.shard_name(index), rows)
            shards.append(dict(file=data.shard_name(index), transitions=int(n),
                               episodes=int(len(np.unique(rows["episode"]))),
                               failures=int(rows["failed"].sum()), sha256=digest))
            done += n
            manifest["counts"] = _counts(shards)
            write_json(out / data.MANIFEST, manifest)
            bar.update(n)
    finally:
        bar.close()
    manifest["complete"] = True
    manifest["counts"] = _counts(shards)
    manifest["wall_s_last_run"] = round(time.monotonic() - t0, 3)
    write_json(out / data.MANIFEST, manifest)
    return manifest


def _start(out: Path, record: dict[str, Any], env: Env, params: Params, cfg: CollectConfig) -> dict:
    """Check ``out`` and return the manifest to continue from: ``shards`` is the verified prefix."""
    manifest = _check_out(out, record)
    out.mkdir(parents=True, exist_ok=True)
    if manifest is not None and manifest.get("complete"):
        data.load(out)  # verify what is there
        return manifest
    if manifest is None:
        manifest = dict(format=data.FORMAT, format_version=data.FORMAT_VERSION, env=env.name, seed=cfg.seed,
                        collect=record, state_dim=env.state_dim, action_dim=env.action_space(params).dim,
                        shards=[], counts=dict(transitions=0, episodes=0, failures=0), complete=False)
    manifest["shards"] = _verified_prefix(out, manifest)
    return manifest


def _from_process_0(fn):
    """``fn()`` (JSON data) run on process 0 alone and handed to every process; its error is raised on all.

    A single process just calls ``fn``. Two broadcasts over all devices: the length, then the JSON bytes.
    """
    if jax.process_count() == 1:
        return fn()
    from jax.experimental import multihost_utils

    # A first collective while the processes are still in step (just past jax.distributed.initialize):
    # on CPU, gloo gives up setting up its communicators after 30 s, and ``fn`` (checking a large dataset)
    # may take longer; collectives after the first one wait as long as XLA's collective timeout allows.
    multihost_utils.sync_global_devices("beliefjax.collect: start")
    error = None
    if jax.process_index() == 0:
        try:
            msg = dict(ok=fn())
        except Exception as e:  # every process must leave, not wait for process 0 in a collective
            error, msg = e, dict(error=f"{type(e).__name__} on process 0: {e}")
        raw = np.frombuffer(json.dumps(msg).encode(), np.uint8)
    else:
        raw = np.zeros(0, np.uint8)
    n = int(multihost_utils.broadcast_one_to_all(np.int32(raw.size)))
    raw = multihost_utils.broadcast_one_to_all(raw if jax.process_index() == 0 else np.zeros(n, np.uint8))
    if error is not None:
        raise error
    msg = json.loads(np.asarray(raw, np.uint8).tobytes())
    if "error" in msg:
        raise ValueError(msg["error"])
    return msg["ok"]


def _counts(shards: list[dict]) -> dict[str, int]:
    return dict(transitions=sum(s["transitions"] for s in shards), episodes=sum(s["episodes"] for s in shards),
                failures=sum(s["failures"] for s in shards))


def _verified_prefix(out: Path, manifest: dict) -> list[dict]:
    """The listed shards that are intact, up to the first that is not (it and later ones are redone)."""
    good = []
    for s in manifest["shards"]:
        try:
            data.read_shard(out / s["file"], s["sha256"], s["transitions"])
        except data.DatasetError as e:
            print(f"collect: {e}; regenerating from shard {s['file']}", file=sys.stderr)
            break
        good.append(s)
    return good


def _env_config(env: Env) -> dict[str, Any]:
    cfg = env.config
    return json.loads(json.dumps(dataclasses.asdict(cfg))) if dataclasses.is_dataclass(cfg) else {}


def _progress(total: int, initial: int, enabled: bool):
    from tqdm.auto import tqdm

    return tqdm(total=total, initial=initial, unit="transition", unit_scale=True, disable=not enabled,
                desc="collect", dynamic_ncols=True)


def main(argv: Sequence[str] | None = None) -> int:
    from beliefjax.config import compose, env_from_config, to_container

    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        cfg = compose("collect", argv)
        if cfg.get("out") in (None, "???") or str(cfg.out) == "???":
            raise ValueError("collect: out=<directory> is required")
        c = to_container(cfg)
        ccfg = CollectConfig(**{k: c[k] for k in ("transitions", "seed", "episodes_per_shard",
                                                   "episode_length", "max_hold", "backend", "chunk",
                                                   "precision")})
        if c.get("distributed"):
            # null fields: JAX_COORDINATOR_ADDRESS, or what JAX detects of a cluster (SLURM, Open MPI, ...)
            jax.distributed.initialize(coordinator_address=c.get("coordinator_address"),
                                       num_processes=c.get("num_processes"), process_id=c.get("process_id"))
        elif any(c.get(k) is not None for k in ("coordinator_address", "num_processes", "process_id")):
            raise ValueError("collect: coordinator_address, num_processes and process_id need distributed=true")
        env = env_from_config(cfg.env)
        manifest = collect(env, c["out"], ccfg, env_config=c["env"], progress=bool(c["progress"]))
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    counts = manifest["counts"]
    print(f"collected {counts['transitions']} transitions in {counts['episodes']} episodes "
          f"({counts['failures']} failures) of {manifest['env']} into {c['out']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

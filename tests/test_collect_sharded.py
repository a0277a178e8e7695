"""Sharded collect: the episode axis split over two devices gives the single-device dataset, bytes and all.

XLA_FLAGS=--xla_force_host_platform_device_count=2 must be set before JAX starts, so the runs happen
in a subprocess with two CPU devices. The hand (MJX backend) run there is also interrupted after its
first shard and resumed, so it shows determinism, resume and device-count independence at once.
"""

import json
import os
import subprocess
import sys
import textwrap

import pytest

SCRIPT = textwrap.dedent(
    """
    import json, sys
    from pathlib import Path

    import jax

    # a compilation cache local to this run, so that the resumed hand run does not compile again
    jax.config.update("jax_compilation_cache_dir", sys.argv[2])
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)

    import beliefjax
    from beliefjax import collect as C, data

    out = Path(sys.argv[1])
    devices = jax.devices()
    assert len(devices) == 2, devices

    def shas(root):
        return [s["sha256"] for s in data.read_manifest(root)["shards"]]

    res = {}
    point = beliefjax.make("point2d")
    cfg = C.CollectConfig(transitions=6000, seed=3, episodes_per_shard=64, episode_length=40, max_hold=5)
    C.collect(point, out / "p1", cfg, progress=False, devices=devices[:1])
    C.collect(point, out / "p2", cfg, progress=False)  # all (two) devices
    C.collect(point, out / "p3", C.CollectConfig(**{**cfg.__dict__, "chunk": 16}), progress=False)
    res["point2d"] = [shas(out / "p1"), shas(out / "p2")]
    res["point2d_chunked"] = shas(out / "p3")

    hand = beliefjax.make("hand")
    cfg = C.CollectConfig(transitions=20, seed=5, episodes_per_shard=4, episode_length=3, max_hold=2, backend="mjx",
                          chunk=2)
    C.collect(hand, out / "h1", cfg, progress=False, devices=devices[:1])

    # two devices, interrupted once the first shard is written, then resumed by the same call
    write, calls = data.write_shard, []
    def interrupting(*a, **k):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return write(*a, **k)
    data.write_shard = interrupting
    try:
        C.collect(hand, out / "h2", cfg, progress=False)
    except KeyboardInterrupt:
        pass
    data.write_shard = write
    partial = data.read_manifest(out / "h2")
    res["hand_partial"] = [partial["complete"], len(partial["shards"])]
    C.collect(hand, out / "h2", cfg, progress=False)
    res["hand"] = [shas(out / "h1"), shas(out / "h2")]
    b = data.load(out / "h2", env="hand")
    res["hand_shape"] = [list(b.x.shape), list(b.u.shape)]
    print("RESULT " + json.dumps(res))
    """
)


@pytest.fixture(scope="module")
def two_device_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("sharded")
    # MJX runs 50 physics steps a transition: here the optimised build (tests/conftest.py compiles without
    # LLVM's passes) is cheaper overall; both sides of each comparison run in this one process
    flags = [f for f in os.environ.get("XLA_FLAGS", "").split() if "xla_backend_optimization_level" not in f]
    env = dict(os.environ, XLA_FLAGS=" ".join([*flags, "--xla_force_host_platform_device_count=2"]),
               JAX_PLATFORMS="cpu")
    proc = subprocess.run([sys.executable, "-c", SCRIPT, str(root / "out"), str(root / "cache")], env=env,
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-4000:]
    line = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT ")][-1]
    return json.loads(line[len("RESULT "):])


def test_point2d_two_devices_equal_one(two_device_run):
    one, two = two_device_run["point2d"]
    assert len(one) >= 2 and one == two
    assert two_device_run["point2d_chunked"] == one  # point2d is elementwise: chunks change nothing


def test_chunk_must_divide_the_episodes_per_device():
    import beliefjax
    from beliefjax.collect import CollectConfig, make_shard_fn

    env = beliefjax.make("point2d")
    with pytest.raises(ValueError, match="chunk = 3 must divide the 8 episodes per device"):
        make_shard_fn(env, env.default_params(), CollectConfig(episodes_per_shard=8, chunk=3))
    with pytest.raises(ValueError, match="chunk = -1"):
        CollectConfig(chunk=-1)


def test_hand_mjx_two_devices_interrupted_and_resumed_equals_one_device(two_device_run):
    assert two_device_run["hand_partial"] == [False, 1]  # the interruption left one shard, incomplete
    one, two = two_device_run["hand"]
    assert len(one) >= 2 and one == two
    assert two_device_run["hand_shape"] == [[20, 4], [20, 2]]

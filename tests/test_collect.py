"""collect: determinism, resume after interruption, dataset checks, bad input."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import beliefjax
from beliefjax import data
from beliefjax.collect import CollectConfig, collect, main

SMALL = dict(transitions=3000, seed=7, episodes_per_shard=64, episode_length=40, max_hold=5)


def _collect(out, **kw):
    cfg = CollectConfig(**{**SMALL, **kw})
    return collect(beliefjax.make("point2d"), out, cfg, progress=False)


def _files(root):
    return {p.name: p.read_bytes() for p in sorted(root.glob("shard-*.npz"))}


def test_deterministic_and_loadable(tmp_path):
    m1 = _collect(tmp_path / "a")
    m2 = _collect(tmp_path / "b")
    assert m1["counts"] == m2["counts"] and m1["counts"]["transitions"] == SMALL["transitions"]
    assert _files(tmp_path / "a") == _files(tmp_path / "b")
    batch = data.load(tmp_path / "a", env="point2d")
    assert len(batch) == SMALL["transitions"]
    assert batch.x.shape == (SMALL["transitions"], 2) and batch.u.shape == (SMALL["transitions"], 2)
    # Random actions are held: consecutive steps of an episode repeat their action often.
    same_ep = (batch.episode[1:] == batch.episode[:-1])
    repeats = np.all(batch.u[1:] == batch.u[:-1], axis=1)[same_ep].mean()
    assert repeats > 0.4
    # Within an episode the next state is the following state, and a failure ends the episode.
    np.testing.assert_array_equal(batch.x[1:][same_ep], batch.x_next[:-1][same_ep])
    assert not batch.failed[:-1][same_ep].any()
    assert np.all(batch.step[1:][same_ep] == batch.step[:-1][same_ep] + 1)
    other = _collect(tmp_path / "c", seed=8)
    assert other["shards"][0]["sha256"] != m1["shards"][0]["sha256"]


def test_resume_after_partial_run(tmp_path):
    full = _collect(tmp_path / "full")
    part = tmp_path / "part"
    _collect(part)
    # Simulate an interruption after the first shard: drop later shards and mark incomplete.
    manifest = json.loads((part / data.MANIFEST).read_text())
    for s in manifest["shards"][1:]:
        (part / s["file"]).unlink()
    manifest["shards"] = manifest["shards"][:1]
    manifest["complete"] = False
    (part / data.MANIFEST).write_text(json.dumps(manifest))
    with pytest.raises(data.DatasetError, match="incomplete"):
        data.load(part)
    resumed = _collect(part)
    assert resumed["counts"] == full["counts"]
    assert _files(part) == _files(tmp_path / "full")


def test_kill_9_then_resume(tmp_path):
    out = tmp_path / "killed"
    args = [sys.executable, "-m", "beliefjax.collect", "env=point2d", "transitions=60000", "seed=1",
            "episodes_per_shard=32", "episode_length=40", f"out={out}", "progress=false"]
    env = dict(os.environ, JAX_PLATFORMS="cpu")
    proc = subprocess.Popen(args, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not len(list(out.glob("shard-*.npz"))) >= 3:
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert (out / data.MANIFEST).exists()
    assert not json.loads((out / data.MANIFEST).read_text())["complete"]
    assert subprocess.run(args, env=env, capture_output=True).returncode == 0
    ref = tmp_path / "ref"
    assert subprocess.run([*args[:-2], f"out={ref}", "progress=false"], env=env, capture_output=True).returncode == 0
    assert _files(out) == _files(ref)
    assert len(data.load(out)) == 60000


def test_corrupt_and_truncated_shards(tmp_path):
    out = tmp_path / "d"
    m = _collect(out)
    shard = out / m["shards"][0]["file"]
    raw = shard.read_bytes()
    shard.write_bytes(raw[: len(raw) // 2])
    with pytest.raises(data.DatasetError, match=f"{shard.name}.*checksum"):
        data.load(out)
    shard.write_bytes(b"not a zip file at all")
    with pytest.raises(data.DatasetError, match=shard.name):
        data.read_shard(shard)
    shard.write_bytes(raw)
    data.load(out)
    with pytest.raises(data.DatasetError, match="of env 'point2d', not 'hand'"):
        data.load(out, env="hand")
    # A shard whose fields do not fit the manifest.
    np.savez(shard, **{k: v for k, v in np.load(tmp_path / "d" / m["shards"][1]["file"]).items()})
    m2 = json.loads((out / data.MANIFEST).read_text())
    m2["shards"][0]["sha256"] = data.sha256(shard)
    (out / data.MANIFEST).write_text(json.dumps(m2))
    with pytest.raises(data.DatasetError, match=f"{shard.name}: holds"):
        data.load(out)


def test_manifest_of_other_version(tmp_path):
    out = tmp_path / "v"
    _collect(out)
    m = json.loads((out / data.MANIFEST).read_text())
    m["format_version"] = 99
    (out / data.MANIFEST).write_text(json.dumps(m))
    before = _files(out)
    with pytest.raises(data.DatasetError, match="format_version is 99"):
        data.load(out)
    with pytest.raises(data.DatasetError, match="format_version is 99"):
        _collect(out)
    assert _files(out) == before


def test_cli_bad_input(tmp_path, capsys):
    f = tmp_path / "file.txt"
    f.write_text("keep me")
    assert main(["env=point2d", "transitions=10", f"out={f}"]) == 2
    assert "is a file" in capsys.readouterr().err and f.read_text() == "keep me"
    assert main(["env=nope", "transitions=10", f"out={tmp_path / 'x'}"]) == 2
    assert "unknown env 'nope'" in capsys.readouterr().err
    assert main(["env=point2d", "transitions=0", f"out={tmp_path / 'x'}"]) == 2
    assert "transitions = 0 must be a positive integer" in capsys.readouterr().err
    assert main(["env=point2d", "transitions=10"]) == 2
    assert "out=<directory> is required" in capsys.readouterr().err
    # A different config into an existing dataset is refused and nothing is changed.
    out = tmp_path / "ds"
    assert main(["env=point2d", "transitions=500", "episodes_per_shard=16", f"out={out}", "progress=false"]) == 0
    before = _files(out)
    assert main(["env=point2d", "transitions=500", "episodes_per_shard=16", "seed=5", f"out={out}"]) == 2
    assert "different config" in capsys.readouterr().err
    assert _files(out) == before
    nonempty = tmp_path / "busy"
    nonempty.mkdir()
    (nonempty / "notes.txt").write_text("x")
    assert main(["env=point2d", "transitions=10", f"out={nonempty}"]) == 2
    assert "non-empty directory" in capsys.readouterr().err


def test_shard_digest_matches_written_file(tmp_path):
    m = _collect(tmp_path / "d")
    arrays = data.read_shard(tmp_path / "d" / m["shards"][0]["file"])
    assert data.shard_digest(arrays) == m["shards"][0]["sha256"]


def test_precision_is_recorded_and_float64_runs_under_x64(tmp_path):
    m32 = _collect(tmp_path / "f32", transitions=500)
    m64 = _collect(tmp_path / "f64", transitions=500, precision="float64")
    assert m32["collect"]["precision"] == "float32" and m64["collect"]["precision"] == "float64"
    a, b = data.load(tmp_path / "f32"), data.load(tmp_path / "f64")
    assert a.x.dtype == b.x.dtype == np.float32  # the dataset format is float32 either way
    # float64 draws other random numbers (jax.random samples in the dtype): another dataset, as deterministic
    assert len(a) == len(b) == 500 and not np.array_equal(a.x_next, b.x_next)
    assert _collect(tmp_path / "f64b", transitions=500, precision="float64")["shards"] == m64["shards"]
    with pytest.raises(ValueError, match=r"differs in \['precision'\]"):
        _collect(tmp_path / "f32", transitions=500, precision="float64")


def test_manifest_from_before_precision_resumes_as_float32(tmp_path):
    _collect(tmp_path / "a", transitions=500)
    path = tmp_path / "a" / data.MANIFEST
    manifest = json.loads(path.read_text())
    del manifest["collect"]["precision"]
    path.write_text(json.dumps(manifest))
    assert _collect(tmp_path / "a", transitions=500)["complete"]
    with pytest.raises(ValueError, match="precision"):
        _collect(tmp_path / "a", transitions=500, precision="float64")


def test_precision_errors_name_the_field(tmp_path):
    with pytest.raises(ValueError, match="precision = 'float16' must be null or one of"):
        CollectConfig(precision="float16")
    from beliefjax.envs.hand import make_hand

    with pytest.raises(ValueError, match="precision = 'float64' applies to the .* backends, not 'native'"):
        collect(make_hand(), tmp_path / "n", CollectConfig(backend="native", precision="float64"), progress=False)
    assert not (tmp_path / "n").exists()

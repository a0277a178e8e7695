"""collect under jax.distributed: two processes on this machine make the single-process dataset, bytes and all,
and a run whose writer is killed resumes to it.

Each process has one CPU device and meets the other through a coordinator on 127.0.0.1. Process 1 is given
an ``out`` of its own that must stay untouched, as on a second host that does not share process 0's
filesystem: only process 0 reads and writes the dataset, and every process continues from what it found.
Every subprocess runs under a timeout and is killed when the test ends, so a stuck collective fails the
test instead of hanging it.
"""

import json
import os
import signal
import socket
import subprocess
import sys
import time

import pytest

from beliefjax import data
from beliefjax.collect import main

TIMEOUT = 120  # seconds for each run of the two processes; a healthy run takes a few


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _files(root):
    return {p.name: p.read_bytes() for p in sorted(root.glob("shard-*.npz"))}


def _manifest(root):
    m = json.loads((root / data.MANIFEST).read_text())
    m.pop("wall_s_last_run", None)  # the one field that differs between identical runs
    return m


def _listed(root):
    """The shards that the manifest lists so far (it is replaced atomically, so a read sees all of one)."""
    try:
        return json.loads((root / data.MANIFEST).read_text())["shards"]
    except FileNotFoundError:
        return []


def _start(args, outs, cache):
    """Start processes 0 and 1 of ``collect args`` with outs[i]; return the two Popen objects."""
    port = _free_port()
    env = dict(os.environ, JAX_PLATFORMS="cpu", JAX_COMPILATION_CACHE_DIR=str(cache),
               JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS="0", JAX_PERSISTENT_CACHE_MIN_ENTRY_SIZE_BYTES="0")
    # one device per process; the test process's other XLA flags kept, so both sides compile alike
    flags = [f for f in os.environ.get("XLA_FLAGS", "").split() if "xla_force_host_platform_device_count" not in f]
    env["XLA_FLAGS"] = " ".join(flags)
    return [subprocess.Popen([sys.executable, "-m", "beliefjax.collect", *args, f"out={out}", "distributed=true",
                              f"coordinator_address=127.0.0.1:{port}", "num_processes=2", f"process_id={i}"],
                             env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
            for i, out in enumerate(outs)]


def _finish(procs, timeout=TIMEOUT):
    """Wait for every process; kill all on timeout. Returns [(returncode, output)]."""
    deadline = time.monotonic() + timeout
    res = []
    try:
        for p in procs:
            out, _ = p.communicate(timeout=max(deadline - time.monotonic(), 1))
            res.append((p.returncode, out))
    except subprocess.TimeoutExpired:
        pytest.fail(f"collect under jax.distributed did not finish within {timeout} s")
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
                p.wait()
    return res


@pytest.fixture
def args():
    return ["env=point2d", "transitions=40000", "seed=2", "episodes_per_shard=32", "episode_length=40",
            "max_hold=5", "progress=false"]


def test_two_processes_killed_and_resumed_equal_one_process(tmp_path, args):
    ref, out, elsewhere = tmp_path / "ref", tmp_path / "out", tmp_path / "process1_out"
    assert main([*args, f"out={ref}"]) == 0  # one process, the same seed and config
    shards = len(data.read_manifest(ref)["shards"])
    assert shards >= 50

    # Two processes; process 0 (the writer) is killed once it has written two shards.
    procs = _start(args, [out, elsewhere], tmp_path / "cache")
    try:
        deadline = time.monotonic() + TIMEOUT
        while len(_listed(out)) < 2:
            assert time.monotonic() < deadline, "no shard written"
            assert procs[0].poll() is None, procs[0].communicate()[0][-3000:]
            time.sleep(0.01)
        procs[0].send_signal(signal.SIGKILL)  # the writer, between or during its writes
        (rc0, _), (rc1, log1) = _finish(procs, timeout=60)  # process 1 must not wait for a dead writer
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
    assert rc0 == -signal.SIGKILL and rc1 != 0, log1[-3000:]
    partial = json.loads((out / data.MANIFEST).read_text())
    assert not partial["complete"] and 2 <= len(partial["shards"]) < shards
    with pytest.raises(data.DatasetError, match="incomplete"):
        data.load(out)

    # The same two commands resume it.
    (rc0, log0), (rc1, log1) = _finish(_start(args, [out, elsewhere], tmp_path / "cache"))
    assert rc0 == 0 and rc1 == 0, (log0[-3000:], log1[-3000:])
    assert "collected 40000 transitions" in log0
    assert _files(out) == _files(ref)
    assert _manifest(out) == _manifest(ref)
    assert len(data.load(out, env="point2d")) == 40000
    assert not elsewhere.exists()  # process 1 neither read nor wrote a dataset

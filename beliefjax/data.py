"""The transition dataset format: ``.npz`` shards plus a JSON manifest, readable with numpy alone.

Layout of a dataset directory::

    manifest.json        format, format_version, env, config, seed, counts, shards[{file, transitions,
                         episodes, sha256}], complete
    shard-00000.npz      x (N, n) f32, u (N, m) f32, x_next (N, n) f32, failed (N,) bool,
                         episode (N,) i64, step (N,) i32

Every file is written to a temporary name, flushed and renamed, so a crash leaves either the old or
the new file, never half of one.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import zipfile
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from beliefjax.io import atomic_write, write_json  # noqa: F401  (write_json: part of the data API)
from beliefjax.types import TransitionBatch

FORMAT = "beliefjax-transitions"
FORMAT_VERSION = 1
MANIFEST = "manifest.json"
FIELDS: dict[str, tuple[type, int]] = {  # name: (dtype, ndim)
    "x": (np.float32, 2),
    "u": (np.float32, 2),
    "x_next": (np.float32, 2),
    "failed": (np.bool_, 1),
    "episode": (np.int64, 1),
    "step": (np.int32, 1),
}


class DatasetError(ValueError):
    """A dataset that cannot be used; the message names the file and the problem."""


def shard_name(index: int) -> str:
    return f"shard-{index:05d}.npz"


def sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def npz_bytes(arrays: Mapping[str, np.ndarray], fields: Mapping[str, tuple[type, int]], what: str = "shard") -> bytes:
    """The exact bytes of an ``.npz`` of ``fields`` (name: (dtype, ndim)) from ``arrays`` (``np.savez``
    output is deterministic)."""
    checked = {}
    for name, (dtype, _) in fields.items():
        if name not in arrays:
            raise DatasetError(f"{what} is missing field {name!r}")
        checked[name] = np.ascontiguousarray(arrays[name], dtype=dtype)
    buf = io.BytesIO()
    np.savez(buf, **checked)
    return buf.getvalue()


def shard_bytes(arrays: Mapping[str, np.ndarray]) -> bytes:
    """The exact bytes of a shard file."""
    return npz_bytes(arrays, FIELDS)


def shard_digest(arrays: Mapping[str, np.ndarray]) -> str:
    """sha256 of the shard file that ``write_shard`` would write."""
    return hashlib.sha256(shard_bytes(arrays)).hexdigest()


def write_shard(path: Path, arrays: Mapping[str, np.ndarray]) -> str:
    """Write one shard atomically and return its sha256."""
    raw = shard_bytes(arrays)
    atomic_write(Path(path), lambda f: f.write(raw))
    return hashlib.sha256(raw).hexdigest()


def read_manifest(root: Path, fmt: str = FORMAT, version: int = FORMAT_VERSION,
                  what: str = "a beliefjax dataset") -> dict:
    """The manifest of ``root``, checked to be of format ``fmt`` at ``version`` (``what``: the kind of
    directory a missing manifest means it is not)."""
    root = Path(root)
    path = root / MANIFEST
    if not path.is_file():
        raise DatasetError(f"{path}: no manifest; {root} is not {what}")
    try:
        manifest = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise DatasetError(f"{path}: manifest is not valid JSON ({e})") from None
    if manifest.get("format") != fmt:
        raise DatasetError(f"{path}: format is {manifest.get('format')!r}, expected {fmt!r}")
    if manifest.get("format_version") != version:
        raise DatasetError(
            f"{path}: format_version is {manifest.get('format_version')!r}; this beliefjax reads "
            f"version {version}"
        )
    return manifest


def existing_manifest(out: Path, what: str) -> dict | None:
    """The manifest of the dataset directory ``out`` that a writer (``what``: collect, importer) is to
    fill: None when ``out`` is absent or empty; refuses a file, or a non-empty directory without a
    manifest (nothing of the user's is overwritten)."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"{what}: out = {str(out)!r} is a file, not a directory; nothing was written")
    if not out.exists():
        return None
    if not (out / MANIFEST).exists():
        if any(p for p in out.iterdir() if not p.name.startswith(".")):
            raise ValueError(f"{what}: out = {str(out)!r} is a non-empty directory without a dataset "
                             "manifest; refusing to write into it")
        return None
    return read_manifest(out)


def config_diff(old: dict | None, new: dict) -> list[str]:
    """The keys whose values differ between two config records."""
    old = old or {}
    return sorted(k for k in set(old) | set(new) if old.get(k) != new.get(k))


def read_npz(path: Path, expected_sha256: str | None = None,
             missing: str = "listed in the manifest but missing") -> dict[str, np.ndarray]:
    """The arrays of an ``.npz`` file, after checking that it exists (else ``missing``) and, if given,
    its sha256; ``DatasetError`` naming the file otherwise."""
    path = Path(path)
    if not path.is_file():
        raise DatasetError(f"{path}: {missing}")
    if expected_sha256 is not None and sha256(path) != expected_sha256:
        raise DatasetError(f"{path}: checksum mismatch (file truncated, corrupt or replaced)")
    try:
        with np.load(path, allow_pickle=False) as z:
            return {k: z[k] for k in z.files}
    except (zipfile.BadZipFile, ValueError, OSError, EOFError) as e:
        raise DatasetError(f"{path}: cannot be read as .npz ({e})") from None


def read_shard(path: Path, expected_sha256: str | None = None, expected_len: int | None = None,
               state_dim: int | None = None, action_dim: int | None = None) -> dict[str, np.ndarray]:
    """Read and check one shard: checksum, fields, dtypes, shapes and length."""
    path = Path(path)
    arrays = read_npz(path, expected_sha256, "shard listed in the manifest is missing")
    n = None
    for name, (dtype, ndim) in FIELDS.items():
        if name not in arrays:
            raise DatasetError(f"{path}: field {name!r} is missing")
        a = arrays[name]
        if a.dtype != dtype or a.ndim != ndim:
            raise DatasetError(f"{path}: field {name!r} has dtype {a.dtype} and {a.ndim} dims, "
                               f"expected {np.dtype(dtype)} with {ndim}")
        if n is None:
            n = a.shape[0]
        elif a.shape[0] != n:
            raise DatasetError(f"{path}: field {name!r} has {a.shape[0]} rows, expected {n}")
    if expected_len is not None and n != expected_len:
        raise DatasetError(f"{path}: holds {n} transitions, the manifest says {expected_len}")
    for name, dim in (("x", state_dim), ("x_next", state_dim), ("u", action_dim)):
        if dim is not None and arrays[name].shape[1] != dim:
            raise DatasetError(f"{path}: field {name!r} has width {arrays[name].shape[1]}, the manifest says {dim}")
    return arrays


def load(path: str | os.PathLike, env: str | None = None) -> TransitionBatch:
    """Load a complete dataset as a ``TransitionBatch`` of numpy arrays, ready for training.

    Every shard's checksum, fields and size are checked against the manifest; ``env`` (a registry
    name), when given, must match the dataset's env. Problems raise ``DatasetError`` naming the file.
    """
    root = Path(path)
    manifest = read_manifest(root)
    if env is not None and manifest.get("env") != env:
        raise DatasetError(f"{root / MANIFEST}: dataset is of env {manifest.get('env')!r}, not {env!r}")
    if not manifest.get("complete", False):
        raise DatasetError(f"{root / MANIFEST}: dataset is incomplete (collection was interrupted; "
                           f"re-run the same collect command to resume)")
    parts = [
        read_shard(root / s["file"], s["sha256"], s["transitions"], manifest["state_dim"], manifest["action_dim"])
        for s in manifest["shards"]
    ]
    if not parts:
        raise DatasetError(f"{root / MANIFEST}: dataset lists no shards")
    cat = {k: np.concatenate([p[k] for p in parts]) for k in FIELDS}
    if len(cat["x"]) != manifest["counts"]["transitions"]:
        raise DatasetError(f"{root / MANIFEST}: shards hold {len(cat['x'])} transitions, counts say "
                           f"{manifest['counts']['transitions']}")
    return TransitionBatch(**cat)


def manifest_id(path: str | os.PathLike) -> str:
    """A short content id of a dataset (sha256 of its shard checksums), stored with trained models."""
    manifest = read_manifest(Path(path))
    h = hashlib.sha256("".join(s["sha256"] for s in manifest["shards"]).encode())
    return h.hexdigest()[:16]

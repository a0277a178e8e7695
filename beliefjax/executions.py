"""Recorded executions held out for multi-step prediction: each a start state, the action sequence
it was given and the states recorded along it (a real hand's test paths, say), so that a belief can
be pushed through the same actions (Alg. 1) and set beside what was recorded.

Layout of an executions directory (``python -m beliefjax.importer ... output=executions``)::

    manifest.json     format, format_version, env, state_dim, action_dim, counts, file {name, sha256},
                      imported (the importer's record: config and every source's sha256), complete
    executions.npz    states (E, S, n) f32, actions (E, A, m) f32 (both NaN past each one's end),
                      num_states (E,) i32, num_actions (E,) i32, failed (E,) bool, source (E,) i32,
                      index (E,) i32

``actions[e, t]`` was taken at ``states[e, t]``; ``states[e, t + 1]`` is what followed it, for
``t + 1 < num_states[e]``. ``num_actions >= num_states - 1``: the actions past the last recorded state
were given but not recorded (the object dropped, or the recorder stopped first). ``failed``: the
execution ended in a failure at its last state. ``source`` indexes the manifest's
``imported.sources`` (and ``objects_per_source``); ``index`` is the execution's index in its file.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
from flax import struct

from beliefjax import data
from beliefjax.data import DatasetError
from beliefjax.io import atomic_write, write_json

FORMAT = "beliefjax-executions"
FORMAT_VERSION = 1
MANIFEST = "manifest.json"
FILE = "executions.npz"
FIELDS: dict[str, tuple[type, int]] = {  # name: (dtype, ndim)
    "states": (np.float32, 3),
    "actions": (np.float32, 3),
    "num_states": (np.int32, 1),
    "num_actions": (np.int32, 1),
    "failed": (np.bool_, 1),
    "source": (np.int32, 1),
    "index": (np.int32, 1),
}


@struct.dataclass
class Executions:
    """E recorded executions, padded to a common length with NaN (fields as in the module docstring).

    states: (E, S, n); actions: (E, A, m); num_states, num_actions, failed, source, index: (E,).
    ``objects``: per execution, the object its source names ('' where none).
    """

    states: np.ndarray
    actions: np.ndarray
    num_states: np.ndarray
    num_actions: np.ndarray
    failed: np.ndarray
    source: np.ndarray
    index: np.ndarray
    objects: tuple[str, ...] = struct.field(pytree_node=False, default=())

    def __len__(self) -> int:
        return int(self.states.shape[0])

    @property
    def start(self) -> np.ndarray:
        """(E, n) the first recorded state of every execution."""
        return self.states[:, 0]

    def recorded(self, e: int) -> tuple[np.ndarray, np.ndarray]:
        """Execution ``e`` unpadded: its states (T, n) and the T - 1 actions between them."""
        t = int(self.num_states[e])
        return self.states[e, :t], self.actions[e, :t - 1]


def pack(executions: list[dict[str, np.ndarray]], n: int, m: int) -> dict[str, np.ndarray]:
    """The file's arrays from executions given as dicts of ``states`` (T, n), ``actions`` (A, m),
    ``failed``, ``source`` and ``index``, padded with NaN to the longest."""
    e = len(executions)
    s_max = max(len(x["states"]) for x in executions)
    a_max = max(max(len(x["actions"]) for x in executions), 1)
    states = np.full((e, s_max, n), np.nan, np.float32)
    actions = np.full((e, a_max, m), np.nan, np.float32)
    for i, x in enumerate(executions):
        states[i, :len(x["states"])] = x["states"]
        actions[i, :len(x["actions"])] = x["actions"]
    return dict(states=states, actions=actions,
                num_states=np.array([len(x["states"]) for x in executions], np.int32),
                num_actions=np.array([len(x["actions"]) for x in executions], np.int32),
                failed=np.array([bool(x["failed"]) for x in executions]),
                source=np.array([x["source"] for x in executions], np.int32),
                index=np.array([x["index"] for x in executions], np.int32))


def write(out: Path, arrays: dict[str, np.ndarray], manifest: dict) -> dict:
    """Write ``executions.npz`` and then the manifest (format, file and counts filled in), each
    atomically; returns the manifest."""
    out = Path(out)
    raw = data.npz_bytes(arrays, FIELDS, "executions")
    out.mkdir(parents=True, exist_ok=True)
    atomic_write(out / FILE, lambda f: f.write(raw))
    manifest = dict(manifest, format=FORMAT, format_version=FORMAT_VERSION,
                    file=dict(name=FILE, sha256=hashlib.sha256(raw).hexdigest()),
                    counts=dict(executions=int(len(arrays["failed"])), states=int(arrays["num_states"].sum()),
                                failed=int(arrays["failed"].sum())),
                    complete=True)
    write_json(out / MANIFEST, manifest)
    return manifest


def read_manifest(root: Path) -> dict:
    return data.read_manifest(root, FORMAT, FORMAT_VERSION, "a set of executions")


def existing_manifest(out: Path) -> dict | None:
    """The manifest of the executions directory ``out`` an import is to fill: None when ``out`` is
    absent or empty; refuses a file, a non-empty directory without a manifest, or another format."""
    out = Path(out)
    if not (out / MANIFEST).is_file():
        return data.existing_manifest(out, "importer")  # None, or the refusal of what is there
    return read_manifest(out)


def load(path: str | Path) -> Executions:
    """Load a set of executions, checking the file's checksum, fields, dtypes and shapes against the
    manifest. Problems raise ``DatasetError`` naming the file."""
    root = Path(path)
    manifest = read_manifest(root)
    if not manifest.get("complete", False):
        raise DatasetError(f"{root / MANIFEST}: incomplete (the import was interrupted; run it again)")
    f = root / manifest["file"]["name"]
    arrays = data.read_npz(f, manifest["file"]["sha256"])
    for name, (dtype, ndim) in FIELDS.items():
        a = arrays.get(name)
        if a is None or a.dtype != dtype or a.ndim != ndim or len(a) != manifest["counts"]["executions"]:
            raise DatasetError(f"{f}: field {name!r} is missing or not {np.dtype(dtype)} of {ndim} dims and "
                               f"{manifest['counts']['executions']} rows")
    if arrays["states"].shape[2] != manifest["state_dim"] or arrays["actions"].shape[2] != manifest["action_dim"]:
        raise DatasetError(f"{f}: states/actions widths {arrays['states'].shape[2]}/{arrays['actions'].shape[2]}, "
                           f"the manifest says {manifest['state_dim']}/{manifest['action_dim']}")
    names = manifest.get("objects_per_source") or []
    objects = tuple((names[s] if s < len(names) else None) or "" for s in arrays["source"].tolist())
    return Executions(**{k: arrays[k] for k in FIELDS}, objects=objects)

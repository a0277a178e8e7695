"""Recorded transitions (a real hand's logs, another simulator's data) as a beliefjax dataset.

    python -m beliefjax.importer source=recordings/ out=data/real_hand              # the hand, .npz logs
    python -m beliefjax.importer source=sim_raw_discrete_v0.obj format=pickle out=data/their_hand

The result is a dataset of the format ``beliefjax.collect`` writes (``beliefjax.data``: shards and a
manifest), so ``python -m beliefjax.train data=...``, the model reports and the planner's
``models.data`` read it as they read collected data. The manifest records the env, every source
file's sha256 and the conversion, and the start belief fitted to the episodes' first states (the
paper's b_0, "approximated ... when grasping the object with a Gaussian").

Sources (``format``; ``auto`` goes by the file's suffix; a directory means its files of the format, sorted):

- ``npz``: arrays ``x``, ``u``, ``x_next`` and optionally ``failed``, ``episode`` (``layout=transitions``),
  or ``x`` (T, k), ``u`` (T, m) and optionally ``done``, ``episode`` (``layout=sequence``).
- ``csv``: a header row naming columns ``x0``, ``x1``, ..., ``u0``, ..., and for transitions
  ``x_next0``, ..., ``failed``, for sequences ``done``; ``episode`` optional in both.
- ``pickle`` (``.pkl``, ``.pickle``, ``.obj``): the authors' recorders (andrewkimmel/beliefspaceplanning):
  a list of ``(state, action, next_state, done)`` tuples (``collect_data``'s transition experience;
  with ``layout=sequence`` the next state is ignored and consecutive records are consecutive samples,
  as their ``recorder.py`` writes them), or a list of (T, k) state arrays, one per execution (their
  rollout sets), whose actions must be read from the state (``actions=from_state``); or a real T42's
  test paths (avishais/t42_autonomous_system, ``testpaths_<object>_d_v<k>.pkl``): ``[action_seq,
  test_paths, object, success]``, action sequences (A_i, 2), the states recorded while each ran (T_i, k),
  T_i <= A_i + 1, sample t's action being ``action_seq[i][t]``, the object's name and one success flag
  per path (a failed path ends in a drop at its last sample). ``paths`` picks executions of such a
  pickle by index. Python 2 pickles are read with ``encoding="latin1"``. A pickle can run code when
  loaded: import only files you trust.
- ``mat``: a MATLAB matrix (variable ``mat_key``, default ``D``) of rows ``[x, u, x_next]``.

Layouts: ``transitions`` records (x, u, x_next, failed); ``sequence`` records samples (x_t, u_t, done_t),
transition t being (x_t, u_t, x_{t+1}) within an episode, and ``done_t`` marking the sample where the
episode ended in a failure (a drop): the transition into it failed. Episodes are split at ``episode``
changes, after failures, and (transitions without ``episode``) where a record's ``x`` is not the
previous record's ``x_next``.

Conversion: ``state_columns`` picks the env's state from wider records (default: the first n columns),
``state_scale`` multiplies each picked column (1000 for metres to millimetres; the authors' published
hand "load" is 200 x the servo command, ours a tension in N m: docs/hand.md, "The load"). With
``actions=from_state`` the action of a step is the change of the (picked, scaled) state columns
``action_columns`` divided by ``action_step``, rounded; a change that is not within a fifth of a step
of a whole one is not an action (a refused step leaves the loads unchanged). Every action must be one
of the env's (discrete) or within its bounds (continuous), or one of ``action_set`` where the recorder's
actions are not the env's (a real hand's). A record that breaks a rule (a non-finite
value, an action not the env's) stops the import with an error naming the file, the record and the
value; ``skip_invalid=true`` drops such transitions instead and counts them, by reason, in the manifest.

Outputs (``output``): ``transitions``, a dataset (``beliefjax.data``); or ``executions``, every
execution (episode) of ``layout=sequence`` recordings kept whole, with its start state and action
sequence (``beliefjax.executions``), held out for multi-step prediction. A test path must agree with
its action sequence: no more states than actions + 1, and, marked successful, at most ``path_slack``
samples short of it (the recorder stops with the last action: theirs are 1 or 2 short). The objects
named (a test-path pickle names its own; ``object`` names it for the others and must agree) are
listed per source in the manifest.

Writes are atomic and deterministic: the same sources and config give the same shards, bit for bit.
An existing complete output made from the same sources and config is verified and kept; one made
from others is refused, as is a non-empty directory that is not a dataset.
"""

from __future__ import annotations

import csv
import dataclasses
import pickle
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from beliefjax import data, executions
from beliefjax.dataclass_config import build
from beliefjax.io import jsonable

FORMATS = ("auto", "npz", "csv", "pickle", "mat")
LAYOUTS = ("transitions", "sequence")
OUTPUTS = ("transitions", "executions")
ACTIONS = ("recorded", "from_state")
_LATER_FIELDS = ("output", "action_set", "object", "paths", "path_slack")  # ImportConfig's, added after version 1
SUFFIXES = {".npz": "npz", ".csv": "csv", ".pkl": "pickle", ".pickle": "pickle", ".obj": "pickle", ".mat": "mat"}


class RecordingError(data.DatasetError):
    """A recording that cannot be imported; the message names the file, the record and the problem."""


@dataclasses.dataclass(frozen=True)
class ImportConfig:
    format: str = "auto"  # auto | npz | csv | pickle | mat (auto: by each file's suffix)
    layout: str = "transitions"  # transitions: (x, u, x_next, failed) records; sequence: (x, u, done) samples
    state_columns: tuple[int, ...] | None = None  # the recorded columns that are the env's state (None: the first n)
    state_scale: tuple[float, ...] | None = None  # a factor per picked column (None: 1)
    actions: str = "recorded"  # recorded | from_state (the change of action_columns over action_step)
    action_columns: tuple[int, ...] = ()  # with from_state: columns of the env's state whose change is the action
    action_step: float = 0.0  # with from_state: their change per unit of action
    mat_key: str = "D"  # the matrix of a .mat file
    shard_size: int = 500_000  # transitions per shard
    skip_invalid: bool = False  # drop (and count) invalid transitions instead of refusing the import
    output: str = "transitions"  # transitions: a dataset | executions: whole executions, held out (layout=sequence)
    action_set: tuple[tuple[float, ...], ...] | None = None  # the recorder's actions, where they are not the env's
    object: str | None = None  # the object recorded (a test-path pickle names its own; they must agree)
    paths: tuple[int, ...] | None = None  # of a pickle of several executions, those to import, by index (None: all)
    path_slack: int = 2  # a test path marked successful may be this many samples short of its action sequence

    def __post_init__(self):
        for name, allowed in (("format", FORMATS), ("layout", LAYOUTS), ("actions", ACTIONS), ("output", OUTPUTS)):
            if getattr(self, name) not in allowed:
                raise ValueError(f"importer: {name} = {getattr(self, name)!r} must be one of {list(allowed)}")
        if not isinstance(self.shard_size, int) or self.shard_size <= 0:
            raise ValueError(f"importer: shard_size = {self.shard_size!r} must be a positive integer")
        if self.state_columns is not None and (not self.state_columns or min(self.state_columns) < 0):
            raise ValueError(f"importer: state_columns = {self.state_columns!r} must be column indices >= 0")
        if self.state_scale is not None and (
                self.state_columns is not None and len(self.state_scale) != len(self.state_columns)):
            raise ValueError(f"importer: state_scale has {len(self.state_scale)} factors for "
                             f"{len(self.state_columns)} state_columns")
        if self.actions == "from_state":
            if not self.action_columns:
                raise ValueError("importer: actions = 'from_state' needs action_columns (the state columns "
                                 "whose change is the action)")
            if not self.action_step > 0:
                raise ValueError(f"importer: action_step = {self.action_step!r} must be > 0 with "
                                 "actions = 'from_state'")
        elif self.action_columns or self.action_step:
            raise ValueError("importer: action_columns and action_step apply to actions = 'from_state' only")
        if self.output == "executions" and self.layout != "sequence":
            raise ValueError("importer: output = 'executions' keeps episodes of samples in order: it needs "
                             "layout = 'sequence'")
        if self.action_set is not None and (not self.action_set or len({len(a) for a in self.action_set}) != 1):
            raise ValueError(f"importer: action_set = {self.action_set!r} must be a non-empty list of actions "
                             "of one width")
        if self.paths is not None and (not self.paths or min(self.paths) < 0):
            raise ValueError(f"importer: paths = {self.paths!r} must be execution indices >= 0")
        if not isinstance(self.path_slack, int) or self.path_slack < 0:
            raise ValueError(f"importer: path_slack = {self.path_slack!r} must be an integer >= 0")
        if self.object is not None and not self.object.strip():
            raise ValueError("importer: object must be a name (or null)")


# --------------------------------------------------------------------------------------------------
# Reading: every format to records of one layout, numpy arrays with a source label per record.
# --------------------------------------------------------------------------------------------------
def source_files(sources: Sequence[str | Path], fmt: str) -> list[tuple[Path, str]]:
    """(file, format) for every source; a directory contributes its files of the format, sorted."""
    out = []
    for s in sources:
        p = Path(s)
        if p.is_dir():
            files = sorted(f for f in p.iterdir() if f.is_file() and _format_of(f, fmt, strict=False))
            if not files:
                raise RecordingError(f"{p}: directory holds no recordings "
                                   f"({'files ending ' + ', '.join(SUFFIXES) if fmt == 'auto' else fmt + ' files'})")
            out += [(f, _format_of(f, fmt)) for f in files]
        elif p.is_file():
            out.append((p, _format_of(p, fmt)))
        else:
            raise RecordingError(f"{p}: no such file or directory")
    if not out:
        raise RecordingError("importer: no source given (source=<file or directory>, or a list of them)")
    return out


def _format_of(path: Path, fmt: str, strict: bool = True) -> str | None:
    """The format of ``path``: ``fmt`` itself unless it is auto (then the suffix's). Not strict (a
    directory's listing): None for a file of another format."""
    by_suffix = SUFFIXES.get(path.suffix.lower())
    if not strict:
        return by_suffix if fmt in ("auto", by_suffix) else None
    if fmt != "auto":
        return fmt
    if by_suffix is None:
        raise RecordingError(f"{path}: cannot tell the format from the suffix {path.suffix!r}; "
                             f"set format to one of {list(FORMATS[1:])}")
    return by_suffix


def read_file(path: Path, fmt: str, cfg: ImportConfig) -> dict[str, Any]:
    """One file as records of ``cfg.layout``: x (N, k), u (N, m) and, for transitions, x_next (N, k) and
    failed (N,); for sequences done (N,). ``episode`` (N,) when the file names episodes; sequences of a
    pickle of several executions come as ``episode`` too, with ``path`` and ``sample`` (N,) naming each
    record's execution and sample in the file. Keys starting ``_`` are not per record: ``_plans`` (a
    test path's whole action sequence, one per episode) and ``_object`` (the object the file names)."""
    try:
        if fmt == "npz":
            rec = _read_npz(path, cfg.layout)
        elif fmt == "csv":
            rec = _read_csv(path, cfg.layout)
        elif fmt == "pickle":
            rec = _read_pickle(path, cfg)
        else:
            rec = _read_mat(path, cfg)
    except RecordingError:
        raise
    except (OSError, ValueError, EOFError, pickle.UnpicklingError, KeyError, IndexError, TypeError) as e:
        raise RecordingError(f"{path}: cannot be read as {fmt} ({type(e).__name__}: {e})") from None
    if cfg.paths is not None and "path" not in rec:
        raise RecordingError(f"{path}: paths = {list(cfg.paths)} picks executions of a pickle of several; this "
                             f"{fmt} file is not one")
    return _checked_shapes(path, rec, cfg.layout)


def _read_npz(path: Path, layout: str) -> dict[str, Any]:
    with np.load(path, allow_pickle=False) as z:
        rec = {k: z[k] for k in z.files}
    need = ("x", "u", "x_next") if layout == "transitions" else ("x", "u")
    missing = [k for k in need if k not in rec]
    if missing:
        raise RecordingError(f"{path}: lacks array(s) {missing} of a {layout} recording (it has {sorted(rec)})")
    return rec


def _read_csv(path: Path, layout: str) -> dict[str, Any]:
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    if not rows:
        raise RecordingError(f"{path}: empty file (a header row naming the columns comes first)")
    header = [h.strip() for h in rows[0]]

    def group(prefix):
        cols = sorted((int(h[len(prefix):]), i) for i, h in enumerate(header)
                      if h.startswith(prefix) and h[len(prefix):].isdigit())
        if [c for c, _ in cols] != list(range(len(cols))):
            raise RecordingError(f"{path}: columns {prefix}0, {prefix}1, ... must be numbered from 0 without gaps "
                               f"(found {[prefix + str(c) for c, _ in cols]})")
        return [i for _, i in cols]

    body = []
    for r, row in enumerate(rows[1:]):
        if not row:  # a blank line
            continue
        if len(row) != len(header):
            raise RecordingError(f"{path}: line {r + 2} has {len(row)} fields, the header {len(header)}")
        body.append(row)
    try:
        table = np.array([[float(v) for v in row] for row in body], np.float64).reshape(len(body), len(header))
    except ValueError as e:
        raise RecordingError(f"{path}: a field is not a number ({e})") from None
    rec = {"x": table[:, group("x")], "u": table[:, group("u")]}
    if layout == "transitions":
        rec["x_next"] = table[:, group("x_next")]
    flag = "failed" if layout == "transitions" else "done"
    if flag in header:
        rec[flag] = table[:, header.index(flag)]
    if "episode" in header:
        rec["episode"] = table[:, header.index("episode")]
    for k in ("x", "u") + (("x_next",) if layout == "transitions" else ()):
        if rec[k].shape[1] == 0:
            raise RecordingError(f"{path}: no columns {k}0, {k}1, ... in the header {header}")
    return rec


def _read_pickle(path: Path, cfg: ImportConfig) -> dict[str, Any]:
    layout = cfg.layout
    with open(path, "rb") as f:
        obj = pickle.load(f, encoding="latin1")
    if isinstance(obj, dict) and "memory" in obj:
        obj = obj["memory"]
    if _is_test_paths(obj):
        return _read_test_paths(path, obj, cfg)
    if not isinstance(obj, (list, tuple)) or not obj:
        what = type(obj).__name__
        if isinstance(obj, np.ndarray):
            what = f"one array of shape {obj.shape}" + (" (states alone: no actions to pair them with)"
                                                          if obj.ndim == 2 else "")
        raise RecordingError(f"{path}: expected a non-empty list of (state, action, next_state, done) records, "
                             f"of (T, k) state arrays or [action sequences, test paths, object, success], found {what}")
    if all(isinstance(r, np.ndarray) and r.ndim == 2 for r in obj):  # executions: one (T, k) array each
        if layout != "sequence":
            raise RecordingError(f"{path}: holds {len(obj)} state arrays (executions); import it with layout=sequence "
                               "and actions=from_state")
        runs = _picked(path, list(obj), cfg.paths)
        x = np.concatenate([np.asarray(r, np.float64) for _, r in runs])
        ep = np.concatenate([np.full(len(r), i) for i, r in runs])
        return {"x": x, "u": np.full((len(x), 0), np.nan), "episode": ep, "path": ep,
                "sample": np.concatenate([np.arange(len(r)) for _, r in runs])}
    if cfg.paths is not None:
        raise RecordingError(f"{path}: paths = {list(cfg.paths)} picks executions of a pickle of several; this one "
                             "holds transition records")
    for i, r in enumerate(obj):
        if not isinstance(r, (list, tuple)) or len(r) != 4:
            size = len(r) if hasattr(r, "__len__") else "?"
            raise RecordingError(f"{path}: record {i} is {type(r).__name__} of length {size}, "
                                 "expected (state, action, next_state, done)")
    try:
        x = np.array([np.asarray(r[0], np.float64) for r in obj])
        u = np.array([np.asarray(r[1], np.float64).reshape(-1) for r in obj])
        x_next = np.array([np.asarray(r[2], np.float64) for r in obj])
    except ValueError as e:
        raise RecordingError(f"{path}: records differ in width ({e})") from None
    done = np.array([bool(r[3]) for r in obj])
    if layout == "transitions":
        return {"x": x, "u": u, "x_next": x_next, "failed": done}
    return {"x": x, "u": u, "done": done}


def _picked(path: Path, items: list, paths: tuple[int, ...] | None) -> list[tuple[int, Any]]:
    """(index, item) of the executions ``paths`` names (all when None)."""
    if paths is None:
        return list(enumerate(items))
    beyond = [i for i in paths if i >= len(items)]
    if beyond:
        raise RecordingError(f"{path}: paths = {list(paths)} names {beyond}; the file holds {len(items)} executions "
                             f"(0 ... {len(items) - 1})")
    return [(i, items[i]) for i in sorted(set(paths))]


def _is_test_paths(obj: Any) -> bool:
    """Whether ``obj`` looks like a T42 test-path pickle: a list whose first entry is a list of 2-D
    arrays (the action sequences); a transition record's first entry is a 1-D state."""
    return (isinstance(obj, (list, tuple)) and bool(obj) and isinstance(obj[0], (list, tuple)) and bool(obj[0])
            and all(isinstance(a, np.ndarray) and a.ndim == 2 for a in obj[0]))


def _read_test_paths(path: Path, obj: Any, cfg: ImportConfig) -> dict[str, Any]:
    """A T42 test-path pickle ``[action_seq, test_paths, object, success]`` as samples in order."""
    if len(obj) != 4:
        raise RecordingError(f"{path}: a test-path pickle holds [action sequences, paths, object, success flags]; "
                             f"this one has {len(obj)} entries")
    seqs, runs, name, success = obj
    if not isinstance(runs, (list, tuple)) or not isinstance(success, (list, tuple)):
        raise RecordingError(f"{path}: entries 1 (paths) and 3 (success flags) must be lists, found "
                             f"{type(runs).__name__} and {type(success).__name__}")
    if not len(seqs) == len(runs) == len(success):
        raise RecordingError(f"{path}: holds {len(seqs)} action sequences, {len(runs)} paths and {len(success)} "
                             "success flags; they must match one to one")
    if not isinstance(name, str) or not name.strip():
        if cfg.object is None:
            raise RecordingError(f"{path}: names no object (entry 2 is {name!r}); set object=<name>")
        name = cfg.object
    elif cfg.object is not None and name != cfg.object:
        raise RecordingError(f"{path}: holds object {name!r}, not object = {cfg.object!r}")
    if cfg.layout != "sequence":
        raise RecordingError(f"{path}: holds test paths (samples in order); import it with layout=sequence")
    width = {}
    for i, (a, s, ok) in enumerate(zip(seqs, runs, success)):
        for what, v in (("action", a), ("state", s)):
            if not (isinstance(v, np.ndarray) and v.ndim == 2 and v.dtype.kind in "fiu"):
                desc = f"{v.dtype} array of shape {v.shape}" if isinstance(v, np.ndarray) else type(v).__name__
                raise RecordingError(f"{path}: path {i}: its {what}s are {desc}, expected a 2-D array of numbers")
            w = width.setdefault(what, (i, v.shape[1]))
            if v.shape[1] != w[1]:
                raise RecordingError(f"{path}: path {i}: {v.shape[1]} {what} columns, path {w[0]} has {w[1]}")
        if not isinstance(ok, (bool, np.bool_)):
            raise RecordingError(f"{path}: path {i}: success flag is {ok!r}, expected true or false")
        if len(s) == 0:
            raise RecordingError(f"{path}: path {i}: records no state")
        if len(s) > len(a) + 1:
            raise RecordingError(f"{path}: path {i}: {len(s)} states for {len(a)} actions; an action sequence "
                                 "covers at most its length + 1 states")
        if ok and len(a) - len(s) > cfg.path_slack:
            raise RecordingError(f"{path}: path {i}: marked successful but records {len(s)} states of its "
                                 f"{len(a)}-action sequence (more than path_slack = {cfg.path_slack} short)")
    picked = _picked(path, list(zip(seqs, runs, success)), cfg.paths)
    m = seqs[0].shape[1]
    x = np.concatenate([np.asarray(s, np.float64) for _, (_, s, _) in picked])
    u = np.concatenate([np.r_[np.asarray(a, np.float64), np.full((1, m), np.nan)][:len(s)]
                        for _, (a, s, _) in picked])  # a path of A + 1 states: its last has no action
    done = np.concatenate([np.r_[np.zeros(len(s) - 1, bool), not ok] for _, (_, s, ok) in picked])
    ep = np.concatenate([np.full(len(s), i) for i, (_, s, _) in picked])
    return {"x": x, "u": u, "done": done, "episode": ep, "path": ep,
            "sample": np.concatenate([np.arange(len(s)) for _, (_, s, _) in picked]),
            "_plans": [np.asarray(a, np.float64) for _, (a, _, _) in picked], "_object": name}


def _read_mat(path: Path, cfg: ImportConfig) -> dict[str, Any]:
    from scipy.io import loadmat

    m = loadmat(path)
    if cfg.mat_key not in m:
        names = sorted(k for k in m if not k.startswith("__"))
        raise RecordingError(f"{path}: no variable {cfg.mat_key!r} (it has {names}); set mat_key")
    d = np.asarray(m[cfg.mat_key], np.float64)
    if cfg.layout != "transitions":
        raise RecordingError(f"{path}: a .mat matrix holds rows [x, u, x_next]: import it with layout=transitions")
    return {"D": d}


def _checked_shapes(path: Path, rec: dict[str, Any], layout: str) -> dict[str, Any]:
    for k, v in list(rec.items()):
        if not k.startswith("_"):
            rec[k] = np.asarray(v)
    if "D" in rec:
        return rec
    n = len(rec["x"])
    if rec["x"].ndim != 2 or rec["u"].ndim != 2:
        raise RecordingError(f"{path}: x and u must be 2-D (records x columns), got shapes {rec['x'].shape} and "
                           f"{rec['u'].shape}")
    for k, v in rec.items():
        if not k.startswith("_") and len(v) != n:
            raise RecordingError(f"{path}: {k} has {len(v)} records, x has {n}")
    if layout == "transitions" and rec["x_next"].shape != rec["x"].shape:
        raise RecordingError(f"{path}: x_next has shape {rec['x_next'].shape}, x {rec['x'].shape}")
    if n == 0:
        raise RecordingError(f"{path}: holds no records")
    return rec


# --------------------------------------------------------------------------------------------------
# Converting: records to the env's transitions, checked.
# --------------------------------------------------------------------------------------------------
def _pick(path: Path, x: np.ndarray, cfg: ImportConfig, n: int) -> np.ndarray:
    cols = list(range(n)) if cfg.state_columns is None else list(cfg.state_columns)
    if len(cols) != n:
        raise RecordingError(f"{path}: state_columns {cols} pick {len(cols)} columns; the env's state has {n}")
    if max(cols) >= x.shape[1]:
        raise RecordingError(f"{path}: records have {x.shape[1]} state columns, state_columns asks for "
                             f"column {max(cols)}")
    out = x[:, cols]
    if cfg.state_scale is not None:
        if len(cfg.state_scale) != n:
            raise RecordingError(f"importer: state_scale has {len(cfg.state_scale)} factors; the env's state has {n}")
        out = out * np.asarray(cfg.state_scale, np.float64)
    return out


def to_transitions(path: Path, rec: dict[str, Any], cfg: ImportConfig, n: int, m: int) -> dict[str, np.ndarray]:
    """One file's records as transitions of the env's width: x, u, x_next (float64), failed, episode
    (file-local, from 0), step, and ``source_index`` (the record each came from, for error messages)."""
    if "D" in rec:
        d = rec["D"]
        k = (d.shape[1] - m) // 2 if d.ndim == 2 else -1
        if d.ndim != 2 or k <= 0 or 2 * k + m != d.shape[1]:
            raise RecordingError(f"{path}: matrix {cfg.mat_key!r} has shape {d.shape}; rows [x, u, x_next] with "
                                 f"actions of width {m} have a width 2k + {m} (k: the recorded state's width)")
        rec = {"x": d[:, :k], "u": d[:, k:k + m], "x_next": d[:, k + m:]}
    if cfg.layout == "transitions":
        x, x_next = _pick(path, rec["x"], cfg, n), _pick(path, rec["x_next"], cfg, n)
        u = np.asarray(rec["u"], np.float64)
        failed = np.asarray(rec.get("failed", np.zeros(len(x))), np.float64) != 0
        idx = np.arange(len(x))
        if "episode" in rec:
            new = np.r_[True, rec["episode"][1:] != rec["episode"][:-1]]
        else:
            new = np.r_[True, np.any(rec["x"][1:] != rec["x_next"][:-1], axis=1)]
        new[1:] |= failed[:-1]
    else:
        xs = _pick(path, rec["x"], cfg, n)
        ep = np.asarray(rec["episode"]) if "episode" in rec else np.zeros(len(xs))
        done = np.asarray(rec.get("done", np.zeros(len(xs))), np.float64) != 0
        # a transition from sample t to t + 1 of the same episode, unless the episode already ended at t
        keep = np.r_[(ep[1:] == ep[:-1]) & ~done[:-1], False]
        idx = np.nonzero(keep)[0]
        x, x_next = xs[idx], xs[idx + 1]
        u = np.asarray(rec["u"], np.float64)[idx]
        failed = done[idx + 1]
        new = np.r_[True, (ep[idx][1:] != ep[idx][:-1]) | (idx[1:] != idx[:-1] + 1)]
        new[1:] |= failed[:-1]
    u = _actions(path, x, x_next, u, cfg, n, m)
    new = new[:len(x)]  # (a sequence of one sample has no transition)
    episode = np.cumsum(new) - 1
    starts = np.nonzero(new)[0]
    step = np.arange(len(x)) - starts[episode]
    return dict(x=x, u=u, x_next=x_next, failed=failed, episode=episode.astype(np.int64),
                step=step.astype(np.int32), source_index=idx)


def _actions(path: Path, x: np.ndarray, x_next: np.ndarray, u: np.ndarray, cfg: ImportConfig, n: int,
             m: int) -> np.ndarray:
    """The actions of transitions (x, x_next): recorded ``u``, or read from the state (``from_state``)."""
    if cfg.actions == "from_state":
        cols = list(cfg.action_columns)
        if max(cols) >= n:
            raise RecordingError(f"importer: action_columns {cols} name a column beyond the env's state (width {n})")
        if len(cols) != m:
            raise RecordingError(f"importer: action_columns {cols} give {len(cols)} action entries; the env's "
                                 f"actions have {m}")
        g = (x_next[:, cols] - x[:, cols]) / cfg.action_step
        u = np.round(g)
        u[np.any(np.abs(g - u) > 0.2, axis=1)] = np.nan  # not a whole step: not an action
        return u
    if u.shape[1] == 0:
        raise RecordingError(f"{path}: the records carry no actions; read them from the state with "
                             "actions=from_state, action_columns and action_step")
    if u.shape[1] != m:
        raise RecordingError(f"{path}: actions have {u.shape[1]} columns; the env's have {m}")
    return u


def to_executions(path: Path, rec: dict[str, Any], cfg: ImportConfig, n: int, m: int) -> list[dict[str, Any]]:
    """One file's samples (``layout=sequence``) as whole executions, split where transitions are (an
    episode change, a failure): ``states`` (T, n), ``actions`` (A, m) (a test path's whole sequence,
    otherwise the T - 1 taken between its states), ``failed``, ``index`` (its path in the file) and
    ``first`` (its first record, for error messages)."""
    xs = _pick(path, rec["x"], cfg, n)
    ep = np.asarray(rec["episode"]) if "episode" in rec else np.zeros(len(xs))
    done = np.asarray(rec.get("done", np.zeros(len(xs))), np.float64) != 0
    starts = np.nonzero(np.r_[True, (ep[1:] != ep[:-1]) | done[:-1]])[0]
    ends = np.r_[starts[1:], len(xs)]
    plans = rec.get("_plans")
    if plans is not None and len(plans) != len(starts):
        raise RecordingError(f"{path}: {len(plans)} action sequences for {len(starts)} executions")
    u = np.asarray(rec["u"], np.float64)
    out = []
    for j, (a, b) in enumerate(zip(starts.tolist(), ends.tolist())):
        x = xs[a:b]
        actions = plans[j] if plans is not None else _actions(path, x[:-1], x[1:], u[a:b - 1], cfg, n, m)
        if plans is not None and actions.shape[1] != m:
            raise RecordingError(f"{path}: actions have {actions.shape[1]} columns; the env's have {m}")
        index = int(rec["path"][a]) if "path" in rec else j
        out.append(dict(states=x, actions=actions, failed=bool(done[b - 1]), index=index, first=a))
    return out


def _in_path(rec: dict[str, Any], i: int) -> str:
    """Where record ``i`` lies in a file of several executions: ", path p sample s" (else "")."""
    return f", path {int(rec['path'][i])} sample {int(rec['sample'][i])}" if "path" in rec else ""


def _allowed(actions: np.ndarray, space_actions: np.ndarray | None, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """(N,) bool: each action is finite and one of ``space_actions`` (or, continuous, within the bounds)."""
    finite = np.isfinite(actions).all(1)
    if space_actions is None:
        return finite & np.all((actions >= low - 1e-9) & (actions <= high + 1e-9), axis=1)
    match = np.zeros(len(actions), bool)
    for a in space_actions:
        match |= np.all(np.abs(actions - a) < 1e-6, axis=1)
    return finite & match


def invalid_reasons(t: dict[str, np.ndarray], actions: np.ndarray | None, low: np.ndarray,
                    high: np.ndarray, action_reason: str) -> dict[str, np.ndarray]:
    """Reason -> (N,) bool of the transitions that break it (``action_reason``: the name of an action
    outside ``actions`` or the bounds)."""
    finite = np.isfinite(t["x"]).all(1) & np.isfinite(t["x_next"]).all(1)
    return {"non-finite state": ~finite, action_reason: ~_allowed(t["u"], actions, low, high)}


def fit_start_belief(first: np.ndarray) -> dict[str, Any] | None:
    """Mean and covariance of the episodes' first states ``first`` (E, n) (the paper's b_0, fitted to
    grasps); None for fewer than n + 1 episodes."""
    if len(first) <= first.shape[1]:
        return None
    cov = np.cov(first, rowvar=False).reshape(first.shape[1], first.shape[1])
    return dict(mean=first.mean(0).tolist(), cov=cov.tolist(), episodes=int(len(first)))


# --------------------------------------------------------------------------------------------------
# Writing.
# --------------------------------------------------------------------------------------------------
def import_recordings(env, sources: Sequence[str | Path], out: str | Path, cfg: ImportConfig | None = None, *,
                      env_config: dict[str, Any] | None = None, params=None) -> dict:
    """Import ``sources`` (files or directories of recordings) as a dataset of ``env`` at ``out``, or
    (``cfg.output = "executions"``) as held-out executions (``beliefjax.executions``).

    Returns the manifest. Raises ``RecordingError`` (a ``DatasetError``) naming the file and record of
    a problem, before anything is written.
    """
    cfg = cfg or ImportConfig()
    out = Path(out)
    params = env.default_params() if params is None else params
    space = env.action_space(params)
    n, m = env.state_dim, space.dim
    actions = None if space.actions is None else np.asarray(space.actions, np.float64)
    reason = "action not the env's" if actions is not None else "action outside the env's bounds"
    if cfg.action_set is not None:
        actions, reason = np.asarray(cfg.action_set, np.float64), "action not in action_set"
        if actions.shape[1] != m:
            raise RecordingError(f"importer: action_set's actions have {actions.shape[1]} entries; the env's have {m}")
    low, high = np.asarray(space.low, np.float64), np.asarray(space.high, np.float64)
    files = source_files(sources, cfg.format)
    sources_rec = [dict(file=str(p), format=f, sha256=data.sha256(p)) for p, f in files]
    # as JSON data, so that a re-run compares like with like (tuples read back as lists)
    conf = dataclasses.asdict(cfg)
    for k in _LATER_FIELDS:  # recorded only when set, so that a re-run of an older import still matches it
        if conf[k] == getattr(ImportConfig, k):
            del conf[k]
    record = jsonable(dict(conf, env=env.name, env_config=env_config, sources=sources_rec))
    existing = _check_out(out, record, cfg.output)
    if existing is not None:
        (executions.load if cfg.output == "executions" else data.load)(out)  # verify what is there
        return existing
    if cfg.output == "executions":
        return _import_executions(env.name, files, record, out, cfg, n, m, (actions, low, high, reason))

    parts, firsts, per_file, episodes_per_file, objects, skipped, first_episode = [], [], [], [], [], {}, 0
    for path, fmt in files:
        rec = read_file(path, fmt, cfg)
        objects.append(rec.get("_object", cfg.object))
        t = to_transitions(path, rec, cfg, n, m)
        # the start belief from every episode's first state, whatever its first action was
        firsts.append(t["x"][(t["step"] == 0) & np.isfinite(t["x"]).all(1)])
        bad_any = np.zeros(len(t["x"]), bool)
        for why, bad in invalid_reasons(t, actions, low, high, reason).items():
            if not bad.any():
                continue
            if not cfg.skip_invalid:
                i = int(np.argmax(bad))
                what = t["u"][i] if "action" in why else np.concatenate([t["x"][i], t["x_next"][i]])
                j = int(t["source_index"][i])
                if cfg.layout == "sequence" and why == "non-finite state" and np.isfinite(t["x"][i]).all():
                    j += 1  # the next sample is the one at fault
                raise RecordingError(f"{path}: record {j}: {why} ({np.round(what, 6).tolist()}){_in_path(rec, j)}; "
                                     f"{int(bad.sum())} such transition(s) in this file; skip_invalid=true drops them")
            skipped[why] = skipped.get(why, 0) + int((bad & ~bad_any).sum())
            bad_any |= bad
        t = {k: v[~bad_any] for k, v in t.items() if k != "source_index"}
        per_file.append(int(len(t["x"])))
        episodes_per_file.append(int(len(np.unique(t["episode"]))))
        if len(t["x"]):
            _, t["episode"] = np.unique(t["episode"], return_inverse=True)
            t["episode"] = t["episode"].astype(np.int64) + first_episode
            first_episode = int(t["episode"].max()) + 1
            parts.append(t)
    if not parts:
        raise RecordingError(f"importer: no valid transitions in {[str(p) for p, _ in files]} (skipped: {skipped})")
    rows = {k: np.concatenate([p[k] for p in parts]) for k in data.FIELDS}
    total = len(rows["x"])
    out.mkdir(parents=True, exist_ok=True)
    shards = []
    for index, lo in enumerate(range(0, total, cfg.shard_size)):
        chunk = {k: v[lo:lo + cfg.shard_size] for k, v in rows.items()}
        digest = data.write_shard(out / data.shard_name(index), chunk)
        shards.append(dict(file=data.shard_name(index), transitions=int(len(chunk["x"])),
                           episodes=int(len(np.unique(chunk["episode"]))), failures=int(chunk["failed"].sum()),
                           sha256=digest))
    manifest = dict(format=data.FORMAT, format_version=data.FORMAT_VERSION, env=env.name, seed=None,
                    imported=record, state_dim=n, action_dim=m, shards=shards,
                    counts=dict(transitions=total, episodes=int(first_episode), failures=int(rows["failed"].sum())),
                    transitions_per_source=per_file, episodes_per_source=episodes_per_file,
                    objects_per_source=objects, skipped=skipped,
                    start_belief=fit_start_belief(np.concatenate(firsts)),
                    complete=True)
    data.write_json(out / data.MANIFEST, manifest)
    return manifest


def _import_executions(env_name: str, files: list[tuple[Path, str]], record: dict, out: Path, cfg: ImportConfig,
                       n: int, m: int, check: tuple) -> dict:
    """The executions of every file, checked whole (one bad state or action refuses, or with
    ``skip_invalid`` drops, its execution), written as one ``executions.npz``."""
    actions, low, high, reason = check
    kept, per_file, objects, skipped = [], [], [], {}
    for source, (path, fmt) in enumerate(files):
        rec = read_file(path, fmt, cfg)
        objects.append(rec.get("_object", cfg.object))
        count = 0
        for x in to_executions(path, rec, cfg, n, m):
            bad_state = ~np.isfinite(x["states"]).all(1)
            bad_action = ~_allowed(x["actions"], actions, low, high)
            problem = None
            if bad_state.any():
                t = x["first"] + int(np.argmax(bad_state))
                problem = ("non-finite state", f"record {t}", x["states"][t - x["first"]], _in_path(rec, t))
            elif bad_action.any():
                t = int(np.argmax(bad_action))
                problem = (reason, f"path {x['index']}, action {t}", x["actions"][t], "")
            if problem is not None:
                why, where, value, more = problem
                if not cfg.skip_invalid:
                    raise RecordingError(f"{path}: {where}: {why} ({np.round(value, 6).tolist()}){more}; "
                                         "skip_invalid=true drops the execution")
                skipped[why] = skipped.get(why, 0) + 1
                continue
            kept.append(dict(x, source=source))
            count += 1
        per_file.append(count)
    if not kept:
        raise RecordingError(f"importer: no valid executions in {[str(p) for p, _ in files]} (skipped: {skipped})")
    arrays = executions.pack(kept, n, m)
    manifest = dict(env=env_name, imported=record, state_dim=n, action_dim=m, executions_per_source=per_file,
                    objects_per_source=objects, skipped=skipped,
                    start_belief=fit_start_belief(np.stack([x["states"][0] for x in kept])))
    return executions.write(out, arrays, manifest)


def _check_out(out: Path, record: dict[str, Any], output: str = "transitions") -> dict | None:
    if output == "executions":
        manifest = executions.existing_manifest(out)
    else:
        manifest = data.existing_manifest(out, "importer")
    if manifest is not None and (manifest.get("imported") != record or not manifest.get("complete")):
        diff = data.config_diff(manifest.get("imported"), record) or ["complete"]
        raise ValueError(f"importer: {out / data.MANIFEST} holds another dataset (differs in {diff}); use another "
                         "out; nothing was changed")
    return manifest


def main(argv: Sequence[str] | None = None) -> int:
    from beliefjax.config import compose, env_from_config, to_container

    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        cfg = compose("importer", argv)
        c = to_container(cfg)
        if c.get("out") in (None, "???"):
            raise ValueError("importer: out=<directory> is required")
        src = c.get("source")
        if src in (None, "???", [], ""):
            raise ValueError("importer: source=<file or directory> (or a list of them) is required")
        sources = [src] if isinstance(src, str) else list(src)
        icfg = build(ImportConfig, {k: v for k, v in c.items() if k not in ("env", "out", "source")},
                     what="importer")
        env = env_from_config(cfg.env)
        manifest = import_recordings(env, sources, c["out"], icfg, env_config=c["env"])
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    counts = manifest["counts"]
    if icfg.output == "executions":
        what = f"{counts['executions']} executions of {counts['states']} states ({counts['failed']} failed)"
    else:
        what = (f"{counts['transitions']} transitions in {counts['episodes']} episodes ({counts['failures']} "
                "failures)")
    print(f"imported {what} of {manifest['env']} into {c['out']}"
          + (f"; skipped {manifest['skipped']}" if manifest.get("skipped") else ""))
    b0 = manifest.get("start_belief")
    if b0 is not None:
        print(f"start belief over {b0['episodes']} episodes: mean {np.round(b0['mean'], 4).tolist()}, "
              f"sd {np.round(np.sqrt(np.diag(b0['cov'])), 4).tolist()} (the env's b0_mean / b0_cov, for planning "
              "on this data)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

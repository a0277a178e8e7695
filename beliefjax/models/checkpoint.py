"""Model checkpoints: one msgpack file (flax.serialization) holding the params pytree and a JSON header.

The header records the model type, the model's static configuration (enough to rebuild the model
object), the resolved training config, the normalisation statistics, the dataset manifest id and the
beliefjax version. ``load(path)`` returns a ready ``(model, params)``.
"""

from __future__ import annotations

import dataclasses
import json
import os
import time
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from flax import serialization

FORMAT = "beliefjax-model"
FORMAT_VERSION = 1


class CheckpointError(ValueError):
    """A checkpoint that cannot be loaded as asked; the message names the file and the problem."""


def _registry() -> dict[str, type]:
    from beliefjax.models.bnn import DropoutBNN, EnsembleBNN
    from beliefjax.models.classifier import FailureClassifier
    from beliefjax.models.gp import LocalGP

    return {c.model_type: c for c in (LocalGP, DropoutBNN, EnsembleBNN, FailureClassifier)}


def save(path: str | os.PathLike, model: Any, params: Any, *, config: dict | None = None,
         dataset: str | None = None, dataset_env: str | None = None, extra: dict | None = None) -> Path:
    """Write ``model`` and ``params`` to ``path`` atomically; returns the path. ``dataset``: the manifest id
    of the data it was fitted on; ``dataset_env``: the name of the env that data came from (the pipeline
    refuses to plan with it on another env)."""
    from beliefjax import __version__
    from beliefjax.io import atomic_write, jsonable

    path = Path(path)
    norm = getattr(params, "norm", None)
    header = dict(format=FORMAT, format_version=FORMAT_VERSION, model_type=model.model_type,
                  static=model.static_config(), config=config or {}, dataset_manifest_id=dataset,
                  dataset_env=dataset_env,
                  normalization=None if norm is None else jax.tree.map(lambda a: np.asarray(a).tolist(),
                                                                       serialization.to_state_dict(norm)),
                  beliefjax_version=__version__, created=time.strftime("%Y-%m-%dT%H:%M:%S"), extra=extra or {})
    state = serialization.to_state_dict(jax.tree.map(np.asarray, params))
    blob = serialization.msgpack_serialize(dict(header=json.dumps(jsonable(header)), params=state))
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(path, lambda f: f.write(blob))
    return path


def read_header(path: str | os.PathLike) -> dict:
    """The JSON header of a checkpoint (no arrays are converted)."""
    return _read(path)[0]


def _read(path):
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path}: no such checkpoint file")
    try:
        raw = serialization.msgpack_restore(path.read_bytes())
        header = json.loads(raw["header"])
    except Exception as e:  # noqa: BLE001 - any decoding failure means "not a checkpoint"
        raise CheckpointError(f"{path}: not a beliefjax model checkpoint ({type(e).__name__}: {e})") from None
    if header.get("format") != FORMAT:
        raise CheckpointError(f"{path}: format is {header.get('format')!r}, expected {FORMAT!r}")
    if header.get("format_version") != FORMAT_VERSION:
        raise CheckpointError(f"{path}: format_version {header.get('format_version')!r}; this beliefjax reads "
                              f"version {FORMAT_VERSION}")
    return header, raw["params"]


def load(path: str | os.PathLike, expected: str | type | tuple | None = None) -> tuple[Any, Any]:
    """Restore ``(model, params)`` from a checkpoint written by ``save``.

    ``expected``: a model type name ("gp", "bnn", "ensemble", "classifier"), a tuple of them, or an
    interface class (``TransitionModel`` / ``ValidityModel``); a checkpoint of another kind raises
    ``CheckpointError`` naming both.
    """
    header, state = _read(path)
    registry = _registry()
    mtype = header.get("model_type")
    if mtype not in registry:
        raise CheckpointError(f"{path}: unknown model type {mtype!r}; known: {sorted(registry)}")
    cls = registry[mtype]
    if expected is not None:
        names = expected if isinstance(expected, tuple) else (expected,)
        ok = any((isinstance(e, str) and e == mtype) or (isinstance(e, type) and issubclass(cls, e)) for e in names)
        if not ok:
            want = ", ".join(e if isinstance(e, str) else e.__name__ for e in names)
            raise CheckpointError(f"{path}: checkpoint holds a {mtype!r} model ({cls.__name__}); expected {want}")
    model = cls.from_static_config(header["static"])
    template = model.params_template()
    if dataclasses.is_dataclass(template) and isinstance(state, dict):
        # Optional fields added after a checkpoint was written (absent there: None in the template).
        for f in dataclasses.fields(template):
            if getattr(template, f.name) is None:
                state.setdefault(f.name, None)
    params = serialization.from_state_dict(template, state)
    params = jax.tree.map(jnp.asarray, params)
    return model, params

"""The systems shipped with beliefjax, and the registry that builds them by name.

The registry names each factory as ``"module:function"`` and imports it only when that system is
asked for, so importing beliefjax imports no system (MuJoCo among them) and nothing here imports the
library's interface module: the systems import ``beliefjax.env``, never the other way round.

Adding a system: a folder ``envs/<name>/`` with its ``make_<name>(**overrides)`` factory, and one
line in ``_FACTORIES`` (or ``register`` at run time for systems outside the distribution).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any

_FACTORIES: dict[str, str | Callable[..., Any]] = {
    "point2d": "beliefjax.envs.point2d:make_point2d",
    "point2d_authors": "beliefjax.envs.point2d:make_point2d_authors",
    "acrobot": "beliefjax.envs.acrobot:make_acrobot",
    "acrobot_sparse_rrt": "beliefjax.envs.acrobot:make_acrobot_sparse_rrt",
    "hand": "beliefjax.envs.hand:make_hand",
    "t42": "beliefjax.envs.t42:make_t42",
}


def register(name: str, factory: str | Callable[..., Any]) -> None:
    """Register a system: ``factory(**overrides) -> Env``, or its ``"module:function"`` name."""
    if isinstance(factory, str) and ":" not in factory:
        raise ValueError(f"env factory {factory!r} for {name!r} is not of the form 'module:function'")
    _FACTORIES[name] = factory


def available() -> list[str]:
    """The registered system names."""
    return sorted(_FACTORIES)


def factory(name: str) -> Callable[..., Any]:
    """The factory registered under ``name`` (imported on first use)."""
    if name not in _FACTORIES:
        raise ValueError(f"unknown env {name!r}; available: {', '.join(available())}")
    f = _FACTORIES[name]
    if isinstance(f, str):
        module, attr = f.split(":", 1)
        f = getattr(importlib.import_module(module), attr)
        _FACTORIES[name] = f
    return f


def make(name: str, **overrides: Any):
    """Build a registered system, e.g. ``make("point2d", sigma_high=0.1)``.

    Unknown names and unknown override fields raise ``ValueError`` naming them.
    """
    return factory(name)(**overrides)

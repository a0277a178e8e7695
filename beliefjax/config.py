"""Configurations: typed dataclass defaults, one builder, and Hydra composition for the faces.

Every component's defaults are written once, as a frozen dataclass (``PlannerConfig``,
``Point2DConfig``, ``GPConfig``, ...). The YAML files in ``beliefjax/conf`` hold only what a preset
changes: each names its dataclass's structured config (``/schema/<group>/<name>``, registered in
Hydra's ConfigStore from the dataclass) or another preset in its defaults list.

- ``build(cls, overrides, what=...)`` (``beliefjax.dataclass_config``, re-exported here) makes a
  dataclass from plain data (keyword overrides, a resolved Hydra node), coercing each value by the
  field's type hint and naming unknown fields and bad values. It imports nothing beyond the standard
  library, so the envs, the models and the planner use it too.
- ``compose`` (the CLIs, notebooks, experiments) composes a config with Hydra's compose API rather
  than ``@hydra.main``, so that it neither changes the working directory nor writes output folders.
  Hydra and OmegaConf are imported there only.
"""

from __future__ import annotations

import dataclasses
import importlib
import types
import typing
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from beliefjax.dataclass_config import SCALAR_KINDS, build, plain

__all__ = ["CONF_DIR", "SCHEMAS", "build", "compose", "env_from_config", "options", "register_schema", "structured",
           "to_container"]

CONF_DIR = Path(__file__).resolve().parent / "conf"

# The structured configs that YAML presets name as ``/schema/<key>``: the dataclass of each, and the
# fields the group's nodes carry besides it (an env node names its registry entry, a model node its
# type). They are imported when a composed config first names them, so composing point2d never
# imports MuJoCo. A new configuration class adds one line here; a new preset of one adds none.
SCHEMAS: dict[str, tuple[str, dict[str, type]]] = {
    "planner": ("beliefjax.planner.config:PlannerConfig", {}),
    "env/point2d": ("beliefjax.envs.point2d:Point2DConfig", {"name": str}),
    "env/acrobot": ("beliefjax.envs.acrobot:AcrobotConfig", {"name": str}),
    "env/hand": ("beliefjax.envs.hand:HandConfig", {"name": str}),
    "env/t42": ("beliefjax.envs.t42:T42Config", {"name": str}),
    "model/gp": ("beliefjax.models.gp:GPConfig", {"type": str}),
    "model/bnn": ("beliefjax.models.bnn:BNNConfig", {"type": str}),
    "model/classifier": ("beliefjax.models.classifier:ClassifierConfig", {"type": str}),
}


# --------------------------------------------------------------------------------------------------
# Structured configs for Hydra
# --------------------------------------------------------------------------------------------------
def structured(cls: type, extra: Mapping[str, type] | None = None) -> type:
    """A mutable dataclass that OmegaConf can type: ``cls``'s fields and defaults, plus ``extra`` fields.

    OmegaConf types scalars, ``Optional`` scalars, lists of scalars or of dataclasses, and nested
    dataclasses; tuples become lists. It cannot type lists of lists (the acrobot's obstacle boxes,
    the hand's ``b0_cov``) or unions of non-scalars: those fields are ``Any`` here, and ``build``
    coerces them when the config meets its dataclass.
    """
    if not extra and cls in _STRUCTURED:
        return _STRUCTURED[cls]
    hints = typing.get_type_hints(cls)
    fields = [(name, t, dataclasses.field(default=None if t is Any else dataclasses.MISSING))
              for name, t in (extra or {}).items()]
    for f in dataclasses.fields(cls):
        t = _omegaconf_type(hints[f.name])
        if f.default is not dataclasses.MISSING:
            default = _omegaconf_value(f.default)
        elif f.default_factory is not dataclasses.MISSING:
            default = _omegaconf_value(f.default_factory())
        else:
            default = dataclasses.MISSING
        if isinstance(default, (list, dict)) or dataclasses.is_dataclass(default):
            fields.append((f.name, t, dataclasses.field(default_factory=lambda d=default: _fresh(d))))
        else:
            fields.append((f.name, t, dataclasses.field(default=default)))
    node = dataclasses.make_dataclass(cls.__name__, fields)
    node.__module__ = cls.__module__
    if not extra:
        _STRUCTURED[cls] = node
    return node


_STRUCTURED: dict[type, type] = {}  # one structured class per nested dataclass (list elements must match)


def _omegaconf_type(hint: Any) -> Any:
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if hint in SCALAR_KINDS:
        return hint
    if origin in (typing.Union, types.UnionType):
        rest = [a for a in args if a is not type(None)]
        if len(rest) == 1 and rest[0] in SCALAR_KINDS and len(args) == 2:
            return typing.Optional[rest[0]]  # noqa: UP045 - OmegaConf reads typing.Optional, not X | None
        return Any  # OmegaConf has no unions beyond Optional of a scalar
    if origin in (tuple, list, Sequence):
        elems = set(a for a in args if a is not Ellipsis)
        if len(elems) == 1:
            (e,) = elems
            if e in SCALAR_KINDS:
                return list[e]
            if dataclasses.is_dataclass(e):
                return list[structured(e)]
        return Any  # lists of lists and mixed tuples are untyped (see ``structured``)
    if dataclasses.is_dataclass(hint) and isinstance(hint, type):
        return structured(hint)
    if origin in (dict, Mapping):
        return dict[str, Any]
    return Any


def _omegaconf_value(v: Any) -> Any:
    if dataclasses.is_dataclass(v) and not isinstance(v, type):
        return structured(type(v))(**{f.name: _omegaconf_value(getattr(v, f.name)) for f in dataclasses.fields(v)})
    if isinstance(v, (tuple, list)):
        return [_omegaconf_value(x) for x in v]
    if isinstance(v, Mapping):
        return {k: _omegaconf_value(x) for k, x in v.items()}
    return v


def _fresh(d: Any) -> Any:
    import copy

    return copy.deepcopy(d)


def register_schema(key: str) -> None:
    """Store the structured config ``/schema/<key>`` (see ``SCHEMAS``) in Hydra's ConfigStore."""
    from hydra.core.config_store import ConfigStore

    path, extra = SCHEMAS[key]
    module, name = path.split(":")
    cls = getattr(importlib.import_module(module), name)
    group, _, option = ("schema/" + key).rpartition("/")
    ConfigStore.instance().store(group=group, name=option, node=structured(cls, extra))


# --------------------------------------------------------------------------------------------------
# Composition (the faces)
# --------------------------------------------------------------------------------------------------
def options(group: str) -> list[str]:
    """The config names available in a group of ``beliefjax/conf`` (e.g. ``env``)."""
    return sorted(p.stem for p in (CONF_DIR / group).glob("*.yaml"))


def compose(config_name: str, overrides: Sequence[str] = (), config_dir: str | Path | None = None):
    """Compose ``config_name`` with Hydra-style ``overrides`` (``env=point2d seed=3 env.goal_radius=.1``).

    Returns an OmegaConf ``DictConfig``. Errors name the offending override and list the options of
    its group.
    """
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.errors import ConfigCompositionException, MissingConfigException, OverrideParseException
    from omegaconf.errors import OmegaConfBaseException

    for o in overrides:
        if "=" not in o:
            raise ValueError(f"override {o!r} is not of the form key=value")
        key, value = o.split("=", 1)
        group = key.lstrip("+~")
        if (CONF_DIR / group).is_dir() and "." not in group and value and value not in options(group):
            raise ValueError(f"unknown {group} {value!r}; available: {', '.join(options(group))}")
    cdir = str(Path(config_dir or CONF_DIR).resolve())
    registered: set[str] = set()
    while True:
        try:
            with initialize_config_dir(config_dir=cdir, version_base=None):
                return hydra_compose(config_name=config_name, overrides=list(overrides))
        except MissingConfigException as e:
            # A preset names a structured config that is not stored yet: store it and compose again.
            key = (e.missing_cfg_file or "").removeprefix("/").removeprefix("schema/")
            if key not in SCHEMAS or key in registered:
                raise ValueError(f"config {config_name!r} with overrides {list(overrides)}: {e}") from None
            register_schema(key)
            registered.add(key)
        except (ConfigCompositionException, OverrideParseException, OmegaConfBaseException) as e:
            why = f"{e}: {e.__cause__}" if e.__cause__ is not None else str(e)  # the cause names field and value
            raise ValueError(f"config {config_name!r} with overrides {list(overrides)}: {why}") from None


def to_container(cfg: Any) -> dict[str, Any]:
    """The resolved config as plain Python data (saved next to every result)."""
    from omegaconf import OmegaConf

    return OmegaConf.to_container(cfg, resolve=True)  # type: ignore[return-value]


def env_from_config(env_cfg: Any):
    """Build the env named by ``env_cfg.name`` with the remaining fields as overrides."""
    from beliefjax.envs import make

    d = dict(plain(env_cfg))
    if "name" not in d:
        raise ValueError(f"env config has no 'name' field: {d}")
    return make(d.pop("name"), **d)

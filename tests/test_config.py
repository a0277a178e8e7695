"""One source of defaults: the YAML presets against the Python ones, and the builder's coercion and errors."""

import dataclasses

import pytest
import yaml
from beliefjax.envs.point2d import Corridor, Point2DConfig

import beliefjax
from beliefjax.config import CONF_DIR, build, compose, env_from_config, options
from beliefjax.planner import PlannerConfig, from_dict

# Presets that are not a registry entry at its defaults: preset -> (registry name it builds, the factory and
# overrides it equals). env=acrobot is Table 1's acrobot (the sparse_rrt constants, durations, the state
# ball of radius 2) under the registry name "acrobot", env=acrobot_swingup the same with the reference
# code's tip goal; env=acrobot_book is beliefjax.make("acrobot").
DERIVED_ENVS = {
    "acrobot": ("acrobot", "acrobot_sparse_rrt", dict(max_action_steps=5, goal_metric="state", goal_radius=2.0)),
    "acrobot_swingup": ("acrobot", "acrobot_sparse_rrt", dict(max_action_steps=5, goal_metric="tip", goal_radius=2.0)),
    "acrobot_book": ("acrobot", "acrobot", {}),
}


@pytest.mark.parametrize("name", options("env"))
def test_every_env_preset_composes_to_the_factorys_config(name):
    node = compose("collect", [f"env={name}"]).env
    registry, factory, overrides = DERIVED_ENVS.get(name, (name, name, {}))
    assert node.name == registry
    assert env_from_config(node).config == beliefjax.make(factory, **overrides).config


@pytest.mark.parametrize("algorithm", options("planner"))
def test_every_planner_preset_composes_to_the_python_preset(algorithm):
    cfg = from_dict(compose("plan", [f"planner={algorithm}"]).planner)
    # the YAML presets plan to point2d's 0.08; the plan CLI adds point2d's planning preset (K) on top
    system = yaml.safe_load((CONF_DIR / "planning" / "point2d.yaml").read_text())["planner"]
    assert cfg == PlannerConfig.preset(algorithm, goal_radius=0.08, **system)


def test_composed_overrides_are_typed():
    c = compose("plan", ["env=point2d_authors", "env.goal_radius=1", "planner=standard", "planner.delta=0.95"])
    assert c.env.goal_radius == 1.0 and isinstance(c.env.goal_radius, float)
    env = env_from_config(c.env)
    assert env.config.goal_radius == 1.0 and env.config.preset == "authors"
    assert from_dict(c.planner).delta == 0.95
    with pytest.raises(ValueError, match="env.bogus"):
        compose("plan", ["env.bogus=1"])
    with pytest.raises(ValueError, match="goal_radius"):
        compose("plan", ["env.goal_radius=abc"])
    with pytest.raises(ValueError, match="particles"):
        compose("plan", ["planner.particles=1.5"])


@dataclasses.dataclass(frozen=True)
class _Inner:
    a: float
    b: int = 1


@dataclasses.dataclass(frozen=True)
class _Outer:
    x: float = 0.5
    n: int = 2
    opt: float | None = None
    pair: tuple[float, float] = (0.0, 1.0)
    boxes: tuple[tuple[float, ...], ...] = ()
    inner: tuple[_Inner, ...] = ()
    one: _Inner = _Inner(0.0)
    flag: bool = False


def test_build_coerces_by_type_hint():
    c = build(_Outer, dict(x=1, opt=2, pair=[3, 4], boxes=[[1, 2], [3]], inner=[{"a": 1}, [2, 3]], one={"a": 5}),
              what="test")
    assert c == _Outer(1.0, 2, 2.0, (3.0, 4.0), ((1.0, 2.0), (3.0,)), (_Inner(1.0), _Inner(2.0, 3)), _Inner(5.0))
    assert isinstance(c.x, float) and isinstance(c.pair, tuple) and isinstance(c.inner[1].a, float)
    assert build(_Outer, dict(opt=None), what="test").opt is None
    assert build(_Outer, dict(n=5), what="test", base=_Outer(x=2.0)) == _Outer(x=2.0, n=5)
    assert build(_Outer, dict(name="ignored"), what="test", ignore=("name",)) == _Outer()


@pytest.mark.parametrize("overrides, match", [
    (dict(y=1), r"unknown test config field\(s\) \['y'\]"),
    (dict(inner=[{"a": 1, "c": 2}]), r"unknown test config field\(s\) \['inner\[0\].c'\]"),
    (dict(inner=[{"b": 2}]), r"test config: inner\[0\] = \{'b': 2\} lacks field\(s\) \['a'\]"),
    (dict(x="big"), r"test config: x = 'big' must be a number"),
    (dict(n=1.5), r"test config: n = 1.5 must be an integer"),
    (dict(flag=1), r"test config: flag = 1 must be a bool"),
    (dict(pair=[1, 2, 3]), r"test config: pair = \[1, 2, 3\] must have 2 entries"),
    (dict(boxes=5), r"test config: boxes = 5 must be a list"),
    (dict(opt="x"), r"test config: opt = 'x' must be a number"),
])
def test_build_names_unknown_fields_and_bad_values(overrides, match):
    with pytest.raises(ValueError, match=match):
        build(_Outer, overrides, what="test")


def test_env_factories_use_the_builder():
    env = beliefjax.make("point2d", corridors=[(-1, 1, 0.01, 0.5)], start_mean=[0, 0])
    assert env.config.corridors == (Corridor(-1.0, 1.0, 0.01, 0.5),) and env.config.start_mean == (0.0, 0.0)
    assert env.config == dataclasses.replace(Point2DConfig(), corridors=env.config.corridors, start_mean=(0.0, 0.0))
    with pytest.raises(ValueError, match=r"point2d config: goal_radius = 'x' must be a number"):
        beliefjax.make("point2d", goal_radius="x")
    with pytest.raises(ValueError, match=r"acrobot config: obstacles\[0\] = \[1, 2\] must have 4 entries"):
        beliefjax.make("acrobot", obstacles=[[1, 2]])

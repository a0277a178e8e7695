"""The real T42 env (envs/t42): its actions, start belief, workspace and validity, its refusal to
simulate (no true system: a real hand is needed), its Hydra config, and the importing=t42 preset's
datasets labelled env=t42 so that train and the planner read them as that env's."""

from __future__ import annotations

import json
import pickle

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from beliefjax.envs.t42 import ACTIONS, NO_HAND, T42Config

from beliefjax import data, make
from beliefjax.config import compose, env_from_config, to_container
from beliefjax.importer import main as import_main
from beliefjax.rollout import rollout
from beliefjax.train import _reference_env


@pytest.fixture(scope="module")
def env():
    return make("t42")


def test_sizes_and_actions(env):
    p = env.default_params()
    space = env.action_space(p)
    assert (env.state_dim, env.goal_dim, space.dim, space.num_actions) == (4, 2, 2, 9)
    assert sorted(map(tuple, np.asarray(space.actions).tolist())) == sorted(ACTIONS)
    np.testing.assert_array_equal(np.asarray(space.low), [-1.5, -1.5])
    assert not env.simulated and not env.has_success_probability
    assert env.dominance_scale == (1.0, 1.0, 0.1, 0.1)
    # the importer preset's action_set is the env's action list
    c = to_container(compose("importer", ["importing=t42", "source=a", "out=b"]))
    assert sorted(map(tuple, c["action_set"])) == sorted(ACTIONS) and c["env"]["name"] == "t42"


def test_start_belief_matches_b0(env):
    p = env.default_params()
    x = np.asarray(env.initial_belief(p, 20_000, key=jax.random.key(0)).particles, np.float64)
    mean, cov = np.asarray(env.config.b0_mean), np.asarray(env.config.b0_cov)
    sd = np.sqrt(np.diag(cov))
    # sample mean within 5 standard errors, sample sd within 5 % (20,000 draws: se of sd about 0.5 %)
    assert np.all(np.abs(x.mean(0) - mean) < 5 * sd / np.sqrt(len(x)))
    np.testing.assert_allclose(x.std(0), sd, rtol=0.05)
    np.testing.assert_allclose(np.corrcoef(x, rowvar=False), cov / np.outer(sd, sd), atol=0.03)
    s0 = env.init_state(p, key=jax.random.key(1))
    assert s0.shape == (4,) and bool(jnp.all(jnp.isfinite(s0)))


def test_start_belief_from_a_manifest(tmp_path):
    mean, cov = [1.0, 100.0, 80.0, -100.0], np.diag([4.0, 9.0, 100.0, 25.0]).tolist()
    (tmp_path / "manifest.json").write_text(json.dumps(dict(start_belief=dict(mean=mean, cov=cov, episodes=6))))
    p = make("t42", start_belief=str(tmp_path)).default_params()
    np.testing.assert_allclose(np.asarray(p.b0_mean), mean)
    np.testing.assert_allclose(np.asarray(p.b0_cov), cov)
    with pytest.raises(ValueError, match="has no manifest.json"):
        make("t42", start_belief=str(tmp_path / "none")).default_params()
    (tmp_path / "manifest.json").write_text(json.dumps(dict(start_belief=None)))
    with pytest.raises(ValueError, match="records no start_belief"):
        make("t42", start_belief=str(tmp_path)).default_params()


def test_validity_box_loads_obstacles():
    env = make("t42", obstacles=[[40.0, 100.0, 3.0]])
    p = env.default_params()
    ok = lambda *x: bool(env.is_valid(p, jnp.asarray(x, jnp.float32)))  # noqa: E731
    assert ok(24.0, 106.0, 85.0, -112.0)
    assert not ok(-50.0, 106.0, 85.0, -112.0)  # left of the box
    assert not ok(24.0, 130.0, 85.0, -112.0)  # above it
    assert not ok(24.0, 106.0, 281.0, -112.0) and not ok(24.0, 106.0, 85.0, -281.0)  # a servo past load_max
    assert not ok(41.0, 101.0, 85.0, -112.0)  # inside the obstacle
    assert bool(env.in_goal(p, jnp.asarray([42.0, 97.0, 0.0, 0.0]))) and not bool(env.in_goal(p, jnp.zeros(4)))


def test_fit_workspace_occupancy(env):
    rng = np.random.default_rng(0)
    held = np.c_[rng.uniform(0, 20, (4000, 2)) + [10.0, 95.0], np.zeros((4000, 2))]
    p = env.fit_workspace(env.default_params(), held, cell=1.0, min_count=2, grow=2)
    inside = lambda x, y: bool(env.in_workspace(p, jnp.asarray([x, y], jnp.float32)))  # noqa: E731
    assert inside(20.0, 105.0) and inside(9.0, 94.0)  # within the grown grid
    assert not inside(50.0, 105.0) and not inside(20.0, 120.0)  # in the box, but never held there


def test_no_true_system(env):
    p = env.default_params()
    with pytest.raises(NotImplementedError, match="a real hand is needed"):
        env.step(p, jnp.zeros(4), jnp.ones(2), key=jax.random.key(0))
    with pytest.raises(ValueError, match=r"env 't42' has no true system .*a real hand is needed"):
        rollout(env, np.ones((3, 2)), key=jax.random.key(0), num_rollouts=2)
    assert "a real hand is needed" in NO_HAND


def test_config_and_overrides():
    c = compose("plan", ["env=t42", "env.goal_radius=3", "env.goal_center=[40,100]"])
    env = env_from_config(c.env)
    assert env.name == "t42" and env.config.goal_radius == 3.0 and env.config.goal_center == (40.0, 100.0)
    with pytest.raises(ValueError, match="unknown t42 config field"):
        make("t42", goal_radiuss=3.0)
    with pytest.raises(ValueError, match="goal_center .* lies outside the workspace box"):
        T42Config(goal_center=(200.0, 100.0))
    with pytest.raises(ValueError, match="b0_cov must be symmetric positive definite"):
        T42Config(b0_cov=((1.0, 0, 0, 0), (0, 1.0, 0, 0), (0, 0, -1.0, 0), (0, 0, 0, 1.0)))


def _paths(rng):
    """[action_seq, test_paths, object, success] of three short paths of their layout (13 columns)."""
    seqs, runs = [], []
    for t in (9, 7, 6):
        seqs.append(np.array(ACTIONS, float)[rng.integers(1, 9, t)])
        s = np.zeros((t - 1, 13))
        s[:, :2] = [24.0, 106.0] + np.cumsum(rng.normal(0, 0.3, (t - 1, 2)), 0)
        s[:, 11:] = np.round([85.0, -112.0] + np.cumsum(rng.normal(0, 2, (t - 1, 2)), 0))
        runs.append(s)
    return [seqs, runs, "cyl35", [True, True, True]]


def test_preset_labels_env_t42(tmp_path, capsys):
    f = tmp_path / "testpaths_cyl35_d_v0.pkl"
    f.write_bytes(pickle.dumps(_paths(np.random.default_rng(0)), protocol=2))
    assert import_main(["importing=t42", f"source={f}", f"out={tmp_path / 'out'}"]) == 0
    assert "of t42 into" in capsys.readouterr().out
    manifest = data.read_manifest(tmp_path / "out")
    assert manifest["env"] == "t42"
    b = data.load(tmp_path / "out", env="t42")
    assert b.x.shape == (16, 4)  # paths of 8, 6 and 5 states
    # train's analytic reference (for a collected dataset's manifest): none for an env without a simulator,
    # whose step raises, though its observation is its state as point2d's is
    assert _reference_env(dict(env="t42", collect=dict(env_config={}))) is None
    assert _reference_env(dict(env="point2d", collect=dict(env_config={}))) is not None

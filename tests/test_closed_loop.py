"""Closed-loop replanning: the particle filter's update, and one closed-loop run on point2d."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import beliefjax
from beliefjax.closed_loop import ClosedLoopConfig, filter_update, run
from beliefjax.models import EnvTransitionModel, EnvValidityModel
from beliefjax.models.base import BeliefModel
from beliefjax.planner import PlannerConfig


def test_filter_update_is_bayes_with_systematic_resampling():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(20_000, 2)).astype(np.float32)  # prior N(0, I)
    z, sd = np.array([1.0, -0.5], np.float32), np.array([0.5, 0.5], np.float32)
    b, ess = filter_update(jnp.asarray(x), jnp.asarray(z), jnp.asarray(sd), key=jax.random.key(0))
    post = np.asarray(b.particles)
    # conjugate posterior: mean z / (1 + sd^2), variance sd^2 / (1 + sd^2)
    np.testing.assert_allclose(post.mean(0), z / 1.25, atol=0.02)
    np.testing.assert_allclose(post.var(0), 0.25 / 1.25, rtol=0.05)
    w = np.exp(-0.5 * np.sum(((z - x) / sd) ** 2, -1))
    w /= w.sum()
    np.testing.assert_allclose(float(ess), 1.0 / np.sum(w**2), rtol=1e-3)
    # every output particle is one of the inputs, and systematic resampling copies particle i
    # floor(M w_i) or ceil(M w_i) times
    idx = np.unique(post, axis=0, return_counts=True)[1]
    assert idx.sum() == len(x)
    counts = np.array([np.sum(np.all(post == xi, axis=1)) for xi in x[np.argsort(-w)[:20]]])
    expect = len(x) * np.sort(w)[::-1][:20]
    assert np.all(np.abs(counts - expect) <= 1.0 + 1e-6)


def test_filter_update_ignores_non_finite_and_keeps_a_belief_without_weight():
    x = jnp.asarray([[0.0, 0.0], [np.nan, 0.0], [1.0, 1.0]])
    b, ess = filter_update(x, jnp.asarray([0.0, 0.0]), jnp.asarray([0.1, 0.1]), key=jax.random.key(1))
    assert np.all(np.isfinite(np.asarray(b.particles)))  # the NaN particle got no weight
    allnan = jnp.full((3, 2), jnp.nan)
    b2, ess2 = filter_update(allnan, jnp.zeros(2), jnp.ones(2), key=jax.random.key(1))
    assert float(ess2) == 0.0 and np.all(np.isnan(np.asarray(b2.particles)))
    # far from every particle: the weights do not underflow to nothing (log space)
    b3, ess3 = filter_update(x[::2], jnp.asarray([40.0, 40.0]), jnp.asarray([0.01, 0.01]), key=jax.random.key(2))
    np.testing.assert_array_equal(np.asarray(b3.particles), [[1.0, 1.0], [1.0, 1.0]])
    assert float(ess3) == pytest.approx(1.0)


@pytest.fixture(scope="module")
def point2d():
    env = beliefjax.make("point2d")
    params = env.default_params()
    model = BeliefModel(EnvTransitionModel(env, num_moment_samples=16), EnvValidityModel(env), params, params)
    return env, params, model


def test_closed_loop_run_on_point2d(point2d):
    env, params, model = point2d
    cfg = PlannerConfig.preset("standard", goal_radius=0.08, time_limit=1.0, batch=6)
    loop = ClosedLoopConfig(execute=4, max_steps=60, observation_sd=0.01, replan_time_limit=0.3)
    runs = [run(model, env, cfg, loop, key=jax.random.key(k), params=params, reach_radius=0.1) for k in (2, 5)]
    a = max(runs, key=lambda r: len(r.plans))
    b = run(model, env, cfg, loop, key=jax.random.key(2 if a is runs[0] else 5), params=params, reach_radius=0.1)
    assert a.outcome in ("reached", "failed", "max_steps", "plan_ended")
    t = len(a.actions)
    assert a.states.shape == (t + 1, 2) and a.observations.shape == (t, 2) and a.beliefs.shape[0] == t + 1
    # a replan after every `execute` actions while the run goes on
    assert len(a.plans) >= 2 and [p["step"] for p in a.plans] == list(range(0, t, 4))[: len(a.plans)]
    if a.outcome != "failed":
        assert len(a.plans) == -(-t // 4)
    # the true system is replayed exactly: the same key gives the same states and actions
    np.testing.assert_array_equal(a.states, b.states)
    np.testing.assert_array_equal(a.actions, b.actions)
    # the filter (420 particles of its own for STANDARD) stays within a few observation sd of the truth
    assert a.beliefs.shape[1] == 420
    err = np.abs(a.beliefs[1:].mean(1) - a.states[1:])
    assert np.all(err < 0.03), err.max()
    # open loop (execute >= max_steps): one plan, executed as planned from the same start
    blind = run(model, env, cfg, ClosedLoopConfig(execute=60, max_steps=60), key=jax.random.key(2 if a is runs[0]
                                                                                                else 5),
                params=params, reach_radius=0.1)
    assert len(blind.plans) == 1 and len(blind.actions) <= blind.plans[0]["actions"]
    np.testing.assert_array_equal(blind.states[0], a.states[0])
    np.testing.assert_array_equal(blind.actions[:4], a.actions[:4])  # the same first plan
    if a.reached:
        assert np.linalg.norm(a.states[-1] - np.asarray(env.goal(params).center)) <= 0.1


def test_closed_loop_config_errors():
    with pytest.raises(ValueError, match="execute = 0"):
        ClosedLoopConfig(execute=0)
    with pytest.raises(ValueError, match="observation_sd"):
        ClosedLoopConfig(observation_sd=0.0)
    with pytest.raises(ValueError, match="replan_time_limit"):
        ClosedLoopConfig(replan_time_limit=-1.0)


def test_experiment_resumes_its_runs_and_refuses_another_config(tmp_path, capsys):
    from experiments import closed_loop as experiment

    args = ["planner=standard", "runs=2", "time_limit=1.0", "loop.replan_time_limit=0.2", "loop.max_steps=12",
            "progress=false", f"out={tmp_path}"]
    assert experiment.main(args) == 0
    files = sorted((tmp_path / "runs").glob("run_*.json"))
    assert len(files) == 2 and (tmp_path / "summary.json").is_file() and (tmp_path / "closed_loop.png").is_file()
    stamps = [f.stat().st_mtime_ns for f in files]
    summary = (tmp_path / "summary.json").read_text()
    assert experiment.main(args) == 0  # the same config: both runs resumed, none re-run
    assert [f.stat().st_mtime_ns for f in files] == stamps and (tmp_path / "summary.json").read_text() == summary
    config = (tmp_path / "config.yaml").read_text()
    assert experiment.main([*args, "seed=5"]) == 2  # another config in the same out: refused, nothing changed
    assert "made with another config" in capsys.readouterr().err
    assert [f.stat().st_mtime_ns for f in files] == stamps and (tmp_path / "config.yaml").read_text() == config

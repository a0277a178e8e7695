"""Alg. 1 particle propagation and the mean-shift goal overlap."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from sklearn.cluster import MeanShift

import beliefjax
from beliefjax.belief import (
    duplicate_survivors,
    goal_fraction,
    goal_overlap,
    mean_shift_mode,
    propagate,
    propagate_sequence,
)
from beliefjax.env import Goal
from beliefjax.models import BeliefModel, EnvTransitionModel, EnvValidityModel
from beliefjax.types import Belief


def _env(p_success=0.6, sigma=0.05):
    # One corridor over the whole middle of the map: every particle there fails with 1 - p_success.
    return beliefjax.make("point2d", corridors=[dict(y_low=-1.0, y_high=1.0, sigma=sigma, p_success=p_success)])


def _model(env):
    params = env.default_params()
    return BeliefModel(EnvTransitionModel(env), EnvValidityModel(env), params, params), params


def _reference_propagate(model, env, params, particles, u, key):
    """Alg. 1 written as a plain per-particle Python loop (numpy), with the same key derivation."""
    k_valid, k_dup, k_model, k_dup_env = jax.random.split(key, 4)
    m = len(particles)
    kv, kd, km, kde = (jax.random.split(k, m) for k in (k_valid, k_dup, k_model, k_dup_env))
    survivors, failed = [], []
    for i in range(m):
        p_s = float(model.validity.p_success(model.validity_params, jnp.asarray(particles[i]), u))
        r = float(jax.random.uniform(kv[i]))
        (failed if r > p_s else survivors).append(i)
    x = particles.copy()
    for i in failed:
        if survivors:
            x[i] = particles[survivors[min(int(math.floor(float(jax.random.uniform(kd[i])) * len(survivors))),
                                           len(survivors) - 1)]]
    nxt = np.stack([np.asarray(model.transition.sample_next(model.transition_params, jnp.asarray(x[i]), u,
                                                            key=km[i], particle=i)) for i in range(m)])
    ok = [bool(env.is_valid(params, jnp.asarray(nxt[i]))) for i in range(m)]
    good = [i for i in range(m) if ok[i]]
    out = nxt.copy()
    for i in range(m):
        if not ok[i] and good:
            out[i] = nxt[good[min(int(math.floor(float(jax.random.uniform(kde[i])) * len(good))), len(good) - 1)]]
    p_valid = (1 - len(failed) / m) * (len(good) / m)
    return out, p_valid, len(failed), m - len(good)


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_batched_propagation_equals_per_particle_loop(seed):
    env = _env(p_success=0.6, sigma=0.05)
    model, params = _model(env)
    # 8 particles near the bottom edge, pushed down: classifier failures and leaving the workspace.
    rng = np.random.default_rng(seed)
    particles = np.stack([rng.uniform(-0.5, 0.5, 8), rng.uniform(-0.99, -0.85, 8)], 1).astype(np.float32)
    u = jnp.array([0.0, -1.0])
    key = jax.random.key(seed)
    fn = jax.jit(lambda b, k: propagate(model, b, u, key=k, env=env, env_params=params))
    got, p_valid = fn(Belief(jnp.asarray(particles)), key)
    want, want_pv, n_fail, n_geom = _reference_propagate(model, env, params, particles, u, key)
    np.testing.assert_allclose(np.asarray(got.particles), want, rtol=5e-4, atol=1e-6)
    assert float(p_valid) == pytest.approx(want_pv, abs=1e-6)
    assert n_fail + n_geom > 0  # the case exercises replacement


def test_propagate_sequence_equals_the_per_particle_loop_step_by_step():
    """Alg. 1 along 5 actions in one scan against the per-particle loop applied 5 times (keys split per step)."""
    env = _env(p_success=0.6, sigma=0.05)
    model, params = _model(env)
    rng = np.random.default_rng(7)
    particles = np.stack([rng.uniform(-0.5, 0.5, 8), rng.uniform(-0.95, -0.8, 8)], 1).astype(np.float32)
    us = jnp.array([[0.0, -1.0], [1.0, 0.0], [0.0, -1.0], [-1.0, 0.0], [0.0, 1.0]])
    key = jax.random.key(3)
    xs, pvs = jax.jit(lambda b, k: propagate_sequence(model, b, us, key=k, env=env, env_params=params))(
        Belief(jnp.asarray(particles)), key)
    assert xs.shape == (5, 8, 2) and pvs.shape == (5,)
    x, pv = particles, 1.0
    for t, k in enumerate(jax.random.split(key, 5)):
        x, p, _, _ = _reference_propagate(model, env, params, x.astype(np.float32), us[t], k)
        pv *= p
        np.testing.assert_allclose(np.asarray(xs[t]), x, rtol=5e-4, atol=1e-5)
        assert float(pvs[t]) == pytest.approx(pv, abs=1e-5)
    assert float(pvs[-1]) < 1.0  # failures happened along the way


def test_all_particles_fail_gives_zero():
    env = _env(p_success=0.0)
    model, params = _model(env)
    b = Belief(jnp.zeros((16, 2)))
    nxt, p_valid = propagate(model, b, jnp.array([1.0, 0.0]), key=jax.random.key(0))
    assert float(p_valid) == 0.0
    assert nxt.particles.shape == (16, 2) and bool(jnp.all(jnp.isfinite(nxt.particles)))


def test_p_valid_matches_classifier_probability():
    p, m, reps = 0.8, 64, 2000
    env = _env(p_success=p, sigma=0.0)
    model, params = _model(env)
    b = Belief(jnp.zeros((m, 2)))
    u = jnp.array([1.0, 0.0])
    keys = jax.random.split(jax.random.key(7), reps)
    pv = np.asarray(jax.jit(jax.vmap(lambda k: propagate(model, b, u, key=k)[1]))(keys))
    # Each p_valid is Binomial(m, p) / m: check its mean and variance with sample-count tolerances.
    se_mean = math.sqrt(p * (1 - p) / (m * reps))
    assert abs(pv.mean() - p) < 4 * se_mean
    var = p * (1 - p) / m
    assert abs(pv.var() - var) < 4 * var * math.sqrt(2 / reps)
    # Thresholded (STANDARD): 0.8 >= 0.5 always survives, 0.3 never.
    assert float(propagate(model, b, u, key=keys[0], validity_threshold=0.5)[1]) == 1.0
    model_low, _ = _model(_env(p_success=0.3))
    assert float(propagate(model_low, b, u, key=keys[0], validity_threshold=0.5)[1]) == 0.0


def test_geometric_validity_counts_particles_leaving_the_workspace():
    env = beliefjax.make("point2d", corridors=[])  # no noise, no classifier failure anywhere
    model, params = _model(env)
    # Half the particles one step from the bottom edge: moving down takes them out.
    x = jnp.array([[0.0, -0.95]] * 8 + [[0.0, 0.0]] * 8)
    nxt, p_valid = propagate(model, Belief(x), jnp.array([0.0, -1.0]), key=jax.random.key(0), env=env,
                             env_params=params)
    assert float(p_valid) == pytest.approx(0.5)
    assert bool(jnp.all(jax.vmap(lambda xi: env.is_valid(params, xi))(nxt.particles)))


def test_duplicate_survivors_copies_only_survivors():
    x = jnp.arange(10.0)[:, None]
    survive = jnp.array([True, False, False, True, False, True, False, False, False, False])
    r = jax.random.uniform(jax.random.key(0), (10,))
    out = np.asarray(duplicate_survivors(x, survive, r))[:, 0]
    assert set(out.tolist()) <= {0.0, 3.0, 5.0}
    assert out[0] == 0 and out[3] == 3 and out[5] == 5


def test_mean_shift_finds_heavier_mode_of_bimodal_mixture():
    rng = np.random.default_rng(0)
    heavy = rng.normal([0.0, 0.0], 0.05, (650, 2))
    light = rng.normal([0.6, 0.6], 0.05, (350, 2))
    pts = np.concatenate([light, heavy]).astype(np.float32)  # the light mode first: index order must not matter
    mode, _ = mean_shift_mode(jnp.asarray(pts), bandwidth=0.1, iterations=50)
    ref = MeanShift(bandwidth=0.1).fit(pts).cluster_centers_[0]  # scikit-learn: centres sorted by support
    assert np.linalg.norm(np.asarray(mode) - ref) < 0.02
    assert np.linalg.norm(np.asarray(mode)) < 0.02
    # The overlap counts the heavy cluster, not the particles around the (empty) mean.
    r = 0.1
    p_success = float(goal_overlap(jnp.asarray(pts), r, iterations=50))
    want = np.mean(np.sum((pts - np.asarray(mode)) ** 2, 1) <= r**2)
    assert p_success == pytest.approx(want, abs=1e-6)
    assert 0.5 < p_success < 0.65
    # Around the mean of all particles almost nothing lies within r.
    assert float(goal_fraction(jnp.asarray(pts), Goal(jnp.asarray(pts.mean(0)), jnp.asarray(r)))) < 0.05


def test_goal_fraction_matches_numpy():
    rng = np.random.default_rng(1)
    pts = rng.normal(0.0, 0.1, (500, 3)).astype(np.float32)
    c, r = np.array([0.05, -0.02], np.float32), 0.08
    got = float(goal_fraction(jnp.asarray(pts), Goal(jnp.asarray(c), jnp.asarray(r)), goal_dim=2))
    assert got == pytest.approx(np.mean(np.sum((pts[:, :2] - c) ** 2, 1) <= r * r), abs=1e-6)

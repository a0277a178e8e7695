"""The acrobot's side of the search: its candidate sampler (``sample_action``) and heuristic options."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import beliefjax


def _draw(env, n=2000):
    p = env.default_params()
    return np.asarray(jax.vmap(lambda k: env.sample_action(p, key=k))(jax.random.split(jax.random.key(0), n))), p


def test_default_sampler_is_the_uniform_box():
    env = beliefjax.make("acrobot_sparse_rrt", max_action_steps=5)
    u, p = _draw(env, 64)
    space = env.action_space(p)
    ref = np.asarray(jax.vmap(lambda k: space.sample(key=k))(jax.random.split(jax.random.key(0), 64)))
    assert np.array_equal(u, ref)  # bit-identical to ActionSpace.sample: fraction 0 changes nothing


@pytest.mark.parametrize("fraction", [1.0, 0.75])
def test_noiseless_candidate_fraction(fraction):
    env = beliefjax.make("acrobot_sparse_rrt", max_action_steps=5, noiseless_candidate_fraction=fraction)
    u, p = _draw(env)
    lim = float(p.noise_threshold * p.tau_max)  # 2 N m
    quiet = np.abs(u[:, 0]) <= lim
    assert np.all(np.abs(u[:, 0]) <= float(p.tau_max))
    # uniform box draws are quiet half the time: the expected quiet share is f + (1 - f) / 2
    assert quiet.mean() == pytest.approx(fraction + (1 - fraction) / 2, abs=0.04)
    steps = np.asarray(jax.vmap(env.action_steps)(jnp.asarray(u)))
    assert set(np.unique(steps)) == {1, 2, 3, 4, 5}


def test_heuristic_options():
    tip = beliefjax.make("acrobot")
    gd = beliefjax.make("acrobot", heuristic="goal_distance")
    p = tip.default_params()
    x = jnp.array([3 * np.pi - 0.3, 0.1, 0.5, -0.2])
    assert float(gd.heuristic(p, x, p.goal)) == pytest.approx(float(gd.goal_distance(p, x)), rel=1e-6)
    assert float(tip.heuristic(p, jnp.array([np.pi, 0.0, 3.0, 1.0]), p.goal)) == pytest.approx(0.0, abs=1e-5)
    with pytest.raises(ValueError, match="heuristic"):
        beliefjax.make("acrobot", heuristic="energy")
    with pytest.raises(ValueError, match="noiseless_candidate_fraction"):
        beliefjax.make("acrobot", noiseless_candidate_fraction=1.5)


def test_one_quadrature_point_is_exact_for_noiseless_torques():
    """Table 1 gives ROBUST (noiseless candidates only) quadrature_points = 1: for a torque within the
    noiseless range every point is the same simulated step, so p_s is the same 0/1 as with 8 points
    (and both models' candidate means agree); a noisy torque is where the points matter."""
    q8 = beliefjax.make("acrobot_sparse_rrt", max_action_steps=5, noiseless_candidate_fraction=1.0)
    q1 = beliefjax.make("acrobot_sparse_rrt", max_action_steps=5, noiseless_candidate_fraction=1.0,
                        quadrature_points=1)
    p8, p1 = q8.default_params(), q1.default_params()
    rng = np.random.default_rng(0)
    n = 512
    x = jnp.asarray(np.c_[rng.uniform(-np.pi, np.pi, (n, 2)), rng.uniform(-4, 4, (n, 2))], jnp.float32)
    u, _ = _draw(q8, n)
    ps8 = np.asarray(jax.vmap(lambda a, b: q8.success_probability(p8, a, b))(x, jnp.asarray(u)))
    ps1 = np.asarray(jax.vmap(lambda a, b: q1.success_probability(p1, a, b))(x, jnp.asarray(u)))
    assert 0.05 < ps8.mean() < 0.95  # both outcomes occur among these states
    assert set(np.unique(ps8)) <= {0.0, 1.0}
    np.testing.assert_array_equal(ps1, ps8)
    noisy = jnp.array([3.5, 3.0])
    s8 = np.asarray(jax.vmap(lambda a: q8.success_probability(p8, a, noisy))(x))
    assert np.any((s8 > 0) & (s8 < 1))  # with noise the 8 points give fractions, one point cannot

"""Sampled control durations of the acrobot (``max_action_steps``): an action (torque, k) is k env steps."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import beliefjax


def test_duration_is_k_steps_of_the_held_torque():
    one = beliefjax.make("acrobot")
    many = beliefjax.make("acrobot", max_action_steps=5)
    p1, p5 = one.default_params(), many.default_params()
    s = jnp.array([0.3, -0.2, 0.5, -0.4])
    key = jax.random.key(3)
    # jitted once each (the same functions, without op-by-op dispatch of every integrator step)
    step1 = jax.jit(lambda x, u: one.step(p1, x, u, key=key))
    step5 = jax.jit(lambda x, u: many.step(p5, x, u, key=key))
    for k in range(1, 6):
        for tau in (0.3, -0.45):  # below the noise threshold: no noise, so k single steps are the reference
            x = s
            for _ in range(k):
                x, failed = step1(x, jnp.array([tau]))
                assert not bool(failed)
            # any duration value that rounds to k gives k steps
            for d in (k - 0.49, k, k + 0.49):
                y, failed = step5(s, jnp.array([tau, d]))
                assert not bool(failed)
                np.testing.assert_allclose(np.asarray(y), np.asarray(x), rtol=1e-5, atol=1e-5)


def test_action_box_and_one_step_default():
    env = beliefjax.make("acrobot", max_action_steps=4, tau_max=2.0)
    space = env.action_space(env.default_params())
    np.testing.assert_allclose(np.asarray(space.low), [-2.0, 0.5])
    np.testing.assert_allclose(np.asarray(space.high), [2.0, 4.5])
    draws = jax.vmap(lambda k: space.sample(key=k))(jax.random.split(jax.random.key(0), 4000))
    steps = np.asarray(jax.vmap(env.action_steps)(draws))
    counts = np.bincount(steps, minlength=5)[1:]
    assert counts.sum() == 4000 and np.all(np.abs(counts / 4000 - 0.25) < 0.03)  # uniform over 1..4
    assert beliefjax.make("acrobot").action_space(beliefjax.make("acrobot").default_params()).dim == 1
    with pytest.raises(ValueError, match="max_action_steps"):
        beliefjax.make("acrobot", max_action_steps=0)


def test_success_probability_counts_the_whole_duration():
    # swinging towards the right-hand obstacle: one step is safe, five steps hit it
    env = beliefjax.make("acrobot", max_action_steps=5)
    p = env.default_params()
    s = jnp.array([1.0, 0.0, 2.0, 0.0])
    short = float(env.success_probability(p, s, jnp.array([0.2, 1.0])))
    long = float(env.success_probability(p, s, jnp.array([0.2, 5.0])))
    _, f1 = env.step(p, s, jnp.array([0.2, 1.0]), key=jax.random.key(0))
    _, f5 = env.step(p, s, jnp.array([0.2, 5.0]), key=jax.random.key(0))
    assert short == float(~f1) and long == float(~f5)
    assert short == 1.0 and long == 0.0

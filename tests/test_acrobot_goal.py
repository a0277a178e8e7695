"""The acrobot's goal tests: the reference code's tip distance ("tip") and the state ball ("state")."""

import math

import jax.numpy as jnp
import numpy as np
import pytest
from beliefjax.envs.acrobot import TIP_SCALE, unit_tip

import beliefjax
from beliefjax.belief import Goal, goal_fraction


def _tip_env(**kw):
    return beliefjax.make("acrobot", goal_metric="tip", goal_radius=2.0, **kw)


def _upright_offset(d):
    """theta1 offset from the upright (theta2 = 0) that puts the tip d link lengths from the upright tip."""
    return 2 * math.asin(d / 4)


@pytest.mark.parametrize("k", [-2, -1, 0, 1, 3])
def test_tip_goal_in_and_out(k):
    env = _tip_env()
    p = env.default_params()
    th = math.pi + 2 * math.pi * k
    near = jnp.array([th + _upright_offset(0.05), 0.0, 1.5, -2.0])  # 0.05 link lengths, moving: in
    bent = jnp.array([th - 0.02, 0.04 + 0.0125, 0.0, 0.0])            # off both joints, tip ~0.0125 off: in
    far = jnp.array([th + _upright_offset(0.2), 0.0, 0.0, 0.0])       # 0.2 link lengths: out
    elbow = jnp.array([th, 0.3, 0.0, 0.0])                            # link 2 bent: out
    down = jnp.array([2 * math.pi * k, 0.0, 0.0, 0.0])                # hanging down: out
    np.testing.assert_allclose(float(env.goal_distance(p, near)), TIP_SCALE * 0.05, rtol=1e-3)
    assert bool(env.in_goal(p, near)) and bool(env.in_goal(p, bent))
    for x in (far, elbow, down):
        assert not bool(env.in_goal(p, x))
    np.testing.assert_allclose(float(env.goal_distance(p, down)), TIP_SCALE * 4, rtol=1e-5)


def test_tip_goal_velocity_bound_and_the_state_ball():
    p_free = _tip_env().default_params()
    bound = _tip_env(goal_max_velocity=1.0)
    p = bound.default_params()
    x = jnp.array([math.pi + _upright_offset(0.05), 0.0, 1.5, 0.0])
    assert bool(_tip_env().in_goal(p_free, x)) and not bool(bound.in_goal(p, x))
    np.testing.assert_allclose(float(bound.goal_distance(p, x)), TIP_SCALE * (0.05 + 0.5), rtol=1e-3)
    assert bool(bound.in_goal(p, x.at[2].set(0.9)))
    # "state" (the default) is the angle-wrapped state ball: the same states by another test.
    st = beliefjax.make("acrobot", goal_radius=2.0)
    ps = st.default_params()
    assert bool(st.in_goal(ps, jnp.array([math.pi + 1.0, 0.5, 0.5, 0.5])))  # tip far from upright, yet in
    np.testing.assert_allclose(float(st.goal_distance(ps, jnp.array([3 * math.pi, 0.0, 0.3, 0.4]))), 0.5, rtol=1e-5)
    with pytest.raises(ValueError, match="goal_metric"):
        beliefjax.make("acrobot", goal_metric="energy")
    with pytest.raises(ValueError, match="goal_max_velocity"):
        beliefjax.make("acrobot", goal_max_velocity=0.0)


def test_tip_goal_fraction_of_a_belief_either_way_round():
    env = _tip_env()
    p = env.default_params()
    rng = np.random.default_rng(0)
    parts = np.zeros((64, 4), np.float32)
    parts[:32, 0] = math.pi + rng.normal(0, 0.004, 32)   # tips within ~0.02 link lengths: in
    parts[32:, 0] = -math.pi + rng.normal(0, 0.1, 32)    # ~0.2 link lengths: mostly out
    frac = float(goal_fraction(jnp.asarray(parts), Goal(p.goal.center, p.goal.radius), 4,
                               distance=lambda x, c: env.goal_distance(p, x, c)))
    tips = np.asarray([unit_tip(jnp.asarray(x)) for x in parts])
    expected = np.mean(TIP_SCALE * np.linalg.norm(tips - [0.0, 2.0], axis=1) <= 2.0)
    assert frac == pytest.approx(expected) and 0.5 <= frac < 0.75


def test_energy_tip_heuristic():
    from beliefjax.envs.acrobot import SPARSE_RRT

    from tests.acrobot_energy import energy

    env = beliefjax.make("acrobot_sparse_rrt", heuristic="energy_tip", heuristic_energy_weight=0.1)
    p = env.default_params()
    rng = np.random.default_rng(1)
    xs = rng.uniform([-4, -2.5, -5, -5], [4, 2.5, 5, 5], (64, 4)).astype(np.float32)
    e = np.asarray([float(env.energy(p, jnp.asarray(x))) for x in xs])
    np.testing.assert_allclose(e, energy(SPARSE_RRT, xs), rtol=1e-4, atol=1e-3)
    tip = beliefjax.make("acrobot_sparse_rrt")
    for x in xs[:8]:
        gap = abs(float(env.energy(p, jnp.asarray(x))) - float(env.energy(p, p.goal.center)))
        h_tip = float(tip.heuristic(p, jnp.asarray(x), p.goal))
        assert float(env.heuristic(p, jnp.asarray(x), p.goal)) == pytest.approx(h_tip + 0.1 * gap, rel=1e-4)
    assert float(env.heuristic(p, p.goal.center, p.goal)) == pytest.approx(0.0, abs=1e-5)

"""The acrobot's goal tests: the reference code's tip distance ("tip") and the state ball ("state")."""

import math

import jax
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


@pytest.mark.parametrize("k", [-3, -2, -1, 0, 1, 2, 3])
def test_tip_goal_in_and_out(k):
    env = _tip_env()
    p = env.default_params()
    th = math.pi + 2 * math.pi * k  # the upright is theta1 = pi (theta1 = 0 hangs down), theta2 = 0
    for th2 in (0.0, 2 * math.pi, -2 * math.pi):  # the tip, so the test, is 2 pi periodic in theta2 too
        for sign in (1.0, -1.0):
            near = jnp.array([th + sign * _upright_offset(0.05), th2, 1.5, -2.0])  # 0.05 link lengths, moving: in
            bend = jnp.array([th, th2 + sign * 2 * math.asin(0.025), 0.0, 0.0])    # elbow bent, tip 0.05 off: in
            far = jnp.array([th + sign * _upright_offset(0.2), th2, 0.0, 0.0])     # 0.2 link lengths: out
            far_bend = jnp.array([th, th2 + sign * 2 * math.asin(0.1), 0.0, 0.0])  # elbow bent, 0.2 off: out
            for x, d in ((near, 0.05), (bend, 0.05), (far, 0.2), (far_bend, 0.2)):
                np.testing.assert_allclose(float(env.goal_distance(p, x)), TIP_SCALE * d, rtol=2e-3)
                assert bool(env.in_goal(p, x)) == (d < 0.1), (k, th2, sign, d)
    bent = jnp.array([th - 0.02, 0.04 + 0.0125, 0.0, 0.0])            # off both joints, tip ~0.0125 off: in
    elbow = jnp.array([th, 0.3, 0.0, 0.0])                            # link 2 bent: out
    down = jnp.array([2 * math.pi * k, 0.0, 0.0, 0.0])                # hanging down: out
    assert bool(env.in_goal(p, bent))
    for x in (elbow, down):
        assert not bool(env.in_goal(p, x))
    np.testing.assert_allclose(float(env.goal_distance(p, down)), TIP_SCALE * 4, rtol=1e-5)


def _reference_tip_distance(x, c):
    """sparse_rrt's two_link_acrobot distance (LENGTH = 20), in its own coordinates: each tip at
    LENGTH (cos(t1 - pi/2) + cos(t1 + t2 - pi/2), sin(t1 - pi/2) + sin(t1 + t2 - pi/2)), float64."""
    def tip(s):
        a, b = s[..., 0] - np.pi / 2, s[..., 0] + s[..., 1] - np.pi / 2
        return 20.0 * np.stack([np.cos(a) + np.cos(b), np.sin(a) + np.sin(b)], -1)

    return np.linalg.norm(tip(np.asarray(x, np.float64)) - tip(np.asarray(c, np.float64)), axis=-1)


def test_tip_distance_is_the_reference_codes():
    env = _tip_env()
    p = env.default_params()
    rng = np.random.default_rng(3)
    xs = rng.uniform([-10, -3, -6, -6], [10, 3, 6, 6], (256, 4)).astype(np.float32)
    cs = rng.uniform([-10, -3, -6, -6], [10, 3, 6, 6], (256, 4)).astype(np.float32)  # e.g. mean-shift modes
    to_goal = np.asarray(jax.vmap(lambda x: env.goal_distance(p, x))(jnp.asarray(xs)))
    np.testing.assert_allclose(to_goal, _reference_tip_distance(xs, [np.pi, 0, 0, 0]), rtol=1e-4, atol=2e-4)
    between = np.asarray(jax.vmap(lambda x, c: env.goal_distance(p, x, c))(jnp.asarray(xs), jnp.asarray(cs)))
    np.testing.assert_allclose(between, _reference_tip_distance(xs, cs), rtol=1e-4, atol=2e-4)
    inside = np.asarray(jax.vmap(lambda x: env.in_goal(p, x))(jnp.asarray(xs)))
    np.testing.assert_array_equal(inside, _reference_tip_distance(xs, [np.pi, 0, 0, 0]) <= 2.0)


def _state_ball_distance(x, c=(np.pi, 0.0, 0.0, 0.0)):
    """The angle-wrapped state distance, float64."""
    d = np.asarray(x, np.float64) - np.asarray(c, np.float64)
    d[..., :2] = (d[..., :2] + np.pi) % (2 * np.pi) - np.pi
    return np.linalg.norm(d, axis=-1)


def _goal_tests(env, xs):
    """The env's goal distance and goal test of states xs (N, 4), as numpy arrays."""
    p = env.default_params()
    x = jnp.asarray(xs)
    return (np.asarray(jax.vmap(lambda xi: env.goal_distance(p, xi))(x)),
            np.asarray(jax.vmap(lambda xi: env.in_goal(p, xi))(x)))


def test_state_ball_is_unchanged():
    from beliefjax.config import compose, env_from_config

    rng = np.random.default_rng(4)
    xs = rng.uniform([-10, -3, -6, -6], [10, 3, 6, 6], (256, 4)).astype(np.float32)
    xs[:64] = np.array([np.pi, 0, 0, 0]) + rng.normal(0, 0.8, (64, 4))  # many near the ball's edge
    for env, radius in ((beliefjax.make("acrobot"), 0.5),   # the dataclass default metric is "state"
                        (env_from_config(compose("plan", ["env=acrobot", "planner=robust"]).env), 2.0)):
        assert env.config.goal_metric == "state" and float(env.default_params().goal.radius) == radius
        d, inside = _goal_tests(env, xs)
        np.testing.assert_allclose(d, _state_ball_distance(xs), rtol=1e-5, atol=1e-5)
        np.testing.assert_array_equal(inside, _state_ball_distance(xs) <= radius)
    # Where a Table 1 plan on the state ball ended (runs/plan_acrobot.json, seed 0): in the ball, tip below
    # the pivot, 68.6 from the reference goal of radius 2.
    end = np.array([-1.247, 0.399, -0.041, 0.11], np.float32)
    ball = env_from_config(compose("plan", ["env=acrobot", "planner=robust"]).env)
    tip = env_from_config(compose("plan", ["env=acrobot_swingup", "planner=robust"]).env)
    assert bool(ball.in_goal(ball.default_params(), jnp.asarray(end))) and not bool(
        tip.in_goal(tip.default_params(), jnp.asarray(end)))
    np.testing.assert_allclose(float(tip.goal_distance(tip.default_params(), jnp.asarray(end))), 68.6, atol=0.1)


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


def _planner_setup(*overrides):
    """The env, planner config, problem and step settings the plan CLI builds for ``overrides``."""
    import dataclasses

    from beliefjax.config import compose, env_from_config, to_container
    from beliefjax.models import BeliefModel, EnvTransitionModel, EnvValidityModel
    from beliefjax.planner import from_dict, loop

    c = to_container(compose("plan", [*overrides, "planner=robust"]))
    env = env_from_config(c["env"])
    cfg = dataclasses.replace(from_dict(c["planner"]), capacity=16)
    params = env.default_params()
    model = BeliefModel(EnvTransitionModel(env, num_moment_samples=1), EnvValidityModel(env), params, params)
    goal = loop.planning_goal(env, params, cfg)
    return env, cfg, loop.make_problem(model, env, params, goal), cfg.static(), cfg.step_params(float(goal.radius))


def test_planner_goal_tests_follow_the_goal_metric():
    """The planner's own goal fraction (the root's, Alg. 2 line 3) and a child's p_success and goal fraction
    (line 15's mean-shift overlap) measure with the env's goal_distance, whichever goal_metric it has."""
    from beliefjax.planner import search
    from beliefjax.types import Belief

    rng = np.random.default_rng(5)
    m = 64
    up = np.zeros((m, 4), np.float32)
    up[:, 0] = np.pi + rng.normal(0, 0.004, m)       # tips within ~0.03 link lengths of upright ...
    up[:, 1] = rng.normal(0, 0.004, m)
    up[:, 2:] = rng.normal(0, 1.5, (m, 2))            # ... at any speed (a third beyond the state ball)
    edge = np.zeros((m, 4), np.float32)               # the old ball's edge: 1.9 rad from upright, at rest
    edge[:, 0] = np.pi + np.where(np.arange(m) % 2 == 0, 1.9, -1.9) + rng.normal(0, 0.01, m)
    up_still = up.copy()
    up_still[:, 2:] = 0.0
    wide = up_still.copy()
    wide[:, 0] = np.pi + rng.normal(0, 0.1, m)        # tips 0.2 link lengths apart (std): a spread tip
    state_up = float(np.mean(_state_ball_distance(up) <= 2.0))
    assert 0.5 < state_up < 0.9

    def planner_numbers(name, metric):
        """The root's goal fraction of up and edge; (p_success, goal fraction) of a child of up_still and
        of wide under a noiseless 0.2 s zero torque."""
        env, cfg, problem, static, sp = _planner_setup(f"env={name}")
        assert env.config.goal_metric == metric and float(problem.goal.radius) == 2.0
        init = jax.jit(lambda b, k: search.init_tree(problem, b, sp, static=static, env=env, key=k))
        roots = [init(Belief(jnp.asarray(x)), jax.random.key(0)).nodes for x in (up, edge)]
        assert [bool(r.is_goal[0]) for r in roots] == [float(r.goal_fraction[0]) >= cfg.kappa for r in roots]
        step = jax.jit(lambda x, k: search.belief_step(problem, x, jnp.array([0.0, 1.0]), sp, static=static, env=env,
                                                       key=k))
        children = [tuple(float(v) for v in step(jnp.asarray(x), jax.random.key(1))[2:4]) for x in (up_still, wide)]
        return [float(r.goal_fraction[0]) for r in roots], children

    fracs, overlaps = {}, {}
    for metric, name in (("tip", "acrobot_swingup"), ("state", "acrobot")):
        fracs[metric], overlaps[metric] = planner_numbers(name, metric)
    assert fracs["tip"] == [1.0, 0.0]
    assert fracs["state"][1] == 1.0 and fracs["state"][0] == pytest.approx(state_up)
    # A still, tight belief at the top stays in either goal for one 0.2 s step: p_success = goal fraction = 1.
    assert overlaps["tip"][0] == overlaps["state"][0] == (1.0, 1.0)
    # A belief whose tips spread 0.2 link lengths: inside the state ball whole, but no goal region of the tip
    # test (0.1 link lengths) holds most of it.
    assert overlaps["state"][1] == (1.0, 1.0)
    assert overlaps["tip"][1][0] < 0.6 and overlaps["tip"][1][1] < 0.6


def test_tip_heuristic_scale_under_the_tip_goal():
    """The "tip" heuristic is the tip goal distance over TIP_SCALE (unit links), and the tip moves at most
    sqrt(5) times as far as the joint angles (the bound env.heuristic's docstring states)."""
    env = beliefjax.make("acrobot_sparse_rrt", goal_metric="tip", goal_radius=2.0)
    p = env.default_params()
    rng = np.random.default_rng(6)
    xs = jnp.asarray(rng.uniform([-10, -3, -6, -6], [10, 3, 6, 6], (128, 4)).astype(np.float32))
    h = np.asarray(jax.vmap(lambda x: env.heuristic(p, x, p.goal))(xs))
    d = np.asarray(jax.vmap(lambda x: env.goal_distance(p, x))(xs))
    np.testing.assert_allclose(h * TIP_SCALE, d, rtol=1e-4, atol=1e-4)
    a, b = np.asarray(xs), rng.uniform([-10, -3, -6, -6], [10, 3, 6, 6], (128, 4))
    gain = (np.linalg.norm(np.asarray(jax.vmap(unit_tip)(xs)) - np.asarray(jax.vmap(unit_tip)(jnp.asarray(b))), axis=1)
            / np.linalg.norm(a[:, :2] - b[:, :2], axis=1))
    assert gain.max() <= math.sqrt(5) + 1e-5
    step = 1e-3 * np.array([2.0, 1.0, 0.0, 0.0]) / math.sqrt(5)  # the steepest direction at theta2 = 0
    x0 = np.array([0.3, 0.0, 0.0, 0.0])
    moved = np.linalg.norm(np.asarray(unit_tip(jnp.asarray(x0 + step))) - np.asarray(unit_tip(jnp.asarray(x0))))
    assert moved / 1e-3 == pytest.approx(math.sqrt(5), rel=1e-3)


"""The noisy acrobot against references written here only from the textbook physics: energy, scipy's
ODE solver, the torque-noise model, validity, the analytic models and collection."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from acrobot_energy import energy
from beliefjax.envs.acrobot import AcrobotConfig, make_acrobot
from scipy.integrate import solve_ivp

import beliefjax
from beliefjax.collect import CollectConfig, collect
from beliefjax.config import compose, env_from_config
from beliefjax.data import load
from beliefjax.models import EnvTransitionModel, EnvValidityModel
from beliefjax.types import Belief

# Free of obstacles and velocity bounds, for the physics tests.
FREE = dict(obstacles=(), max_vel1=1e3, max_vel2=1e3)


def _mass_matrix_ode(c: AcrobotConfig, tau: float):
    """The acrobot from its Lagrangian (M(q) ddq + C(q, dq) dq + G(q) = (-b1 dq1, tau - b2 dq2)),
    float64 numpy, written independently of the env's closed form."""
    a = c.m1 * c.lc1**2 + c.m2 * c.l1**2 + c.i1
    b = c.m2 * c.lc2**2 + c.i2
    h = c.m2 * c.l1 * c.lc2

    def f(_t, s):
        q1, q2, w1, w2 = s
        m = np.array([[a + b + 2 * h * np.cos(q2), b + h * np.cos(q2)], [b + h * np.cos(q2), b]])
        cor = np.array([-h * np.sin(q2) * (2 * w1 * w2 + w2**2), h * np.sin(q2) * w1**2])
        grav = c.g * np.array([(c.m1 * c.lc1 + c.m2 * c.l1) * np.sin(q1) + c.m2 * c.lc2 * np.sin(q1 + q2),
                               c.m2 * c.lc2 * np.sin(q1 + q2)])
        gen = np.array([-c.b1 * w1, tau - c.b2 * w2])
        return np.concatenate([[w1, w2], np.linalg.solve(m, gen - cor - grav)])

    return f


def _rollout(env, params, x0, u, steps):
    def body(s, k):
        s, failed = env.step(params, s, u, key=k)
        return s, (s, failed)

    _, (xs, failed) = jax.lax.scan(body, x0, jax.random.split(jax.random.key(0), steps))
    return xs, failed


def test_energy_is_conserved_without_torque_damping_or_noise():
    env = make_acrobot(**FREE)
    params = env.default_params()
    x0 = jnp.array([1.2, -0.7, 0.5, -1.0])
    steps = 25  # 25 x 0.2 s = 5 s
    xs, failed = jax.jit(_rollout, static_argnums=(0, 4))(env, params, x0, jnp.zeros(1), steps)
    xs = np.asarray(xs)
    assert not np.asarray(failed).any()
    assert np.ptp(xs[:, 0]) > 1.0  # it really swings
    e0 = energy(env.config, np.asarray(x0))
    e = energy(env.config, xs)
    # Energy scale: the potential range 2 g (m1 lc1 + m2 (l1 + lc2)) = 39.2 J.
    assert np.max(np.abs(e - e0)) < 2e-3 * 39.2, (e0, e[np.argmax(np.abs(e - e0))])
    # Damping takes energy out, a check that the test can see a change.
    damped = make_acrobot(**FREE, b1=0.1, b2=0.1)
    xd, _ = jax.jit(_rollout, static_argnums=(0, 4))(damped, damped.default_params(), x0, jnp.zeros(1), steps)
    assert energy(env.config, np.asarray(xd)[-1]) < e0 - 0.1


@pytest.mark.parametrize("tau", [0.0, 0.35, -0.45])
def test_one_step_matches_solve_ivp(tau):
    env = make_acrobot(**FREE, b1=0.05, b2=0.02)
    params = env.default_params()
    c = env.config
    step = jax.jit(lambda x: env.step(params, x, jnp.array([tau]), key=jax.random.key(1))[0])
    rng = np.random.default_rng(0)
    for _ in range(4):
        x0 = rng.uniform([-np.pi, -2.5, -3.0, -5.0], [np.pi, 2.5, 3.0, 5.0])
        ref = solve_ivp(_mass_matrix_ode(c, tau), (0.0, c.dt * c.substeps), x0, method="DOP853",
                        rtol=1e-11, atol=1e-11).y[:, -1]
        got = np.asarray(step(jnp.asarray(x0, jnp.float32)))
        np.testing.assert_allclose(got, ref, atol=2e-4, rtol=2e-5, err_msg=f"x0={x0}")


def test_noise_zero_below_threshold_and_scaling_above():
    n = 4000
    # One tiny step from rest hanging down: d(dtheta2) = dt * tau / (m2 lc2^2 + I2 - d2^2 / d1) to first
    # order, with d1 = 4.5, d2 = 1.75 for the book constants at theta2 = 0.
    gain = 1.0 / (1.25 - 1.75**2 / 4.5)
    x0 = jnp.zeros(4)
    keys = jax.random.split(jax.random.key(7), n)
    stds = {}
    env = make_acrobot(dt=1e-3, substeps=1)
    base = env.default_params()
    step = jax.jit(jax.vmap(lambda p, u, k: env.step(p, x0, u, key=k)[0], in_axes=(None, None, 0)))
    for noise_std in (0.1, 0.2):
        params = base.replace(noise_std=jnp.float32(noise_std))  # params are swept, not recompiled
        quiet = np.asarray(step(params, jnp.array([0.5]), keys))  # exactly at 50%: still noiseless
        assert np.all(quiet == quiet[0])
        quiet = np.asarray(step(params, jnp.array([-0.3]), keys))
        assert np.all(quiet == quiet[0])
        loud = np.asarray(step(params, jnp.array([0.9]), keys))
        stds[noise_std] = loud[:, 3].std()
        expected = 1e-3 * noise_std * gain
        # std of a sample std: sigma / sqrt(2 n); 5 of those, plus 1% for the first-order model.
        np.testing.assert_allclose(stds[noise_std], expected, rtol=5 / np.sqrt(2 * n) + 0.01)
        np.testing.assert_allclose(loud[:, 3].mean(), 1e-3 * 0.9 * gain, rtol=0.02)
    np.testing.assert_allclose(stds[0.2] / stds[0.1], 2.0, rtol=1e-3)  # same keys: linear in noise_std


def test_obstacle_self_collision_and_velocity_fail():
    env = make_acrobot()
    params = env.default_params()
    valid = jax.jit(lambda x: env.is_valid(params, x))
    assert bool(valid(jnp.array([0.0, 0.0, 0.0, 0.0])))
    assert bool(valid(jnp.array([np.pi, 0.0, 0.0, 0.0])))
    # Arm straight out to the right: the tip (2, 0) is inside the box [1.5, 2.5] x [-0.25, 0.25].
    assert not bool(valid(jnp.array([np.pi / 2, 0.0, 0.0, 0.0])))
    np.testing.assert_allclose(np.asarray(env.joint_positions(params, jnp.array([np.pi / 2, 0.0, 0, 0]))[1]),
                               [2.0, 0.0], atol=1e-6)
    # The elbow alone (link 2 folded up and back) clears it.
    assert bool(valid(jnp.array([np.pi / 2, 2.5, 0.0, 0.0])))
    # Self collision, also for an unwrapped theta2.
    assert not bool(valid(jnp.array([0.0, np.pi - 0.1, 0.0, 0.0])))
    assert not bool(valid(jnp.array([0.0, -np.pi + 0.1 + 2 * np.pi, 0.0, 0.0])))
    assert bool(valid(jnp.array([0.0, np.pi - 0.3, 0.0, 0.0])))
    assert not bool(valid(jnp.array([0.0, 0.0, 4 * np.pi + 0.1, 0.0])))

    step = jax.jit(lambda x, u: env.step(params, x, u, key=jax.random.key(0)))
    # Swinging into the box: arm extended, just below horizontal, moving up.
    x_next, failed = step(jnp.array([np.pi / 2 - 0.3, 0.0, 3.0, 0.0]), jnp.zeros(1))
    assert bool(failed) and not bool(valid(x_next))  # x_next is the state at failure
    # Folding link 2 onto link 1.
    _, failed = step(jnp.array([0.0, 2.7, 0.0, 6.0]), jnp.zeros(1))
    assert bool(failed)
    _, failed = step(jnp.array([0.0, 0.0, 0.0, 0.0]), jnp.array([0.3]))
    assert not bool(failed)


@pytest.mark.parametrize("q", [8, 32])
def test_success_probability_against_monte_carlo(q):
    env = make_acrobot(quadrature_points=q)
    params = env.default_params()
    p_s = jax.jit(lambda x, u: env.success_probability(params, x, u))
    # Noiseless torque: exactly the deterministic outcome.
    assert float(p_s(jnp.zeros(4), jnp.array([0.4]))) == 1.0
    assert float(p_s(jnp.array([np.pi / 2 - 0.3, 0.0, 3.0, 0.0]), jnp.array([0.4]))) == 0.0
    # Noisy full torque folding link 2 towards self collision; at these speeds the noise decides.
    n = 4000
    keys = jax.random.split(jax.random.key(11), n)
    step_failed = jax.jit(jax.vmap(lambda x, k: env.step(params, x, jnp.array([1.0]), key=k)[1], in_axes=(None, 0)))
    for w in (2.83, 2.85, 2.87):
        x = jnp.array([0.0, 2.4, 0.0, w])
        p_mc = 1.0 - np.asarray(step_failed(x, keys)).mean()
        assert 0.05 < p_mc < 0.95, (w, p_mc)  # a case where noise matters
        got = float(p_s(x, jnp.array([1.0])))
        # One validity flip along the noise axis: the midpoint rule errs by at most 1 / (2q).
        assert abs(got - p_mc) <= 1 / (2 * q) + 4 * np.sqrt(p_mc * (1 - p_mc) / n), (w, got, p_mc)


def test_analytic_models_on_a_belief():
    env = beliefjax.make("acrobot")
    params = env.default_params()
    belief = jax.jit(lambda k: env.initial_belief(params, 64, key=k))(jax.random.key(2))
    assert isinstance(belief, Belief) and belief.particles.shape == (64, 4)
    np.testing.assert_allclose(np.asarray(belief.particles).std(0), 0.05, rtol=0.4)
    tm, vm = EnvTransitionModel(env, num_moment_samples=32), EnvValidityModel(env)
    sample = jax.jit(lambda p, u, k: tm.sample_particles(params, p, u, key=k))
    loud, quiet = jnp.array([0.9]), jnp.array([0.2])
    a, b = sample(belief.particles, loud, jax.random.key(3)), sample(belief.particles, loud, jax.random.key(4))
    assert a.shape == (64, 4) and np.isfinite(np.asarray(a)).all()
    assert not np.allclose(np.asarray(a), np.asarray(b))  # the noisy torque differs per key
    a, b = sample(belief.particles, quiet, jax.random.key(3)), sample(belief.particles, quiet, jax.random.key(4))
    np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    mean, var = jax.jit(lambda x: tm.predict(params, x, loud))(belief.particles[0])
    assert mean.shape == (4,) and float(var[3]) > 0
    p_success = jax.jit(lambda q, u: vm.p_success_particles(params, q, u))
    p = np.asarray(p_success(belief.particles, loud))
    assert p.shape == (64,) and np.all(p == 1.0)  # hanging down, a gentle push: nothing to hit
    bad = belief.particles.at[:, 0].set(np.pi / 2 - 0.3).at[:, 2].set(3.0)  # swinging into the right box
    assert np.all(np.asarray(p_success(bad, quiet)) == 0.0)


def test_goal_is_angle_aware_and_upright():
    env = make_acrobot()
    params = env.default_params()
    g = env.goal(params)
    np.testing.assert_allclose(np.asarray(g.center), [np.pi, 0, 0, 0], atol=1e-6)
    assert env.goal_dim == 4
    assert bool(env.in_goal(params, jnp.array([np.pi + 0.1, -0.1, 0.1, 0.0])))
    assert bool(env.in_goal(params, jnp.array([-np.pi, 0.0, 0.0, 0.0])))  # swung up the other way
    assert bool(env.in_goal(params, jnp.array([3 * np.pi, 0.0, 0.0, 0.0])))
    assert not bool(env.in_goal(params, jnp.array([np.pi, 0.0, 1.0, 0.0])))  # too fast
    assert not bool(env.in_goal(params, jnp.zeros(4)))


def test_bad_config_errors():
    with pytest.raises(ValueError, match=r"tau_max = -1\.0"):
        make_acrobot(tau_max=-1.0)
    with pytest.raises(ValueError, match=r"unknown acrobot config field\(s\) \['torque'\]"):
        beliefjax.make("acrobot", torque=2.0)
    with pytest.raises(ValueError, match=r"obstacles\[0\]"):
        make_acrobot(obstacles=[[1.0, 1.0, 0.0, 2.0]])
    with pytest.raises(ValueError, match="substeps"):
        make_acrobot(substeps=0)
    with pytest.raises(ValueError, match="noise_threshold = 1.5"):
        make_acrobot(noise_threshold=1.5)


def test_yaml_is_the_default_config_and_collect_runs(tmp_path):
    # env=acrobot_book is the dataclass defaults (the book acrobot); env=acrobot is Table 1's system
    # (tests/test_table1_presets.py).
    env = env_from_config(compose("collect", ["env=acrobot_book"]).env)
    assert env.config == AcrobotConfig() and env.name == "acrobot"
    space = env.action_space(env.default_params())
    assert not space.discrete and space.dim == 1
    cfg = CollectConfig(transitions=3000, episodes_per_shard=256, episode_length=20, max_hold=5)
    manifest = collect(env, tmp_path / "acro", cfg, progress=False)
    assert manifest["complete"] and manifest["counts"]["transitions"] == 3000
    batch = load(tmp_path / "acro")
    u = np.asarray(batch.u)
    assert u.shape == (3000, 1) and np.all(np.abs(u) <= 1.0) and u.std() > 0.4  # uniform on [-1, 1]: 0.577
    assert np.isfinite(np.asarray(batch.x_next)).all()
    assert 0 < manifest["counts"]["failures"] < manifest["counts"]["episodes"]


def test_task_space_heuristic_is_the_tip_distance():
    env = make_acrobot()
    params = env.default_params()
    goal = env.goal(params)
    l1, l2 = env.config.l1, env.config.l2
    # Hanging straight down: the tip is l1 + l2 below the pivot, the upright tip l1 + l2 above it.
    np.testing.assert_allclose(float(env.heuristic(params, jnp.zeros(4), goal)), 2 * (l1 + l2), rtol=1e-6)
    # The upright, whichever way it swung, and at any velocity: the tip is on the goal tip.
    for th1 in (np.pi, -np.pi, 3 * np.pi):
        assert float(env.heuristic(params, jnp.array([th1, 0.0, 2.0, -1.0]), goal)) < 1e-5
    # Horizontal first link, second link straight on: tip at (l1 + l2, 0), goal tip at (0, l1 + l2).
    h = float(env.heuristic(params, jnp.array([np.pi / 2, 0.0, 0.0, 0.0]), goal))
    np.testing.assert_allclose(h, np.sqrt(2) * (l1 + l2), rtol=1e-5)


def test_goal_fraction_and_overlap_use_the_envs_wrapped_distance():
    from beliefjax.belief import goal_fraction, goal_overlap

    env = make_acrobot()
    params = env.default_params()
    goal = env.goal(params)
    rng = np.random.default_rng(0)
    up = np.array([3 * np.pi, 0.0, 0.0, 0.0]) + 0.05 * rng.standard_normal((200, 4))  # upright, swung twice
    dist = lambda x, c: env.goal_distance(params, x, c)  # noqa: E731
    assert float(goal_fraction(jnp.asarray(up, jnp.float32), goal, 4, distance=dist)) == 1.0
    # Plain Euclidean distance on the raw angles misses this goal entirely.
    assert float(goal_fraction(jnp.asarray(up, jnp.float32), goal, 4)) == 0.0
    assert float(goal_overlap(jnp.asarray(up, jnp.float32), 0.5, goal_dim=4, distance=dist)) == 1.0

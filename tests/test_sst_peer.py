"""OMPL's SST as the acrobot's peer (beliefjax.peers.sst): its propagator and validity against the
env's own step, the goal, a tiny instance SST solves, determinism per seed and the noisy rollouts."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

pytest.importorskip("ompl", reason="OMPL's Python bindings are not installed (the peers extra: "
                                   "pip install -e '.[peers]')")

from beliefjax.envs.acrobot import make_acrobot, make_acrobot_sparse_rrt  # noqa: E402

from beliefjax.env import Goal  # noqa: E402
from beliefjax.peers.sst import AcrobotSST, SSTConfig, _Run, rollout_plan  # noqa: E402
from beliefjax.rollout import rollout  # noqa: E402


class _SO2:
    def __init__(self, value):
        self.value = value


def _state(x):
    """A stand-in for an OMPL state of the peer's space: SO2, SO2, (dtheta1, dtheta2), (theta1, theta2)
    unwrapped."""
    x = [float(v) for v in x]
    return [_SO2(x[0]), _SO2(x[1]), [x[2], x[3]], [x[0], x[1]]]


def _as_array(state):
    return np.array([state[3][0], state[3][1], state[2][0], state[2][1]], np.float32)


@pytest.fixture(scope="module")
def book():
    env = make_acrobot()
    return env, env.default_params()


@pytest.fixture(scope="module")
def easy_sst(book):
    """A tiny instance: bend the elbow to ~0.6 rad and hold it near rest, from the hanging start."""
    env, params = book
    easy = params.replace(goal=Goal(jnp.array([0.0, 0.6, 0.0, 0.0], jnp.float32), jnp.float32(0.5)))
    return AcrobotSST(env, easy, SSTConfig(stop_at_first_solution=True, clock="process"))


def _env_samples(env, params, n, seed):
    """Valid-looking and invalid states: the data-collection distribution widened past the bounds."""
    wide = params.replace(sample_velocity_scale=jnp.float32(1.1), self_collision_margin=jnp.float32(0.0))
    keys = jax.random.split(jax.random.key(seed), n)
    return np.asarray(jax.vmap(lambda k: env.sample_state(wide, key=k))(keys))


@pytest.mark.parametrize("preset", ["book", "sparse_rrt"])
def test_propagator_equals_the_env_noiseless_step(preset):
    env = make_acrobot() if preset == "book" else make_acrobot_sparse_rrt()
    params = env.default_params()
    sst = AcrobotSST(env, params)
    run = _Run(sst)
    quiet = params.replace(noise_std=jnp.float32(0.0))
    step = jax.jit(jax.vmap(lambda x, u: env.step(quiet, x, u, key=jax.random.key(0)), in_axes=(0, 0)))
    xs = _env_samples(env, params, 256, seed=1)
    rng = np.random.default_rng(2)
    tau_max = float(params.tau_max)
    us = rng.uniform(-tau_max, tau_max, (len(xs), 1)).astype(np.float32)
    want, want_failed = (np.asarray(a) for a in step(jnp.asarray(xs), jnp.asarray(us)))
    dist = jax.jit(jax.vmap(lambda x: env.goal_distance(params, x)))
    got = np.zeros_like(xs)
    got_failed = np.zeros(len(xs), bool)
    for i, (x, u) in enumerate(zip(xs, us)):
        result = _state(np.zeros(4))
        run.propagate(_state(x), [float(u[0])], sst.action_duration, result)
        got[i] = _as_array(result)
        # The SO2 components hold the same angles, wrapped, for OMPL's distance.
        np.testing.assert_allclose(np.cos([result[0].value, result[1].value]), np.cos(got[i][:2]), atol=1e-6)
        valid, d = run.lookup(result)
        got_failed[i] = not valid
        np.testing.assert_allclose(d, float(dist(got[i][None])[0]), rtol=1e-6)
    assert 0.05 < want_failed.mean() < 0.95  # both outcomes are exercised
    np.testing.assert_array_equal(got_failed, want_failed)
    # The same float32 RK4; only XLA's compilation of the two call sites may differ, by rounding.
    np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-5)
    assert run.propagations == len(xs)


def test_validity_agrees_with_the_env(book):
    env, params = book
    run = _Run(AcrobotSST(env, params))
    xs = _env_samples(env, params, 512, seed=3)
    # Add states known to be invalid: the tip in the right-hand box, folded links, too fast.
    xs = np.concatenate([xs, [[np.pi / 2, 0, 0, 0], [0, np.pi - 0.1, 0, 0], [0, 0, 4 * np.pi + 0.1, 0]]])
    want = np.asarray(jax.jit(jax.vmap(lambda x: env.is_valid(params, x)))(jnp.asarray(xs, jnp.float32)))
    got = np.array([run.is_valid(_state(x)) for x in xs])
    assert 0.1 < want.mean() < 0.9
    np.testing.assert_array_equal(got, want)
    assert not got[-3:].any()


def test_sst_solves_a_tiny_instance_deterministically(easy_sst, book):
    env, _ = book
    params = easy_sst.params
    plans = [easy_sst.plan(seed=s, time_limit=20.0) for s in (0, 1, 2)]
    for plan in plans:
        assert plan.solved and plan.stop_reason == "first_solution"
        assert plan.first_solution_time is not None and plan.first_solution_time <= plan.planning_time
        assert plan.num_actions >= 1 and plan.actions.shape == (plan.num_actions, 1)
        assert np.all(np.abs(plan.actions) <= float(params.tau_max))
        assert plan.states.shape == (plan.num_actions + 1, 4)
        np.testing.assert_array_equal(plan.states[0], np.zeros(4))
        assert plan.replay_error == 0.0  # the tree's states are the env's, bit for bit
        assert bool(env.in_goal(params, jnp.asarray(plan.states[-1])))
        assert plan.goal_distance <= 0.5
        steps = np.diff(plan.states, axis=0)
        np.testing.assert_allclose(plan.path_length, np.linalg.norm(steps, axis=1).sum(), rtol=1e-5)
        assert plan.initial_path_length == pytest.approx(plan.path_length)
        st = plan.stats()
        assert st["solved"] and st["num_actions"] == plan.num_actions and st["expansions"] == plan.propagations
        # Executed without noise from the exact start, through the env's own step, the plan ends in the goal.
        quiet = params.replace(noise_std=jnp.float32(0.0), init_std=jnp.float32(0.0))
        ro = rollout_plan(env, plan.actions, key=jax.random.key(0), num_rollouts=2, params=quiet)
        assert ro.valid.all() and ro.reached.all()
        np.testing.assert_allclose(ro.states[0], plan.states, atol=1e-4)
    again = easy_sst.plan(seed=1, time_limit=20.0)
    np.testing.assert_array_equal(again.actions, plans[1].actions)
    assert again.propagations == plans[1].propagations
    assert any(not np.array_equal(p.actions, plans[0].actions) for p in plans[1:])  # seeds differ


def test_anytime_run_keeps_improving_to_the_limit(easy_sst, book):
    env, _ = book
    sst = AcrobotSST(env, easy_sst.params, dataclasses.replace(easy_sst.config, stop_at_first_solution=False))
    plan = sst.plan(seed=0, time_limit=1.0)
    assert plan.solved and plan.stop_reason == "time_limit"
    assert plan.planning_time >= 1.0
    costs = [s["cost"] for s in plan.solutions]
    assert len(costs) >= 1 and all(b < a for a, b in zip(costs, costs[1:]))
    assert plan.first_solution_time <= plan.final_solution_time <= plan.planning_time
    assert plan.replay_error == 0.0 and plan.initial_num_actions is not None
    assert bool(env.in_goal(sst.params, jnp.asarray(plan.states[-1])))


def test_rollout_plan_uses_the_angle_aware_goal(book):
    env, params = book
    # The goal at theta1 = 2 pi is the hanging pose, one turn round: only an angle-aware test counts
    # the start as reached.
    params = params.replace(goal=Goal(jnp.array([2 * np.pi, 0.0, 0.0, 0.0], jnp.float32), jnp.float32(0.5)))
    actions = np.zeros((3, 1), np.float32)
    ro = rollout_plan(env, actions, key=jax.random.key(4), num_rollouts=16, params=params)
    assert ro.valid.all() and ro.reached.all() and ro.reach_radius == 0.5
    far = params.replace(goal=Goal(jnp.array([np.pi, 0.0, 0.0, 0.0], jnp.float32), jnp.float32(0.5)))
    assert not rollout_plan(env, actions, key=jax.random.key(4), num_rollouts=16, params=far).reached.any()
    plain = rollout(env, actions, key=jax.random.key(4), num_rollouts=16, params=params, reach_radius=0.5)
    np.testing.assert_array_equal(ro.states, plain.states)
    np.testing.assert_array_equal(ro.reached, plain.reached)


def test_bad_arguments(book):
    env, params = book
    with pytest.raises(ValueError, match="max_control_steps"):
        SSTConfig(min_control_steps=3, max_control_steps=2)
    with pytest.raises(ValueError, match="clock"):
        SSTConfig(clock="cpu")
    with pytest.raises(ValueError, match="not valid"):
        AcrobotSST(env, params, x0=np.array([np.pi / 2, 0, 0, 0]))  # starts inside an obstacle
    with pytest.raises(TypeError, match="acrobot"):
        AcrobotSST(beliefjax_point2d(), None)
    sst = AcrobotSST(env, params)
    with pytest.raises(ValueError, match="seed"):
        sst.plan(seed=-1, time_limit=1.0)


def beliefjax_point2d():
    import beliefjax

    return beliefjax.make("point2d")


def test_cli_runs_and_its_yaml_holds_the_defaults(tmp_path):
    import csv
    from pathlib import Path

    from omegaconf import OmegaConf

    root = Path(__file__).resolve().parent.parent
    yaml = OmegaConf.to_container(OmegaConf.load(root / "experiments/conf/sst_peer.yaml"))
    assert SSTConfig(**yaml["sst"]) == SSTConfig()
    from experiments.acrobot import sst_peer
    rc = sst_peer.main(["trials=2", "time_limit=0.3", "rollouts=2", "sst.clock=process", f"out={tmp_path}",
                        "env.goal_center_unused=1"])
    assert rc == 2  # an unknown env field is an error, not a crash
    rc = sst_peer.main(["trials=2", "time_limit=0.3", "rollouts=2", "sst.clock=process", f"out={tmp_path}"])
    assert rc == 0
    rows = list(csv.DictReader(open(tmp_path / "trials.csv")))
    assert [r["seed"] for r in rows] == ["0", "1"] and all(r["algorithm"] == "sst" for r in rows)
    summary = next(csv.DictReader(open(tmp_path / "summary.csv")))
    assert summary["trials"] == "2" and "solved_rate_10s" in summary
    assert (tmp_path / "plans.npz").exists() and (tmp_path / "config.yaml").exists()


def test_goal_samples_lie_in_the_goal():
    from beliefjax.peers.sst import goal_offset

    rng = np.random.default_rng(0)
    for kw in (dict(goal_metric="tip", goal_radius=2.0), dict(goal_radius=0.5),
               dict(goal_metric="tip", goal_radius=2.0, goal_max_velocity=0.5)):
        env = make_acrobot_sparse_rrt(**kw)
        p = env.default_params()
        d = np.stack([goal_offset(env.config, kw["goal_radius"], np.asarray(p.max_vel), rng.uniform, rng.normal)
                      for _ in range(200)])
        x = jnp.asarray(d + np.array([np.pi, 0.0, 0.0, 0.0]), jnp.float32)
        inside = np.asarray(jax.vmap(env.in_goal, in_axes=(None, 0))(p, x))
        assert inside.mean() == 1.0, kw
        if "goal_max_velocity" in kw:
            assert np.abs(d[:, 2:]).max() <= 0.5

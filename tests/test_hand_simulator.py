"""The hand's own physics as a transition model (envs/hand/simulator.py): the packing of the simulator
state into particles, its steps against native MuJoCo, the failure rule, and a plan with it."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from beliefjax.envs.hand import layout as L
from beliefjax.envs.hand import make_hand
from beliefjax.envs.hand.simulator import DROPPED, simulator_model

from beliefjax.belief import propagate
from beliefjax.env import Goal
from beliefjax.planner import PlannerConfig, plan
from beliefjax.types import Belief


@pytest.fixture(scope="module")
def sim():
    env, model = simulator_model(make_hand())
    return env, model, env.default_params()


def test_steps_are_native_mujoco_steps(sim):
    """Noise-free steps of packed grasps equal NativeSim's steps of the same (float32) states."""
    env, model, params = sim
    b0 = env.initial_belief(params, 6, key=jax.random.key(0))
    m = env.mj_model
    assert b0.particles.shape == (6, env.state_dim) and env.state_dim == 4 + m.nq + m.nv + m.nu
    u = jnp.array([1.0, -1.0])
    nxt, var = model.transition.predict_particles(params, b0.particles, u)
    _, qpos, qvel, ctrl = (np.asarray(a, np.float64) for a in env.unpack(np.asarray(b0.particles)))
    ctrl_n = L.servo_targets(np, env.layout, params.task(np), ctrl, np.broadcast_to(np.asarray(u), (6, 2)),
                             np.zeros((6, 2)))
    ref = env.native_sim()
    q, v, ok = ref.run_checked(qpos, qvel, ctrl_n[:, None], nstep=env.config.substeps)
    ref.close()
    assert ok.all()
    obs = L.observe(np, env.layout, L.actuator_arrays(env.mj_model), q, v, ctrl_n)
    np.testing.assert_allclose(np.asarray(nxt), env.pack(obs, q, v, ctrl_n), rtol=1e-5, atol=1e-5)
    assert np.all(np.asarray(var) == 0)
    moved = np.asarray(nxt[:, 0] - b0.particles[:, 0])
    assert np.all((moved > 0.1) & (moved < 2.0))  # (1, -1) moves the object right, about 0.7 mm a step


def test_dropped_particles_fail_and_are_replaced(sim):
    """A particle whose step fails (here: not finite, or already dropped) goes to DROPPED, so that
    propagation's validity check counts it and replaces it by a survivor; vmapped beliefs work."""
    env, model, params = sim
    x = np.array(env.initial_belief(params, 8, key=jax.random.key(1)).particles)
    x[2, 6] = np.nan
    x[5, :2] = DROPPED
    nxt = np.asarray(model.transition.sample_particles(params, jnp.asarray(x), jnp.array([0.0, 1.0]),
                                                       key=jax.random.key(2)))
    assert np.all(nxt[[2, 5], :2] == DROPPED) and np.all(np.abs(nxt[[0, 1, 3, 4, 6, 7], :2]) < 200)
    b, pv = propagate(model, Belief(jnp.asarray(x)), jnp.array([0.0, 1.0]), key=jax.random.key(2), env=env,
                      env_params=params)
    assert float(pv) == pytest.approx(6 / 8) and np.all(np.abs(np.asarray(b.particles[:, :2])) < 200)
    both = jax.vmap(lambda p, k: propagate(model, Belief(p), jnp.array([1.0, 0.0]), key=k, env=env,
                                           env_params=params))(jnp.stack([jnp.asarray(x)] * 2),
                                                               jax.random.split(jax.random.key(3), 2))
    assert both[0].particles.shape == (2, 8, env.state_dim) and np.allclose(both[1], 6 / 8)


def test_robust_plans_with_the_true_physics(sim):
    """ROBUST with the simulator as its model reaches a goal a few steps right of the grasp, and the plan
    works in native rollouts from fresh grasps."""
    env, model, params = sim
    params = params.replace(goal=Goal(jnp.array([6.0, 117.5]), jnp.asarray(3.0)))
    cfg = PlannerConfig.preset("robust", particles=16, capacity=256, time_limit=60.0, max_iterations=200,
                               stop_at_first_solution=True, goal_radius=3.0, dominance_radius=0.5,
                               selection_temperature=5.0, action_repeats=[1, 4])
    b0 = env.initial_belief(params, cfg.particles, key=jax.random.key(0))
    res = plan(model, env, b0, cfg, env_params=params)
    assert res.solved and res.means.shape[1] == env.state_dim
    ro = env.rollouts_native(params, res.step_actions, 10, 0)
    end = ro["x"][:, -1, :2]
    assert ro["alive"][:, -1].all() and np.all(np.linalg.norm(end - [6.0, 117.5], axis=1) < 4.0)

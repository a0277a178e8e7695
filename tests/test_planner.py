"""The ROBUST planner (Alg. 2) and its MEAN-ONLY / STANDARD configurations, on CPU, small."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import beliefjax
from beliefjax.belief import goal_fraction, goal_overlap
from beliefjax.env import Goal, Obstacles
from beliefjax.models import BeliefModel, EnvTransitionModel, EnvValidityModel
from beliefjax.planner import PlannerConfig, compile_count, plan, start_belief
from beliefjax.rollout import rollout


def _setup(env):
    params = env.default_params()
    return BeliefModel(EnvTransitionModel(env, num_moment_samples=32), EnvValidityModel(env), params, params), params


def _plan(env, algorithm="robust", goal=None, params=None, **kw):
    model, p = _setup(env)
    params = p if params is None else params
    model = model.replace(transition_params=params, validity_params=params)
    base = dict(capacity=1024, time_limit=20.0) | ({} if algorithm == "standard" else dict(particles=32))
    cfg = PlannerConfig.preset(algorithm, **(base | kw))
    b0 = start_belief(env, params, cfg, key=jax.random.key(cfg.seed))
    return plan(model, env, b0, cfg, env_params=params, goal=goal), cfg, params


def test_finds_path_on_obstacle_free_map():
    env = beliefjax.make("point2d", corridors=[])  # no noise, no failures, no obstacles
    res, cfg, params = _plan(env, stop_at_first_solution=True)
    assert res.solved and res.stop_reason == "first_solution"
    goal = env.goal(params)
    assert np.linalg.norm(res.means[-1] - np.asarray(goal.center)) < float(goal.radius)
    # 1.9 apart with steps of 0.1 (diagonals 0.14): at least 19 actions, and not a wild detour.
    assert 19 <= len(res.actions) <= 30
    ro = rollout(env, res.actions, key=jax.random.key(1), num_rollouts=200, reach_radius=0.1)
    assert ro.valid_rate == 1.0 and ro.reached_rate > 0.95
    assert res.first_solution_time is not None and res.first_solution_time <= res.wall_time + 1e-6


def test_batched_expansion_finds_path():
    env = beliefjax.make("point2d", corridors=[])
    res, _, _ = _plan(env, batch=4, stop_at_first_solution=True)
    assert res.solved
    assert res.expansions > res.iterations  # several pairs per step


def test_continuous_actions_and_several_steps_per_call():
    env = beliefjax.make("point2d", corridors=[], continuous=True)
    res, cfg, params = _plan(env, stop_at_first_solution=True, num_candidates=8, batch=2, iterations_per_call=3)
    assert res.solved and res.iterations % 3 == 0
    acts = np.asarray(res.actions)
    assert np.all(np.abs(acts) <= 1.0) and len(np.unique(acts.round(4), axis=0)) > 8  # sampled, not the grid
    assert np.linalg.norm(res.means[-1] - np.asarray(env.goal(params).center)) < 0.08


def test_robust_path_respects_delta_and_kappa():
    # Goal in the top corridor {low noise, high p_valid}: the straight way crosses the corridors of
    # per-step success 0.97 (pruned by delta = 0.99) and of high noise (pruned by kappa).
    env = beliefjax.make("point2d", goal_center=(0.05, 0.7))  # on the lattice of steps from the start
    res, cfg, params = _plan(env, particles=128, capacity=4096, stop_at_first_solution=True, delta=0.99,
                             kappa=0.9, goal_radius=0.08, time_limit=60.0)
    assert res.solved
    assert np.all(res.p_valid >= cfg.delta) and np.all(res.p_success >= cfg.kappa)
    assert np.all(np.diff(res.p_valid) <= 0) and np.all(np.diff(res.p_success) <= 0)  # bottlenecks
    # Recompute each node's overlap from its returned particles, and the final goal test.
    for x in res.particles:
        assert float(goal_overlap(jnp.asarray(x), 0.08)) >= cfg.kappa - 1e-6
    assert float(goal_fraction(jnp.asarray(res.particles[-1]), Goal(jnp.array([0.05, 0.7]), jnp.array(0.08)))) \
        >= cfg.kappa
    # No node of the path sits in a corridor that fails the per-step delta (y < 0.5 with |x| <= 0.8),
    # except the last one on the way out, since p_s is that of the state a step starts from.
    mids = res.means[:-1]
    in_bad = (np.abs(mids[:, 0]) <= 0.8) & (mids[:, 1] < 0.5)
    assert not np.any(in_bad)


def test_hundred_iterations_on_growing_tree_compile_once():
    env = beliefjax.make("point2d")
    before = compile_count()
    # A capacity no other test uses, so the first plan must compile.
    res, _, _ = _plan(env, capacity=777, max_iterations=100, time_limit=60.0, sync_every=3)
    assert res.iterations == 100 and res.stop_reason == "max_iterations"
    assert res.tree_size > 20  # the tree grew
    assert compile_count() - before == 1
    # Other device parameters (delta, kappa, temperature, seed) reuse the compiled step.
    res2, _, _ = _plan(env, capacity=777, max_iterations=100, time_limit=60.0, sync_every=3, delta=0.95,
                       kappa=0.8, selection_temperature=1.0, seed=5)
    assert compile_count() - before == 1
    assert res2.iterations == 100

    # plan() passes the problem as flat leaves (``_run_flat``, flattened once per plan); the tree it grew
    # must be the one the plain jitted step (``_run_steps``, the earlier dispatch) grows, bit for bit.
    from beliefjax.planner import loop
    from beliefjax.types import Belief

    model, params = _setup(env)
    cfg = PlannerConfig.preset("robust", particles=32, capacity=777, max_iterations=100, time_limit=60.0,
                               sync_every=3)
    goal = loop.planning_goal(env, params, cfg)
    static, sp = cfg.static(), cfg.step_params(float(goal.radius))
    problem = loop.make_problem(model, env, params, goal)
    b0 = start_belief(env, params, cfg, key=jax.random.key(cfg.seed))
    tree = loop._init_tree(problem, Belief(b0.particles), sp, static=static, env=env, key=jax.random.key(cfg.seed))
    for _ in range(100):
        tree = loop._run_steps(tree, problem, sp, static=static, env=env)
    size = int(tree.size)
    assert res.tree_size == size and res.expansions == int(tree.stats.expansions)
    np.testing.assert_array_equal(res.tree_means, np.asarray(tree.nodes.mean)[:size])
    np.testing.assert_array_equal(res.tree_parents, np.asarray(tree.nodes.parent)[:size])
    assert res.pruned["dominated"] == int(tree.stats.pruned_dominated)


def test_unreachable_goal_returns_unsolved_within_time_limit():
    env = beliefjax.make("point2d", corridors=[])
    params = env.default_params()
    # Walls (thicker than a step, so no step jumps them) close the corner around the goal (0.95, -0.9)
    # together with the workspace edges.
    lo = np.array([[0.55, -1.0], [0.55, -0.7]], np.float32)
    hi = np.array([[0.75, -0.5], [1.1, -0.5]], np.float32)
    frame = Obstacles(jnp.asarray(lo), jnp.asarray(hi), jnp.zeros((0, 2)), jnp.zeros((0,)))
    params = params.replace(obstacles=frame)
    limit = 4.0
    res, _, _ = _plan(env, params=params, time_limit=limit, capacity=4096)
    assert not res.solved and len(res.actions) == 0
    assert res.stop_reason in ("time_limit", "exhausted")
    assert res.wall_time < limit + 2.0


def test_standard_and_mean_only_are_configurations():
    env = beliefjax.make("point2d", corridors=[])
    std, cfg, _ = _plan(env, "standard", stop_at_first_solution=True)
    assert cfg.particles == 1 and std.solved and std.particles.shape[1] == 1
    assert set(np.unique(std.p_valid)) <= {0.0, 1.0}
    mo, cfg, _ = _plan(env, "mean_only", stop_at_first_solution=True)
    assert mo.solved
    spread = np.ptp(mo.particles, axis=1)  # collapsed: every node's particles coincide
    assert np.all(spread[1:] < 1e-6)


@pytest.mark.parametrize("bad, match", [
    (dict(delta=0.0), "delta"), (dict(delta=1.5), "delta"), (dict(kappa=-0.1), "kappa"),
    (dict(kappa=1.01), "kappa"), (dict(particles=0), "particles"), (dict(capacity=1), "capacity"),
    (dict(time_limit=0), "time_limit"), (dict(algorithm="fast"), "algorithm"), (dict(batch=0), "batch"),
    (dict(selection_voronoi=1.5), "selection_voronoi"), (dict(selection_cost_weight=-1.0), "selection_cost_weight"),
    (dict(candidate_means="exact"), "candidate_means"), (dict(action_repeats=[]), "action_repeats"),
    (dict(action_repeats=[1, 0]), "action_repeats"), (dict(action_repeats=[2, 2]), "action_repeats"),
])
def test_bad_configs_raise(bad, match):
    with pytest.raises(ValueError, match=match):
        PlannerConfig(**bad)


def test_goal_outside_workspace_and_wrong_belief_raise():
    env = beliefjax.make("point2d")
    model, params = _setup(env)
    cfg = PlannerConfig.preset("robust", particles=8, capacity=64, time_limit=1.0)
    b0 = start_belief(env, params, cfg, key=jax.random.key(0))
    with pytest.raises(ValueError, match="outside the workspace"):
        plan(model, env, b0, cfg, goal=Goal(jnp.array([3.0, 0.0]), jnp.array(0.1)))
    with pytest.raises(ValueError, match="particles of shape"):
        plan(model, env, start_belief(env, params, PlannerConfig(particles=4), key=jax.random.key(0)), cfg)
    with pytest.raises(ValueError, match="unknown algorithm"):
        PlannerConfig.preset("fastest")
    with pytest.raises(ValueError, match=r"unknown planner config field\(s\) \['particle'\]"):
        PlannerConfig.preset("robust", particle=3)


@pytest.mark.parametrize("algorithm", ["robust", "mean_only", "standard"])
def test_planner_yaml_matches_preset(algorithm):
    from omegaconf import OmegaConf

    from beliefjax.config import CONF_DIR, compose
    from beliefjax.planner import from_dict

    cfg = from_dict(compose("plan", [f"planner={algorithm}"]).planner)
    # The YAML presets plan to point2d's goal radius 0.08; the Python presets default to the env's.
    # plan also layers point2d's planning preset (conf/planning/point2d.yaml: K = 6) over the planner.
    system = OmegaConf.to_container(OmegaConf.load(CONF_DIR / "planning" / "point2d.yaml")).get("planner") or {}
    assert cfg == PlannerConfig.preset(algorithm, goal_radius=0.08, **system)


def test_plan_cli(tmp_path, capsys):
    from beliefjax import plan as plan_cli

    out = tmp_path / "plan.json"
    assert plan_cli.main(["env=point2d", "planner=standard", "planner.time_limit=2", "rollouts=20",
                          f"out={out}", "progress=false"]) == 0
    doc = __import__("json").loads(out.read_text())
    assert doc["plan"]["solved"] and doc["rollout"]["num_rollouts"] == 20
    assert plan_cli.main(["planner.kappa=0"]) == 2
    assert "kappa" in capsys.readouterr().err


def test_voronoi_and_heuristic_only_selection_find_path():
    """RRT's Voronoi bias (every slot the node nearest a random state) and selection by the heuristic
    alone (cost weight 0) are settings of the same search: both still solve the obstacle-free map."""
    env = beliefjax.make("point2d", corridors=[], continuous=True)
    for kw in (dict(selection_voronoi=1.0), dict(selection_voronoi=0.5, selection_cost_weight=0.0)):
        res, cfg, params = _plan(env, stop_at_first_solution=True, num_candidates=8, batch=4, **kw)
        assert res.solved, kw
        assert np.linalg.norm(res.means[-1] - np.asarray(env.goal(params).center)) < 0.08


def test_default_selection_unchanged_by_the_new_settings():
    """selection_voronoi = 0 and selection_cost_weight = 1 (the defaults) search exactly as before."""
    env = beliefjax.make("point2d", corridors=[], continuous=True)
    a, _, _ = _plan(env, max_iterations=30, num_candidates=8, batch=2)
    b, _, _ = _plan(env, max_iterations=30, num_candidates=8, batch=2, selection_voronoi=0.0,
                    selection_cost_weight=1.0)
    assert a.tree_size == b.tree_size and np.array_equal(a.tree_means, b.tree_means)


def test_dominance_distance_weights_the_envs_coordinates():
    """Dominance compares belief means in ``Env.dominance_scale``: by default the goal coordinates only;
    the hand weights its loads in, so a squeeze (loads up, position nearly still) is not merged."""
    from beliefjax.planner.search import Footprint, dominance

    def fp(mean, cost):
        one = jnp.asarray(1.0)
        return Footprint(mean=jnp.asarray(mean), cost=jnp.asarray(cost), p_valid=one, p_success=one, spread=one)

    parent, squeezed = fp([0.0, 0.0, 1.5, 1.5], 1.0), fp([0.1, 0.0, 1.514, 1.514], 1.1)
    by_position, with_loads = (1.0, 1.0, 0.0, 0.0), (1.0, 1.0, 50.0, 50.0)
    assert bool(dominance(parent, squeezed, 0.5, by_position)[0])
    assert not bool(dominance(parent, squeezed, 0.5, with_loads)[0])
    assert bool(dominance(parent, squeezed, 1.1, with_loads)[0])  # sqrt(0.1^2 + 2 (50 * 0.014)^2) = 0.997
    assert not bool(dominance(parent, squeezed, 0.5, with_loads)[1])  # the costlier one never dominates
    assert beliefjax.make("point2d").dominance_scale == (1.0, 1.0)


def test_bad_dominance_scale_names_the_env():
    from beliefjax.planner.loop import make_problem

    class Lopsided(type(beliefjax.make("point2d"))):
        @property
        def dominance_scale(self):
            return (1.0,)

    env = Lopsided()
    model, params = _setup(env)
    with pytest.raises(ValueError, match="env 'point2d': dominance_scale \\(1.0,\\) must be 2"):
        make_problem(model, env, params, env.goal(params))



def test_macro_actions_hold_each_action_for_its_repeats():
    """action_repeats: each edge holds its action for one of the repeat counts. The executed plan
    (step_actions) reaches the goal; STANDARD's deterministic edges equal that many model steps."""
    env = beliefjax.make("point2d", corridors=[])
    res, cfg, params = _plan(env, "standard", stop_at_first_solution=True, action_repeats=[1, 4])
    assert res.solved and set(res.repeats.tolist()) <= {1, 4} and 4 in res.repeats.tolist()
    assert len(res.step_actions) == res.repeats.sum() == res.stats()["num_actions"]
    assert res.stats()["num_edges"] == len(res.actions) < len(res.step_actions)
    model, _ = _setup(env)
    x = res.means[0]
    for t, (u, r) in enumerate(zip(res.actions, res.repeats)):  # each edge = r steps of the model's mean
        for _ in range(r):
            x = np.asarray(model.transition.predict(params, jnp.asarray(x), jnp.asarray(u))[0])
        np.testing.assert_allclose(x, res.means[t + 1], atol=1e-5)
    ro = rollout(env, res.step_actions, key=jax.random.key(1), num_rollouts=50, reach_radius=0.1)
    assert ro.valid_rate == 1.0 and ro.reached_rate > 0.9
    # the cost is the means' path length summed step by step; a held action moves the noise-free point in
    # a straight line, so it equals the sum of the edges' chords
    assert res.cost == pytest.approx(np.sum(np.linalg.norm(np.diff(res.means, axis=0), axis=1)), abs=1e-4)
    robust, _, _ = _plan(env, stop_at_first_solution=True, action_repeats=[1, 4])
    assert robust.solved and len(robust.step_actions) == robust.repeats.sum()

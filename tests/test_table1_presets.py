"""The acrobot's planning preset: what ``python -m beliefjax.plan env=acrobot`` resolves is what Table 1 plans with."""

import dataclasses

import pytest
from beliefjax.envs.acrobot import SPARSE_RRT

from beliefjax.config import compose, env_from_config, to_container
from beliefjax.planner import from_dict

# Set by the experiment, not by the system's preset (Table 1's delta / kappa, its limit, its stopping rule).
EXPERIMENT_FIELDS = ("delta", "kappa", "time_limit", "stop_at_first_solution", "seed")


@pytest.fixture(scope="module")
def table1():
    from experiments import table1 as t1

    return t1


def _plan(*overrides):
    c = to_container(compose("plan", list(overrides)))
    return from_dict(c["planner"]), c["env"], c["num_moment_samples"]


def _drop(cfg):
    return {k: v for k, v in dataclasses.asdict(cfg).items() if k not in EXPERIMENT_FIELDS}


@pytest.mark.parametrize("algorithm", ["robust", "standard"])
def test_plan_cli_resolves_table1s_settings(table1, algorithm):
    c, env, planners = table1.load_config([])
    pcfg, env_node, nms = _plan("env=acrobot_swingup", f"planner={algorithm}")  # Table 1's default env
    assert _drop(pcfg) == _drop(planners[algorithm])
    assert env_from_config(env_node) == env_from_config(table1.algorithm_env_node(c, algorithm))
    assert nms == table1.algorithm_models_node(c, algorithm)["num_moment_samples"]
    assert (pcfg.num_candidates, pcfg.dominance_radius, pcfg.batch, pcfg.goal_radius) == (8, 0.3, 8, None)
    if algorithm == "robust":
        assert (pcfg.particles, pcfg.filter_particles, nms) == (50, 8, 1)
        assert (env_node["noiseless_candidate_fraction"], env_node["quadrature_points"]) == (1.0, 1)
    else:
        assert nms == 32 and env_node["noiseless_candidate_fraction"] == 0.0


def test_explicit_overrides_win_over_the_preset(table1):
    pcfg, env_node, nms = _plan("env=acrobot", "planner=robust", "planner.dominance_radius=0.7",
                                "env.quadrature_points=4", "num_moment_samples=3")
    assert (pcfg.dominance_radius, env_node["quadrature_points"], nms) == (0.7, 4, 3)
    c, _, planners = table1.load_config(["experiment.planner.dominance_radius=0.6",
                                         "experiment.by_algorithm.robust.planner.particles=20"])
    assert planners["robust"].dominance_radius == planners["standard"].dominance_radius == 0.6
    assert planners["robust"].particles == 20


def test_acrobot_envs():
    srrt = {f.name: getattr(SPARSE_RRT, f.name) for f in dataclasses.fields(SPARSE_RRT)}
    table = env_from_config(compose("plan", ["env=acrobot", "planner=standard"]).env)
    assert table.name == "acrobot"  # the registry name: checkpoints of this system stay valid
    assert table.config.max_action_steps == 5 and table.config.goal_radius == 2.0
    assert {k: v for k, v in dataclasses.asdict(table.config).items()
            if k not in ("max_action_steps", "goal_radius", "goal_metric")} == {
        k: v for k, v in srrt.items() if k not in ("max_action_steps", "goal_radius", "goal_metric")}
    # env=acrobot: the state ball of radius 2; env=acrobot_swingup (Table 1's default, issue 27) the reference
    # code's tip test, the tip within 0.1 link lengths of the upright, on the same system with the same planner.
    assert table.config.goal_metric == "state"
    swing = env_from_config(_plan("env=acrobot_swingup", "planner=robust")[1])
    assert swing.config == dataclasses.replace(env_from_config(_plan("env=acrobot", "planner=robust")[1]).config,
                                               goal_metric="tip")
    assert _plan("env=acrobot_swingup", "planner=robust")[0] == _plan("env=acrobot", "planner=robust")[0]
    # env=acrobot_sparse_rrt plans with the same durations and goal through its planning preset.
    pcfg, node, _ = _plan("env=acrobot_sparse_rrt", "planner=robust")
    other = env_from_config(node)
    assert other.name == "acrobot_sparse_rrt" and other.config.goal_metric == "state"
    assert other.config == env_from_config(_plan("env=acrobot", "planner=robust")[1]).config
    assert pcfg == _plan("env=acrobot", "planner=robust")[0]


def test_table1_defaults_to_the_reference_goal(table1):
    """Issue 27: Table 1 and its SST peer plan to the reference code's tip goal unless told env=acrobot."""
    from beliefjax.config import CONF_DIR

    for overrides, metric in (([], "tip"), (["env=acrobot"], "state")):
        c, _, _ = table1.load_config(overrides)
        for algorithm in ("standard", "robust"):
            env = env_from_config(table1.algorithm_env_node(c, algorithm))
            assert (env.name, env.config.goal_metric, env.config.goal_radius) == ("acrobot", metric, 2.0)
        assert c["out"].endswith(f"acrobot_{metric}_analytic")
        sst = to_container(compose("sst_peer", [*overrides, f"hydra.searchpath=[file://{CONF_DIR}]"],
                                   config_dir=table1.CONF_DIR))
        assert (sst["env"]["goal_metric"], sst["env"]["max_action_steps"]) == (metric, 1)


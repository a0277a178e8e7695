"""A system's settings come with it: ``python -m beliefjax.plan env=hand`` resolves the planner, radii,
rollouts and workspace Table 3 uses; ``collect env=hand`` the data its models are trained on; the
demo's per-system sizes; an explicit override wins over every preset."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from beliefjax.config import CONF_DIR, compose, to_container
from beliefjax.planner import from_dict

EXPERIMENT_FIELDS = ("time_limit", "stop_at_first_solution", "seed")  # Table 3's own, not the system's
REPO = Path(__file__).resolve().parents[1]


def _table3(overrides=()):
    from experiments import table3 as t3

    c = to_container(compose("table3", [*overrides, f"hydra.searchpath=[file://{CONF_DIR}]"],
                             config_dir=REPO / "experiments" / "conf"))
    return c, {a: t3.planner_config(c["planners"][a], a, c["experiment"]) for a in c["experiment"]["algorithms"]}


def _drop(cfg):
    return {k: v for k, v in dataclasses.asdict(cfg).items() if k not in EXPERIMENT_FIELDS}


@pytest.mark.parametrize("algorithm", ["standard", "mean_only", "robust"])
def test_plan_cli_resolves_table3s_settings(algorithm):
    c, planners = _table3()
    p = to_container(compose("plan", ["env=hand", f"planner={algorithm}"]))
    pcfg, exp = from_dict(p["planner"]), c["experiment"]
    assert _drop(pcfg) == _drop(planners[algorithm])
    assert (pcfg.goal_radius, pcfg.dominance_radius, pcfg.selection_temperature) == (7.0, 0.5, 5.0)  # mm
    assert (p["reach_radius"], p["rollouts"]) == (exp["reach_radius"], exp["rollouts"]) == (10.0, 10)
    assert {k: p["workspace"][k] for k in ("cell", "min_count", "grow")} == \
        {k: exp["workspace"][k] for k in ("cell", "min_count", "grow")}
    # the checkpoints and data the plan CLI loads are the ones Table 3's default models name
    assert (p["transition"], p["validity"], p["workspace"]["data"]) == \
        (c["models"]["checkpoint"], c["models"]["classifier_checkpoint"], c["models"]["data"])


def test_explicit_overrides_win_over_the_hand_preset():
    p = to_container(compose("plan", ["env=hand", "planner.dominance_radius=2.0", "reach_radius=5", "workspace=null"]))
    assert (p["planner"]["dominance_radius"], p["reach_radius"], p["workspace"]) == (2.0, 5, None)
    _, planners = _table3(["experiment.planner.selection_temperature=1.5"])
    assert {planners[a].selection_temperature for a in planners} == {1.5}
    point2d = to_container(compose("plan", ["planner.batch=2"]))
    assert (point2d["planner"]["batch"], point2d["reach_radius"], point2d["workspace"]) == (2, 0.1, None)


def test_collect_defaults_are_the_documented_data():
    hand = to_container(compose("collect", ["env=hand", "out=x"]))
    # the command the hand's model configs document (experiments/conf/models/hand_bnn.yaml)
    documented = (REPO / "experiments/conf/models/hand_bnn.yaml").read_text()
    for key in ("transitions", "max_hold", "episode_length", "episodes_per_shard"):
        assert f"{key}={hand[key]}" in documented, key
    assert hand["backend"] == "native" and "backend=native" in documented
    assert to_container(compose("collect", ["env=hand", "out=x", "max_hold=3"]))["max_hold"] == 3
    acro = to_container(compose("collect", ["env=acrobot", "out=x"]))
    assert f"transitions={acro['transitions']}" in (REPO / "experiments/conf/models/acrobot_bnn.yaml").read_text()
    point2d = to_container(compose("collect", ["out=x"]))
    assert (point2d["transitions"], point2d["max_hold"], point2d["episode_length"]) == (500000, 10, 100)


def test_plan_cli_fits_the_workspace_and_refuses_a_missing_dataset(tmp_path, capsys):
    import beliefjax
    from beliefjax.plan import fit_workspace, main

    env = beliefjax.make("hand")
    with pytest.raises(ValueError, match="is not a dataset"):
        fit_workspace(env, env.default_params(), dict(data=str(tmp_path / "none")))
    assert main(["env=hand", f"workspace.data={tmp_path / 'none'}"]) == 2
    assert "is not a dataset" in capsys.readouterr().err
    # the env's capability: an occupancy grid of the held positions, grown by `grow` cells
    xy = np.stack(np.meshgrid(np.linspace(-20, 20, 41), np.linspace(100, 110, 11)), -1).reshape(-1, 2)
    x = np.concatenate([xy, np.full((len(xy), 2), 1.5)], 1)
    params = env.fit_workspace(env.default_params(), x, cell=1.0, min_count=1, grow=2)
    inside = lambda px, py: bool(env.in_workspace(params, np.asarray([px, py], np.float32)))  # noqa: E731
    assert inside(0.0, 105.0) and inside(21.5, 105.0) and not inside(30.0, 105.0) and not inside(0.0, 90.0)
    with pytest.raises(ValueError, match="no workspace"):
        beliefjax.make("point2d").fit_workspace(None, x)


def test_demo_presets():
    hand = to_container(compose("demo", ["env=hand"]))
    assert (hand["transitions"], hand["rollouts"], hand["out"]) == (300000, 10, "runs/demo_hand")
    assert to_container(compose("demo", ["env=hand", "transitions=5000"]))["transitions"] == 5000
    acro = to_container(compose("demo", ["env=acrobot"]))
    assert (acro["rollouts"], acro["out"]) == (50, "runs/demo_acrobot")
    assert to_container(compose("demo", []))["out"] == "runs/demo"


@pytest.mark.parametrize("env", ["point2d", "point2d_authors"])
def test_plan_cli_resolves_table2s_settings(env):
    from experiments import table2 as t2

    c = to_container(compose("table2", [f"env={env}", f"hydra.searchpath=[file://{CONF_DIR}]"],
                             config_dir=REPO / "experiments" / "conf"))
    for algorithm in c["experiment"]["algorithms"]:
        table = t2.planner_config(c["planners"][algorithm], algorithm, c["experiment"])
        p = to_container(compose("plan", [f"env={env}", f"planner={algorithm}"]))
        assert _drop(from_dict(p["planner"])) == _drop(table)
        assert p["reach_radius"] == c["experiment"]["reach_radius"] == 0.1
        assert (table.batch, table.delta, table.goal_radius) == (6, 0.95 if env == "point2d_authors" else 0.99, 0.08)

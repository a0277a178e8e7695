"""Table 3 on the hand: obstacles in ``is_valid`` and in native rollouts, ``in_workspace``, and the
script on a tiny configuration (a small native dataset, small models, one goal, a short limit)."""

import json

import jax.numpy as jnp
import numpy as np
import pytest
from beliefjax.envs.hand import (
    OBSTACLES_GOALS_1_3,
    OBSTACLES_GOALS_4_6,
    grown,
    make_hand,
    obstacles_of,
    workspace_from_positions,
)

from beliefjax.collect import CollectConfig, collect

RIGHT = np.array([[1.0, -1.0]] * 20)  # moves the object along the arch to +x, about 0.65 mm a step


@pytest.fixture(scope="module")
def hand():
    env = make_hand()
    return env, env.default_params()


def test_obstacles_in_is_valid():
    env = make_hand(obstacles=OBSTACLES_GOALS_4_6)
    params = env.default_params()
    assert env.obstacles(params).ball_center.shape == (6, 2)
    x = lambda px, py: jnp.asarray([px, py, 1.5, 1.5], jnp.float32)  # noqa: E731
    assert not bool(env.is_valid(params, x(32.0, 102.0)))       # the centre of (32, 102, 6)
    assert not bool(env.is_valid(params, x(32.0, 107.9)))       # inside its 6 mm
    assert bool(env.is_valid(params, x(32.0, 108.1)))           # just outside
    inflated = params.replace(obstacles=obstacles_of(OBSTACLES_GOALS_4_6, 1.2))
    assert not bool(env.is_valid(inflated, x(32.0, 108.1)))     # inside 7.2 mm
    assert bool(env.is_valid(make_hand().default_params(), x(32.0, 102.0)))  # no obstacles by default
    with pytest.raises(ValueError, match="obstacles"):
        make_hand(obstacles=((0.0, 0.0, -1.0),))
    assert len(OBSTACLES_GOALS_1_3) == 6


def test_in_workspace_refuses_goals_outside_the_data():
    env = make_hand()
    params = env.default_params()
    assert bool(env.in_workspace(params, jnp.asarray([40.0, 91.0])))  # no workspace: the in-plane box
    assert not bool(env.in_workspace(params, jnp.asarray([0.0, 250.0])))
    rng = np.random.default_rng(0)
    xy = rng.uniform((-10, 100), (10, 120), (4000, 2))
    ws = workspace_from_positions(xy, cell=1.0, min_count=1)
    p = params.replace(workspace=ws)
    assert bool(env.in_workspace(p, jnp.asarray([0.0, 110.0])))
    assert not bool(env.in_workspace(p, jnp.asarray([0.0, 95.0])))
    assert bool(env.in_workspace(p.replace(workspace=grown(ws, 6)), jnp.asarray([0.0, 95.0])))
    from beliefjax.planner import PlannerConfig
    from beliefjax.planner.loop import planning_goal

    with pytest.raises(ValueError, match="outside the workspace"):
        planning_goal(env, p.replace(goal=p.goal.replace(center=jnp.asarray([0.0, 95.0]))), PlannerConfig())


def test_hand_workspace_from_held_positions_file(tmp_path):
    """Table 3's workspace from an .npz of held positions equals the one from the positions themselves;
    a file of another layout is refused by name."""
    from beliefjax.envs.hand.workspace import held_workspace

    from experiments.table3 import hand_workspace

    xy = np.random.default_rng(0).uniform((-10, 100), (10, 120), (3000, 2)).astype(np.float32)
    np.savez(tmp_path / "held.npz", xy=xy)
    ws, held = hand_workspace(str(tmp_path / "held.npz"), 1.0, 2, 1)
    ref = held_workspace(xy, 1.0, 2, 1)
    assert held.shape == (3000, 2) and ws.area == ref.area
    np.testing.assert_array_equal(np.asarray(ws.mask), np.asarray(ref.mask))
    np.savez(tmp_path / "bad.npz", positions=xy)
    with pytest.raises(ValueError, match=r"bad\.npz has no held positions 'xy'"):
        hand_workspace(str(tmp_path / "bad.npz"), 1.0, 2, 1)


def test_native_rollout_into_an_obstacle_fails(hand):
    env, params = hand
    free = env.rollouts_native(params, RIGHT, 3, seed=1)
    assert free["alive"].all() and not free["hit"].any() and not free["dropped"].any()
    assert free["x"].shape == (3, len(RIGHT) + 1, 4)
    assert np.all(free["x"][:, -1, 0] - free["x"][:, 0, 0] > 8.0)  # moved to +x
    again = env.rollouts_native(params, RIGHT, 3, seed=1)
    np.testing.assert_array_equal(free["x"], again["x"])  # deterministic given the seed
    # an obstacle of 3 mm on the path every rollout takes, at step 10
    c = free["x"][:, 10, :2].mean(0)
    blocked = env.rollouts_native(params.replace(obstacles=obstacles_of([(c[0], c[1], 3.0)])), RIGHT, 3, seed=1)
    assert blocked["hit"].all() and not blocked["dropped"].any()
    assert not blocked["alive"][:, -1].any()
    first = np.argmin(blocked["alive"], axis=1)
    assert np.all((first >= 5) & (first <= 11)), first
    d = np.linalg.norm(blocked["x"][np.arange(3), first, :2] - c, axis=1)
    assert np.all(d <= 3.0)  # the state of failure is inside the obstacle ...
    np.testing.assert_array_equal(blocked["x"][:, -1], blocked["x"][np.arange(3), first])  # ... and stays


@pytest.fixture(scope="module")
def tiny_models(tmp_path_factory):
    from beliefjax.train import main as train

    root = tmp_path_factory.mktemp("t3")
    collect(make_hand(), root / "data", CollectConfig(backend="native", transitions=6000, seed=0, episodes_per_shard=16,
                                                      episode_length=600, max_hold=20), progress=False)
    small = ["model.hidden=[32,32]", "model.train.max_epochs=1", "model.train.steps_per_epoch=30", "progress=false",
             "plot=false", "eval_max=200"]
    for m in ("bnn", "classifier"):
        assert train([f"model={m}", f"data={root / 'data'}", f"out={root / m}", *small]) == 0
    return root


def test_table3_tiny_run_and_resume(tiny_models, tmp_path, capsys):
    from experiments import table3

    r = tiny_models
    out = tmp_path / "t3"
    args = [f"models.checkpoint={r / 'bnn' / 'model.msgpack'}",
            f"models.classifier_checkpoint={r / 'classifier' / 'model.msgpack'}", f"models.data={r / 'data'}",
            "experiment.goals=[{center:[8.0,117.0],obstacles:goals_4_6}]", "experiment.runs_per_goal=1",
            "experiment.time_limit=4", "experiment.rollouts=2", "experiment.algorithms=[standard,robust]",
            "planners.robust.particles=32", "experiment.progress=false", f"out={out}"]
    assert table3.main(args) == 0, capsys.readouterr().err
    md = (out / "table3.md").read_text()
    assert "STANDARD (paper)" in md and "ROBUST (paper)" in md and "615.9" in md
    for f in ("table3.csv", "trials.csv", "fig5.png", "config.yaml", "model_info.json"):
        assert (out / f).is_file(), f
    for a in ("standard", "robust"):
        path = out / "trials" / a / "goal1_run0.json"
        rec = json.loads(path.read_text())
        assert rec["goal"] == 0 and rec["goal_x"] == 8.0 and rec["algorithm"] == a
        if rec["solved"]:
            ro = rec["rollouts"]
            assert rec["num_rollouts"] == 2 and len(ro["valid"]) == 2
            assert np.asarray(ro["states"]).shape == (2, rec["num_actions"] + 1, 2)
            assert rec["reached_rate"] <= rec["valid_rate"]
            assert rec["valid_rate"] == pytest.approx(np.mean(ro["valid"]))
            assert rec["valid_rate"] == pytest.approx(1 - np.mean(np.asarray(ro["dropped"]) | np.asarray(ro["hit"])))
            assert 0 <= rec["predicted_valid"] <= 1 and rec["initial_path_length"] >= rec["final_path_length"] - 1e-6
            end = np.asarray(ro["states"])[:, -1]
            reached = np.asarray(ro["valid"]) & (np.linalg.norm(end - [8.0, 117.0], axis=1) <= 10.0)
            assert rec["reached_rate"] == pytest.approx(reached.mean())
        else:
            assert rec["num_rollouts"] == 0 and rec["reached_rate"] is None
    mtime = (out / "trials" / "robust" / "goal1_run0.json").stat().st_mtime_ns
    assert table3.main(args) == 0  # resumed: nothing re-run
    assert (out / "trials" / "robust" / "goal1_run0.json").stat().st_mtime_ns == mtime
    assert table3.main([*args, "experiment.rollouts=3"]) == 2  # another config into the same out
    assert "another config" in capsys.readouterr().err
    # a goal outside the data workspace is refused with a message naming it
    far = [a for a in args if not a.startswith("experiment.goals=")] + [
        "experiment.goals=[{center:[0.0,30.0],obstacles:goals_1_3}]", f"out={tmp_path / 'far'}"]
    assert table3.main(far) == 2
    assert "outside the hand's workspace" in capsys.readouterr().err


def test_snap_routes_judge_and_family():
    """The snap-route census's verdicts on known trajectories: a path through a circle is invalid from the
    step it enters (not after a drop), an inflated circle catches a near miss, reach needs validity."""
    from experiments.hand.snap_routes import family, judge

    us = family(np.array([-1.0, 1.0]), 3, 5, 2)
    assert us.shape == (10, 2) and (us[:3] == [-1, 1]).all() and (us[3:8] == 1).all() and (us[8:] == [-1, 1]).all()
    t = np.linspace(0.0, 1.0, 11)
    line = np.stack([-40 * t, 110 - 30 * t], axis=-1)           # (0, 110) -> (-40, 80)
    x = np.stack([line, line + [0.0, 8.0], line + [0.0, 4.5]])  # (3, 11, 2)
    alive = np.ones((3, 11), bool)
    circle = np.array([[-20.0, 95.0, 4.0]])                     # on the first path
    center = np.array([-40.0, 80.0])
    valid, reached = judge(x, alive, circle, center, 10.0)
    assert valid.tolist() == [False, True, True] and reached.tolist() == [False, True, True]
    valid, _ = judge(x, alive, circle * [1, 1, 1.2], center, 10.0)  # 4.8 mm: the 4.5 mm near miss is caught
    assert valid.tolist() == [False, True, False]
    dropped = alive.copy()
    dropped[0, 3:] = False                                      # dropped before it reached the circle
    valid, reached = judge(x, dropped, circle, center, 10.0)
    assert valid.tolist() == [False, True, True] and not reached[0]

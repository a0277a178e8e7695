"""Table 3's geometry (b): the rule that moves goals and obstacles onto the simulated arch."""

import numpy as np
import pytest

from experiments.hand.arch_geometry import move, our_upper_edge


def test_rule_moves_y_by_the_difference_of_the_upper_edges():
    rng = np.random.default_rng(0)
    x = rng.uniform(-60, 60, 200_000)
    top = 120.0 - 0.002 * x**2  # our arch's top: y uniform in [top - 20, top]
    held = np.stack([x, top - 20 * rng.uniform(0, 1, x.size)], 1)
    centres, edge = our_upper_edge(held, bin_mm=2.0, pct=99.0, min_count=50)
    np.testing.assert_allclose(edge, 120.0 - 0.002 * centres**2 - 0.2, atol=0.25)  # 99 % of a 20 mm band
    theirs = np.array([(-80.0, 130.0), (0.0, 140.0), (80.0, 130.0)])
    pts = np.array([(0.0, 100.0, 4.0), (-40.0, 90.0, 3.0)])
    moved, shift = move(pts, theirs, (centres, edge))
    expect = np.interp(pts[:, 0], theirs[:, 0], theirs[:, 1]) - (120.0 - 0.002 * pts[:, 0] ** 2 - 0.2)
    np.testing.assert_allclose(shift, expect, atol=0.3)
    np.testing.assert_allclose(moved[:, 1], pts[:, 1] - shift)
    np.testing.assert_array_equal(moved[:, [0, 2]], pts[:, [0, 2]])  # x and radii unchanged
    with pytest.raises(ValueError, match=r"x = \[70.0\] lies outside our edge"):
        move(np.array([(70.0, 90.0)]), theirs, (centres, edge))


def test_table3_arch_node_composes_with_the_moved_geometry():
    from beliefjax.config import CONF_DIR as PACKAGE_CONF_DIR
    from beliefjax.config import compose, to_container
    from experiments.table3 import CONF_DIR

    def exp(*over):
        return to_container(compose("table3", [*over, f"hydra.searchpath=[file://{PACKAGE_CONF_DIR}]"],
                                    config_dir=CONF_DIR))["experiment"]

    a, b = exp(), exp("experiment=table3_arch")
    assert [g["center"][0] for g in a["goals"]] == [g["center"][0] for g in b["goals"]]
    assert all(gb["center"][1] < ga["center"][1] for ga, gb in zip(a["goals"], b["goals"]))
    assert b["time_limit"] == a["time_limit"] and b["obstacle_inflation"] == a["obstacle_inflation"]
    for name in a["obstacle_sets"]:
        ra, rb = np.asarray(a["obstacle_sets"][name]), np.asarray(b["obstacle_sets"][name])
        np.testing.assert_array_equal(ra[:, [0, 2]], rb[:, [0, 2]])


def test_geodesic_heuristic_goes_around_walls_and_obstacles():
    """The field is the shortest 8-connected path through free cells: around a wall with one gap, around
    an obstacle circle; bilinear between cell centres; unreachable points get UNREACHABLE."""
    import jax.numpy as jnp
    from beliefjax.envs.hand.workspace import UNREACHABLE, Workspace, geodesic_field

    mask = np.ones((20, 10), bool)
    mask[10, :8] = False  # a wall at x = 10..11 with a gap at y = 8..10
    ws = Workspace(origin=jnp.zeros(2), cell=jnp.asarray(1.0), mask=jnp.asarray(mask))
    f = geodesic_field(ws, np.array([15.5, 0.5]), 0.4)
    d = np.asarray(f.dist)
    assert d[15, 0] == 0 and np.isinf(d[10, 0])
    # cell (5, 0) -> the gap (10, 8): 5 diagonals and 3 straight steps; the same down to (15, 0)
    assert d[5, 0] == pytest.approx(2 * (5 * np.sqrt(2) + 3), rel=1e-6)
    assert float(f.at(jnp.array([5.5, 0.5]))) == pytest.approx(d[5, 0], rel=1e-6)
    mid = float(f.at(jnp.array([6.0, 0.5])))
    assert min(d[5, 0], d[6, 0]) <= mid <= max(d[5, 0], d[6, 0])
    assert float(f.at(jnp.array([10.5, 0.5]))) >= UNREACHABLE
    # an obstacle circle blocks the gap: the left half cannot reach the goal
    g = geodesic_field(ws, np.array([15.5, 0.5]), 0.4, np.array([[10.5, 9.0, 2.0]]))
    assert np.isinf(np.asarray(g.dist)[5, 0])


def test_hand_heuristic_reads_the_field():
    import jax.numpy as jnp
    from beliefjax.envs.hand import make_hand
    from beliefjax.envs.hand.workspace import workspace_from_positions

    from beliefjax.env import Goal

    env = make_hand()
    p = env.default_params()
    goal = Goal(jnp.array([30.0, 110.0]), jnp.asarray(5.0))
    x = jnp.array([0.0, 118.0, 1.5, 1.5])
    assert float(env.heuristic(p, x, goal)) == pytest.approx(float(np.hypot(30, 8)), rel=1e-5)
    with pytest.raises(ValueError, match="needs params.workspace"):
        env.with_geodesic_heuristic(p, goal.center, 5.0)
    xs, ys = np.meshgrid(np.linspace(-40, 40, 161), np.linspace(100, 125, 51))
    ws = workspace_from_positions(np.stack([xs.ravel(), ys.ravel()], 1), cell=1.0)
    q = env.with_geodesic_heuristic(p.replace(workspace=ws), goal.center, 5.0, np.array([[15.0, 112.0, 6.0]]))
    h = float(env.heuristic(q, x, goal))
    assert h > float(np.hypot(30, 8)) - 5.0 and np.isfinite(h)  # no shorter than the straight line to the ball

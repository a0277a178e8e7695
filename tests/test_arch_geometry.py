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

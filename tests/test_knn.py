"""The device kNN (grid index, k-d partition and blocked brute force) against scipy's cKDTree."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.spatial import cKDTree

from beliefjax.models.knn import _partition_level, build_index, knn


@pytest.fixture
def x64():
    prev = jax.config.jax_enable_x64
    jax.config.update("jax_enable_x64", True)
    yield
    jax.config.update("jax_enable_x64", prev)


def _data(rng, n=3000):
    """Clustered continuous coordinates plus one discrete column (like a discrete action)."""
    centers = rng.uniform(-2, 2, (6, 2))
    x = centers[rng.integers(0, 6, n)] + rng.normal(0, rng.uniform(0.05, 0.6, (n, 1)), (n, 2))
    a = rng.choice([-1.5, 0.0, 1.5], size=(n, 1))
    return np.concatenate([x, a], axis=1)


def _queries(rng, pts, q=400):
    near = pts[rng.integers(0, len(pts), q)] + rng.normal(0, 0.05, (q, pts.shape[1]))
    far = rng.uniform(-6, 6, (40, pts.shape[1]))  # outside the data: exercises the grid's outer cells
    return np.concatenate([near, far])


@pytest.mark.parametrize("kind,opts", [("grid", {}), ("grid", dict(cell_quantile=0.05, max_cap=8, levels=1)),
                                       ("brute", dict(block=257, query_block=100)),
                                       ("partition", {}), ("partition", dict(leaf_size=16, probe=1, levels=1)),
                                       ("partition", dict(leaf_size=5000))])
def test_knn_matches_ckdtree_x64(x64, kind, opts):
    rng = np.random.default_rng(0)
    pts, k = _data(rng), 15
    q = _queries(rng, pts)
    spec, index = build_index(pts, k, kind=kind, brute_above=10.0, reads_above=np.inf, **opts)  # never replaced
    assert spec.kind == kind
    d2, pos = jax.jit(lambda i, z: knn(spec, i, z, k))(index, jnp.asarray(q))
    ref_d, ref_i = cKDTree(pts).query(q, k=k)
    np.testing.assert_allclose(np.sqrt(np.asarray(d2)), ref_d, rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(np.asarray(index.order)[np.asarray(pos)], ref_i)


@pytest.mark.parametrize("kind", ["grid", "partition"])
def test_knn_float32_and_vmap_flattening(kind):
    rng = np.random.default_rng(1)
    pts = _data(rng).astype(np.float32)
    q = _queries(rng, pts, q=200).astype(np.float32)
    spec, index = build_index(pts, 10, kind=kind)
    assert spec.kind == kind
    flat = jax.jit(lambda i, z: knn(spec, i, z, 10))(index, jnp.asarray(q))
    ref_d, _ = cKDTree(pts.astype(np.float64)).query(q.astype(np.float64), k=10)
    np.testing.assert_allclose(np.sqrt(np.asarray(flat[0])), ref_d, rtol=2e-5, atol=2e-6)
    # vmap over a batch of query sets (as over beliefs) and over single queries: same answer.
    batched = jax.jit(jax.vmap(lambda z: knn(spec, index, z, 10)))(jnp.asarray(q[:240]).reshape(4, 60, -1))
    single = jax.jit(jax.vmap(jax.vmap(lambda z: knn(spec, index, z, 10))))(jnp.asarray(q[:240]).reshape(4, 60, -1))
    np.testing.assert_array_equal(np.asarray(batched[1]).reshape(240, 10), np.asarray(flat[1])[:240])
    np.testing.assert_array_equal(np.asarray(single[1]).reshape(240, 10), np.asarray(flat[1])[:240])


def test_knn_bad_input():
    pts = np.random.default_rng(2).normal(size=(50, 3))
    with pytest.raises(ValueError, match="k = 60 neighbours requested but the training set has only N = 50"):
        build_index(pts, 60)
    with pytest.raises(ValueError, match="empty"):
        build_index(np.zeros((0, 3)), 1)
    bad = pts.copy()
    bad[[3, 7], 1] = np.nan
    with pytest.raises(ValueError, match="2 of 50 points have NaN or inf"):
        build_index(bad, 5)
    with pytest.raises(ValueError, match="must be \\(N, d\\)"):
        build_index(pts[:, 0], 5)


def test_clustered_points_get_the_partition_index():
    """A grid whose busiest neighbourhood holds a large share of the points (clustered data: most points
    in one small blob, a sparse rest) would read that share for every query; build_index returns the
    k-d partition then (or brute force, on request), uniform points keep the grid, and all answer exactly."""
    rng = np.random.default_rng(0)
    uniform = rng.uniform(-1, 1, (20_000, 3))
    clustered = np.concatenate([0.01 * rng.normal(size=(15_000, 3)), rng.uniform(-1, 1, (5_000, 3))])
    q = rng.uniform(-0.5, 0.5, (64, 3))
    assert build_index(clustered.astype(np.float32), 16, clustered="brute")[0].kind == "brute"
    for pts, want in ((uniform, "grid"), (clustered, "partition")):
        spec, index = build_index(pts.astype(np.float32), 16)
        assert spec.kind == want
        _, pos = knn(spec, index, jnp.asarray(q, jnp.float32), 16)
        got = np.sort(np.asarray(index.order)[np.asarray(pos)], axis=1)
        _, ref = cKDTree(pts.astype(np.float32)).query(q.astype(np.float32), k=16)
        assert np.mean(np.all(got == np.sort(ref, axis=1), axis=1)) > 0.98  # float32 ties aside
    spec, _ = build_index(clustered.astype(np.float32), 16, brute_above=10.0, reads_above=np.inf)
    assert spec.kind == "grid"  # the rule can be turned off


def test_partition_duplicates_and_every_fallback_level(x64):
    """Many exact copies of a few points (ties across leaves) and queries far outside the data; a
    partition made to certify almost nothing at its first levels still answers exactly (the later
    levels and brute force), and its automatic probe certifies nearly every query at once."""
    rng = np.random.default_rng(3)
    pts = _data(rng, 2000)
    pts = np.concatenate([pts, np.repeat(pts[:5], 60, axis=0), np.repeat(pts[5:6] + 10.0, 30, axis=0)])
    q = np.concatenate([_queries(rng, pts, q=200), pts[:5], pts[5:6] + 10.0])
    k = 40
    ref_d, _ = cKDTree(pts).query(q, k=k)

    def check(spec, index):
        d2, pos = jax.jit(lambda i, z: knn(spec, i, z, k))(index, jnp.asarray(q))
        rows = np.asarray(index.order)[np.asarray(pos)]
        np.testing.assert_allclose(np.sqrt(np.asarray(d2)), ref_d, rtol=1e-12, atol=1e-12)
        assert all(len(set(r)) == k for r in rows)  # k distinct points...
        np.testing.assert_allclose(np.linalg.norm(pts[rows] - q[:, None], axis=-1), ref_d, atol=1e-12)  # ...at those

    first = jax.jit(lambda s, i, z: _partition_level(s, 0, k, i, z), static_argnums=0)
    spec, index = build_index(pts, k, kind="partition", leaf_size=8, probe=1, levels=1)
    assert spec.ring[0] == -(-k // int(np.diff(np.asarray(index.cell_start)).min()))  # leaves that hold k
    assert spec.ring[1] == 4 * spec.ring[0]
    assert float(np.mean(np.asarray(first(spec, index, jnp.asarray(q))[2]))) < 0.5
    check(spec, index)
    spec, index = build_index(pts, k, kind="partition")
    assert float(np.mean(np.asarray(first(spec, index, jnp.asarray(q[:200]))[2]))) > 0.9
    check(spec, index)


def test_partition_small_sets():
    """One leaf (N <= leaf_size) with k = N, and leaves of one point: still exact."""
    rng = np.random.default_rng(4)
    for n, k, leaf in ((30, 30, 256), (64, 5, 1)):
        pts = rng.normal(size=(n, 3))
        spec, index = build_index(pts, k, kind="partition", leaf_size=leaf, levels=0)
        assert spec.kind == "partition" and int(index.cell_start[-1]) == n
        q = rng.normal(size=(20, 3)) * 3
        d2, _ = knn(spec, index, jnp.asarray(q), k)
        ref_d, _ = cKDTree(pts).query(q, k=k)
        np.testing.assert_allclose(np.sqrt(np.asarray(d2)), ref_d.reshape(20, k), rtol=2e-5, atol=2e-6)
    with pytest.raises(ValueError, match="leaf_size"):
        build_index(pts, 3, kind="partition", leaf_size=0)
    with pytest.raises(ValueError, match="kind 'kd' is not one of"):
        build_index(pts, 3, kind="kd")

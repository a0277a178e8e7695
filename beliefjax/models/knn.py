"""Exact k-nearest-neighbour search on the device, for the local GP (Sec. 4.1.1).

Three searches behind one call, ``knn(spec, index, queries, k)``:

- ``brute``: every query against every training point, in blocks of training points scanned with
  ``lax.scan`` while a running top-k is kept, so memory stays ``O(query_block * (block + k))`` for any
  N. Right on a GPU.
- ``grid``: the normalised inputs are cut into cells (uniform cells along continuous dimensions; one
  cell per value along dimensions that take few, well-separated values, such as a discrete action);
  the points are sorted by cell. A query scans the cells within ``ring`` cells of its own and keeps the
  top k. The result is exact when k candidates were found, no scanned range of cells held more points
  than its slot capacity, and the k-th distance is no larger than the distance from the query to the edge of the
  scanned block (every point outside lies farther). Queries that fail the check are searched again
  with one more ring, and so on for ``levels`` rings, then by brute force: the answer is always the
  exact k nearest neighbours. Fast on a CPU, where brute force over millions of points dominates.
- ``partition``: for clustered points (the hand's, where a grid's busiest cells hold thousands): a
  balanced k-d split of the points into leaves of ``leaf_size`` points (every node cut at the median of
  its widest dimension, host side, once), the leaves contiguous in the sorted
  points with the bounding boxes of their points. A query ranks all leaves by the lower bound of its
  distance to their boxes, scans the ``probe`` nearest leaves and keeps the top k; it is exact when the
  k-th distance is no larger than the bound of the nearest unscanned leaf (every point there lies at
  least that far). ``probe`` is set at build time to the leaves that 99 % of a sample of the points
  need (cKDTree on the host); the rest are searched again with 4x and 16x the leaves, then by brute
  force. The work per query is the leaf ranking (linear in the leaves, cheap) and ``probe`` leaves.
  ``build_index``'s default (grid) returns this index when the grid would read too much.

All are written for a flat batch of queries; ``jax.vmap`` over queries (for example over beliefs in
the planner) is caught by a ``custom_vmap`` rule that flattens the batch into one search, so the
data-dependent fallback loop runs once for all queries rather than once per vmapped lane.
"""

from __future__ import annotations

import dataclasses
import functools
import itertools

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

KINDS = ("grid", "brute", "partition")
_PARTITION_ENTRIES = 1 << 22


@dataclasses.dataclass(frozen=True)
class IndexSpec:
    """Static part of a neighbour index (shapes and search settings).

    kind: "grid", "brute" or "partition"; shape: cells per dimension (partition: (leaves,)); ring:
    cells searched on each side of the query's cell per dimension at the first level (partition: the
    leaves scanned at each level); levels: extra rings (leaf counts) tried before brute force; caps:
    slots read per range of cells at each level (partition: (points of the largest leaf,)); block:
    training points per brute-force block; query_block: queries per brute-force chunk;
    fallback_chunk: queries re-searched at once by a fallback level.
    """

    kind: str = "grid"
    shape: tuple[int, ...] = ()
    ring: tuple[int, ...] = ()
    levels: int = 2
    caps: tuple[int, ...] = ()
    strip: int = 0
    block: int = 8192
    query_block: int = 2048
    fallback_chunk: int = 512

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @staticmethod
    def from_dict(d: dict) -> IndexSpec:
        d = dict(d)
        for f in ("shape", "ring", "caps"):
            d[f] = tuple(int(v) for v in d.get(f, ()))
        return IndexSpec(**d)


@struct.dataclass
class NeighborIndex:
    """Arrays of a neighbour index.

    points: (N, d) training inputs, sorted by cell (grid), by leaf (partition) or as given (brute);
    order: (N,) int32 original row of each sorted point;
    cell_start: (C + 1,) int32 first sorted position of each cell or leaf ((1,) for brute);
    edges: (d, E) float per dimension: the grid's interior cell edges, padded with +inf; the
    partition's (d, 2C + N) leaf box corners (lower, then upper) and the sorted points, column by
    column (XLA's CPU loops over a minor dimension of d = 6 ran 7-13x slower than over rows).
    """

    points: jax.Array
    order: jax.Array
    cell_start: jax.Array
    edges: jax.Array

    @property
    def size(self) -> int:
        return int(self.points.shape[0])


# --------------------------------------------------------------------------------------------------
# Building (host side, once per dataset)
# --------------------------------------------------------------------------------------------------
def build_index(points, k: int, *, kind: str = "grid", cell_quantile: float = 0.9, cell_scale: float = 1.0,
                max_discrete: int = 64, max_cap: int = 4096, levels: int = 2, block: int = 8192,
                query_block: int = 2048, fallback_chunk: int = 512, max_cells: int | None = None,
                seed: int = 0, brute_above: float = 0.125, leaf_size: int = 256, probe: int = 0,
                probe_quantile: float = 0.99, clustered: str = "partition",
                reads_above: float = 256.0) -> tuple[IndexSpec, NeighborIndex]:
    """Build a neighbour index over ``points`` (N, d) for searches of ``k`` neighbours.

    The grid's cell width along continuous dimensions is ``cell_scale`` times the ``cell_quantile``
    of the k-th neighbour distance of a sample of the points (measured with scipy's cKDTree, host
    side). Dimensions with at most ``max_discrete`` distinct values spaced wider than twice that get
    one cell per value and are searched only in the query's own cell (ring 0).

    Clustered points defeat a grid: where a few cells hold thousands of points, every query reads
    its whole neighbourhood of cells at the largest cell's size. When one query would read more than
    ``brute_above`` of all N points or more than ``reads_above * max(k, 16)`` (slots at the first
    level, as many as its busiest range of cells holds), the ``clustered`` kind is returned
    instead, a k-d partition by default ("brute": brute force): on the hand's 500,000 transitions the
    grid read 110,592 slots per query and answered 500 queries in 31 s, brute force in 1.9 s (2-core
    CPU), the partition in about 0.1 s (docs/BENCHMARKS.md); point2d's grid reads about 2 % of N and
    stays (there it beat the partition on batches of queries).

    kind "partition": ``leaf_size`` most points per leaf; ``probe`` leaves scanned at the first
    level (0: the ``probe_quantile`` of the leaves that a sample of 1,024 points needs); ``levels``
    more levels of 4x the leaves before brute force.
    """
    pts = np.asarray(points)
    if pts.ndim != 2:
        raise ValueError(f"knn: points must be (N, d), got shape {pts.shape}")
    n, d = pts.shape
    check_k(k, n)
    if not np.all(np.isfinite(pts)):
        bad = int(np.sum(~np.all(np.isfinite(pts), axis=1)))
        raise ValueError(f"knn: {bad} of {n} points have NaN or inf coordinates")
    if kind == "brute":
        return _brute(pts, block, query_block, fallback_chunk)
    if kind == "partition":
        return _partition(pts, k, leaf_size, probe, probe_quantile, levels, block, query_block, fallback_chunk, seed)
    if kind != "grid":
        raise ValueError(f"knn: kind {kind!r} is not one of {KINDS}")
    if clustered not in ("partition", "brute"):
        raise ValueError(f"knn: clustered = {clustered!r} is not one of 'partition', 'brute'")
    spec, index = _grid(pts, k, cell_quantile, cell_scale, max_discrete, max_cap, levels, block, query_block,
                        fallback_chunk, max_cells, seed, brute_above, reads_above)
    if spec is None:  # too clustered for the grid
        if clustered == "brute":
            return _brute(pts, block, query_block, fallback_chunk)
        return _partition(pts, k, leaf_size, probe, probe_quantile, levels, block, query_block, fallback_chunk, seed)
    return spec, index


def _brute(pts: np.ndarray, block: int, query_block: int, fallback_chunk: int) -> tuple[IndexSpec, NeighborIndex]:
    n, d = pts.shape
    spec = IndexSpec(kind="brute", block=block, query_block=query_block, fallback_chunk=fallback_chunk, levels=0)
    index = NeighborIndex(jnp.asarray(pts), jnp.arange(n, dtype=jnp.int32), jnp.zeros((1,), jnp.int32),
                          jnp.full((d, 1), jnp.inf, pts.dtype))
    return spec, index


def _grid(pts, k, cell_quantile, cell_scale, max_discrete, max_cap, levels, block, query_block, fallback_chunk,
          max_cells, seed, brute_above, reads_above) -> tuple[IndexSpec | None, NeighborIndex | None]:
    from scipy.spatial import cKDTree

    n, d = pts.shape

    rng = np.random.default_rng(seed)
    sample = pts[rng.choice(n, size=min(n, 2048), replace=False)].astype(np.float64)
    tree = cKDTree(pts.astype(np.float64))
    # The sample is part of the points, so its (k+1)-th neighbour stands for a new query's k-th.
    kk = min(k + 1, n)
    dk, _ = tree.query(sample, k=kk)
    dk = dk.reshape(len(sample), -1)[:, -1]
    lo, hi = pts.min(0).astype(np.float64), pts.max(0).astype(np.float64)
    h = max(float(np.quantile(dk, cell_quantile)) * cell_scale, 1e-6 * float(np.max(hi - lo)), 1e-30)
    max_cells = max_cells or max(4 * n, 1 << 16)

    def make_edges(h: float):
        edges, rings = [], []
        for j in range(d):
            vals = np.unique(pts[:, j])
            if 1 < len(vals) <= max_discrete and np.min(np.diff(vals)) > 2 * h:
                edges.append(0.5 * (vals[1:] + vals[:-1]))  # one cell per value
                rings.append(0)
            elif hi[j] - lo[j] <= h or len(vals) == 1:
                edges.append(np.zeros((0,)))
                rings.append(0)
            else:
                g = int(np.floor((hi[j] - lo[j]) / h))
                edges.append(lo[j] + h * np.arange(1, g))
                rings.append(1)
        return edges, rings

    edges, rings = make_edges(h)
    while int(np.prod([len(e) + 1 for e in edges], dtype=np.float64)) > max_cells:
        h *= 1.25  # too many cells for a dense cell table: coarser cells, more points per cell
        edges, rings = make_edges(h)
    shape = tuple(len(e) + 1 for e in edges)
    # Cells are numbered with the "strip" dimension (a searched dimension with the most cells) last, so
    # that the cells of a block adjacent along it are contiguous in sorted order: one range per strip.
    searched = [j for j in range(d) if rings[j] > 0]
    strip = max(searched, key=lambda j: shape[j]) if searched else d - 1
    strides = _strides(shape, strip)
    coords = np.stack([np.searchsorted(e, pts[:, j], side="right") for j, e in enumerate(edges)], 1)
    cell = coords.astype(np.int64) @ strides
    order = np.argsort(cell, kind="stable")
    counts = np.bincount(cell, minlength=int(np.prod(shape)))
    cell_start = np.concatenate([[0], np.cumsum(counts)]).astype(np.int32)
    caps = []
    for level in range(levels + 1):
        r = rings[strip] + level if rings[strip] > 0 else 0
        r = min(r, shape[strip] - 1)
        # Most points in any 2r+1 consecutive cells along the strip dimension.
        c = np.moveaxis(counts.reshape([shape[j] for j in range(d) if j != strip] + [shape[strip]]), -1, 0)
        csum = np.concatenate([np.zeros((1,) + c.shape[1:], np.int64), np.cumsum(c, axis=0)])
        hi_i = np.minimum(np.arange(shape[strip]) + r + 1, shape[strip])
        lo_i = np.maximum(np.arange(shape[strip]) - r, 0)
        window = csum[hi_i] - csum[lo_i]
        n_strips = int(np.prod([2 * (min(rings[j] + level, shape[j] - 1) if rings[j] > 0 else 0) + 1
                                for j in range(d) if j != strip]))
        if level == 0:
            busiest = max(int(window.max()), 1)
        cap = int(min(max(int(window.max()), 1), max_cap))
        caps.append(max(cap, -(-k // n_strips)))  # every level must offer at least k slots
    strips0 = int(np.prod([2 * min(rings[j], shape[j] - 1) + 1 for j in range(d) if j != strip and rings[j] > 0]))
    # The slots a query would read for every range to fit, whether or not max_cap cuts them: on the
    # hand's 2.4 M transitions the cut caps read 4.6 % of N, but the busiest ranges overflowed and their
    # queries went on to brute force (105 ms a query against brute force's 63, 2026-12-21).
    # Besides a share of N, an absolute limit: a partition reads about 30-70 k points (hand, point2d),
    # point2d's grid 10 k (its anchors' 75 k at k = 1), the hand's more than 1,100 k.
    if strips0 * max(busiest, caps[0]) > min(brute_above * n, reads_above * max(k, 16)):
        return None, None
    width = max(max(len(e) for e in edges), 1)
    edge_arr = np.full((d, width), np.inf, pts.dtype)
    for j, e in enumerate(edges):
        edge_arr[j, : len(e)] = e
    spec = IndexSpec(kind="grid", shape=shape, ring=tuple(rings), levels=levels, caps=tuple(caps), strip=strip,
                     block=block, query_block=query_block, fallback_chunk=fallback_chunk)
    index = NeighborIndex(jnp.asarray(pts[order]), jnp.asarray(order.astype(np.int32)), jnp.asarray(cell_start),
                          jnp.asarray(edge_arr))
    return spec, index

def _partition(pts: np.ndarray, k: int, leaf_size: int, probe: int, probe_quantile: float, levels: int, block: int,
               query_block: int, fallback_chunk: int, seed: int) -> tuple[IndexSpec, NeighborIndex]:
    """Balanced k-d partition into ``ceil(N / leaf_size)`` leaves of equal size (to one point): every
    node is cut at the median of its widest dimension (in proportion to its leaves); the leaves are
    contiguous in the sorted points and carry the bounding boxes of their points."""
    n, d = pts.shape
    if not isinstance(leaf_size, int | np.integer) or leaf_size <= 0:
        raise ValueError(f"knn: leaf_size = {leaf_size!r} must be a positive integer")
    leaves = -(-n // leaf_size)
    start = np.arange(leaves + 1, dtype=np.int64) * n // leaves  # leaf j: sorted points [start[j], start[j+1])
    x = pts.astype(np.float64)
    order = np.arange(n)
    nodes = np.array([0, leaves])  # node i: leaves [nodes[i], nodes[i + 1])
    while len(nodes) <= leaves:
        bounds = start[nodes]
        xs = x[order]
        spread = np.maximum.reduceat(xs, bounds[:-1], axis=0) - np.minimum.reduceat(xs, bounds[:-1], axis=0)
        counts = np.diff(bounds)
        dim = np.repeat(np.argmax(spread, axis=1), counts)
        # Each node sorted by its widest coordinate, then cut at its middle leaf: a split at the median.
        order = order[np.lexsort((xs[np.arange(n), dim], np.repeat(np.arange(len(counts)), counts)))]
        mid = (nodes[:-1] + nodes[1:]) // 2
        nodes = np.unique(np.concatenate([nodes, mid]))
    xs = pts[order]
    lo = np.minimum.reduceat(xs, start[:-1], axis=0)
    hi = np.maximum.reduceat(xs, start[:-1], axis=0)
    sizes = np.diff(start)
    fewest = -(-k // int(sizes.min()))  # leaves that surely hold k points
    if probe <= 0:
        # Leaves whose boxes come nearer than the k-th neighbour, for a sample of the points (their own
        # point aside: the (k+1)-th); a query is certified when they all were scanned.
        from scipy.spatial import cKDTree

        rng = np.random.default_rng(seed)
        sample = x[rng.choice(n, size=min(n, 1024), replace=False)]
        dk = cKDTree(x).query(sample, k=min(k + 1, n))[0].reshape(len(sample), -1)[:, -1]
        lb = np.zeros((len(sample), leaves))
        for j in range(d):
            lb += np.maximum(np.maximum(lo[:, j] - sample[:, j, None], sample[:, j, None] - hi[:, j]), 0) ** 2
        need = np.sum(lb < dk[:, None] ** 2, axis=1)
        probe = int(np.ceil(np.quantile(need, probe_quantile)))
    probe = min(max(probe, fewest), leaves)
    probes = [probe]
    while len(probes) <= levels and probes[-1] < leaves:
        probes.append(min(4 * probes[-1], leaves))
    spec = IndexSpec(kind="partition", shape=(leaves,), ring=tuple(probes), levels=len(probes) - 1,
                     caps=(int(sizes.max()),), block=block, query_block=query_block, fallback_chunk=fallback_chunk)
    index = NeighborIndex(jnp.asarray(xs), jnp.asarray(order.astype(np.int32)), jnp.asarray(start.astype(np.int32)),
                          jnp.asarray(np.concatenate([lo, hi, xs]).T))
    return spec, index


def _strides(shape: tuple[int, ...], strip: int) -> np.ndarray:
    d = len(shape)
    major = [j for j in range(d) if j != strip] + [strip]
    strides = np.zeros(d, np.int64)
    acc = 1
    for j in reversed(major):
        strides[j] = acc
        acc *= shape[j]
    return strides


def check_k(k: int, n: int) -> None:
    if not isinstance(k, int | np.integer) or k <= 0:
        raise ValueError(f"knn: k = {k!r} must be a positive integer")
    if n == 0:
        raise ValueError("knn: the training set is empty (N = 0)")
    if k > n:
        raise ValueError(f"knn: k = {k} neighbours requested but the training set has only N = {n} points")


# --------------------------------------------------------------------------------------------------
# Searching (device side)
# --------------------------------------------------------------------------------------------------
def knn(spec: IndexSpec, index: NeighborIndex, queries: jax.Array, k: int) -> tuple[jax.Array, jax.Array]:
    """Exact k nearest neighbours of ``queries`` (Q, d) or (d,).

    Returns ``(sqdist, pos)``, each (Q, k) (or (k,)), sorted by distance; ``pos`` indexes
    ``index.points`` (``index.order[pos]`` is the row in the points the index was built from).
    """
    if k > index.points.shape[0]:
        check_k(k, index.points.shape[0])
    single = queries.ndim == 1
    q = queries[None] if single else queries
    d2, pos = _search_fn(spec, k)(index, q)
    return (d2[0], pos[0]) if single else (d2, pos)


@functools.lru_cache(maxsize=64)
def _search_fn(spec: IndexSpec, k: int):
    impl = functools.partial(_search_flat, spec, k)

    @jax.custom_batching.custom_vmap
    def search(index, q):
        return impl(index, q)

    @search.def_vmap
    def _rule(axis_size, in_batched, index, q):
        index_batched, q_batched = in_batched
        if any(jax.tree.leaves(index_batched)):
            # A batch of indexes (unusual): search each with its own queries.
            qq = q if q_batched else jnp.broadcast_to(q, (axis_size,) + q.shape)
            idx = jax.tree.map(lambda a, b: a if b else jnp.broadcast_to(a, (axis_size,) + a.shape),
                               index, index_batched)
            return jax.lax.map(lambda args: impl(*args), (idx, qq)), (True, True)
        if not q_batched:
            return search(index, q), (False, False)
        flat = q.reshape((-1, q.shape[-1]))
        d2, pos = search(index, flat)
        shape = q.shape[:-1] + (k,)
        return (d2.reshape(shape), pos.reshape(shape)), (True, True)

    return search


def _search_flat(spec: IndexSpec, k: int, index: NeighborIndex, q: jax.Array):
    if spec.kind == "brute":
        return brute_force(index.points, q, k, block=spec.block, query_block=spec.query_block)
    level_fn = _partition_level if spec.kind == "partition" else _grid_level

    def chunk(level: int, limit: int) -> int:
        if spec.kind != "partition":
            return limit
        # A partition query holds a lower bound per leaf and its candidates: keep a chunk's arrays to
        # about 4 M entries (16 MB in float32) each.
        return max(1, min(limit, _PARTITION_ENTRIES // (spec.shape[0] + spec.ring[level] * spec.caps[0])))

    d2, pos, ok = _chunked(lambda qc: level_fn(spec, 0, k, index, qc), q, chunk(0, spec.query_block))
    for level in range(1, spec.levels + 1):

        def fix(idx, level=level):
            return level_fn(spec, level, k, index, q[idx])

        # A partition's first level certifies about 99 % of the queries (its probe is set so).
        d2, pos, ok = _fallback(fix, d2, pos, ok, chunk(level, spec.fallback_chunk),
                                32 if spec.kind == "partition" and level == 1 else 8)

    def brute(idx):
        bd, bp = brute_force(index.points, q[idx], k, block=spec.block, query_block=spec.query_block)
        return bd, bp, jnp.ones(idx.shape, bool)

    d2, pos, _ = _fallback(brute, d2, pos, ok, spec.fallback_chunk)
    return d2, pos


def _chunked(fn, q: jax.Array, chunk: int):
    """``fn`` over chunks of ``chunk`` queries (``lax.map``), so that memory stays bounded."""
    nq, d = q.shape
    if nq <= chunk:
        return fn(q)
    nc = -(-nq // chunk)
    qpad = jnp.concatenate([q, jnp.broadcast_to(q[:1], (nc * chunk - nq, d))])
    out = jax.lax.map(fn, qpad.reshape(nc, chunk, d))
    return jax.tree.map(lambda a: a.reshape((nc * chunk,) + a.shape[2:])[:nq], out)


def _fallback(fn, d2, pos, ok, chunk, share: int = 8):
    """Re-search the queries with ``ok == False`` in chunks of ``chunk``, on the device."""
    q_count = ok.shape[0]
    # A few percent of the queries fail a level: a chunk of an eighth of them (``share``; at most
    # ``chunk``) is usually one pass, and a small batch (the planner's K beliefs) re-searches one query,
    # not all K.
    chunk = min(chunk, max(1, -(-q_count // share)))

    def cond(carry):
        return jnp.any(~carry[3])

    def body(carry):
        d2, pos, ok, pending = carry
        idx = jnp.nonzero(~pending, size=chunk, fill_value=q_count)[0]
        safe = jnp.minimum(idx, q_count - 1)
        nd, npos, nok = fn(safe)
        d2 = d2.at[idx].set(nd, mode="drop")
        pos = pos.at[idx].set(npos, mode="drop")
        ok = ok.at[idx].set(nok, mode="drop")
        pending = pending.at[idx].set(True, mode="drop")
        return d2, pos, ok, pending

    def loop(d2, pos, ok):
        d2, pos, ok, _ = jax.lax.while_loop(cond, body, (d2, pos, ok, ok))
        return d2, pos, ok

    # The loop behind a cond: with a single query XLA ran the loop's body once even when no query
    # had failed (a brute-force search of every point, 4 ms on 500,000 points, every planner step).
    return jax.lax.cond(jnp.all(ok), lambda *a: a, loop, d2, pos, ok)


def _grid_level(spec: IndexSpec, level: int, k: int, index: NeighborIndex, q: jax.Array):
    """Top-k among the cells within ``ring + level`` of each query's cell, and whether it is exact."""
    d = q.shape[-1]
    ring = tuple(min(r + level, g - 1) if r > 0 else 0 for r, g in zip(spec.ring, spec.shape))
    cap = spec.caps[level]
    s = spec.strip
    shape = jnp.asarray(spec.shape, jnp.int32)
    strides = jnp.asarray(_strides(spec.shape, s), jnp.int32)
    coords = jax.vmap(lambda e, z: jnp.searchsorted(e, z, side="right"), in_axes=(0, 1), out_axes=1)(
        index.edges, q).astype(jnp.int32)  # (Q, d)
    ranges = [range(-r, r + 1) if j != s else range(1) for j, r in enumerate(ring)]
    offsets = np.array(list(itertools.product(*ranges)), np.int32).reshape(-1, d)
    cells = coords[:, None, :] + offsets[None]  # (Q, S, d): the first cell of each strip, before clipping
    inside = jnp.all((cells >= 0) & (cells < shape), axis=-1)
    first = cells.at[..., s].set(jnp.maximum(cells[..., s] - ring[s], 0))
    last = cells.at[..., s].set(jnp.minimum(cells[..., s] + ring[s], spec.shape[s] - 1))
    first_id = jnp.sum(jnp.clip(first, 0, shape - 1) * strides, axis=-1)
    last_id = jnp.sum(jnp.clip(last, 0, shape - 1) * strides, axis=-1)
    start = index.cell_start[first_id]
    count = jnp.where(inside, index.cell_start[last_id + 1] - start, 0)
    overflow = jnp.any(count > cap, axis=-1)
    slot = jnp.arange(cap, dtype=jnp.int32)
    cand = (start[..., None] + slot).reshape(q.shape[0], -1)  # (Q, S * cap)
    valid = (slot < count[..., None]).reshape(q.shape[0], -1)
    cand = jnp.minimum(cand, index.points.shape[0] - 1)
    diff = index.points[cand] - q[:, None, :]
    d2 = jnp.where(valid, jnp.sum(diff * diff, axis=-1), jnp.inf)
    neg, slot_k = jax.lax.top_k(-d2, k)
    d2k = -neg
    posk = jnp.take_along_axis(cand, slot_k, axis=-1)
    # Distance from the query to the nearest face of the scanned block, ignoring faces on the grid's
    # outer boundary (no training point lies beyond them).
    ring_a = jnp.asarray(ring, jnp.int32)
    lo_cell, hi_cell = coords - ring_a, coords + ring_a
    e_lo = jnp.take_along_axis(index.edges, jnp.clip(lo_cell - 1, 0, index.edges.shape[1] - 1).T, axis=1).T
    e_hi = jnp.take_along_axis(index.edges, jnp.clip(hi_cell, 0, index.edges.shape[1] - 1).T, axis=1).T
    down = jnp.where(lo_cell >= 1, q - e_lo, jnp.inf)
    up = jnp.where(hi_cell <= shape - 2, e_hi - q, jnp.inf)
    guard = jnp.min(jnp.minimum(down, up), axis=-1)
    ok = jnp.isfinite(d2k[:, -1]) & ~overflow & (d2k[:, -1] <= guard * guard)
    return d2k, posk, ok


def _partition_level(spec: IndexSpec, level: int, k: int, index: NeighborIndex, q: jax.Array):
    """Top-k among the ``probe`` leaves whose boxes lie nearest each query, and whether it is exact."""
    leaves, probe, cap = spec.shape[0], spec.ring[level], spec.caps[0]
    # Dimension by dimension on (d, .) rows: with d = 6 minor, XLA's CPU loops ran 7-13x slower.
    lo, hi, cols = index.edges[:, :leaves], index.edges[:, leaves:2 * leaves], index.edges[:, 2 * leaves:]
    lb = 0
    for j in range(q.shape[1]):
        gap = jnp.maximum(jnp.maximum(lo[j][None] - q[:, j, None], q[:, j, None] - hi[j][None]), 0)
        lb = lb + gap * gap  # (Q, C): no point of a leaf lies nearer than this
    more = probe < leaves
    # The barrier keeps XLA (CPU) from merging the slices below into the top-k: it only replaces a
    # sort by its fast top-k when every use is the leading k, else every row is fully sorted (25x).
    neg, leaf = jax.lax.optimization_barrier(jax.lax.top_k(-lb, probe + 1 if more else probe))
    # Every unscanned leaf is at least as far as the nearest of them.
    guard = -neg[:, probe] if more else jnp.full(q.shape[:1], jnp.inf, lb.dtype)
    leaf = leaf[:, :probe]
    start = index.cell_start[leaf]
    count = index.cell_start[leaf + 1] - start
    slot = jnp.arange(cap, dtype=jnp.int32)
    cand = (start[..., None] + slot).reshape(q.shape[0], -1)  # (Q, probe * cap)
    valid = (slot < count[..., None]).reshape(q.shape[0], -1)
    cand = jnp.minimum(cand, index.points.shape[0] - 1)
    d2 = 0
    for j in range(q.shape[1]):  # in the bound's order: rounding keeps every distance >= its leaf's bound
        diff = cols[j][cand] - q[:, j, None]
        d2 = d2 + diff * diff
    d2 = jnp.where(valid, d2, jnp.inf)
    neg, slot_k = jax.lax.top_k(-d2, k)
    d2k = -neg
    posk = jnp.take_along_axis(cand, slot_k, axis=-1)
    ok = jnp.isfinite(d2k[:, -1]) & (d2k[:, -1] <= guard)
    return d2k, posk, ok


def brute_force(points: jax.Array, queries: jax.Array, k: int, *, block: int = 8192,
                query_block: int = 2048) -> tuple[jax.Array, jax.Array]:
    """Exact kNN by scanning blocks of ``points`` (N, d) with a running top-k: (Q, k) sqdist, index."""
    n, d = points.shape
    block = min(block, n)
    nb = -(-n // block)
    pad = nb * block - n
    pts = jnp.concatenate([points, jnp.zeros((pad, d), points.dtype)]).reshape(nb, block, d)
    valid = (jnp.arange(nb * block) < n).reshape(nb, block)

    def one_chunk(qc):
        def body(carry, blk):
            best_d, best_i = carry
            p, v, b = blk
            diff = qc[:, None, :] - p[None]
            dist = jnp.where(v, jnp.sum(diff * diff, -1), jnp.inf)
            alld = jnp.concatenate([best_d, dist], axis=1)
            alli = jnp.concatenate([best_i, jnp.broadcast_to(b * block + jnp.arange(block, dtype=jnp.int32),
                                                             dist.shape)], axis=1)
            neg, sel = jax.lax.top_k(-alld, k)
            return (-neg, jnp.take_along_axis(alli, sel, axis=1)), None

        init = (jnp.full((qc.shape[0], k), jnp.inf, points.dtype), jnp.zeros((qc.shape[0], k), jnp.int32))
        (bd, bi), _ = jax.lax.scan(body, init, (pts, valid, jnp.arange(nb, dtype=jnp.int32)))
        return bd, bi

    return _chunked(one_chunk, queries, query_block)

"""The hand's approximate workspace, from data: where the object has been held (Fig. 1 right).

The workspace is an occupancy grid over the hand plane (mm): a cell is inside when enough recorded
object positions fall in it. ``convex_hull`` gives the outline the paper draws.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct
from scipy import ndimage
from scipy.spatial import ConvexHull


@struct.dataclass
class Workspace:
    """Occupancy grid: ``mask[i, j]`` covers ``origin + cell * ((i, j), (i + 1, j + 1))`` (mm).

    origin: (2,) lower corner (x, y); cell: () side; mask: (Nx, Ny) bool.
    """

    origin: jax.Array
    cell: jax.Array
    mask: jax.Array

    def contains(self, p: jax.Array) -> jax.Array:
        """Whether the point p (2,) (mm) lies in an occupied cell."""
        idx = jnp.floor((p - self.origin) / self.cell).astype(jnp.int32)
        shape = jnp.asarray(self.mask.shape)
        inside = jnp.all((idx >= 0) & (idx < shape))
        idx = jnp.clip(idx, 0, shape - 1)
        return inside & self.mask[idx[0], idx[1]]

    @property
    def area(self) -> float:
        """Occupied area, mm^2 (host value)."""
        return float(np.sum(np.asarray(self.mask))) * float(self.cell) ** 2


def workspace_from_positions(xy: np.ndarray, cell: float = 1.0, min_count: int = 1, close: int = 1) -> Workspace:
    """The occupancy workspace of object positions ``xy`` (N, 2) in mm.

    A cell counts when at least ``min_count`` positions fall in it; ``close`` rounds of binary closing
    fill single-cell gaps between visited cells (0: none).
    """
    xy = np.asarray(xy, np.float64)
    if xy.ndim != 2 or xy.shape[1] != 2 or len(xy) == 0:
        raise ValueError(f"workspace: positions must be a non-empty (N, 2) array, got shape {xy.shape}")
    if not cell > 0:
        raise ValueError(f"workspace: cell = {cell} must be positive")
    lo = np.floor(xy.min(0) / cell) * cell - cell * (close + 1)
    n = np.floor((xy - lo) / cell).astype(int)
    shape = n.max(0) + close + 2
    counts = np.zeros(shape, np.int64)
    np.add.at(counts, (n[:, 0], n[:, 1]), 1)
    mask = counts >= min_count
    if close:
        mask = ndimage.binary_closing(mask, iterations=close)
    return Workspace(origin=jnp.asarray(lo, jnp.float32), cell=jnp.asarray(cell, jnp.float32), mask=jnp.asarray(mask))


def convex_hull(xy: np.ndarray) -> np.ndarray:
    """(V, 2) the vertices of the convex hull of positions ``xy`` (N, 2), counter-clockwise."""
    xy = np.asarray(xy, np.float64)
    hull = ConvexHull(xy)
    return xy[hull.vertices]


def grown(ws: Workspace, cells: int) -> Workspace:
    """``ws`` grown by ``cells`` cells in every direction (binary dilation, the grid padded to hold it):
    the held positions of a finite dataset thin out towards the edge of where the object goes."""
    if cells <= 0:
        return ws
    mask = np.pad(np.asarray(ws.mask), cells)
    mask = ndimage.binary_dilation(mask, iterations=int(cells))
    return Workspace(origin=ws.origin - ws.cell * cells, cell=ws.cell, mask=jnp.asarray(mask))


def held_workspace(xy: np.ndarray, cell: float = 1.0, min_count: int = 2, grow: int = 4) -> Workspace:
    """The planner's workspace of held object positions ``xy`` (N, 2) in mm: their occupancy grid
    grown by ``grow`` cells (Table 3's settings: goals 1, 3 and 4 lie 1.7-3.3 mm beyond the nearest
    held position). ``Hand.fit_workspace``, the plan CLI and the experiments all use this rule."""
    return grown(workspace_from_positions(xy, cell=cell, min_count=min_count), grow)


@struct.dataclass
class DistanceField:
    """The geodesic distance (mm) to a goal over a grid of the hand plane: ``dist[i, j]`` at the centre of
    the cell ``origin + cell * ((i, j), (i + 1, j + 1))``; inf where the goal cannot be reached.

    origin: (2,); cell: (); dist: (Nx, Ny) float32.
    """

    origin: jax.Array
    cell: jax.Array
    dist: jax.Array

    def at(self, p: jax.Array) -> jax.Array:
        """The distance at point p (2,) (mm), bilinear between the four nearest cell centres that are
        finite; ``UNREACHABLE`` plus the distance to the grid's centre where none is."""
        f = (p - self.origin) / self.cell - 0.5
        i0 = jnp.floor(f).astype(jnp.int32)
        t = f - i0
        shape = jnp.asarray(self.dist.shape)
        corners, weights = [], []
        for di in (0, 1):
            for dj in (0, 1):
                idx = jnp.clip(i0 + jnp.array([di, dj]), 0, shape - 1)
                corners.append(self.dist[idx[0], idx[1]])
                weights.append((t[0] if di else 1 - t[0]) * (t[1] if dj else 1 - t[1]))
        d, w = jnp.stack(corners), jnp.stack(weights)
        ok = jnp.isfinite(d)
        w = jnp.where(ok, w, 0.0)
        wsum = jnp.sum(w)
        est = jnp.sum(w * jnp.where(ok, d, 0.0)) / jnp.maximum(wsum, 1e-12)
        centre = self.origin + 0.5 * self.cell * shape
        return jnp.where(wsum > 1e-6, est, UNREACHABLE + jnp.linalg.norm(p - centre))


UNREACHABLE = 1.0e4  # mm: the heuristic of a point from which the goal cannot be reached


def geodesic_field(ws: Workspace, center: np.ndarray, radius: float, circles: np.ndarray | None = None
                   ) -> DistanceField:
    """The shortest-path distance (mm) from every free cell of ``ws`` to the goal ball (``center`` (2,),
    ``radius``), through free cells only: occupied cells whose centre lies outside the (K, 3) circles
    (x, y, r), 8-connected (Dijkstra, ``scipy.sparse.csgraph``). A planner heuristic that knows the
    obstacles and the shape of the reachable region, where the straight line to the goal does not.
    Goal cells: the free cells within ``radius`` of the centre (the nearest free cell when none is)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

    mask = np.asarray(ws.mask, bool)
    cell, origin = float(ws.cell), np.asarray(ws.origin, np.float64)
    nx, ny = mask.shape
    gi, gj = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    centres = origin + cell * (np.stack([gi, gj], -1) + 0.5)
    free = mask.copy()
    for x, y, r in np.asarray(circles if circles is not None else np.zeros((0, 3)), np.float64).reshape(-1, 3):
        free &= np.hypot(centres[..., 0] - x, centres[..., 1] - y) > r
    ids = -np.ones(mask.shape, np.int64)
    ids[free] = np.arange(int(free.sum()))
    fi, fj = np.nonzero(free)
    rows, cols, wts = [], [], []
    for di, dj in ((1, 0), (0, 1), (1, 1), (1, -1)):
        i2, j2 = fi + di, fj + dj
        ok = (i2 >= 0) & (i2 < nx) & (j2 >= 0) & (j2 < ny)
        ok[ok] = free[i2[ok], j2[ok]]
        rows.append(ids[fi[ok], fj[ok]]), cols.append(ids[i2[ok], j2[ok]])
        wts.append(np.full(int(ok.sum()), cell * np.hypot(di, dj)))
    n = int(free.sum())
    graph = coo_matrix((np.concatenate(wts), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)).tocsr()
    d_goal = np.hypot(centres[..., 0] - center[0], centres[..., 1] - center[1])
    goal = free & (d_goal <= radius)
    if not goal.any():
        goal = free & (d_goal == d_goal[free].min())
    dist = dijkstra(graph, directed=False, indices=ids[goal], min_only=True)
    out = np.full(mask.shape, np.inf)
    out[free] = dist
    return DistanceField(origin=jnp.asarray(origin, jnp.float32), cell=jnp.asarray(cell, jnp.float32),
                         dist=jnp.asarray(out, jnp.float32))

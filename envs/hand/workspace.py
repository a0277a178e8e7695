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

"""Where Table 3's goals and obstacles fall relative to the hand's reachable region in a dataset.

    python experiments/hand/goals.py data/hand

For each goal (x, y): the 5-95 % (and 1-99 %) range of held object y within 2.5 mm of the goal's x,
the held states within the 7 mm goal radius, the distance from the centre to the nearest held
state, and whether the centre lies in the occupancy workspace (1 mm cells, 2 visits). For each
obstacle: the held states inside it and whether it lies on the band (its disc overlaps
the 5-95 % range at its x).
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
from beliefjax.envs.hand import workspace_from_positions
from beliefjax.envs.hand.env import OBSTACLES_GOALS_1_3, OBSTACLES_GOALS_4_6

from beliefjax import data

GOALS = ((-59.0, 90.0), (-42.0, 94.0), (53.0, 93.0), (40.0, 91.0), (75.0, 81.0), (-38.0, 92.0))


def band(held: np.ndarray, x: float, half_width: float = 2.5, pct: float = 5.0) -> tuple[float, float, int]:
    y = held[np.abs(held[:, 0] - x) <= half_width, 1]
    if len(y) == 0:
        return float("nan"), float("nan"), 0
    lo, hi = np.percentile(y, [pct, 100 - pct])
    return float(lo), float(hi), len(y)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dataset")
    ap.add_argument("--radius", type=float, default=7.0, help="goal radius, mm")
    args = ap.parse_args(argv)
    batch = data.load(args.dataset, env="hand")
    x, failed = np.asarray(batch.x), np.asarray(batch.failed)
    held = x[~failed, :2].astype(np.float64)
    ws = workspace_from_positions(held, cell=1.0, min_count=2)
    mask, o = np.asarray(ws.mask), np.asarray(ws.origin)

    def in_ws(p):
        i, j = np.floor((np.asarray(p) - o) / float(ws.cell)).astype(int)
        return bool(0 <= i < mask.shape[0] and 0 <= j < mask.shape[1] and mask[i, j])

    print(f"{len(x):,} transitions, {len(held):,} held; x {held[:, 0].min():.1f}..{held[:, 0].max():.1f} mm; "
          f"occupied {ws.area:.0f} mm^2")
    print("goal            band 5-95 %     band 1-99 %     n(x)   in 7 mm  nearest  in workspace  below band by")
    for g, (gx, gy) in enumerate(GOALS, 1):
        lo, hi, n = band(held, gx)
        lo1, hi1, _ = band(held, gx, pct=1.0)
        d = np.linalg.norm(held - (gx, gy), axis=1)
        below = lo - gy
        near = int((d <= args.radius).sum())
        print(f"{g} ({gx:5.0f}, {gy:3.0f})  {lo:6.1f}-{hi:6.1f}  {lo1:6.1f}-{hi1:6.1f}  {n:6d}  {near:7d}"
              f"  {d.min():6.1f}   {str(in_ws((gx, gy))):12s}  {below:+.1f}")
    print("obstacle (x, y, r)       band 5-95 % at x    held inside   on the band")
    for name, obs in (("goals 1-3", OBSTACLES_GOALS_1_3), ("goals 4-6", OBSTACLES_GOALS_4_6)):
        for ox, oy, r in obs:
            lo, hi, _ = band(held, ox)
            inside = int((np.linalg.norm(held - (ox, oy), axis=1) <= r).sum())
            on_band = bool(oy + r >= lo and oy - r <= hi)
            print(f"{name} ({ox:6.1f}, {oy:6.1f}, {r:.0f})  {lo:6.1f}-{hi:6.1f}   {inside:10d}   {on_band}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

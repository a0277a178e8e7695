"""Table 3's goals and obstacles moved onto the arch of the simulated hand (geometry (b), docs/hand.md).

    python experiments/hand/arch_geometry.py --data data/hand_2m4 --out experiments/conf/experiment/table3_arch.yaml

The rule, fixed before any planning run on it: x and radii unchanged; y moved down by the difference of
the two arches' upper edges at that x,

    y' = y - (U_theirs(x) - U_ours(x)),

U_theirs the upper edge of the authors' T42 workspace (``fidelity.THEIR_UPPER``, linear between its
points), U_ours the 99th percentile of the held object positions' y in 2 mm bins of x (bins with at
least ``--min-count`` positions; linear between bin centres). Every gap then keeps its width, against
the grasp's spread, and its depth below the top of the reachable region. The authors' plan executions
are not used for U_theirs: they cover x = -49..67 mm only and steer around the obstacles, so their top
percentile lies below the obstacles the rule is to place (121.9 mm at x = 0, where their arch tops at 137).

Prints the moved goals and obstacles; writes the Hydra experiment node (defaults: ``table3``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:
    sys.path.append(str(ROOT))


def our_upper_edge(held_xy: np.ndarray, bin_mm: float = 2.0, pct: float = 99.0, min_count: int = 50):
    """(centres (B,), edge (B,)): the ``pct``-th percentile of y of held positions (N, 2) per x bin."""
    lo, hi = np.floor(held_xy[:, 0].min() / bin_mm) * bin_mm, np.ceil(held_xy[:, 0].max() / bin_mm) * bin_mm
    idx = np.floor((held_xy[:, 0] - lo) / bin_mm).astype(int)
    centres, edge = [], []
    for b in range(int(round((hi - lo) / bin_mm)) + 1):
        y = held_xy[idx == b, 1]
        if len(y) >= min_count:
            centres.append(lo + (b + 0.5) * bin_mm)
            edge.append(np.percentile(y, pct))
    return np.asarray(centres), np.asarray(edge)


def move(points: np.ndarray, theirs: np.ndarray, ours: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Points (K, >= 2) with y moved by the rule; and the shift (K,) subtracted from y."""
    x = points[:, 0]
    for name, xs in (("the authors' edge", theirs[:, 0]), ("our edge", ours[0])):
        if np.any((x < xs.min()) | (x > xs.max())):
            raise ValueError(f"arch geometry: x = {x[(x < xs.min()) | (x > xs.max())].tolist()} lies outside {name} "
                             f"({xs.min():.0f}..{xs.max():.0f} mm)")
    shift = np.interp(x, theirs[:, 0], theirs[:, 1]) - np.interp(x, *ours)
    out = points.astype(float).copy()
    out[:, 1] -= shift
    return out, shift


def main(argv=None) -> int:
    from beliefjax import data
    from experiments.hand.fidelity import THEIR_UPPER

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", default="data/hand_2m4", help="the hand dataset whose held positions give our edge")
    ap.add_argument("--experiment", default=str(ROOT / "experiments/conf/experiment/table3.yaml"))
    ap.add_argument("--min-count", type=int, default=50, help="held positions a 2 mm bin needs")
    ap.add_argument("--out", default=None, help="the experiment node to write (YAML)")
    args = ap.parse_args(argv)
    exp = yaml.safe_load(Path(args.experiment).read_text())
    b = data.load(args.data, env="hand")
    held = np.asarray(b.x)[~np.asarray(b.failed), :2].astype(np.float64)
    ours = our_upper_edge(held, min_count=args.min_count)
    goals = np.array([g["center"] for g in exp["goals"]], float)
    new_goals, gs = move(goals, THEIR_UPPER, ours)
    print(f"our upper edge from {len(held):,} held positions of {args.data}: "
          f"x {ours[0].min():.0f}..{ours[0].max():.0f} mm")
    print("goal   (x, y) paper -> moved    shift (mm)")
    for i, (g, n, s) in enumerate(zip(goals, new_goals, gs)):
        print(f"{i + 1:4d}   ({g[0]:6.1f}, {g[1]:6.1f}) -> ({n[0]:6.1f}, {n[1]:6.1f})   {s:5.1f}")
    sets = {}
    for name, circ in exp["obstacle_sets"].items():
        c = np.asarray(circ, float).reshape(-1, 3)
        moved, sh = move(c, THEIR_UPPER, ours)
        sets[name] = [[round(float(v), 1) for v in row] for row in moved]
        for row, m, s in zip(c, moved, sh):
            print(f"  {name}: ({row[0]:6.1f}, {row[1]:6.1f}, r {row[2]:.1f}) -> y {m[1]:6.1f}  (shift {s:4.1f})")
    node = {"defaults": ["table3", "_self_"],
            "goals": [{"center": [round(float(n[0]), 1), round(float(n[1]), 1)], "obstacles": g["obstacles"]}
                      for n, g in zip(new_goals, exp["goals"])],
            "obstacle_sets": sets}
    if args.out:
        head = ("# Table 3, geometry (b): the paper's goals and obstacles moved onto the arch of the simulated hand\n"
                "# by one rule (docs/hand.md): x and radii unchanged, y - (U_theirs(x) - U_ours(x)), U the arches'\n"
                "# upper edges (theirs: fidelity.THEIR_UPPER; ours: 99th percentile of held y in 2 mm bins of x).\n"
                f"# Written by: python experiments/hand/arch_geometry.py --data {args.data} --out <this file>\n"
                "#   python -m experiments.table3 experiment=table3_arch\n")
        Path(args.out).write_text(head + yaml.safe_dump(node, sort_keys=False, default_flow_style=None))
        print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

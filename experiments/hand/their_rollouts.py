"""Motion per action and the squeeze response of the authors' Gazebo T42, from their public rollouts.

    git clone https://github.com/andrewkimmel/beliefspaceplanning
    python experiments/hand/their_rollouts.py beliefspaceplanning/rollout_node/set/ISRR/set14_nn \
        beliefspaceplanning/rollout_node/set/ISRR/set21_nn beliefspaceplanning/rollout_node/set/set14c_7 \
        beliefspaceplanning/rollout_node/set/set19c_7

Each ``*_plan.pkl`` of their result sets holds the Gazebo executions of one plan: a list of (T, 8)
arrays, one row per action, (object x, y in mm, load 1, load 2, ...) in their hand frame. Their
published load is the servo command times 200 (``hand_node.py`` publishes the tendon forces), so the
action taken at a row is the change of the loads divided by 200 x 0.00015 (their step). Only rows
whose load change is exactly such a step are used (a refused step leaves the loads unchanged).

Prints, per action, the mean motion of the object per step, each as a ratio to the sideways action
(1, -1); and at |x| = 20, 35, 50, 65 mm, the spread of y and the slope of y against the command sum
c1 + c2 over the visited states (the squeeze response: how far the object moves towards the palm
when both servos are closed further). Python 2 pickles: read with ``encoding="latin1"``.
"""

from __future__ import annotations

import argparse
import pickle
import sys
from pathlib import Path

import numpy as np

THEIR_STEP = 0.00015
LOAD_PER_COMMAND = 200.0


def load_rollouts(dirs: list[str]) -> list[np.ndarray]:
    out = []
    for d in dirs:
        for f in sorted(Path(d).glob("*_plan.pkl")):
            try:
                with open(f, "rb") as fh:
                    runs = pickle.load(fh, encoding="latin1")
            except Exception:  # noqa: BLE001 - some files of their sets are not rollouts
                continue
            if not isinstance(runs, list):
                continue
            out += [np.asarray(r, float) for r in runs if np.ndim(r) == 2 and np.shape(r)[1] == 8 and len(r) > 1]
    return out


def motion_per_action(runs: list[np.ndarray]) -> dict[tuple[int, int], np.ndarray]:
    """(g1, g2) -> (n, 2) object motion (mm) of every step taken with that action."""
    unit = LOAD_PER_COMMAND * THEIR_STEP
    steps: dict[tuple[int, int], list] = {}
    for r in runs:
        dl, dp = np.diff(r[:, 2:4], axis=0), np.diff(r[:, :2], axis=0)
        g = np.round(dl / unit)
        exact = np.all(np.abs(dl - unit * g) < 0.2 * unit, axis=1) & np.all(np.abs(g) <= 1, axis=1) & np.any(g != 0, 1)
        for gi, d in zip(g[exact].astype(int), dp[exact]):
            steps.setdefault((int(gi[0]), int(gi[1])), []).append(d)
    return {k: np.array(v) for k, v in steps.items()}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dirs", nargs="+", help="directories of their *_plan.pkl result files")
    args = ap.parse_args(argv)
    runs = load_rollouts(args.dirs)
    if not runs:
        print("no rollouts found", file=sys.stderr)
        return 1
    mo = motion_per_action(runs)
    side = np.linalg.norm(mo[(1, -1)].mean(0)) if (1, -1) in mo else np.nan
    print(f"{len(runs)} rollouts, {sum(len(r) for r in runs)} states")
    print("action   steps   mean dx, dy per their step (mm)   |d| / |d(1,-1)|")
    for g in sorted(mo):
        m = mo[g].mean(0)
        print(f"{str(g):8s} {len(mo[g]):6d}   {m[0]:+.4f} {m[1]:+.4f}   {np.linalg.norm(m) / side:.3f}")
    a = np.vstack(runs)
    csum = (a[:, 2] + a[:, 3]) / LOAD_PER_COMMAND
    print("|x| mm   states   y 5/50/95 %        c1+c2 5/50/95 %        slope dy/d(c1+c2), mm per unit command")
    for at in (20, 35, 50, 65):
        s = np.abs(np.abs(a[:, 0]) - at) < 2.5
        if s.sum() < 10:
            continue
        y, c = a[s, 1], csum[s]
        slope = np.polyfit(c, y, 1)[0] if c.std() > 0.005 else np.nan
        print(f"{at:5d}   {s.sum():6d}   {np.percentile(y, [5, 50, 95]).round(1)}   "
              f"{np.percentile(c, [5, 50, 95]).round(3)}   {slope:.0f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

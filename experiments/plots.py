"""Figures of the Table 2 experiment (a Fig. 4 of the paper: planned path and rollouts per algorithm).

    python experiments/plots.py runs/table2/point2d_gp [--trial 0] [--out fig4.png]

Reads the trial JSON files that ``experiments/table2.py`` wrote; draws, for each algorithm, the
planned path of belief means (yellow) and its rollouts in the true system (red; blue dots where a
rollout failed) over the corridor map (green: high per-step success, red: low; dotted: high noise).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from beliefjax.demo import ALGORITHM_NAMES, draw_map, draw_plan  # noqa: E402


def pick_trial(recs: list[dict[str, Any]], trial: int | None = None) -> dict[str, Any] | None:
    """The requested trial, else the first solved one, else the first."""
    if trial is not None:
        return next((r for r in recs if r["trial"] == trial), None)
    return next((r for r in recs if r.get("solved")), recs[0] if recs else None)


def figure4(records: dict[str, list[dict[str, Any]]], env, params, path: str | Path, *, reach_radius: float = 0.1,
            planning_radius: float | None = None, title: str | None = None, trial: int | None = None,
            max_rollouts: int = 25) -> None:
    algos = list(records)
    fig, axes = plt.subplots(1, len(algos), figsize=(4.2 * len(algos), 4.3), squeeze=False)
    for ax, a in zip(axes[0], algos):
        draw_map(ax, env, params, planning_radius=planning_radius, reach_radius=reach_radius)
        r = pick_trial(records[a], trial)
        name = ALGORITHM_NAMES.get(a, a)
        if r is None or not r.get("solved"):
            ax.set_title(f"{name}\nno solution", fontsize=9)
            continue
        ro = r.get("rollouts") or {}
        states = np.asarray(ro.get("states", []))[:max_rollouts] if ro else None
        valid = np.asarray(ro.get("valid", []))[:max_rollouts] if ro else None
        failed = np.asarray(ro.get("failed_step", []))[:max_rollouts] if ro else None
        draw_plan(ax, np.asarray(r["path"]["means"]), states, valid, failed)
        solved = [x for x in records[a] if x.get("solved")]
        ax.set_title(f"{name} (trial {r['trial']}: reached {r['reached_rate']:.2f}, valid {r['valid_rate']:.2f})\n"
                     f"all {len(solved)} solved: reached {np.mean([x['reached_rate'] for x in solved]):.2f}, "
                     f"valid {np.mean([x['valid_rate'] for x in solved]):.2f}", fontsize=8)
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout(rect=(0, 0, 1, 0.93 if title else 1))
    fig.savefig(path, dpi=130)
    plt.close(fig)


def load_records(out: Path) -> dict[str, list[dict[str, Any]]]:
    recs: dict[str, list[dict[str, Any]]] = {}
    for a in ("standard", "mean_only", "robust"):
        files = sorted((out / "trials" / a).glob("trial_*.json"))
        if files:
            recs[a] = [json.loads(f.read_text()) for f in files]
    if not recs:
        raise SystemExit(f"plots: no trials under {out / 'trials'}")
    return recs


def main(argv=None) -> int:
    from omegaconf import OmegaConf

    from beliefjax.config import env_from_config

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("out", type=Path, help="an output directory of experiments/table2.py")
    ap.add_argument("--trial", type=int, default=None)
    ap.add_argument("--dest", type=Path, default=None)
    args = ap.parse_args(argv)
    cfg = OmegaConf.load(args.out / "config.yaml")
    env = env_from_config(cfg.env)
    exp = cfg.experiment
    figure4(load_records(args.out), env, env.default_params(), args.dest or args.out / "fig4.png",
            reach_radius=float(exp.reach_radius), planning_radius=float(cfg.planners.robust.goal_radius),
            trial=args.trial, title=f"{env.name}, model {cfg.models.kind}")
    print(f"wrote {args.dest or args.out / 'fig4.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Metrics of trials and of a set of trials: Table 2's columns (Sec. 6.1, "Metrics"), and CSV writing.

Per trial (one plan and its rollouts) the metrics are: solved, initial and final solution time,
initial and final path length, reached-goal rate, validity rate, and the plan's predicted reach and
validity probabilities beside them (``beliefjax.planner.outcome``). ``aggregate`` averages trials into
one column of Table 2: times, lengths and rates over the solved trials; the solved rate over all, and
at given time marks (a trial counts as solved at t when its first solution came by t).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

TRIAL_FIELDS = ("algorithm", "env", "trial", "seed", "solved", "initial_solution_time", "final_solution_time",
                "initial_path_length", "final_path_length", "num_actions", "reached_rate", "valid_rate",
                "num_rollouts", "iterations", "expansions", "tree_size", "wall_time", "compile_time",
                "stop_reason", "path_p_valid", "path_p_success", "path_goal_fraction", "predicted_valid",
                "predicted_valid_low", "predicted_valid_high", "predicted_reach", "predicted_reach_low",
                "predicted_reach_high", "device")


def trial_record(plan_stats: dict[str, Any], rollout_stats: dict[str, Any] | None, **meta: Any) -> dict[str, Any]:
    """One trial as a flat JSON-ready record (plan statistics, rollout rates, ``meta`` fields)."""
    rec = dict(meta)
    rec.update({k: v for k, v in plan_stats.items()})
    ro = rollout_stats or {}
    rec.update(reached_rate=ro.get("reached_rate"), valid_rate=ro.get("valid_rate"),
               num_rollouts=ro.get("num_rollouts", 0))
    return rec


def _mean(values: Iterable[Any]) -> float | None:
    v = [float(x) for x in values if x is not None and not (isinstance(x, float) and math.isnan(x))]
    return float(np.mean(v)) if v else None


def aggregate(records: Sequence[dict[str, Any]], time_marks: Sequence[float] = (10.0, 60.0)) -> dict[str, Any]:
    """Table 2's column for one algorithm from its trial records."""
    n = len(records)
    solved = [r for r in records if r.get("solved")]
    out: dict[str, Any] = dict(
        trials=n,
        initial_solution_time=_mean(r["initial_solution_time"] for r in solved),
        initial_path_length=_mean(r["initial_path_length"] for r in solved),
        final_path_length=_mean(r["final_path_length"] for r in solved),
        solved_rate=len(solved) / n if n else None,
        reached_rate=_mean(r["reached_rate"] for r in solved),
        valid_rate=_mean(r["valid_rate"] for r in solved),
        predicted_reach=_mean(r.get("predicted_reach") for r in solved),
        predicted_valid=_mean(r.get("predicted_valid") for r in solved),
    )
    for t in time_marks:
        out[f"solved_rate_{t:g}s"] = (sum(1 for r in solved if r["initial_solution_time"] <= t) / n) if n else None
    return out


def write_csv(path: str | Path, records: Sequence[dict[str, Any]], fields: Sequence[str] | None = None) -> None:
    """Records as CSV (columns: ``fields``, default every key seen, in first-seen order)."""
    if fields is None:
        fields = list(dict.fromkeys(k for r in records for k in r if not isinstance(r[k], (list, dict))))
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(fields), extrasaction="ignore")
        w.writeheader()
        for r in records:
            w.writerow({k: r.get(k) for k in fields})


def cached_trial(path: Path, digest: str, run: Any) -> dict[str, Any]:
    """The trial record at ``path`` when an earlier run of the same config (``digest``) wrote it;
    otherwise ``run()``, tagged with the digest and written there atomically. A record of another
    config raises ``ValueError`` naming the file, so a re-run never mixes two configs."""
    import json

    from beliefjax.io import jsonable, write_json

    if path.exists():
        rec = json.loads(path.read_text())
        if rec.get("config_digest") != digest:
            raise ValueError(f"{path} was made with another config (digest {rec.get('config_digest')} != {digest}); "
                             "use another out=")
        return rec
    rec = run()
    rec["config_digest"] = digest
    write_json(path, jsonable(rec))
    return rec


def run_trials(tdir: Path, digest: str, trials: int, run_one: Any, *, desc: str, progress: bool = True) -> list[dict]:
    """Trials 0 .. ``trials - 1`` of one planner: ``run_one(i)`` through ``cached_trial`` (a re-run skips
    the ones written under ``tdir`` with the same ``digest``), with a progress bar of the solved count
    and the mean reached rate. A record of another config raises ``ValueError`` (``cached_trial``)."""
    from tqdm.auto import tqdm

    tdir.mkdir(parents=True, exist_ok=True)
    records: list[dict] = []
    bar = tqdm(range(trials), desc=desc, unit="trial", disable=not progress, dynamic_ncols=True)
    for i in bar:
        records.append(cached_trial(tdir / f"trial_{i:03d}.json", digest, lambda: run_one(i)))  # noqa: B023
        done = [r for r in records if r["solved"]]
        bar.set_postfix(solved=f"{len(done)}/{len(records)}",
                        reached=f"{np.mean([r['reached_rate'] for r in done]):.2f}" if done else "-")
    bar.close()
    return records


def run_algorithms(out: Path, algorithms: Any, trials: int, setup: Any, *, names: dict[str, str],
                   progress: bool = True) -> dict[str, list[dict]]:
    """``run_trials`` for each algorithm in turn, its trials under ``out/trials/<algorithm>``:
    ``setup(a)`` returns the algorithm's ``(digest, run_one)``. Raises ``ValueError`` as ``run_trials``."""
    records: dict[str, list[dict]] = {}
    for a in algorithms:
        digest, run_one = setup(a)
        records[a] = run_trials(out / "trials" / a, digest, trials, run_one, desc=names[a], progress=progress)
    return records

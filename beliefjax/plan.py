"""Plan once and roll the plan out, from the command line:

    python -m beliefjax.plan env=point2d planner=robust                       # the env's true model
    python -m beliefjax.plan planner=standard transition=runs/models/gp/model.msgpack \\
        validity=runs/models/classifier/model.msgpack out=runs/plan.json
    python -m beliefjax.plan env=point2d_authors planner.delta=0.95 planner.time_limit=30 rollouts=100
    python -m beliefjax.plan env=acrobot                                       # the acrobot's planning preset

A system's planning settings (dominance radius, selection, candidates, particles, ...) come with it:
``conf/planning/<env>.yaml`` and ``conf/planning/by_algorithm/<env>_<planner>.yaml``, the presets its
table reads too; an explicit ``planner.<field>=`` override wins over them.

``transition`` / ``validity``: model checkpoints (``python -m beliefjax.train``), or ``analytic`` for the
env's own dynamics and per-step success. Prints the plan's statistics, its predicted validity and
reach probabilities (with 95 % intervals from the particle count) and its rollout rates; with
``out`` writes them, the path and the resolved config as JSON.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from beliefjax.io import jsonable


def fit_workspace(env, params, ws: dict):
    """``params`` with the workspace of the held (not failed) states of the dataset ``ws["data"]``,
    the other fields of ``ws`` passed to ``env.fit_workspace``."""
    from beliefjax import data

    path = ws.pop("data", None)
    if not path or not (Path(path) / "manifest.json").is_file():
        raise ValueError(f"workspace.data = {path!r} is not a dataset (python -m beliefjax.collect env={env.name} "
                         f"out=...); the planner's workspace is fitted to its held states (workspace=null: none)")
    batch = data.load(path, env=env.name)
    return env.fit_workspace(params, np.asarray(batch.x)[~np.asarray(batch.failed)], **ws)


def main(argv: Sequence[str] | None = None) -> int:
    from beliefjax.config import compose, env_from_config, to_container
    from beliefjax.pipeline import ModelSpec, build_model, plan_and_rollout
    from beliefjax.planner import from_dict

    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        cfg = compose("plan", argv)
        c = to_container(cfg)
        pcfg = from_dict(c["planner"])
        env = env_from_config(cfg.env)
        params = env.default_params()
        if c.get("workspace"):  # a reachable region fitted to a dataset's held states (the hand)
            params = fit_workspace(env, params, dict(c["workspace"]))
        spec = ModelSpec(transition=str(c["transition"]), validity=str(c["validity"]),
                         neighbor_mode=c.get("neighbor_mode"), num_moment_samples=int(c["num_moment_samples"]))
        model, _ = build_model(spec, env, params)
    except ValueError as e:  # bad overrides, checkpoints, or a model of other widths than the env
        print(f"error: {e}", file=sys.stderr)
        return 2
    try:
        res, ro = plan_and_rollout(model, env, pcfg, params=params, rollouts=int(c["rollouts"]),
                                   reach_radius=float(c["reach_radius"]), progress=bool(c["progress"]))
    except ValueError as e:  # a start or goal the planner refuses (outside the workspace, in an obstacle, ...)
        print(f"error: {e}", file=sys.stderr)
        return 2
    stats = res.stats()
    print(f"{pcfg.algorithm}: solved {res.solved} ({res.stop_reason}), first solution "
          f"{stats['initial_solution_time']} s, path length {stats['final_path_length']}, {res.iterations} iterations, "
          f"{res.expansions} expansions, {res.tree_size} nodes, compile {res.compile_time:.1f} s")
    if res.outcome is not None:
        o = res.outcome
        print(f"predicted: valid {o.p_valid:.3f} [{o.p_valid_low:.3f}, {o.p_valid_high:.3f}], reached {o.p_reach:.3f} "
              f"[{o.p_reach_low:.3f}, {o.p_reach_high:.3f}] (95 % Wilson intervals, M = {o.particles} particles; "
              f"reached: within {o.reach_radius:g} of the goal)")
    if ro is not None:
        print(f"rollouts: {ro.stats()}")
    elif not env.simulated:
        print(f"rollouts: none (env {env.name!r} has no true system; a real hand is needed to execute the plan)")
    if c.get("out"):
        out = Path(c["out"])
        out.parent.mkdir(parents=True, exist_ok=True)
        doc = dict(config=c, plan=stats, rollout=ro.stats() if ro else None,
                   path=dict(actions=res.actions.tolist(), repeats=res.repeats.tolist(), means=res.means.tolist()))
        out.write_text(json.dumps(jsonable(doc), indent=2))
        print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

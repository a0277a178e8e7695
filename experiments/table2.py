"""Table 2 of the paper: STANDARD, MEAN-ONLY and ROBUST on the 2D point system, with rollouts.

    python -m experiments.table2                                     # env=point2d, local GP, 25 trials
    python -m experiments.table2 env=point2d_authors                 # delta 0.95, as the authors ran it
    python -m experiments.table2 experiment.trials=5 experiment.time_limit=30 out=runs/t2_small
    python -m experiments.table2 models=analytic                     # the true model, for reference
    python -m experiments.table2 models.checkpoint=runs/models/gp/model.msgpack \
        models.classifier_checkpoint=runs/models/classifier/model.msgpack

Run from the repository root (``experiments`` is a package there). Configs: ``experiments/conf``
(``table2.yaml``; groups ``models``, the planner's transition model and classifier, and
``experiment``) on top of the package's ``env`` and ``planner`` groups. For every algorithm and trial
i the planner runs with seed ``experiment.seed + i`` until ``experiment.time_limit``; a solved plan is
rolled out ``experiment.rollouts`` times in the true env (``beliefjax.pipeline.plan_and_rollout``).
Each trial is written atomically to ``<out>/trials/<algorithm>/trial_<i>.json`` as it finishes, and
a re-run skips the trials already there (it refuses to mix trials of another config). Finally
``<out>`` gets ``trials.csv`` (one row a trial), ``table2.csv`` and ``table2.md`` (the table, beside
the paper's numbers; ``experiments/metrics.py``), ``fig4.png`` and the resolved ``config.yaml``.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import jax
import numpy as np
from omegaconf import OmegaConf

from beliefjax.config import CONF_DIR as PACKAGE_CONF_DIR
from beliefjax.config import compose, env_from_config, to_container
from beliefjax.io import jsonable, write_json
from beliefjax.pipeline import FIT_CLASSIFIER, FIT_GP, ModelSpec, build_model, config_digest, plan_and_rollout
from beliefjax.planner import PlannerConfig, from_dict
from beliefjax.planner.config import ALGORITHM_NAMES
from beliefjax.viz import figure4
from experiments.metrics import TRIAL_FIELDS, aggregate, run_algorithms, trial_record, write_csv

CONF_DIR = Path(__file__).resolve().parent / "conf"

# What the paper reports (Table 2, env=point2d) and what the authors' published result files give
# (env=point2d_authors: their simulator's values); references to compare with, not results.
REFERENCE = {
    "point2d": ("paper, Table 2", {
        "standard": dict(initial_solution_time=2.9, solved_rate=1.0, reached_rate=0.04, valid_rate=0.24),
        "mean_only": dict(initial_solution_time=25.1, solved_rate=1.0, reached_rate=0.08, valid_rate=0.20),
        "robust": dict(initial_solution_time=61.7, solved_rate=1.0, reached_rate=0.96, valid_rate=0.96)}),
    "point2d_authors": ("authors' result files", {
        "standard": dict(reached_rate=0.029, valid_rate=0.224),
        "mean_only": dict(reached_rate=0.058, valid_rate=0.371),
        "robust": dict(reached_rate=0.492, valid_rate=0.584)}),
}
ROWS = [("Initial Solution Time [s]", "initial_solution_time", "{:.1f}"),
        ("Initial Solution Path Length", "initial_path_length", "{:.2f}"),
        ("Final Solution Path Length", "final_path_length", "{:.2f}"),
        ("Planning Solved Rate", "solved_rate", "{:.2f}"),
        ("Reached Goal Success Rate", "reached_rate", "{:.2f}"),
        ("Validity Rate", "valid_rate", "{:.2f}"),
        ("Predicted Reach Probability", "predicted_reach", "{:.2f}"),
        ("Predicted Validity Probability", "predicted_valid", "{:.2f}")]


# --------------------------------------------------------------------------------------------------
def model_spec(mcfg: dict[str, Any]) -> ModelSpec:
    """The ``models`` config node as a pipeline spec: analytic, or the local GP + classifier (loaded
    from checkpoints, or fitted on the first ``transitions`` of ``data``; fits are cached under
    ``<out>/models`` and reused by a re-run with the same model config)."""
    kind = mcfg.get("kind")
    if kind == "analytic":
        return ModelSpec(num_moment_samples=int(mcfg.get("num_moment_samples", 256)))
    if kind != "gp":
        raise ValueError(f"table2: models.kind = {kind!r} is not 'gp' or 'analytic'")
    return ModelSpec(transition=str(mcfg["checkpoint"]) if mcfg.get("checkpoint") is not None else FIT_GP,
                     validity=(str(mcfg["classifier_checkpoint"]) if mcfg.get("classifier_checkpoint") is not None
                               else FIT_CLASSIFIER),
                     neighbor_mode=mcfg.get("neighbor_mode"), data=mcfg.get("data"),
                     transitions=int(mcfg["transitions"]) if mcfg.get("transitions") is not None else None,
                     gp=dict(mcfg.get("gp") or {}), classifier=dict(mcfg.get("classifier") or {}),
                     seed=int(mcfg.get("seed", 0)), check_env=bool(mcfg.get("check_env", True)))


def planner_config(node: dict[str, Any], algorithm: str, exp: dict[str, Any]) -> PlannerConfig:
    """The algorithm's planner node with the system's planning preset (``experiment.planner``: K, delta)
    and the experiment's time limit."""
    d = {**dict(node), **dict(exp.get("planner") or {})}
    d["time_limit"] = float(exp["time_limit"])
    if d.get("algorithm") != algorithm:
        raise ValueError(f"table2: planners.{algorithm}.algorithm = {d.get('algorithm')!r}, expected {algorithm!r}")
    return from_dict(d)


def run_trial(model, env, params, cfg: PlannerConfig, trial: int, exp: dict[str, Any]) -> dict[str, Any]:
    seed = int(exp["seed"]) + trial
    cfg = PlannerConfig(**{**cfg.__dict__, "seed": seed})
    res, ro = plan_and_rollout(model, env, cfg, params=params, rollouts=int(exp["rollouts"]),
                               reach_radius=float(exp["reach_radius"]))
    rec = trial_record(res.stats(), ro.stats() if ro else None, algorithm=cfg.algorithm, env=env.name, trial=trial,
                       seed=seed)
    rec["path"] = dict(means=res.means.tolist(), actions=res.actions.tolist(), p_valid=res.p_valid.tolist(),
                       p_success=res.p_success.tolist())
    if ro is not None:
        rec["rollouts"] = dict(states=np.round(ro.states, 5).tolist(), valid=ro.valid.tolist(),
                               reached=ro.reached.tolist(), failed_step=ro.failed_step.tolist())
    return rec


def markdown_table(summary: dict[str, dict[str, Any]], algorithms: Sequence[str], env_name: str,
                   exp: dict[str, Any]) -> str:
    ref_name, ref = REFERENCE.get(env_name, (None, {}))
    head = "| | " + " | ".join(ALGORITHM_NAMES[a] for a in algorithms)
    if ref:
        head += " | " + " | ".join(f"{ALGORITHM_NAMES[a]} ({ref_name})" for a in algorithms)
    lines = [head + " |", "|---" * (1 + len(algorithms) * (2 if ref else 1)) + "|"]
    rows = list(ROWS) + [(f"Solved Rate at {t:g} s", f"solved_rate_{t:g}s", "{:.2f}") for t in exp["time_marks"]]
    for label, key, fmt in rows:
        cells = [summary[a].get(key) for a in algorithms]
        line = f"| {label} | " + " | ".join("-" if v is None else fmt.format(v) for v in cells)
        if ref:
            line += " | " + " | ".join("-" if ref[a].get(key) is None else fmt.format(ref[a][key]) for a in algorithms)
        lines.append(line + " |")
    n = {a: summary[a]["trials"] for a in algorithms}
    lines.append("")
    lines.append(f"Trials per algorithm: {n}; {exp['rollouts']} rollouts per solved plan, reaching radius "
                 f"{exp['reach_radius']}; time limit {exp['time_limit']} s; times, lengths and rates averaged over "
                 f"the solved trials. Predicted: the planner's own estimates from its particles (the product of "
                 f"the per-step survival fractions, times the final fraction within the reaching radius); "
                 f"python -m experiments.calibration sets them against the rollouts.")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        cfg = compose("table2", [*argv, f"hydra.searchpath=[file://{PACKAGE_CONF_DIR}]"], config_dir=CONF_DIR)
        c = to_container(cfg)
        exp = c["experiment"]
        algorithms = list(exp["algorithms"])
        unknown = [a for a in algorithms if a not in ALGORITHM_NAMES]
        if unknown:
            raise ValueError(f"table2: unknown algorithm(s) {unknown} in experiment.algorithms; "
                             f"known: {list(ALGORITHM_NAMES)}")
        if not (isinstance(exp["trials"], int) and exp["trials"] >= 1):
            raise ValueError(f"table2: experiment.trials = {exp['trials']!r} must be an integer >= 1")
        env = env_from_config(cfg.env)
        planners = {a: planner_config(c["planners"][a], a, exp) for a in algorithms}
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    out = Path(c["out"])
    out.mkdir(parents=True, exist_ok=True)
    (out / "config.yaml").write_text(OmegaConf.to_yaml(OmegaConf.create(c)))
    params = env.default_params()
    dev = jax.devices()[0]
    print(f"table2: env {env.name}, model {c['models']['kind']}, {exp['trials']} trials x {algorithms}, "
          f"time limit {exp['time_limit']} s, device {dev.platform} ({dev.device_kind}); out {out}", flush=True)

    model, model_info = build_model(model_spec(c["models"]), env, params, cache_dir=out / "models",
                                    config=c["models"], progress=bool(exp.get("progress", True)))
    write_json(out / "model_info.json", jsonable(dict(kind=c["models"]["kind"], **model_info)))

    def setup(a: str):
        key = config_digest(dict(planner=planners[a].__dict__ | {"seed": None}, env=c["env"], model=c["models"],
                           rollouts=exp["rollouts"], reach_radius=exp["reach_radius"], seed=exp["seed"]))
        return key, lambda i: run_trial(model, env, params, planners[a], i, exp)

    try:
        records = run_algorithms(out, algorithms, exp["trials"], setup, names=ALGORITHM_NAMES,
                                 progress=exp.get("progress", True))
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2

    summary = {a: aggregate(records[a], exp["time_marks"]) for a in algorithms}
    flat = [r for a in algorithms for r in records[a]]
    write_csv(out / "trials.csv", flat, TRIAL_FIELDS)
    write_csv(out / "table2.csv", [dict(algorithm=a, **summary[a]) for a in algorithms])
    md = markdown_table(summary, algorithms, env.name, exp)
    (out / "table2.md").write_text(md + "\n")
    figure4(records, env, params, out / "fig4.png", reach_radius=float(exp["reach_radius"]),
                  planning_radius=float(planners[algorithms[-1]].goal_radius or 0.08),
                  title=f"{env.name}, model {c['models']['kind']}")
    print(md)
    print(f"wrote {out / 'table2.md'}, {out / 'table2.csv'}, {out / 'trials.csv'}, {out / 'fig4.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Table 1 of the paper: STANDARD and ROBUST on the noisy acrobot (Sec. 6.1.1), with rollouts.

    python -m experiments.table1                                    # the true (analytic) model, 25 trials
    python -m experiments.table1 models=acrobot_bnn                 # learned: MC-dropout BNN + classifier
    python -m experiments.table1 experiment.trials=5 experiment.time_limit=30 out=runs/t1_small

Run from the repository root (``experiments`` is a package there). Configs:
``experiments/conf/table1.yaml`` (groups ``models`` and ``experiment``) on top of the package's ``env``
and ``planner`` groups. The acrobot's planning settings are its preset, the one ``python -m beliefjax.plan
env=acrobot`` reads (``beliefjax/conf/planning/<env>.yaml`` composed at ``experiment``: ``planner``, ``env``,
``num_moment_samples``; ``by_algorithm/<env>_<algorithm>.yaml`` at ``experiment.by_algorithm.<algorithm>``);
the experiment's own (delta 0.8, kappa 0.7, the stopping rule) go on top. For every algorithm and trial i
the planner runs with seed ``experiment.seed + i`` from the hanging start belief until its first
solution or ``experiment.time_limit``; a solved plan is rolled out ``experiment.rollouts`` times in the
true noisy acrobot (``beliefjax.pipeline.plan_and_rollout``; reached: the env's angle-aware goal test
on the final state of a valid rollout). Each trial is written atomically to
``<out>/trials/<algorithm>/trial_<i>.json`` as it finishes; a re-run skips the trials already there
and refuses to mix trials of another config. Then ``<out>`` gets ``trials.csv`` (one row a trial),
``table1.csv`` and ``table1.md`` (the table beside the paper's; ``experiments/metrics.py``),
``fig3.png`` (``beliefjax.viz.figure3``: arm configurations along the planned path, the rollouts' tip
traces, failures marked) and the resolved ``config.yaml``.

SST (OMPL) is Table 1's peer: with ``experiment.sst=true`` its column is added by calling
``beliefjax.peers.sst.run_trials`` over the same seeds (left out, with the reason under the table,
where that module or ``ompl`` is not installed).
"""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import jax
import numpy as np
from omegaconf import OmegaConf

from beliefjax.config import CONF_DIR as PACKAGE_CONF_DIR
from beliefjax.config import compose, env_from_config, to_container
from beliefjax.io import jsonable, write_json
from beliefjax.pipeline import ModelSpec, build_model, config_digest, plan_and_rollout
from beliefjax.planner import PlannerConfig, from_dict
from beliefjax.viz import figure3
from experiments.metrics import TRIAL_FIELDS, aggregate, run_algorithms, trial_record, write_csv

HERE = Path(__file__).resolve().parent
CONF_DIR = HERE / "conf"

NAMES = {"standard": "STANDARD", "robust": "ROBUST", "sst": "SST"}
ALGORITHMS = ("standard", "robust")

# Table 1 of the paper (25 trials, 5-minute limit, Xeon E5-4650, analytic model): a reference, not a result.
PAPER = {
    "standard": dict(initial_solution_time=221.5, initial_path_length=52.4, final_path_length=47.8,
                     solved_rate=0.68, reached_rate=0.00, valid_rate=0.16),
    "robust": dict(initial_solution_time=312.5, initial_path_length=72.7, final_path_length=59.3,
                   solved_rate=0.64, reached_rate=0.72, valid_rate=0.84),
}
ROWS = [("Initial Solution Time [s]", "initial_solution_time", "{:.1f}"),
        ("Initial Solution Path Length", "initial_path_length", "{:.1f}"),
        ("Final Solution Path Length", "final_path_length", "{:.1f}"),
        ("Planning Solved Rate", "solved_rate", "{:.2f}"),
        ("Reached Goal Success Rate", "reached_rate", "{:.2f}"),
        ("Validity Rate", "valid_rate", "{:.2f}")]
# How upright the plans and rollouts end: tip heights in m, the upright tip is at l1 + l2 = 2 m.
TIP_ROWS = [("Final Tip Height of the Plan [m]", "plan_tip_height", "{:.2f}"),
            ("Final Tip Height of the Valid Rollouts [m]", "rollout_tip_height", "{:.2f}"),
            ("Rollouts Ending with the Tip above 1 m", "rollout_tip_above_1m", "{:.2f}")]


# --------------------------------------------------------------------------------------------------
def model_spec(mcfg: dict[str, Any]) -> ModelSpec:
    """The ``models`` node as a pipeline spec: the env's own models (``kind: analytic``) or two
    checkpoints written by ``python -m beliefjax.train`` (``kind: checkpoint``, ``transition`` and
    ``validity`` paths)."""
    kind = mcfg.get("kind")
    if kind == "analytic":
        return ModelSpec(num_moment_samples=int(mcfg.get("num_moment_samples", 32)))
    if kind != "checkpoint":
        raise ValueError(f"table1: models.kind = {kind!r} is not 'analytic' or 'checkpoint'")
    for name in ("transition", "validity"):
        path = mcfg.get(name)
        if not path or not Path(path).is_file():
            raise ValueError(f"table1: models.{name} = {path!r} is not a checkpoint file (python -m beliefjax.train)")
    return ModelSpec(transition=str(mcfg["transition"]), validity=str(mcfg["validity"]))


def planner_config(node: dict[str, Any], algorithm: str, exp: dict[str, Any]) -> PlannerConfig:
    """The algorithm's planner preset with the system's planning preset and the experiment's settings
    (``experiment.planner``), the algorithm's (``experiment.by_algorithm.<algorithm>.planner``) on top,
    and the time limit."""
    d = {**dict(node), **dict(exp.get("planner") or {}), **dict(_by_algorithm(exp, algorithm).get("planner") or {})}
    d["time_limit"] = float(exp["time_limit"])
    if d.get("algorithm") != algorithm:
        raise ValueError(f"table1: planners.{algorithm}.algorithm = {d.get('algorithm')!r}, expected {algorithm!r}")
    return from_dict(d)


BY_ALGORITHM_KEYS = ("planner", "env", "num_moment_samples")


def _by_algorithm(exp: dict[str, Any], algorithm: str) -> dict[str, Any]:
    """``experiment.by_algorithm.<algorithm>``: the planning preset's per-algorithm part
    (``beliefjax/conf/planning/by_algorithm/<env>_<algorithm>.yaml``) and its overrides."""
    return dict((exp.get("by_algorithm") or {}).get(algorithm) or {})


def reach_radius(exp: dict[str, Any], params) -> float:
    r = exp.get("reach_radius")
    return float(np.asarray(params.goal.radius)) if r is None else float(r)


def run_trial(model, env, params, cfg: PlannerConfig, trial: int, exp: dict[str, Any]) -> dict[str, Any]:
    """Plan with seed ``exp.seed + trial`` and roll a solution out: one JSON-ready record. The start
    belief and the rollouts use ``split(key(seed))`` (the SST peer's rollouts use the same key)."""
    seed = int(exp["seed"]) + trial
    cfg = PlannerConfig(**{**cfg.__dict__, "seed": seed})
    res, ro = plan_and_rollout(model, env, cfg, params=params, rollouts=int(exp["rollouts"]),
                               reach_radius=reach_radius(exp, params))
    rec = trial_record(res.stats(), ro.stats() if ro else None, algorithm=cfg.algorithm, env=env.name, trial=trial,
                       seed=seed)
    rec["path"] = dict(means=res.means.tolist(), actions=res.actions.tolist(), p_valid=res.p_valid.tolist(),
                       p_success=res.p_success.tolist(), goal_fraction=res.goal_fraction.tolist())
    if ro is not None:
        rec["rollouts"] = dict(states=np.round(ro.states, 5).tolist(), valid=ro.valid.tolist(),
                               reached=ro.reached.tolist(), failed_step=ro.failed_step.tolist())
    return rec


def sst_records(env_node: dict[str, Any], exp: dict[str, Any], out: Path
                ) -> tuple[list[dict[str, Any]] | None, str | None]:
    """SST's trials over the same seeds (``beliefjax.peers.sst``), each written atomically to
    ``<out>/trials/sst`` and skipped by a re-run: ``(records, None)``, or ``(None, why)`` where SST cannot
    run here. Plans stop at the first solution when the belief planners do (``stop_at_first_solution``).

    SST samples its own control durations (1-5 env steps, ``SSTConfig``), so it plans on the same
    acrobot with one-step actions (``max_action_steps = 1``): the same physics, obstacles, goal and
    torque box; its rollouts use the belief planners' rollout key (``rollout_key(seed)``)."""
    try:
        from beliefjax.peers import sst
    except ImportError as e:
        return None, f"beliefjax.peers.sst is not available ({e})"
    try:
        sst.import_ompl()
    except ImportError as e:
        return None, f"ompl is not installed ({e}); pip install -e '.[peers]'"
    env_node = {**env_node, "max_action_steps": 1}
    env = env_from_config(env_node)
    params = env.default_params()
    scfg = sst.SSTConfig(**{"stop_at_first_solution": bool((exp.get("planner") or {}).get("stop_at_first_solution")),
                            **dict(exp.get("sst_config") or {})})
    tdir = out / "trials" / "sst"
    tdir.mkdir(parents=True, exist_ok=True)
    key = config_digest(dict(peer="sst", env=env_node, sst=scfg.__dict__, time_limit=exp["time_limit"],
                             rollouts=exp["rollouts"], seed=exp["seed"]))
    records: list[dict[str, Any]] = []
    planner = None
    for i in range(int(exp["trials"])):
        path = tdir / f"trial_{i:03d}.json"
        if path.exists():
            rec = json.loads(path.read_text())
            if rec.get("config_digest") == key:
                records.append(rec)
                continue
        seed = int(exp["seed"]) + i
        planner = planner or sst.AcrobotSST(env, params, scfg)  # compiles the env's functions once
        p = planner.plan(seed=seed, time_limit=float(exp["time_limit"]))
        ro = (sst.rollout_plan(env, p.actions, key=sst.rollout_key(seed), num_rollouts=int(exp["rollouts"]),
                               params=params) if p.solved else None)
        rec = trial_record(p.stats(), ro.stats() if ro else None, algorithm="sst", env=env.name, trial=i, seed=seed,
                           device="cpu (OMPL)")
        rec["config_digest"] = key
        if p.solved:
            rec["path"] = dict(means=np.asarray(p.states).tolist(), actions=np.asarray(p.actions).tolist())
            rec["rollouts"] = dict(states=np.round(ro.states, 5).tolist(), valid=ro.valid.tolist(),
                                   reached=ro.reached.tolist(), failed_step=ro.failed_step.tolist())
        write_json(path, jsonable(rec))
        records.append(rec)
    return records, None


def tip_heights(records: Sequence[dict[str, Any]], params) -> dict[str, float | None]:
    """Over the solved trials: the mean tip height of the plan's final belief mean, the mean final tip
    height of a plan's valid rollouts (averaged over the plans that have one), and the mean fraction of a
    plan's rollouts whose final tip is above 1 m (failed rollouts count as not)."""
    l1, l2 = float(np.asarray(params.l1)), float(np.asarray(params.l2))

    def tip_y(x: np.ndarray) -> np.ndarray:
        return -l1 * np.cos(x[..., 0]) - l2 * np.cos(x[..., 0] + x[..., 1])

    plan_y, ro_y, above = [], [], []
    for r in records:
        if not r.get("solved") or not (r.get("path") or {}).get("means"):
            continue
        plan_y.append(float(tip_y(np.asarray(r["path"]["means"][-1]))))
        ro = r.get("rollouts")
        if ro:
            final, valid = np.asarray(ro["states"])[:, -1], np.asarray(ro["valid"], bool)
            above.append(float(np.mean(valid & (tip_y(final) > 1.0))))
            if valid.any():
                ro_y.append(float(np.mean(tip_y(final[valid]))))
    mean = lambda v: float(np.mean(v)) if v else None  # noqa: E731
    return dict(plan_tip_height=mean(plan_y), rollout_tip_height=mean(ro_y), rollout_tip_above_1m=mean(above))


def markdown_table(summary: dict[str, dict[str, Any]], algorithms: Sequence[str], exp: dict[str, Any],
                   notes: Sequence[str] = ()) -> str:
    marks = [f"solved_rate_{t:g}s" for t in exp["time_marks"]]
    head = "| | " + " | ".join(NAMES[a] for a in algorithms) + " | " + " | ".join(
        f"{NAMES[a]} (paper, 300 s)" for a in ALGORITHMS) + " |"
    lines = [head, "|---" * (1 + len(algorithms) + len(ALGORITHMS)) + "|"]
    rows = list(ROWS) + [(f"Solved Rate at {t:g} s", m, "{:.2f}") for t, m in zip(exp["time_marks"], marks)] + TIP_ROWS
    for label, key, fmt in rows:
        cells = [summary[a].get(key) for a in algorithms]
        ref = [PAPER[a].get(key) for a in ALGORITHMS]
        lines.append(f"| {label} | " + " | ".join("-" if v is None else fmt.format(v) for v in cells) + " | "
                     + " | ".join("-" if v is None else fmt.format(v) for v in ref) + " |")
    n = {NAMES[a]: summary[a]["trials"] for a in algorithms}
    lines.append("")
    lines.append(f"Trials: {n}; {exp['rollouts']} rollouts per solved plan; time limit {exp['time_limit']} s"
                 + (", each plan stopped when the loop first saw a solution (final path length: the best one by then)"
                    if (exp.get("planner") or {}).get("stop_at_first_solution") else "")
                 + "; times, lengths and rates averaged over the solved trials.")
    lines.extend(notes)
    return "\n".join(lines)


def load_config(argv: Sequence[str]) -> tuple[dict[str, Any], Any, dict[str, PlannerConfig]]:
    cfg = compose("table1", [*argv, f"hydra.searchpath=[file://{PACKAGE_CONF_DIR}]"], config_dir=CONF_DIR)
    c = to_container(cfg)
    exp = c["experiment"]
    algorithms = list(exp["algorithms"])
    unknown = [a for a in algorithms if a not in ALGORITHMS]
    if unknown:
        raise ValueError(f"table1: unknown algorithm(s) {unknown} in experiment.algorithms; known: {list(ALGORITHMS)}")
    if not (isinstance(exp["trials"], int) and exp["trials"] >= 1):
        raise ValueError(f"table1: experiment.trials = {exp['trials']!r} must be an integer >= 1")
    env = env_from_config(system_env_node(c))
    if not env.name.startswith("acrobot"):
        raise ValueError(f"table1: env {env.name!r} is not an acrobot")
    extra = [a for a in (exp.get("by_algorithm") or {}) if a not in ALGORITHMS]
    if extra:
        raise ValueError(f"table1: unknown algorithm(s) {extra} in experiment.by_algorithm; known: {list(ALGORITHMS)}")
    for a in ALGORITHMS:
        bad = [k for k in _by_algorithm(exp, a) if k not in BY_ALGORITHM_KEYS]
        if bad:
            raise ValueError(f"table1: experiment.by_algorithm.{a} has unknown key(s) {bad}; "
                             f"known: {list(BY_ALGORITHM_KEYS)}")
    planners = {a: planner_config(c["planners"][a], a, exp) for a in algorithms}
    for a in algorithms:
        env_from_config(algorithm_env_node(c, a))  # a bad override fails here, before any trial
        model_spec(algorithm_models_node(c, a))
    return c, env, planners


def system_env_node(c: dict[str, Any]) -> dict[str, Any]:
    """The system: ``env`` with the planning preset's ``experiment.env`` on top (e.g. sampled control
    durations for a preset of constants only). SST plans on it; the table's tip heights use it."""
    return {**c["env"], **dict(c["experiment"].get("env") or {})}


def algorithm_env_node(c: dict[str, Any], algorithm: str) -> dict[str, Any]:
    """The env node an algorithm plans in: the system (``system_env_node``) with
    ``experiment.by_algorithm.<algorithm>.env`` on top (the same system; what may differ is the env's side
    of the search, e.g. its candidate sampler)."""
    return {**system_env_node(c), **dict(_by_algorithm(c["experiment"], algorithm).get("env") or {})}


def algorithm_models_node(c: dict[str, Any], algorithm: str | None) -> dict[str, Any]:
    """The models node an algorithm plans with: ``models`` with the preset's ``num_moment_samples``
    (``experiment.num_moment_samples``, then ``experiment.by_algorithm.<algorithm>.num_moment_samples``) on
    top: the analytic model's draws behind its predictive mean (one is exact for noiseless torques)."""
    node = dict(c["models"])
    for src in (c["experiment"], _by_algorithm(c["experiment"], algorithm)):
        if src.get("num_moment_samples") is not None:
            node["num_moment_samples"] = int(src["num_moment_samples"])
    return node


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        c, env, planners = load_config(argv)
        exp = c["experiment"]
        algorithms = list(exp["algorithms"])
        params = env.default_params()
        base_models = algorithm_models_node(c, None)
        spec = model_spec(base_models)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    out = Path(c["out"])
    out.mkdir(parents=True, exist_ok=True)
    (out / "config.yaml").write_text(OmegaConf.to_yaml(OmegaConf.create(c)))
    built: dict[str, tuple[Any, dict[str, Any]]] = {}

    def model_for(a: str, env_a, params_a):
        """The algorithm's model (``algorithm_models_node``), on the algorithm's env (the analytic models
        are the env's own: its overrides apply to them), built once."""
        node = algorithm_models_node(c, a)
        d = config_digest(dict(models=node, env=algorithm_env_node(c, a)))
        if d not in built:
            built[d] = build_model(model_spec(node), env_a, params_a, progress=bool(exp.get("progress", True)))
        return node, built[d][0]

    base = config_digest(dict(models=base_models, env=system_env_node(c)))
    built[base] = build_model(spec, env, params, progress=bool(exp.get("progress", True)))
    model_info = built[base][1]
    write_json(out / "model_info.json", jsonable(dict(kind=c["models"]["kind"], **model_info)))
    dev = jax.devices()[0]
    print(f"table1: env {env.name}, model {c['models']['kind']}, {exp['trials']} trials x {algorithms}, "
          f"time limit {exp['time_limit']} s, device {dev.platform} ({dev.device_kind}); out {out}", flush=True)

    def setup(a: str):
        env_node = algorithm_env_node(c, a)
        env_a = env if env_node == system_env_node(c) else env_from_config(env_node)
        params_a = params if env_a is env else env_a.default_params()
        models_node, model = model_for(a, env_a, params_a)
        key = config_digest(dict(planner=planners[a].__dict__ | {"seed": None}, env=env_node, model=models_node,
                           rollouts=exp["rollouts"], reach_radius=reach_radius(exp, params), seed=exp["seed"]))
        return key, lambda i: run_trial(model, env_a, params_a, planners[a], i, exp)

    t_start = time.monotonic()
    try:
        records = run_algorithms(out, algorithms, exp["trials"], setup, names=NAMES, progress=exp.get("progress", True))
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2

    notes: list[str] = []
    columns = list(algorithms)
    if exp.get("sst"):
        sst_recs, why = sst_records(system_env_node(c), exp, out)
        if sst_recs is None:
            notes.append(f"SST: not run ({why}).")
        else:
            records["sst"] = sst_recs
            columns.append("sst")
    summary = {a: {**aggregate(records[a], exp["time_marks"]), **tip_heights(records[a], params)} for a in columns}
    flat = [r for a in columns for r in records[a]]
    write_csv(out / "trials.csv", flat, TRIAL_FIELDS)
    write_csv(out / "table1.csv", [dict(algorithm=a, **summary[a]) for a in columns])
    md = markdown_table(summary, columns, exp, notes)
    (out / "table1.md").write_text(md + "\n")
    figure3({a: records[a] for a in columns}, env, params, out / "fig3.png",
                  title=f"acrobot, model {c['models']['kind']}")
    print(md)
    print(f"wrote {out / 'table1.md'}, {out / 'table1.csv'}, {out / 'trials.csv'}, {out / 'fig3.png'} "
          f"({time.monotonic() - t_start:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

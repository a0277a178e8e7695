"""Table 3 of the paper: STANDARD, MEAN-ONLY and ROBUST on the simulated adaptive hand, rolled out in
native MuJoCo.

    python -m experiments.table3                                             # 6 goals x 2 runs, 60 s
    python -m experiments.table3 experiment.runs_per_goal=1 experiment.time_limit=20 out=runs/table3_20s
    python -m experiments.table3 experiment.goal_indices=[0] experiment.runs_per_goal=1   # goal 1 only
    python -m experiments.table3 models.checkpoint=/path/bnn/model.msgpack \
        models.classifier_checkpoint=/path/classifier/model.msgpack models.data=/path/hand_s0

Run from the repository root. Configs: ``experiments/conf/table3.yaml`` (groups ``models``: the
paper's MC-dropout BNN and the failure classifier from checkpoints; ``experiment``: goals, obstacle
sets, limits) on top of the package's ``env`` and ``planner`` groups. For every goal g, run r and
algorithm the planner runs from b_0 with seed ``experiment.seed + 100 g + r`` among the goal's
obstacles (radii times ``obstacle_inflation``) inside the data workspace; a solved plan is executed
``experiment.rollouts`` times in native MuJoCo, each from a fresh grasp (``Hand.rollouts_native``): a
rollout fails when the object drops or its centre enters an obstacle (true radii), and it reached the
goal when it did not fail and ends within ``reach_radius`` of the goal centre.

Each trial is written atomically to ``<out>/trials/<algorithm>/goal<g>_run<r>.json`` as it finishes;
a re-run skips the trials already there (and refuses trials of another config). Finally ``<out>``
gets ``trials.csv``, ``table3.csv``, ``table3.md`` (beside the paper's numbers), ``fig5.png`` and the
resolved ``config.yaml``.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from beliefjax.envs.hand import obstacles_of
from beliefjax.envs.hand.workspace import held_workspace
from omegaconf import OmegaConf

from beliefjax.config import CONF_DIR as PACKAGE_CONF_DIR
from beliefjax.config import compose, env_from_config, to_container
from beliefjax.env import Goal
from beliefjax.io import jsonable, write_json
from beliefjax.pipeline import ModelSpec, build_model, config_digest
from beliefjax.planner import PlannerConfig, from_dict
from beliefjax.planner.config import ALGORITHM_NAMES
from beliefjax.planner.loop import plan, start_belief
from beliefjax.rollout import RolloutResult
from experiments.metrics import aggregate, cached_trial, trial_record, write_csv

CONF_DIR = Path(__file__).resolve().parent / "conf"

# Table 3 of the paper (Gazebo T42, 12 trials); a reference to compare with, not a result of ours.
PAPER = {
    "standard": dict(initial_solution_time=15.6, initial_path_length=51.28, final_path_length=49.73,
                     solved_rate=0.833, reached_rate=0.04, valid_rate=0.06),
    "mean_only": dict(initial_solution_time=550.6, initial_path_length=55.98, final_path_length=50.12,
                      solved_rate=0.583, reached_rate=0.25, valid_rate=0.78),
    "robust": dict(initial_solution_time=615.9, initial_path_length=67.01, final_path_length=65.42,
                   solved_rate=0.917, reached_rate=0.62, valid_rate=0.73),
}
ROWS = [("Initial Solution Time [s]", "initial_solution_time", "{:.1f}"),
        ("Initial Solution Path Length [mm]", "initial_path_length", "{:.2f}"),
        ("Final Solution Path Length [mm]", "final_path_length", "{:.2f}"),
        ("Planning Solved Rate", "solved_rate", "{:.2f}"),
        ("Reached Goal Success Rate", "reached_rate", "{:.2f}"),
        ("Validity Rate", "valid_rate", "{:.2f}")]
EXTRA_ROWS = [("Dropped Rate (rollouts)", "dropped_rate", "{:.2f}"),
              ("Obstacle Hit Rate (rollouts)", "hit_rate", "{:.2f}"),
              ("Predicted Validity (plan)", "predicted_valid", "{:.2f}"),
              ("Predicted Reach (plan)", "predicted_reached", "{:.2f}")]
TRIAL_FIELDS = ("algorithm", "goal", "run", "seed", "goal_x", "goal_y", "solved", "initial_solution_time",
                "final_solution_time", "initial_path_length", "final_path_length", "num_actions", "reached_rate",
                "valid_rate", "dropped_rate", "hit_rate", "final_distance_mean", "predicted_valid",
                "predicted_reached", "closest_approach_mm", "num_rollouts", "iterations", "expansions", "tree_size",
                "wall_time", "compile_time", "stop_reason", "path_p_valid", "path_p_success", "path_goal_fraction",
                "device")


# --------------------------------------------------------------------------------------------------
SIMULATOR = "simulator"  # models.kind of the control: the hand's own physics (envs/hand/simulator.py)


def model_spec(mcfg: dict[str, Any]) -> ModelSpec | None:
    """The ``models`` node as a pipeline spec: transition model and classifier from checkpoints (None
    for ``kind: simulator``, the hand's own physics)."""
    if mcfg.get("kind") == SIMULATOR:
        return None
    for k in ("checkpoint", "classifier_checkpoint"):
        if not mcfg.get(k) or not Path(mcfg[k]).is_file():
            raise ValueError(f"table3: models.{k} = {mcfg.get(k)!r} is not a file (python -m beliefjax.train ...; "
                             f"docs/hand.md)")
    return ModelSpec(transition=str(mcfg["checkpoint"]), validity=str(mcfg["classifier_checkpoint"]),
                     neighbor_mode=mcfg.get("neighbor_mode"), check_env=bool(mcfg.get("check_env", True)),
                     sampling=mcfg.get("sampling"), noise_scale=mcfg.get("noise_scale"))


def planner_config(node: dict[str, Any], algorithm: str, exp: dict[str, Any]) -> PlannerConfig:
    """The algorithm's planner node with the experiment's limits, goal radius and hand settings."""
    d = {**dict(node), **dict(exp.get("planner") or {})}
    d.update(time_limit=float(exp["time_limit"]), goal_radius=float(exp["goal_radius"]),
             stop_at_first_solution=bool(exp["stop_at_first_solution"]))
    if d.get("algorithm") != algorithm:
        raise ValueError(f"table3: planners.{algorithm}.algorithm = {d.get('algorithm')!r}, expected {algorithm!r}")
    return from_dict(d)


def goal_list(exp: dict[str, Any]) -> list[tuple[int, np.ndarray, np.ndarray]]:
    """``[(g, centre (2,), obstacle circles (K, 3))]`` of the selected goals."""
    goals, sets = exp["goals"], exp["obstacle_sets"]
    idx = range(len(goals)) if exp.get("goal_indices") is None else list(exp["goal_indices"])
    out = []
    for g in idx:
        if not (isinstance(g, int) and 0 <= g < len(goals)):
            raise ValueError(f"table3: experiment.goal_indices has {g!r}; goals are 0..{len(goals) - 1}")
        name = goals[g]["obstacles"]
        if name not in sets:
            raise ValueError(f"table3: goal {g} names obstacle set {name!r}; known: {list(sets)}")
        out.append((g, np.asarray(goals[g]["center"], np.float32), np.asarray(sets[name], np.float32).reshape(-1, 3)))
    return out


def hand_workspace(data_dir: str, cell: float, min_count: int, grow: int):
    """(the occupancy workspace of the held object positions of a hand dataset, grown by ``grow`` cells;
    the held positions (N, 2)). ``data_dir`` is the dataset's directory, or an ``.npz`` of its held
    positions (key ``xy``, written by ``benchmarks/bench_hand_planner.py --save-held-positions``) for a
    machine without the data."""
    from beliefjax import data

    if str(data_dir).endswith(".npz"):
        with np.load(data_dir) as f:
            if "xy" not in f or f["xy"].ndim != 2 or f["xy"].shape[1] != 2:
                raise ValueError(f"table3: {data_dir} has no held positions 'xy' of shape (N, 2) (keys {list(f)})")
            held = np.asarray(f["xy"])  # as stored (float32, as the dataset's own positions)
        return held_workspace(held, cell, min_count, grow), held
    batch = data.load(data_dir, env="hand")
    held = np.asarray(batch.x)[~np.asarray(batch.failed), :2]
    return held_workspace(held, cell, min_count, grow), held


def goal_report(center: np.ndarray, held: np.ndarray, radius: float) -> dict[str, Any]:
    """Where a goal lies against the held positions: the nearest one (mm) and how many lie within ``radius``."""
    d = np.linalg.norm(held - center, axis=1)
    return dict(nearest_held_mm=round(float(d.min()), 2), held_within_goal_radius=int(np.sum(d <= radius)))


def trial_params(env, params, center: np.ndarray, circles: np.ndarray, exp: dict[str, Any], workspace):
    """(planner params, true params) of one goal: the goal (planning radius), the obstacles inflated
    for the planner and true for the rollouts, the workspace for the planner's validity."""
    goal = Goal(jnp.asarray(center), jnp.asarray(float(exp["goal_radius"]), jnp.float32))
    true = params.replace(goal=goal, obstacles=obstacles_of(circles))
    planning = true.replace(obstacles=obstacles_of(circles, float(exp["obstacle_inflation"])),
                            workspace=workspace if exp["workspace"].get("planner_validity", True) else None)
    heuristic = exp.get("heuristic", "euclidean")
    if heuristic == "geodesic":  # around the planner's (inflated) obstacles, through the workspace
        planning = env.with_geodesic_heuristic(planning, center, float(exp["goal_radius"]), workspace=workspace)
    elif heuristic != "euclidean":
        raise ValueError(f"table3: experiment.heuristic = {heuristic!r} is not 'euclidean' or 'geodesic'")
    return planning, true


def run_trial(model, env, plan_params, true_params, cfg: PlannerConfig, g: int, run: int, exp: dict[str, Any],
              progress: bool = False) -> dict[str, Any]:
    seed = int(exp["seed"]) + 100 * g + run
    cfg = PlannerConfig(**{**cfg.__dict__, "seed": seed})
    k_b, _ = jax.random.split(jax.random.key(seed))
    res = plan(model, env, start_belief(env, plan_params, cfg, key=k_b), cfg, env_params=plan_params,
               progress=progress)
    center = np.asarray(true_params.goal.center, np.float64)
    extra: dict[str, Any] = {}
    ro_stats = None
    rec_rollouts = None
    if res.solved:
        r = env.rollouts_native(true_params, res.step_actions, int(exp["rollouts"]), seed)
        valid = r["alive"][:, -1]
        dist = np.linalg.norm(r["x"][:, -1, :2] - center, axis=-1)
        reached = valid & (dist <= float(exp["reach_radius"]))
        failed_step = np.where(valid, -1, np.argmin(r["alive"], axis=1) - 1)
        ro = RolloutResult(states=r["x"], valid=valid, reached=reached, failed_step=failed_step,
                           reach_radius=float(exp["reach_radius"]))
        ro_stats = ro.stats()
        extra = dict(dropped_rate=float(np.mean(r["dropped"])), hit_rate=float(np.mean(r["hit"])),
                     final_distance_mean=float(np.mean(dist)))
        rec_rollouts = dict(states=np.round(r["x"][:, :, :2], 3).tolist(), valid=valid.tolist(),
                            reached=reached.tolist(), dropped=r["dropped"].tolist(), hit=r["hit"].tolist(),
                            failed_step=failed_step.tolist())
    stats = res.stats()
    # the plan's own prediction of its rollouts: ``predicted_*`` where PlanResult provides them, else
    # the path's survival product (valid) and the final goal fraction times it (reached)
    if res.solved:
        stats.setdefault("predicted_valid", float(res.p_path[-1]))
        stats.setdefault("predicted_reached", float(res.p_path[-1] * res.goal_fraction[-1]))
    rec = trial_record(stats, ro_stats, algorithm=cfg.algorithm, env=env.name, goal=g, run=run, seed=seed,
                       goal_x=float(center[0]), goal_y=float(center[1]))
    rec.update(extra)
    # how near the tree's belief means came to the goal centre (the why of an unsolved trial)
    d_tree = np.linalg.norm(res.tree_means[:, :2] - center, axis=-1)
    near = int(np.argmin(d_tree))
    rec.update(closest_approach_mm=float(d_tree[near]), closest_mean=np.round(res.tree_means[near, :2], 2).tolist())
    step = max(1, len(res.tree_means) // 2000)
    rec["tree"] = np.round(res.tree_means[::step, :2], 2).tolist()  # where the search went (up to ~2,000 means)
    rec["path"] = dict(means=np.round(res.means, 4).tolist(), actions=res.actions.tolist(),
                       repeats=res.repeats.tolist(),
                       p_valid=res.p_valid.tolist(), p_success=res.p_success.tolist())
    if rec_rollouts is not None:
        rec["rollouts"] = rec_rollouts
    return rec


def summarize(records: Sequence[dict[str, Any]], time_marks: Sequence[float]) -> dict[str, Any]:
    s = aggregate(records, time_marks)
    solved = [r for r in records if r.get("solved")]
    for key in ("dropped_rate", "hit_rate", "predicted_valid", "predicted_reached"):
        v = [r[key] for r in solved if r.get(key) is not None]
        s[key] = float(np.mean(v)) if v else None
    s["solved"] = len(solved)
    return s


def markdown_table(summary: dict[str, dict[str, Any]], algorithms: Sequence[str], exp: dict[str, Any]) -> str:
    head = "| | " + " | ".join(ALGORITHM_NAMES[a] for a in algorithms) + " | " + \
        " | ".join(f"{ALGORITHM_NAMES[a]} (paper)" for a in algorithms) + " |"
    lines = [head, "|---" * (1 + 2 * len(algorithms)) + "|"]
    rows = ROWS + EXTRA_ROWS + [(f"Solved Rate at {t:g} s", f"solved_rate_{t:g}s", "{:.2f}")
                                for t in exp["time_marks"]]
    for label, key, fmt in rows:
        ours = [summary[a].get(key) for a in algorithms]
        paper = [PAPER[a].get(key) for a in algorithms]
        lines.append(f"| {label} | " + " | ".join("-" if v is None else fmt.format(v) for v in ours) + " | "
                     + " | ".join("-" if v is None else fmt.format(v) for v in paper) + " |")
    n = {a: f"{summary[a]['solved']}/{summary[a]['trials']}" for a in algorithms}
    lines += ["", f"Solved/trials: {n}; {exp['rollouts']} native rollouts per solved plan, reaching radius "
              f"{exp['reach_radius']} mm, planning goal radius {exp['goal_radius']} mm, obstacles inflated "
              f"x{exp['obstacle_inflation']} for the planner; time limit {exp['time_limit']} s"
              f"{' (stop at the first solution)' if exp['stop_at_first_solution'] else ''}; times, lengths and "
              f"rates averaged over the solved trials. Paper: Intel Xeon E5-4650, 12 trials."]
    return "\n".join(lines)


def per_goal_table(records: dict[str, list[dict[str, Any]]], algorithms: Sequence[str]) -> str:
    lines = ["| goal | run | " + " | ".join(ALGORITHM_NAMES[a] for a in algorithms) + " |",
             "|---|---|" + "---|" * len(algorithms)]
    keys = sorted({(r["goal"], r["run"]) for a in algorithms for r in records[a]})
    for g, run in keys:
        cells = []
        for a in algorithms:
            r = next((x for x in records[a] if (x["goal"], x["run"]) == (g, run)), None)
            if r is None:
                cells.append("-")
            elif not r["solved"]:
                cells.append(f"not solved ({r['stop_reason']}; nearest {r['closest_approach_mm']:.1f} mm from the goal "
                             f"at ({r['closest_mean'][0]:.1f}, {r['closest_mean'][1]:.1f}))")
            else:
                cells.append(f"t {r['initial_solution_time']:.1f} s, L {r['final_path_length']:.1f} mm, reached "
                             f"{r['reached_rate']:.1f}, valid {r['valid_rate']:.1f} (drop {r['dropped_rate']:.1f}, "
                             f"hit {r['hit_rate']:.1f})")
        lines.append(f"| {g + 1} ({r['goal_x']:g}, {r['goal_y']:g}) | {run} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        cfg = compose("table3", [*argv, f"hydra.searchpath=[file://{PACKAGE_CONF_DIR}]"], config_dir=CONF_DIR)
        c = to_container(cfg)
        exp = c["experiment"]
        algorithms = list(exp["algorithms"])
        unknown = [a for a in algorithms if a not in ALGORITHM_NAMES]
        if unknown:
            raise ValueError(f"table3: unknown algorithm(s) {unknown}; known: {list(ALGORITHM_NAMES)}")
        if not (isinstance(exp["runs_per_goal"], int) and exp["runs_per_goal"] >= 1):
            raise ValueError(f"table3: experiment.runs_per_goal = {exp['runs_per_goal']!r} must be an integer >= 1")
        goals = goal_list(exp)
        env = env_from_config(cfg.env)
        if env.name != "hand":
            raise ValueError(f"table3: env {env.name!r}: Table 3 is the hand's")
        planners = {a: planner_config(c["planners"][a], a, exp) for a in algorithms}
        spec = model_spec(c["models"])
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    out = Path(c["out"])
    out.mkdir(parents=True, exist_ok=True)
    (out / "config.yaml").write_text(OmegaConf.to_yaml(OmegaConf.create(c)))
    params = env.default_params()
    dev = jax.devices()[0]
    progress = bool(exp.get("progress", True))
    print(f"table3: goals {[g + 1 for g, _, _ in goals]} x {exp['runs_per_goal']} runs x {algorithms}, time limit "
          f"{exp['time_limit']} s, device {dev.platform} ({dev.device_kind}); out {out}", flush=True)
    ws_cfg = exp["workspace"]
    workspace, held = hand_workspace(c["models"]["data"], float(ws_cfg["cell"]), int(ws_cfg["min_count"]),
                                     int(ws_cfg.get("grow", 0)))
    if spec is None:  # the control: the planner steps the hand's physics (a SimulatedHand's particles)
        from beliefjax.envs.hand.simulator import simulator_model

        env, model = simulator_model(env, params)
        params = env.default_params()
        model_info = dict(model="native MuJoCo (envs/hand/simulator.py)", state_dim=env.state_dim)
    else:
        model, model_info = build_model(spec, env, params, progress=progress)
    reports = {g + 1: goal_report(center, held, float(exp["goal_radius"])) for g, center, _ in goals}
    write_json(out / "model_info.json", jsonable(dict(kind=c["models"]["kind"], **model_info,
                                                      workspace_area_mm2=workspace.area, goals=reports)))
    for g, center, _ in goals:
        print(f"goal {g + 1} {center.tolist()} mm: nearest held position {reports[g + 1]['nearest_held_mm']} mm, "
              f"{reports[g + 1]['held_within_goal_radius']} held within {exp['goal_radius']} mm", flush=True)
        if not bool(env.in_workspace(params.replace(workspace=workspace), jnp.asarray(center))):
            print(f"error: goal {g + 1} {center.tolist()} mm lies outside the hand's workspace (held positions of "
                  f"{c['models']['data']}, grown by {ws_cfg.get('grow', 0)} cells); drop it with "
                  f"experiment.goal_indices or grow the workspace (experiment.workspace.grow)", file=sys.stderr)
            return 2
    from tqdm.auto import tqdm

    records: dict[str, list[dict[str, Any]]] = {a: [] for a in algorithms}
    jobs = [(g, center, circles, run) for g, center, circles in goals for run in range(exp["runs_per_goal"])]
    bar = tqdm(total=len(jobs) * len(algorithms), desc="table3", unit="trial", disable=not progress,
               dynamic_ncols=True)
    digest_of = {a: config_digest(dict(planner=planners[a].__dict__ | {"seed": None}, env=c["env"], model=c["models"],
                                       exp={k: v for k, v in exp.items() if k not in ("goal_indices", "runs_per_goal",
                                                                                      "progress", "algorithms")}))
                 for a in algorithms}
    for g, center, circles, run in jobs:
        plan_params, true_params = trial_params(env, params, center, circles, exp, workspace)
        for a in algorithms:
            tdir = out / "trials" / a
            tdir.mkdir(parents=True, exist_ok=True)
            try:
                rec = cached_trial(tdir / f"goal{g + 1}_run{run}.json", digest_of[a],
                                   lambda: run_trial(model, env, plan_params, true_params, planners[a], g, run,  # noqa: B023
                                                     exp))
            except ValueError as e:
                print(f"error: {e}", file=sys.stderr)
                return 2
            records[a].append(rec)
            bar.update(1)
            bar.set_postfix(goal=g + 1, algo=a, solved=rec["solved"],
                            reached="-" if rec.get("reached_rate") is None else f"{rec['reached_rate']:.1f}")
    bar.close()

    summary = {a: summarize(records[a], exp["time_marks"]) for a in algorithms}
    write_csv(out / "trials.csv", [r for a in algorithms for r in records[a]], TRIAL_FIELDS)
    write_csv(out / "table3.csv", [dict(algorithm=a, **summary[a]) for a in algorithms])
    md = markdown_table(summary, algorithms, exp) + "\n\n" + per_goal_table(records, algorithms)
    (out / "table3.md").write_text(md + "\n")
    from beliefjax.viz import figure5_hand

    figure5_hand(records, exp, workspace, out / "fig5.png", title=f"hand, model {c['models']['kind']}, "
                 f"time limit {exp['time_limit']:g} s, {exp['rollouts']} native rollouts per plan")
    print(md)
    print(f"wrote {out / 'table3.md'}, {out / 'table3.csv'}, {out / 'trials.csv'}, {out / 'fig5.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

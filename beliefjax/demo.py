"""The main job, end to end on a laptop CPU in a few minutes:

    python -m beliefjax.demo                      # point2d: collect, train, plan, roll out, table, figure
    python -m beliefjax.demo env=point2d_authors robust_time_limit=30 out=runs/demo_authors
    python -m beliefjax.demo env=acrobot          # Table 1's acrobot, the true model: plans to its goal, Fig. 3
    python -m beliefjax.demo env=hand             # the hand: data, BNN + classifier, plans, native rollouts

On the acrobot and the hand the planners run with the system's planning preset (``conf/planning``,
as ``python -m beliefjax.plan env=...`` and the tables), and the demo's own per-system sizes come
from ``conf/demoing/<env>.yaml``. The hand's demo plans on the models of ``conf/planning/hand.yaml``
(the 2.4 M-transition BNN and classifier) when they are there and ``models=auto``, else it collects
``transitions`` native transitions and fits a BNN and a classifier on them in ``out`` first.

1. collects a point2d dataset (500,000 random-action transitions, seconds; ``beliefjax.collect``);
2. fits the local GP transition model and the failure classifier on it (``beliefjax.models``);
3. plans with ROBUST and STANDARD on the learned models (``beliefjax.planner``);
4. rolls every plan out in the true system (``beliefjax.rollout``);
5. prints the metrics table and saves ``<out>/demo.png`` (planned path and rollouts over the map)
   and ``<out>/results.json``.

Every step is a library call a notebook makes too: ``beliefjax.pipeline.build_model`` and
``plan_and_rollout``, the figure ``beliefjax.viz.plan_figure``.
"""

from __future__ import annotations

import dataclasses
import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from beliefjax.io import jsonable
from beliefjax.pipeline import PlanRollout
from beliefjax.planner.config import ALGORITHM_NAMES


@dataclasses.dataclass(frozen=True)
class DemoConfig:
    env: str = "point2d"
    env_overrides: dict[str, Any] = dataclasses.field(default_factory=dict)  # fields of the env's config
    transitions: int = 500_000
    seed: int = 0
    out: str = "runs/demo"
    algorithms: tuple[str, ...] = ("standard", "robust")
    robust_time_limit: float = 60.0
    standard_time_limit: float = 10.0
    particles: int = 420
    batch: int = 8                   # (node, action) pairs per planner step
    delta: float | None = None       # None: 0.99 on point2d, 0.95 on point2d_authors
    kappa: float = 0.9
    goal_radius: float = 0.08
    rollouts: int = 100
    reach_radius: float = 0.1
    gp: dict[str, Any] = dataclasses.field(default_factory=lambda: dict(k=50, hyper_mode="anchors", num_anchors=5000,
                                                                         neighbor_mode="mean"))
    classifier: dict[str, Any] = dataclasses.field(default_factory=lambda: dict(
        hidden=(256, 256, 256), train=dict(max_epochs=60, patience=6)))
    progress: bool = True
    # acrobot and hand: the planners' own presets (conf/planning); these are the demo's choices on top
    models: str = "auto"             # hand: "auto" (the preset's checkpoints if present, else fit here) or "fit"
    bnn: dict[str, Any] = dataclasses.field(default_factory=dict)  # hand, when fitting: BNNConfig fields
    delta_kappa: tuple[float, float] | None = None  # acrobot and hand: (delta, kappa); None: the preset's
    env_args: tuple[str, ...] = ()   # acrobot and hand: the command line's env.<field>=value overrides

    def __post_init__(self):
        if not isinstance(self.transitions, int) or self.transitions < 1000:
            raise ValueError(f"demo: transitions = {self.transitions!r} must be an integer >= 1000")
        for f in ("robust_time_limit", "standard_time_limit"):
            if not getattr(self, f) > 0:
                raise ValueError(f"demo: {f} = {getattr(self, f)!r} must be positive")
        if not isinstance(self.rollouts, int) or self.rollouts < 1:
            raise ValueError(f"demo: rollouts = {self.rollouts!r} must be an integer >= 1")

    def planner_delta(self) -> float:
        return self.delta if self.delta is not None else (0.95 if self.env == "point2d_authors" else 0.99)


# --------------------------------------------------------------------------------------------------
def run(cfg: DemoConfig) -> dict[str, Any]:
    """The whole demo; returns the runs (``beliefjax.pipeline.PlanRollout``), the summary and the figure's path."""
    if cfg.env == "hand":
        return run_hand(cfg)
    if cfg.env.startswith("acrobot"):
        return run_acrobot(cfg)
    return run_point2d(cfg)


def preset_planner(cfg: DemoConfig, algorithm: str, time_limit: float) -> tuple[Any, dict[str, Any]]:
    """(PlannerConfig, the resolved ``plan`` config) of ``algorithm`` on the demo's env with its planning
    preset, the demo's time limit and seed (and ``delta_kappa`` when set)."""
    from beliefjax.config import compose, to_container
    from beliefjax.planner import from_dict

    over = [f"env={cfg.env}", f"planner={algorithm}", f"planner.time_limit={time_limit}", f"planner.seed={cfg.seed}"]
    if cfg.delta_kappa is not None:
        over += [f"planner.delta={cfg.delta_kappa[0]}", f"planner.kappa={cfg.delta_kappa[1]}"]
    over += list(cfg.env_args)
    c = to_container(compose("plan", over))
    return from_dict(c["planner"]), c


def _plan_all(cfg: DemoConfig, model, env, params, step: str) -> tuple[list[PlanRollout], dict[str, Any]]:
    from beliefjax.pipeline import plan_and_rollout

    runs, c = [], {}
    for algo in cfg.algorithms:
        limit = cfg.robust_time_limit if algo != "standard" else cfg.standard_time_limit
        pcfg, c = preset_planner(cfg, algo, limit)
        print(f"{step} planning with {ALGORITHM_NAMES[algo]} (time limit {limit:g} s, {pcfg.particles} particles) "
              f"and rolling out {cfg.rollouts} times", flush=True)
        runs.append(plan_and_rollout(model, env, pcfg, params=params, rollouts=cfg.rollouts,
                                     reach_radius=float(c["reach_radius"]), progress=cfg.progress))
    return runs, c


def _summary(cfg: DemoConfig, runs, timings: dict[str, float], out: Path, fig_path: Path, **extra) -> dict[str, Any]:
    table = format_table(runs)
    print(table, flush=True)
    summary = jsonable(dict(config=dataclasses.asdict(cfg), timings=timings, **extra,
                            results=[dict(algorithm=r.algorithm, **r.plan.stats(),
                                          rollout=r.rollout.stats() if r.rollout else None) for r in runs]))
    (out / "results.json").write_text(json.dumps(summary, indent=2))
    print(f"wrote {fig_path} and {out / 'results.json'} ({timings['total_s']:.0f} s in all)")
    return dict(runs=runs, summary=summary, figure=str(fig_path))


def run_acrobot(cfg: DemoConfig) -> dict[str, Any]:
    """The acrobot of Table 1 with its true (analytic) model: STANDARD and ROBUST plans to its goal with the
    acrobot's planning preset, rolled out in the true noisy acrobot; Fig. 3 of the runs."""
    from beliefjax.config import env_from_config
    from beliefjax.pipeline import ModelSpec, build_model
    from beliefjax.viz import figure3

    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    runs, records = [], {}
    for i, algo in enumerate(cfg.algorithms):
        _, c = preset_planner(cfg, algo, 1.0)
        env = env_from_config(c["env"])  # the preset may set env fields per algorithm (candidate torques)
        params = env.default_params()
        model, _ = build_model(ModelSpec(num_moment_samples=int(c["num_moment_samples"])), env, params)
        one, _ = _plan_all(dataclasses.replace(cfg, algorithms=(algo,)), model, env, params,
                           f"[{i + 1}/{len(cfg.algorithms)}]")
        runs += one
        r = one[0]
        rec = dict(trial=0, solved=bool(r.plan.solved), path=dict(means=r.plan.means.tolist()))
        if r.rollout is not None:
            rec.update(reached_rate=r.rollout.reached_rate, valid_rate=r.rollout.valid_rate,
                       rollouts=dict(states=r.rollout.states, valid=r.rollout.valid, failed_step=r.rollout.failed_step))
        records[algo] = [rec]
    fig_path = out / "demo.png"
    figure3(records, env, params, fig_path, title=f"{cfg.env}: the true model, plans and their rollouts")
    return _summary(cfg, runs, dict(plan_s=time.monotonic() - t0, total_s=time.monotonic() - t0), out, fig_path)


def run_hand(cfg: DemoConfig) -> dict[str, Any]:
    """The hand: the BNN + classifier of its planning preset (or ones fitted here on ``transitions``
    native transitions), STANDARD and ROBUST plans to the env's goal inside the data's workspace, each
    rolled out in native MuJoCo from fresh grasps; a figure of the plans, rollouts and trees."""
    from beliefjax.collect import CollectConfig, collect
    from beliefjax.config import build, compose, env_from_config, to_container
    from beliefjax.pipeline import ModelSpec, build_model, config_digest
    from beliefjax.plan import fit_workspace
    from beliefjax.train import train_model
    from beliefjax.viz import figure5_hand

    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    _, c = preset_planner(cfg, cfg.algorithms[0], 1.0)
    env = env_from_config(c["env"])
    params = env.default_params()
    transition, validity, ws = c["transition"], c["validity"], dict(c["workspace"])
    have = all(Path(p).is_file() for p in (transition, validity)) and (Path(ws["data"]) / "manifest.json").is_file()
    if cfg.models not in ("auto", "fit"):
        raise ValueError(f"demo: models = {cfg.models!r} must be 'auto' or 'fit'")
    if cfg.models == "auto" and have:
        print(f"[1/3] the hand's models: {transition}, {validity}; workspace of {ws['data']}", flush=True)
    else:
        tag = config_digest(dict(env=c["env"], transitions=cfg.transitions, seed=cfg.seed, bnn=cfg.bnn))[:8]
        data_dir = out / f"data_hand_{cfg.transitions}_{cfg.seed}_{tag}"  # models: <data_dir>/bnn, /classifier
        ccfg = to_container(compose("collect", ["env=hand", f"transitions={cfg.transitions}", f"seed={cfg.seed}",
                                                f"out={data_dir}"]))  # the hand's data preset (conf/collecting)
        ccfg = build(CollectConfig, {k: v for k, v in ccfg.items() if k in CollectConfig.__dataclass_fields__},
                     what="collect")
        print(f"[1/3] collecting {cfg.transitions} native transitions of the hand into {data_dir}, then fitting "
              f"the BNN and the classifier", flush=True)
        collect(env, data_dir, ccfg, progress=cfg.progress)
        for kind, node in (("bnn", cfg.bnn), ("classifier", {})):
            mc = to_container(compose("train", [f"model={kind}", f"data={data_dir}", "out=unused"]))["model"]
            mc.pop("type", None)
            mc = {**mc, **node}
            if not (data_dir / kind / "model.msgpack").is_file():  # a re-run keeps them
                train_model(kind, data_dir, data_dir / kind, mc, seed=cfg.seed, progress=cfg.progress, plot=False)
        transition, validity = str(data_dir / "bnn" / "model.msgpack"), str(data_dir / "classifier" / "model.msgpack")
        ws["data"] = str(data_dir)
    t1 = time.monotonic()
    params = fit_workspace(env, params, dict(ws))
    model, _ = build_model(ModelSpec(transition=transition, validity=validity), env, params)
    runs, c = _plan_all(cfg, model, env, params, "[2/3]")
    t2 = time.monotonic()
    print("[3/3] results", flush=True)
    center = np.asarray(params.goal.center, float)
    records = {}
    for r in runs:
        tree = np.asarray(r.plan.tree_means)[:, :2]
        rec = dict(goal=0, run=0, solved=bool(r.plan.solved), path=dict(means=r.plan.means.tolist()),
                   tree=tree.tolist(), closest_approach_mm=float(np.min(np.linalg.norm(tree - center, axis=-1))))
        if r.rollout is not None:
            ro = r.rollout
            rec.update(reached_rate=ro.reached_rate, valid_rate=ro.valid_rate,
                       rollouts=dict(states=ro.states[:, :, :2].tolist(), valid=ro.valid.tolist(),
                                     reached=ro.reached.tolist(), failed_step=ro.failed_step.tolist()))
        records[r.algorithm] = [rec]
    exp = dict(goals=[dict(center=center.tolist(), obstacles="env")], obstacle_sets=dict(env=_circles(params)),
               obstacle_inflation=1.0, goal_radius=float(c["planner"]["goal_radius"]),
               reach_radius=float(c["reach_radius"]))
    fig_path = out / "demo.png"
    figure5_hand(records, exp, params.workspace, fig_path, title=f"hand: plans to ({center[0]:g}, {center[1]:g}) mm, "
                 f"{cfg.rollouts} native rollouts each")
    return _summary(cfg, runs, dict(models_s=t1 - t0, plan_s=t2 - t1, total_s=time.monotonic() - t0), out, fig_path,
                    models=dict(transition=transition, validity=validity, workspace_data=ws["data"]))


def _circles(params) -> list[list[float]]:
    from beliefjax.envs.hand.env import obstacle_circles

    return np.asarray(obstacle_circles(params), float).reshape(-1, 3).tolist()


def run_point2d(cfg: DemoConfig) -> dict[str, Any]:
    """point2d: collect, fit the local GP and the classifier, plan, roll out, table and figure."""
    import beliefjax
    from beliefjax import data as bdata
    from beliefjax.collect import CollectConfig, collect
    from beliefjax.pipeline import FIT_CLASSIFIER, FIT_GP, ModelSpec, build_model, plan_and_rollout
    from beliefjax.planner import PlannerConfig
    from beliefjax.viz import plan_figure

    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    env = beliefjax.make(cfg.env, **cfg.env_overrides)
    params = env.default_params()
    t0 = time.monotonic()
    data_dir = out / f"data_{cfg.env}_{cfg.transitions}_{cfg.seed}"
    print(f"[1/4] collecting {cfg.transitions} transitions of {cfg.env} into {data_dir}", flush=True)
    collect(env, data_dir, CollectConfig(transitions=cfg.transitions, seed=cfg.seed, episodes_per_shard=512),
            progress=cfg.progress)
    batch = bdata.load(data_dir, env=cfg.env)
    t1 = time.monotonic()
    print(f"[2/4] fitting the local GP and the failure classifier on {len(batch)} transitions", flush=True)
    spec = ModelSpec(transition=FIT_GP, validity=FIT_CLASSIFIER, gp=cfg.gp, classifier=cfg.classifier, seed=cfg.seed)
    model, info = build_model(spec, env, params, batch=batch, progress=cfg.progress)
    t2 = time.monotonic()
    runs = []
    for algo in cfg.algorithms:
        limit = cfg.robust_time_limit if algo != "standard" else cfg.standard_time_limit
        print(f"[3/4] planning with {ALGORITHM_NAMES[algo]} (time limit {limit:g} s) and rolling out", flush=True)
        overrides = dict(delta=cfg.planner_delta(), kappa=cfg.kappa, goal_radius=cfg.goal_radius, time_limit=limit,
                         batch=cfg.batch)
        if algo != "standard":
            overrides["particles"] = cfg.particles
        pcfg = PlannerConfig.preset(algo, **{**overrides, "seed": cfg.seed})
        runs.append(plan_and_rollout(model, env, pcfg, params=params, rollouts=cfg.rollouts,
                                     reach_radius=cfg.reach_radius, progress=cfg.progress))
    t3 = time.monotonic()
    table = format_table(runs)
    print("[4/4] results\n" + table, flush=True)
    fig_path = out / "demo.png"
    plan_figure(runs, env, params, fig_path, reach_radius=cfg.reach_radius,
                planning_radius=cfg.goal_radius, title=f"{cfg.env}: learned local GP from {len(batch)} transitions")
    summary = dict(config=dataclasses.asdict(cfg), timings=dict(collect_s=t1 - t0, train_s=t2 - t1, plan_s=t3 - t2,
                                                                total_s=time.monotonic() - t0),
                   model_info=dict(gp=info["gp_fit"], classifier=info["classifier_fit"]),
                   results=[dict(algorithm=r.algorithm, **r.plan.stats(),
                                 rollout=r.rollout.stats() if r.rollout else None) for r in runs])
    summary = jsonable(summary)
    (out / "results.json").write_text(json.dumps(summary, indent=2))
    print(f"wrote {fig_path} and {out / 'results.json'} ({summary['timings']['total_s']:.0f} s in all)")
    return dict(runs=runs, summary=summary, figure=str(fig_path))


def format_table(runs: Sequence[PlanRollout]) -> str:
    """A plain-text table of the metrics, one column per ``PlanRollout`` (its algorithm)."""
    rows = [("Initial solution time [s]", "initial_solution_time", "{:.2f}"),
            ("Initial solution path length", "initial_path_length", "{:.2f}"),
            ("Final solution path length", "final_path_length", "{:.2f}"),
            ("Planning solved", "solved", "{}"),
            ("Reached goal rate", "reached_rate", "{:.2f}"),
            ("Validity rate", "valid_rate", "{:.2f}")]
    names = [ALGORITHM_NAMES.get(r.algorithm, r.algorithm) for r in runs]
    stats = [(r.plan.stats(), r.rollout.stats() if r.rollout else None) for r in runs]
    lines = [f"{'':30s}" + "".join(f"{n:>12s}" for n in names)]
    for label, key, fmt in rows:
        cells = []
        for plan_stats, rollout_stats in stats:
            v = (rollout_stats or {}).get(key) if key in ("reached_rate", "valid_rate") else plan_stats.get(key)
            cells.append("-" if v is None else fmt.format(v))
        lines.append(f"{label:30s}" + "".join(f"{c:>12s}" for c in cells))
    return "\n".join(lines)


# --------------------------------------------------------------------------------------------------
def main(argv: Sequence[str] | None = None) -> int:
    from omegaconf import OmegaConf

    from beliefjax.config import build, compose, to_container

    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        c = to_container(compose("demo", argv))
        env_node = dict(c.pop("env"))
        c["env"], c["env_overrides"] = env_node.pop("name"), env_node
        c["env_args"] = [a for a in argv if a.startswith("env.")]
        cfg = build(DemoConfig, c, what="demo")
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(OmegaConf.to_yaml(OmegaConf.create(dataclasses.asdict(cfg))).strip(), flush=True)
    try:
        run(cfg)
    except ValueError as e:  # a goal outside the workspace, a missing dataset, a refused config
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())

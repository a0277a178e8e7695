"""Closed-loop replanning against open-loop execution of the same plan (``beliefjax.closed_loop``).

    python -m experiments.closed_loop                       # point2d, the true model, ROBUST, 20 runs
    python -m experiments.closed_loop runs=5 planner=standard out=runs/closed_loop/standard
    python -m experiments.closed_loop --config-name closed_loop_hand   # the hand among Table 3's obstacles

On the hand (``closed_loop_hand.yaml``) the true system is native MuJoCo (``Hand.native_system``,
failing on a drop or on entering an obstacle at its true radius) and the planner sees the obstacles
inflated and the data's workspace, as in Table 3. Run i draws its true start state, its first plan,
the system's noise and the observation noise from ``key(seed + i)``; the open-loop run executes that
first plan to its end with the same start and the same per-step system noise
(``ClosedLoopConfig(execute=max_steps)``: it never replans), so the pair differs only in the feedback.
Each pair is written atomically to ``<out>/runs/run_<i>.json`` and a re-run resumes; the summary goes
to ``<out>/summary.json`` and ``summary.md``, the trajectories to ``<out>/closed_loop.png``.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path

import jax
import numpy as np
from omegaconf import OmegaConf

from beliefjax.closed_loop import ClosedLoopConfig, run
from beliefjax.config import CONF_DIR as PACKAGE_CONF_DIR
from beliefjax.config import compose, env_from_config, to_container
from beliefjax.io import jsonable, write_json
from beliefjax.pipeline import build_model, config_digest
from beliefjax.planner import from_dict
from experiments.metrics import cached_trial
from experiments.table2 import model_spec

CONF_DIR = Path(__file__).resolve().parent / "conf"


def record(res) -> dict:
    return dict(outcome=res.outcome, reached=res.reached, valid=res.valid, steps=int(len(res.actions)),
                plans=res.plans, planning_time=res.planning_time, states=np.round(res.states, 5).tolist(),
                ess=np.round(res.ess, 2).tolist())


def summarize(recs: list[dict]) -> dict:
    out = {}
    for mode in ("closed", "open"):
        rs = [r[mode] for r in recs]
        out[mode] = dict(runs=len(rs), reached=float(np.mean([r["reached"] for r in rs])),
                         valid=float(np.mean([r["valid"] for r in rs])),
                         steps=float(np.mean([r["steps"] for r in rs])),
                         plans=float(np.mean([len(r["plans"]) for r in rs])),
                         planning_time=float(np.mean([r["planning_time"] for r in rs])),
                         outcomes={o: sum(r["outcome"] == o for r in rs) for o in sorted({r["outcome"] for r in rs})})
    out["pairs"] = dict(closed_only=sum(r["closed"]["reached"] and not r["open"]["reached"] for r in recs),
                        open_only=sum(r["open"]["reached"] and not r["closed"]["reached"] for r in recs))
    return out


def figure(recs: list[dict], env, params, path: Path, reach_radius: float) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from beliefjax.viz import draw_point2d_map

    fig, axes = plt.subplots(1, 2, figsize=(10, 5), dpi=120)
    for ax, mode in zip(axes, ("open", "closed")):
        if env.name.startswith("point2d"):
            draw_point2d_map(ax, env, params)
        if env.name == "hand":  # the planner's (inflated) obstacles
            obs = env.obstacles(params)
            for (cx, cy), r in zip(np.asarray(obs.ball_center).reshape(-1, 2), np.asarray(obs.ball_radius).ravel()):
                ax.add_patch(plt.Circle((cx, cy), r, color="0.6"))
        for r in recs:
            s = np.asarray(r[mode]["states"])
            ax.plot(s[:, 0], s[:, 1], "-", lw=0.8, c="tab:blue" if r[mode]["reached"] else "tab:red", alpha=0.8)
        g = np.asarray(env.goal(params).center)
        ax.add_patch(plt.Circle(g[:2], reach_radius, fill=False, color="m", lw=1.5))
        n = sum(r[mode]["reached"] for r in recs)
        ax.set_title(f"{mode} loop: {n} of {len(recs)} reached (blue)", fontsize=9)
        ax.set_aspect("equal")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def hand_setup(env, params, c: dict):
    """(planner params, a factory of native true systems) for the hand: Table 3's goal, obstacles and workspace."""
    from experiments.table3 import hand_workspace, trial_params

    h = c["hand"]
    ws = h["workspace"]
    workspace, _ = hand_workspace(c["models"]["data"], float(ws["cell"]), int(ws["min_count"]), int(ws["grow"]))
    exp = dict(goal_radius=float(c["planner"]["goal_radius"]), obstacle_inflation=float(h["obstacle_inflation"]),
               workspace=ws)
    plan_params, true_params = trial_params(env, params, np.asarray(h["goal"], float),
                                            np.asarray(h["obstacles"], float).reshape(-1, 3), exp, workspace)
    return plan_params, lambda: env.native_system(true_params)


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    name = "closed_loop"
    if argv[:1] == ["--config-name"] and len(argv) >= 2:
        name, argv = argv[1], argv[2:]
    try:
        cfg = compose(name, [*argv, f"hydra.searchpath=[file://{PACKAGE_CONF_DIR}]"], config_dir=CONF_DIR)
        c = to_container(cfg)
        if not (isinstance(c["runs"], int) and c["runs"] >= 1):
            raise ValueError(f"closed_loop: runs = {c['runs']!r} must be an integer >= 1")
        env = env_from_config(cfg.env)
        pcfg = from_dict(dict(c["planner"], time_limit=float(c["time_limit"])))
        lc = dict(c["loop"])
        if isinstance(lc.get("observation_sd"), list):
            lc["observation_sd"] = tuple(lc["observation_sd"])
        loop = ClosedLoopConfig(**lc)
        blind = ClosedLoopConfig(execute=loop.max_steps, max_steps=loop.max_steps, observation_sd=loop.observation_sd)
        params = env.default_params()
        if env.name == "hand":
            from experiments.table3 import model_spec as hand_spec

            params, make_system = hand_setup(env, params, c)
            spec = hand_spec(c["models"])
        else:
            make_system, spec = (lambda: None), model_spec(c["models"])
        model, _ = build_model(spec, env, params, progress=bool(c["progress"]))
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    out = Path(c["out"])
    (out / "runs").mkdir(parents=True, exist_ok=True)
    print(f"closed_loop: env {env.name}, {pcfg.algorithm}, {c['runs']} paired runs, execute {loop.execute}, "
          f"observation sd {loop.observation_sd}; device {jax.devices()[0].platform}; out {out}", flush=True)
    from tqdm.auto import tqdm

    # a run's record is kept under the digest of everything that made it (not runs, out, progress), so
    # a re-run resumes the runs of the same config and refuses to mix in those of another
    digest = config_digest({k: v for k, v in c.items() if k not in ("runs", "out", "progress")})

    def one(i: int) -> dict:
        key = jax.random.key(int(c["seed"]) + i)
        rec = dict(run=i)
        for mode, lc in (("closed", loop), ("open", blind)):
            system = make_system()
            try:
                rec[mode] = record(run(model, env, pcfg, lc, key=key, params=params, system=system,
                                       reach_radius=float(c["reach_radius"])))
            finally:
                getattr(system, "close", lambda: None)()
        return jsonable(rec)

    try:
        recs = [cached_trial(out / "runs" / f"run_{i}.json", digest, lambda i=i: one(i))
                for i in tqdm(range(c["runs"]), desc="runs", disable=not c["progress"])]
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    (out / "config.yaml").write_text(OmegaConf.to_yaml(OmegaConf.create(c)))
    summ = summarize(recs)
    write_json(out / "summary.json", jsonable(summ))
    lines = ["| | open loop | closed loop |", "|---|---|---|"]
    for k, name in (("reached", "reached goal"), ("valid", "valid"), ("steps", "executed actions"),
                    ("plans", "plans per run"), ("planning_time", "planning time per run [s]")):
        lines.append(f"| {name} | {summ['open'][k]:.2f} | {summ['closed'][k]:.2f} |")
    lines.append(f"| outcomes | {summ['open']['outcomes']} | {summ['closed']['outcomes']} |")
    text = "\n".join(lines) + (f"\n\nPairs reached by closed loop only: {summ['pairs']['closed_only']}; by open loop "
                               f"only: {summ['pairs']['open_only']}.\n")
    (out / "summary.md").write_text(text)
    print(text)
    figure(recs, env, params, out / "closed_loop.png", float(c["reach_radius"]))
    print(f"wrote {out / 'summary.md'}, {out / 'summary.json'}, {out / 'closed_loop.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

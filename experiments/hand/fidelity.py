"""The hand against the authors' Gazebo Model T42: the fidelity targets of docs/hand.md, as a table
*target | authors | ours*, and a figure of our reachable region over their arch.

    python experiments/hand/fidelity.py --out docs/hand_fidelity.png            # native MuJoCo, ~2 min
    python experiments/hand/fidelity.py --mjx --out docs/hand_fidelity.png      # + MJX = native (slow on CPU)
    python experiments/hand/fidelity.py --hand model_file=variant.xml --out /tmp/variant.png   # another model

The authors' numbers come from their public code and results (github.com/avishais/
gazebo_adaptive_hand_simulator, github.com/andrewkimmel/beliefspaceplanning): the start grasp and the
arch from their Table 3 rollouts, the open-loop arc of repeated (1, -1). Ours are measured here on
native MuJoCo with the environment's own grasp, actions and failure rule; every number is computed
when the script runs.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from beliefjax.envs.hand import layout as L
from beliefjax.envs.hand import make_hand, native
from beliefjax.envs.hand.env import _GRID, step_data

# --- the authors' Gazebo T42, hand frame, mm ------------------------------------------------------
THEIR_START = (0.0, 119.0)  # after the grasp: (0 +/- 1.5, 118-120), spread about 1.4 mm per axis
THEIR_LOWER = np.array([(-87, 41), (-76, 52), (-60, 67), (-46, 79), (-32, 90), (-18, 100), (0, 105),
                        (18, 100), (32, 90), (46, 79), (60, 67), (76, 52), (87, 41)], float)
THEIR_UPPER = np.array([(-80, 82), (-60, 108), (-40, 124), (-20, 133), (0, 137), (20, 133), (40, 124),
                        (60, 108), (80, 82)], float)
THEIR_ARC = np.array([(17.8, 116.5), (38.8, 109.7), (54.9, 99.7), (68.3, 87.9), (77.9, 74.6)])  # (1, -1) repeated
THEIR_STEP = 0.00015  # their servo step, command units
THEIR_MM_PER_STEP = 0.36  # their object motion per step
# slope of y against c1 + c2 over the states of their rollouts near |x| = 35, 50, 65 mm
# (experiments/hand/their_rollouts.py)
THEIR_SQUEEZE = {35: -66.0, 50: -85.0, 65: -75.0}


def _arch_depth(xy: np.ndarray, at: float, half_width: float = 2.5, pct: float = 1.0) -> tuple[float, float, int]:
    """(low y, high y, count) of held positions within ``half_width`` of |x| = at: their ``pct``-th and
    (100 - ``pct``)-th percentiles."""
    s = xy[np.abs(np.abs(xy[:, 0]) - at) < half_width]
    if len(s) < 10:
        return np.nan, np.nan, len(s)
    return float(np.percentile(s[:, 1], pct)), float(np.percentile(s[:, 1], 100 - pct)), len(s)


def _polyline_distance(points: np.ndarray, line: np.ndarray) -> np.ndarray:
    """(P,) distance of each point to the polyline ``line`` (K, 2)."""
    a, b = line[:-1], line[1:]
    ab = b - a
    t = np.clip(np.einsum("pkd,kd->pk", points[:, None] - a, ab) / np.maximum((ab ** 2).sum(1), 1e-12), 0, 1)
    proj = a + t[..., None] * ab
    return np.linalg.norm(points[:, None] - proj, axis=-1).min(1)


def apply(env, p, sim, state, g, n, noise_std=0.0, rng=None, final_state=False):
    """n steps of the action g from ``state`` (batched); returns observations (n + 1, B, 4) and failures (n, B),
    and with ``final_state`` the (qpos, qvel, ctrl) after them."""
    act = L.actuator_arrays(env.mj_model)
    qpos, qvel, ctrl = (a.copy() for a in state)
    xs, fails = [L.observe(np, env.layout, act, qpos, qvel, ctrl)], []
    alive = np.ones(len(qpos), bool)
    for _ in range(n):
        noise = 0.0 if rng is None else noise_std * rng.standard_normal((len(qpos), 2))
        ctrl = L.servo_targets(np, env.layout, p, ctrl, np.broadcast_to(g, (len(qpos), 2)), noise)
        qpos, qvel, stable = sim.run_checked(qpos, qvel, ctrl[:, None], nstep=env.config.substeps)
        xs.append(L.observe(np, env.layout, act, qpos, qvel, ctrl))
        alive &= ~(L.failed(np, env.layout, act, p, qpos, qvel, ctrl) | ~stable)
        fails.append(~alive)
    if final_state:
        return np.array(xs), np.array(fails), (qpos, qvel, ctrl)
    return np.array(xs), np.array(fails)


def random_episodes(env, params, episodes: int, length: int, max_hold: int, seed: int):
    """Random-action episodes from grasps until a drop, as ``beliefjax.collect`` records them."""
    cfg = dict(seed=seed, episodes_per_shard=episodes, episode_length=length, max_hold=max_hold)
    with env.native_sim() as sim:
        rec = native.collect_shard(sim, env.layout, params.task(np), env.config.grasp_steps, env.config.substeps,
                                   _GRID.astype(np.float64), cfg["seed"], 0, episodes, length, max_hold)
    alive = rec["alive"]
    return rec["x"][alive], rec["u"][alive], rec["failed"][alive], rec["x_next"][alive]


def fast_close_open(lay: L.Layout, nu: int, peak: float) -> np.ndarray:
    """(400, nu) controls: both servos close 0 -> ``peak`` within 0.1 s on the supported object (the
    fingers strike it and grip it), the support lets go at 0.2 s, the servos open to 0 within 0.05 s
    at 0.3 s, then 0.5 s of the object falling out of the plane."""
    n = 400
    k = np.arange(n)
    s = np.clip((k + 1) / 50, 0, 1) * peak
    s = np.where(k >= 150, peak * np.clip(1 - (k - 149) / 25, 0, 1), s)
    c = np.zeros((n, nu))
    c[:, list(lay.servo_ids)] = s[:, None]
    c[:100, lay.support_id] = lay.object_weight
    return c


def mjx_vs_native(env, precision: str = "float64") -> dict:
    """Max |qpos| difference MJX - native over ``fast_close_open`` with peaks 0.3, 0.5 and 0.7 (the top of
    the valid command range), and over a grasp after which both servos open within 0.08 s (a drop).
    Also the difference without the object's spin angle (a symmetric, unobserved degree of freedom), and
    how many of 128 grasps MJX loses in ``precision`` and in float32. ``precision``: MJX's (float64 is
    the hand's collect precision; float32 shows what it costs)."""
    import jax

    with jax.enable_x64(precision == "float64"):
        out = _mjx_vs_native(env, precision)
    out["grasps_lost"] = {p: grasps_lost(env, p) for p in dict.fromkeys((precision, "float32"))}
    return out


def grasps_lost(env, precision: str, n: int = 128, seed: int = 5) -> int:
    """Of ``n`` MJX grasps from the start distribution (no servo noise), how many end failed or with the
    object more than 10 mm from the grasp position (0, 118) mm, in ``precision``."""
    import jax
    import jax.numpy as jnp

    from beliefjax.collect import as_precision

    rng = np.random.default_rng(seed)
    start = np.array([0.0, 118.0]) + rng.uniform(-2, 2, (n, 2))
    targets = 0.08 + 0.0007 * rng.standard_normal((n, 2))
    with jax.enable_x64(precision == "float64"):
        params = as_precision(env.default_params(), precision)
        s = jax.jit(jax.vmap(env.grasp, in_axes=(None, 0, 0)))(params, jnp.asarray(start, precision),
                                                               jnp.asarray(targets, precision))
        qpos, qvel, ctrl = (np.asarray(a, np.float64) for a in (s.qpos, s.qvel, s.ctrl))
    act = L.actuator_arrays(env.mj_model)
    x = L.observe(np, env.layout, act, qpos, qvel, ctrl)
    lost = L.failed(np, env.layout, act, params.task(np), qpos, qvel, ctrl) | (np.abs(x[:, 0]) > 10) \
        | (np.abs(x[:, 1] - 118.0) > 10)
    return int(lost.sum())


def _mjx_vs_native(env, precision: str) -> dict:
    import jax
    import jax.numpy as jnp
    import mujoco
    from mujoco import mjx

    m, lay = env.mj_model, env.layout
    runs = {f"close_open{peak}": fast_close_open(lay, m.nu, peak) for peak in (0.3, 0.5, 0.7)}
    g = L.grasp_schedule(np, lay, np.array([0.08, 0.08]), *env.config.grasp_steps)
    op = np.tile(g[-1], (800 - len(g), 1))
    op[:40, :2] = (0.08 * (1 - np.arange(1, 41) / 40))[:, None]
    op[40:, :2] = 0.0
    runs = {k: np.vstack([v, v[-1:].repeat(400, 0)]) for k, v in runs.items()}  # all 800 steps: one compile
    runs["grasp_drop"] = np.vstack([g, op])
    mx = mjx.put_model(m, impl="jax")

    @jax.jit
    def run(ctrl):
        def body(d, c):
            d = mjx.step(mx, d.replace(ctrl=c))
            return d, d.qpos
        return jax.lax.scan(body, step_data(mx), ctrl)[1]

    out = {}
    spin = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "obj_spin")
    rest = np.setdiff1d(np.arange(m.nq), [m.jnt_qposadr[spin]])
    for name, ctrl in runs.items():
        a = np.asarray(run(jnp.asarray(ctrl, precision)))
        d, b = mujoco.MjData(m), []
        for c in ctrl:
            d.ctrl[:] = c
            mujoco.mj_step(m, d)
            b.append(d.qpos.copy())
        b = np.array(b)
        out[name] = float(np.abs(a - b).max())
        out[name + "_no_spin"] = float(np.abs(a - b)[:, rest].max())
        out[name + "_obj_z_end_mm"] = float(1000 * (b[-1, lay.obj_qadr[2]] + lay.obj_offset[2]))
    return out


def measure(episodes: int = 48, length: int = 600, max_hold: int = 20, seed: int = 0, with_mjx: bool = False,
            hand: dict | None = None, precision: str = "float64"):
    env = make_hand(**(hand or {}))
    params = env.default_params()
    p = params.task(np)
    res: dict = {}
    t0 = time.monotonic()
    # 1. start
    with env.native_sim() as sim:
        state, x0 = env.grasps_native(params, 400, seed=seed + 1, sim=sim)
        res["start_mean"], res["start_std"] = x0[:, :2].mean(0), x0[:, :2].std(0)
        res["start_load"] = x0[:, 2:].mean(0)
        # 3. motion per action: 5 steps from 32 grasps, no servo noise, per unit of their step
        units = float(p["lam"]) / THEIR_STEP
        res["motion"] = {}
        for g in _GRID:
            xs, fails = apply(env, p, sim, state, g, 5)
            ok = ~fails[-1]
            d = (xs[-1] - xs[0])[ok, :2] / 5 / units
            res["motion"][tuple(int(v) for v in g)] = d.mean(0)
        # 4. open-loop arc of (1, -1) from the nominal grasp
        nominal, _ = env.grasps_native(params.replace(start_jitter=params.start_jitter * 0,
                                                      grasp_target_std=params.grasp_target_std * 0), 1, 0, sim)
        arc, arc_fail = apply(env, p, sim, nominal, np.array([1.0, -1.0]), 80)
    arc = arc[:, 0, :2][np.r_[True, ~arc_fail[:, 0]]]
    res["arc"] = arc
    res["arc_dist"] = _polyline_distance(THEIR_ARC, arc)
    # 2 and 6. the arch and the drops under random actions
    x, u, failed, xn = random_episodes(env, params, episodes, length, max_hold, seed)
    res["held"], res["failed_from"], res["failed_u"] = x[~failed, :2], x[failed, :2], u[failed]
    # the squeeze response: slope of y against the command sum over the held states near |x| = 50, the
    # command read from the measured loads (tension = gain c - 0.07 L: c within 0.01 of load / gain)
    gain = env.mj_model.actuator_gainprm[list(env.layout.servo_ids), 0]
    res["squeeze"] = {}
    for at in THEIR_SQUEEZE:
        s = (np.abs(np.abs(x[:, 0]) - at) < 2.5) & ~failed
        csum = (x[s, 2:4] / gain).sum(1)
        res["squeeze"][at] = (float(np.polyfit(csum, x[s, 1], 1)[0]) if s.sum() > 10 and csum.std() > 0.005 else np.nan,
                              int(s.sum()))
    res["episode_steps"] = len(x) / max(failed.sum(), 1)
    res["episodes"] = episodes
    res["transitions"] = len(x)
    if with_mjx:
        res["mjx"] = mjx_vs_native(env, precision)
        res["mjx_precision"] = precision
    res["wall_s"] = time.monotonic() - t0
    return env, res


def table(res: dict) -> list[tuple[str, str, str, str]]:
    rows = []
    sm, ss = res["start_mean"], res["start_std"]
    ok = abs(sm[0]) <= 1.5 and 118 <= sm[1] <= 120
    rows.append(("1 start (x, y) mm", "(0 +/- 1.5, 118-120)", "(0, 118-120), sd ~1.4",
                 f"({sm[0]:.2f}, {sm[1]:.2f}), sd ({ss[0]:.2f}, {ss[1]:.2f}) {'ok' if ok else 'MISS'}"))
    held = res["held"]
    x_ext = held[:, 0].max() - held[:, 0].min()
    rows.append(("2 arch x-extent mm", ">= 150", "~180 (-90..90)",
                 f"{x_ext:.0f} ({held[:, 0].min():.0f}..{held[:, 0].max():.0f}) {'ok' if x_ext >= 150 else 'MISS'}"))
    for at, need, theirs in ((0, 25, "32 (105..137)"), (50, 30, "~40 (76..116)")):
        lo, hi, n = _arch_depth(held, at)
        lo5, hi5, _ = _arch_depth(held, at, pct=5.0)
        rows.append((f"2 arch depth at |x| = {at} mm", f">= {need}", theirs,
                     f"{hi - lo:.1f} ({lo:.0f}..{hi:.0f}, 1-99 %; 5-95 %: {hi5 - lo5:.1f}, n = {n}) "
                     f"{'ok' if hi - lo >= need else 'MISS'}"))
    tops = [_arch_depth(held, at)[1] for at in (0, 20, 40, 60, 80)]
    rows.append(("2 arch upper edge y at |x| = 0, 20, 40, 60, 80 mm (99 %)", "about theirs",
                 "137, 133, 124, 108, 82", ", ".join("-" if not np.isfinite(t) else f"{t:.0f}" for t in tops)))
    mo = res["motion"]
    side = 0.5 * (mo[(1, -1)][0] - mo[(-1, 1)][0])
    rows.append(("3 dx of (1,-1), (-1,1) per their step", "mirror, ~0.15 (g1 - g2)", "+/-0.30",
                 f"{mo[(1, -1)][0]:+.3f} / {mo[(-1, 1)][0]:+.3f} = {side / 2:.3f} (g1 - g2)"))
    single = np.mean([abs(mo[g][0]) for g in ((1, 0), (0, -1), (-1, 0), (0, 1))])
    rows.append(("3 single servo / (1,-1)", "~0.5", "~0.5", f"{single / side:.2f}"))
    both = np.mean([np.hypot(*mo[g]) for g in ((1, 1), (-1, -1))])
    ratio_ok = 0.05 <= both / side <= 0.2  # within a factor 2 of the goal
    rows.append(("3 (1,1), (-1,-1) / (1,-1)", "~0.1", "~0.1 (their rollouts: 0.066, 0.057)",
                 f"{both / side:.3f} (dy {mo[(1, 1)][1]:+.4f}, {mo[(-1, -1)][1]:+.4f}) {'ok' if ratio_ok else 'MISS'}"))
    sq = res["squeeze"]
    sq_ok = all(0.5 <= sq[at][0] / THEIR_SQUEEZE[at] <= 2 for at in THEIR_SQUEEZE)  # each within a factor 2
    rows.append(("3 squeeze: dy / d(c1 + c2) at |x| = 35, 50, 65", "as theirs (x 1/2..2)",
                 ", ".join(f"{THEIR_SQUEEZE[at]:.0f}" for at in THEIR_SQUEEZE) + " mm per unit (their rollouts)",
                 ", ".join(f"{sq[at][0]:.0f}" for at in THEIR_SQUEEZE) + " mm per unit (n = "
                 + ", ".join(str(sq[at][1]) for at in THEIR_SQUEEZE) + f") {'ok' if sq_ok else 'MISS'}"))
    toward_palm = sum(mo[g][1] < 0 for g in mo)
    rows.append(("3 drift toward the palm (dy < 0)", "every action", "every action", f"{toward_palm} of 8 actions"))
    dmax = res["arc_dist"].max()
    rows.append(("4 arc of (1,-1) to theirs, max mm", "<= 10", "0 (their points)",
                 f"{dmax:.1f} ({', '.join(f'{v:.1f}' for v in res['arc_dist'])}) {'ok' if dmax <= 10 else 'MISS'}"))
    if "mjx" in res:
        mj = res["mjx"]
        which = f"MJX ({res['mjx_precision']})"
        for name in ("close_open0.3", "close_open0.5", "close_open0.7", "grasp_drop"):
            rows.append((f"5 {which} - native qpos, max: {name}", "<= 1e-3", "-",
                         f"{mj[name]:.1e} (without the spin {mj[name + '_no_spin']:.1e}) "
                         f"{'ok' if mj[name] <= 1e-3 else 'MISS'}"))
        lost = mj["grasps_lost"]
        mine = lost[res["mjx_precision"]]
        rows.append((f"5 {which}: grasps lost of 128", "0 (native holds them)", "-",
                     f"{mine} {'ok' if mine == 0 else 'MISS'}"
                     + ("" if res["mjx_precision"] == "float32" else f" (float32: {lost['float32']})")))
    ff, fu = res["failed_from"], res["failed_u"]
    edge = (np.abs(ff[:, 0]) > 60) | (ff[:, 1] > 125)
    opening = np.any(fu < 0, axis=1)
    rows.append(("6 drops at the arch's edges / after opening", "at edges, after opening", "at edges, after opening",
                 f"{len(ff)} drops: {edge.mean():.0%} at |x| > 60 or y > 125; {opening.mean():.0%} under an "
                 f"action opening a servo (6 of 8 actions do)"))
    return rows


def plot(res: dict, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 5), dpi=130)
    h = res["held"]
    keep = np.random.default_rng(0).permutation(len(h))[:40_000]
    ax.scatter(h[keep, 0], h[keep, 1], s=0.5, c="tab:blue", alpha=0.3, lw=0, label="ours: held (random actions)")
    ax.scatter(*res["failed_from"].T, s=6, c="tab:red", lw=0, label="ours: failed from here")
    ax.plot(*THEIR_LOWER.T, "k-", lw=1.5, label="theirs: arch edges")
    ax.plot(*THEIR_UPPER.T, "k-", lw=1.5)
    ax.plot(*res["arc"].T, "-", c="tab:green", lw=1.5, label="ours: (1,-1) repeated")
    ax.plot(*THEIR_ARC.T, "o", c="tab:green", mfc="none", label="theirs: (1,-1) repeated")
    ax.plot(*res["start_mean"], "k+", ms=10, label="ours: start")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_aspect("equal")
    ax.set_xlim(-110, 110)
    ax.set_ylim(20, 150)
    ax.legend(fontsize=7, loc="lower center", ncol=2)
    ax.set_title("reachable region of the hand (ours) over the authors' Gazebo T42 arch", fontsize=9)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=48)
    ap.add_argument("--length", type=int, default=600)
    ap.add_argument("--max-hold", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--mjx", action="store_true", help="also compare MJX with native MuJoCo (slow on a CPU)")
    ap.add_argument("--precision", choices=("float32", "float64"), default="float64",
                    help="with --mjx: MJX's precision (float64: the hand's collect precision; float32: what it costs)")
    ap.add_argument("--hand", action="append", default=[], metavar="KEY=VALUE",
                    help="a HandConfig override, e.g. model_file=/path/to/variant.xml or object_radius=9.6")
    ap.add_argument("--out", default="docs/hand_fidelity.png")
    args = ap.parse_args(argv)
    hand = {}
    for kv in args.hand:
        key, sep, value = kv.partition("=")
        if not sep:
            ap.error(f"--hand {kv!r}: expected KEY=VALUE")
        try:
            hand[key] = value if key in ("model_file", "calibration") else float(value)
        except ValueError:
            ap.error(f"--hand {kv!r}: {key} needs a number")
    _, res = measure(args.episodes, args.length, args.max_hold, args.seed, args.mjx, hand, args.precision)
    rows = table(res)
    w = [max(len(r[i]) for r in rows) for i in range(3)]
    print(f"{'target':<{w[0]}} | {'goal':<{w[1]}} | {'authors':<{w[2]}} | ours")
    for r in rows:
        print(f"{r[0]:<{w[0]}} | {r[1]:<{w[1]}} | {r[2]:<{w[2]}} | {r[3]}")
    print(f"# {res['episodes']} random-action episodes ({res['transitions']} transitions, "
          f"{res['episode_steps']:.0f} steps per drop), {res['wall_s']:.0f} s")
    plot(res, Path(args.out))
    print(f"figure: {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

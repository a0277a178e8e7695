"""The hand calibrated to recorded executions: system identification with ``mujoco.sysid`` (issue 22).

    python -m beliefjax.calibrate data=data/their_set14 holdout=data/their_set21 env.lam=0.00015 \\
        recorded_load=command load_scale=200 out=runs/calibrate/isrr

Recorded executions in the importer's dataset format (``beliefjax.data``; ``python -m beliefjax.importer``)
are replayed in the MJCF: each from a grasp matching its first state (the object's placement, and in
``recorded_load=tension`` the servo targets, solved by Newton's method on native grasps), then its
command sequence (``lam`` per unit of action, the hand's ``substeps`` physics steps an action; a step
the importer dropped as "not one action" is replayed as the command change its recorded loads show).
The residual is simulated minus recorded object position (mm) at every sample of the execution, and
in ``tension`` mode the loads (``load_weight`` per recorded unit), softly clipped at ``clip_mm`` so a
simulated drop does not swamp the fit. ``mujoco.sysid`` does the rest: a ``ParameterDict`` of the free
parameters (``PARAMETERS``: SI values over a unit that makes them O(1), so one finite-difference step
fits all), ``ModelSequences`` of the executions, ``build_residual_fn`` with a custom rollout (grasp,
then the held commands, batched over finite-difference columns by ``mujoco.rollout``), ``optimize``
(box-constrained Gauss-Newton), ``calculate_intervals``, ``save_results`` and ``default_report``.
Grasps are re-matched between ``rounds`` (a grasp matched under the starting parameters biases the fit).

Writes ``out/calibration.json`` (the parameter file ``HandConfig.calibration`` loads: SI values, 95 %
half-widths, residuals before / after, held-out replay errors), ``out/sysid/`` (``save_results``) and
``out/sysid/report.html``. Deterministic given ``seed`` (which executions; the optimiser and the
rollouts are deterministic). Each iteration's parameters go to ``out/progress.json``; a re-run with the
same config resumes from there, and a finished one is kept; another config's output is refused.
"""

from __future__ import annotations

import copy
import dataclasses
import io
import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import mujoco
import mujoco.rollout
import numpy as np

from beliefjax import data
from beliefjax.dataclass_config import build
from beliefjax.io import jsonable, write_json

FORMAT = "beliefjax-hand-calibration"  # = envs.hand.env.CALIBRATION_FORMAT
RECORDED_LOADS = ("tension", "command")
EVAL_STEPS = (10, 40, 100)

# name -> (unit: the optimiser's variable is the SI value / unit, unit label, default box in SI units).
# Boxes are wide but physical: a friction below 0.85 drops the grasp; a contact time constant below two
# time steps (4 ms) is unstable.
PARAMETERS: dict[str, tuple[float, str, tuple[float, float]]] = {
    "distal_ratio": (1.0, "-", (0.3, 1.2)),
    "prox_stiffness": (1.0, "N m/rad", (0.2, 2.5)),
    "dist_stiffness": (1.0, "N m/rad", (0.3, 5.0)),
    "prox_rest": (1.0, "rad", (-0.3, 0.8)),
    "dist_rest": (1.0, "rad", (-0.3, 0.8)),
    "finger_damping": (0.01, "N m s/rad", (0.01, 0.5)),
    "finger_armature": (1e-5, "kg m^2", (1e-5, 1e-3)),
    "friction": (1.0, "-", (0.85, 2.5)),
    "contact_timeconst": (1e-3, "s", (0.004, 0.02)),
    "contact_dampratio": (1.0, "-", (0.3, 2.0)),
    "solimp_dmin": (1.0, "-", (0.8, 0.995)),
    "spin_damping": (0.01, "N m s/rad", (0.01, 1.0)),
    "spin_armature": (1e-5, "kg m^2", (1e-6, 1e-3)),
    "slide_damping": (0.01, "N s/m", (0.005, 0.2)),
    "object_mass": (0.01, "kg", (0.05, 0.3)),
    "tendon_stiffness": (0.01, "N m/rad", (0.0, 0.3)),
    "servo_gain": (1.0, "N m", (10.0, 40.0)),
    "grasp_command": (0.01, "command", (0.05, 0.12)),
}
DEFAULT_FREE = ("distal_ratio", "prox_stiffness", "dist_stiffness", "prox_rest", "dist_rest", "finger_damping",
                "friction", "contact_timeconst", "spin_damping", "tendon_stiffness", "servo_gain")


class CalibrationError(ValueError):
    """Input that cannot be calibrated on; the message names the dataset, the execution and the problem."""


@dataclasses.dataclass(frozen=True)
class CalibrateConfig:
    free: tuple[str, ...] = DEFAULT_FREE  # the parameters fitted (PARAMETERS); the rest keep the hand's values
    bounds: dict = dataclasses.field(default_factory=dict)  # name -> [low, high], SI (default: PARAMETERS' box)
    start: dict = dataclasses.field(default_factory=dict)  # name -> SI start value (default: the hand's)
    recorded_load: str = "tension"  # tension: the env's load (x load_scale) | command: load_scale x servo command
    load_scale: float = 1.0  # a recorded load unit per N m (tension) or per unit of command (command; theirs 200)
    load_weight: float = 1.0  # residual weight of one recorded load unit, against 1 mm of position (tension mode)
    clip_mm: float = 20.0  # soft clip of a sample's position error (c tanh(e / c)): a drop does not swamp the fit
    executions: int = 24  # executions fitted, drawn with ``seed`` (0: all)
    max_steps: int = 100  # replay horizon of an execution, actions
    seed: int = 0
    rounds: int = 2  # grasp matching + fit, repeated (the grasps re-matched under the fitted parameters)
    max_iters: int = 15  # Gauss-Newton iterations per round
    fd_step: float = 1e-3  # finite-difference step of the optimiser's (unit-scaled) variables
    # a grasp matches a first state within this (mm; loads: this x 0.01 N m), else it is refused. The
    # grasp centres the object: their x at the start, under asymmetric commands, is within 0.5 mm of ours
    match_tol_mm: float = 0.5
    match_iters: int = 12
    threads: int = 0  # rollout threads (0: one per core)
    report: bool = True  # sysid's HTML report

    def __post_init__(self):
        unknown = sorted(set(self.free) - set(PARAMETERS))
        if unknown or not self.free:
            raise ValueError(f"calibrate: free = {list(self.free)}: unknown parameter(s) {unknown}; known: "
                             f"{list(PARAMETERS)}" if unknown else "calibrate: free lists no parameter")
        for what in ("bounds", "start"):
            bad = sorted(set(getattr(self, what)) - set(PARAMETERS))
            if bad:
                raise ValueError(f"calibrate: {what} names unknown parameter(s) {bad}; known: {list(PARAMETERS)}")
        if self.recorded_load not in RECORDED_LOADS:
            raise ValueError(f"calibrate: recorded_load = {self.recorded_load!r} must be one of {list(RECORDED_LOADS)}")
        for name in ("load_scale", "clip_mm", "fd_step", "match_tol_mm"):
            if not getattr(self, name) > 0:
                raise ValueError(f"calibrate: {name} = {getattr(self, name)!r} must be > 0")
        for name in ("max_steps", "rounds", "max_iters", "match_iters"):
            if not isinstance(getattr(self, name), int) or getattr(self, name) < 1:
                raise ValueError(f"calibrate: {name} = {getattr(self, name)!r} must be an integer >= 1")
        if self.executions < 0 or self.load_weight < 0 or self.threads < 0:
            raise ValueError("calibrate: executions, load_weight and threads must be >= 0")
        if self.recorded_load == "command" and "grasp_command" in self.free:
            raise ValueError("calibrate: with recorded_load=command the grasp's command is recorded; "
                             "grasp_command cannot be free")


@dataclasses.dataclass
class Executions:
    """Recorded executions, each cut at ``max_steps`` actions (padded with NaN to the longest).

    episode: (E,) dataset episode ids; obs: (E, T + 1, 4) the recorded states (NaN: not recorded or
    past the end); dcmd: (E, T, 2) the servo command change of each action; length: (E,) actions.
    """

    episode: np.ndarray
    obs: np.ndarray
    dcmd: np.ndarray
    length: np.ndarray

    def __len__(self) -> int:
        return len(self.episode)

    def take(self, idx) -> Executions:
        return Executions(self.episode[idx], self.obs[idx], self.dcmd[idx], self.length[idx])


# --------------------------------------------------------------------------------------------------
# Reading recorded executions
# --------------------------------------------------------------------------------------------------
def recorded_env_config(manifest: dict) -> dict | None:
    """The env config a dataset was recorded with (importer or collect), if its manifest keeps one."""
    for rec in (manifest.get("imported"), manifest.get("collect")):
        if isinstance(rec, dict) and isinstance(rec.get("env_config"), dict):
            return rec["env_config"]
    return None


def read_executions(path: str | Path, env, cfg: CalibrateConfig) -> Executions:
    """The executions of a dataset at ``path``, checked (env, object size, finite values, not empty).

    An execution starts at its episode's first recorded state; an action the dataset lacks (the
    importer dropped it as not one action) is replayed as the change of its recorded ``action_columns``
    over ``action_step`` (``actions=from_state`` imports); where that cannot be read either, the
    execution ends.
    """
    path = Path(path)
    manifest = data.read_manifest(path)
    if manifest.get("env") != env.name:
        raise CalibrationError(f"{path}: a dataset of env {manifest.get('env')!r}, not {env.name!r}")
    rec_env = recorded_env_config(manifest)
    if rec_env is not None and "object_radius" in rec_env and \
            abs(float(rec_env["object_radius"]) - env.config.object_radius) > 1e-9:
        raise CalibrationError(f"{path}: executions of an object of radius {rec_env['object_radius']} mm; this hand's "
                               f"object has {env.config.object_radius} mm (set env.object_radius)")
    b = data.load(path)
    x, u, xn = (np.asarray(a, np.float64) for a in (b.x, b.u, b.x_next))
    ep, step = np.asarray(b.episode), np.asarray(b.step)
    bad = ~(np.isfinite(x).all(1) & np.isfinite(xn).all(1) & np.isfinite(u).all(1))
    if bad.any():
        i = int(np.argmax(bad))
        raise CalibrationError(f"{path}: episode {int(ep[i])} step {int(step[i])}: a non-finite value "
                               f"(x {x[i].tolist()}, u {u[i].tolist()}, x_next {xn[i].tolist()}); "
                               f"{int(bad.sum())} such row(s)")
    if len(x) == 0:
        raise CalibrationError(f"{path}: holds no transitions")
    imp = manifest.get("imported") or {}
    from_state = imp.get("actions") == "from_state"
    cols, a_step = list(imp.get("action_columns") or []), float(imp.get("action_step") or 0.0)
    lam = float(env.config.lam)
    t_max = cfg.max_steps
    episodes = np.unique(ep)
    obs = np.full((len(episodes), t_max + 1, 4), np.nan)
    dcmd = np.zeros((len(episodes), t_max, 2))
    length = np.zeros(len(episodes), np.int64)
    order = np.lexsort((step, ep))
    starts = np.searchsorted(ep[order], episodes)
    ends = np.r_[starts[1:], len(order)]
    for e, (lo, hi) in enumerate(zip(starts, ends)):
        rows = order[lo:hi]
        s0 = int(step[rows[0]])
        n = int(step[rows[-1]]) - s0 + 1
        st = np.full((n + 1, 4), np.nan)
        g = np.full((n, 2), np.nan)
        k = step[rows] - s0
        st[k], st[k + 1], g[k] = x[rows], xn[rows], u[rows]
        if from_state:  # the dropped actions, from the state's change
            miss = np.isnan(g[:, 0]) & np.isfinite(st[:-1, 0]) & np.isfinite(st[1:, 0])
            g[miss] = (st[1:][miss][:, cols] - st[:-1][miss][:, cols]) / a_step
        ok = np.isfinite(g).all(1) & np.isfinite(st[1:]).all(1)
        t = min(int(np.argmin(ok)) if not ok.all() else n, t_max)
        obs[e, :t + 1] = st[:t + 1]
        dcmd[e, :t] = lam * g[:t]
        length[e] = t
    keep = length > 0
    if not keep.any():
        raise CalibrationError(f"{path}: no execution has a replayable action")
    return Executions(episodes[keep], obs[keep], dcmd[keep], length[keep])


def select(ex: Executions, num: int, seed: int) -> Executions:
    """``num`` executions drawn with ``seed`` (0: all), in episode order."""
    if num == 0 or num >= len(ex):
        return ex
    idx = np.sort(np.random.default_rng(np.random.SeedSequence([seed, 0xca1])).choice(len(ex), num, replace=False))
    return ex.take(idx)


# --------------------------------------------------------------------------------------------------
# The hand's model under parameters, grasps and replays (native MuJoCo, batched by mujoco.rollout)
# --------------------------------------------------------------------------------------------------
def si_values(params) -> dict[str, float]:
    """A ``ParameterDict`` of unit-scaled variables as SI values, name -> value."""
    return {name: float(p.value[0]) * PARAMETERS[name][0] for name, p in params.items()}


def model_with(base: mujoco.MjModel, values: dict[str, float]) -> mujoco.MjModel:
    """A copy of ``base`` with the calibration ``values`` (SI) written in."""
    from beliefjax.envs.hand.env import apply_calibration

    m = copy.copy(base)
    apply_calibration(m, {k: v for k, v in values.items() if k != "grasp_command"})
    return m


class Replayer:
    """Grasps and replays of the hand's model on a thread pool; the formulas are the env's."""

    def __init__(self, env, threads: int = 0):
        from beliefjax.envs.hand import layout as L
        from beliefjax.envs.hand import native

        self.env, self.L = env, L
        self.nthread = native.default_threads() if threads <= 0 else threads
        self.steps = env.config.grasp_steps
        self.substeps = env.config.substeps
        self.k_grasp = sum(self.steps)
        self.dt = env.mj_model.opt.timestep
        self.drop_depth = float(env.config.drop_depth)

    def placed_states(self, m: mujoco.MjModel, start_mm: np.ndarray) -> np.ndarray:
        """(B, nstate) full-physics states of the open hand with the object placed at ``start_mm`` (B, 2)."""
        lay = self.env.layout
        d = mujoco.MjData(m)
        full = mujoco.mjtState.mjSTATE_FULLPHYSICS.value
        out = np.empty((len(start_mm), mujoco.mj_stateSize(m, full)))
        for i, s in enumerate(start_mm):
            d.qpos[:] = m.qpos0
            d.qpos[lay.obj_qadr[:2]] = s / 1000.0 - lay.obj_offset[:2]
            d.qvel[:] = 0
            mujoco.mj_getState(m, d, out[i], full)
        return out

    def run(self, models: Sequence[mujoco.MjModel], start_mm: np.ndarray, commands: np.ndarray) -> np.ndarray:
        """Grasp from ``start_mm`` (B, 2) closing to ``commands[:, 0]``, then hold ``commands[:, k]`` (B, T + 1, 2)
        for each action k. Returns the observations (B, T + 1, 4) after the grasp and after each action
        (NaN from an unstable step or a drop, the object ``drop_depth`` below the plane, on)."""
        L, lay = self.L, self.env.layout
        b, t1 = commands.shape[:2]
        lo, hi = lay.servo_ctrlrange[:, 0], lay.servo_ctrlrange[:, 1]
        commands = np.clip(commands, lo, hi)
        sched = L.grasp_schedule(np, lay, commands[:, 0], *self.steps)
        act = np.zeros((b, (t1 - 1) * self.substeps, lay.nu))
        act[:, :, list(lay.servo_ids)] = np.repeat(commands[:, 1:], self.substeps, axis=1)
        control = np.ascontiguousarray(np.concatenate([sched, act], axis=1))
        init = np.concatenate([self.placed_states(m, s[None]) for m, s in zip(models, start_mm)])
        datas = [mujoco.MjData(models[0]) for _ in range(min(self.nthread, b))]
        state, _ = mujoco.rollout.rollout(list(models), datas, init, control)
        at = self.k_grasp - 1 + self.substeps * np.arange(t1)
        st = state[:, at]
        stable = np.abs(st[:, :, 0] - (at + 1) * self.dt) < 0.5 * self.dt
        stable = np.cumprod(stable & np.isfinite(st).all(-1), axis=1).astype(bool)
        nq, nv = models[0].nq, models[0].nv
        obs = np.full((b, t1, 4), np.nan)
        for i, m in enumerate(models):
            lay_i = L.Layout.of(m)
            qpos, qvel = st[i, :, 1:1 + nq], st[i, :, 1 + nq:1 + nq + nv]
            ctrl = np.zeros((t1, lay.nu))
            ctrl[:, list(lay.servo_ids)] = commands[i]
            o = L.observe(np, lay_i, L.actuator_arrays(m), qpos, qvel, ctrl)
            held = np.cumprod(L.object_position_mm(np, lay_i, qpos)[:, 2] > -self.drop_depth).astype(bool)
            obs[i] = np.where((stable[i] & held)[:, None], o, np.nan)
        return obs


def recorded_commands(ex: Executions, cfg: CalibrateConfig, grasp_command: float) -> np.ndarray:
    """(E, T + 1, 2) servo commands relative to ``grasp_command``: row 0 the grasp's (the recorded command
    in command mode, else 0 until matched), row k the command of action k."""
    first = ex.obs[:, :1, 2:] / cfg.load_scale - grasp_command if cfg.recorded_load == "command" else 0.0
    return first + np.concatenate([np.zeros((len(ex), 1, 2)), np.cumsum(ex.dcmd, axis=1)], axis=1)


def match_grasps(rep: Replayer, m: mujoco.MjModel, ex: Executions, cfg: CalibrateConfig, grasp_command: float,
                 where: str = "data", progress: bool = False):
    """Grasps matching each execution's first state: (E, 2) placements (mm) and (E, 2) servo target offsets
    (from ``grasp_command``; recorded in command mode, solved in tension mode). Levenberg-Marquardt on
    finite differences of native grasps, batched over executions (the grasp centres the object, so the
    placement's x is nearly free: the damping keeps it where it starts). Raises ``CalibrationError``
    naming the executions whose first state no grasp of this hand reaches."""
    from tqdm import tqdm

    first = ex.obs[:, 0]
    e = len(ex)
    tension = cfg.recorded_load == "tension"
    if tension:
        offset = np.zeros((e, 2))
    else:
        targets = first[:, 2:] / cfg.load_scale
        lo, hi = rep.env.config.command_range
        bad = np.nonzero((targets < lo).any(1) | (targets > hi).any(1))[0]
        if len(bad):
            i = int(bad[0])
            raise CalibrationError(f"{where}: episode {int(ex.episode[i])}: first loads {first[i, 2:].tolist()} are "
                                   f"commands {targets[i].tolist()}, outside {[lo, hi]} (load_scale {cfg.load_scale})")
        offset = targets - grasp_command
    # unknowns, scaled to O(1): placement (mm), and in tension mode the target offsets (1e-3 command)
    z = np.concatenate([first[:, :2] - (0.0, 0.2), np.zeros((e, 2 if tension else 0))], axis=1)
    n = z.shape[1]
    # the mismatch, scaled: mm, and loads in units of 0.01 N m
    scale = np.array([1.0, 1.0, 100.0 / cfg.load_scale, 100.0 / cfg.load_scale])[:2 + (2 if tension else 0)]
    target = first[:, :len(scale)]

    def mismatch(zz, rows):
        off = zz[:, 2:] * 1e-3 if tension else offset[rows]
        o = rep.run([m] * len(zz), zz[:, :2], (grasp_command + off)[:, None])[:, 0]
        o = np.concatenate([o[:, :2], o[:, 2:] * cfg.load_scale], axis=1)[:, :len(scale)]
        return np.nan_to_num((o - target[rows]) * scale, nan=1e3), o

    f, o_best = mismatch(z, np.arange(e))
    mu = np.full(e, 1e-2)
    h = 0.02
    for _ in tqdm(range(cfg.match_iters), desc=f"grasps ({where})", disable=not progress, leave=False):
        todo = np.nonzero(np.abs(f).max(1) > min(0.02, cfg.match_tol_mm))[0]  # as close as it gets
        if not len(todo):
            break
        pts = np.concatenate([z[todo] + h * np.eye(n)[j] for j in range(n)])
        fh = mismatch(pts, np.tile(todo, n))[0].reshape(n, len(todo), -1)
        jac = (fh - f[todo][None]).transpose(1, 2, 0) / h  # (k, residuals, n)
        jtj = np.einsum("kri,krj->kij", jac, jac)
        g = np.einsum("kri,kr->ki", jac, f[todo])
        dz = -np.linalg.solve(jtj + mu[todo, None, None] * np.eye(n), g[..., None])[..., 0]
        dz = np.clip(dz, -2.0, 2.0)
        f_new, o_new = mismatch(z[todo] + dz, todo)
        better = (f_new ** 2).sum(1) < (f[todo] ** 2).sum(1)
        idx = todo[better]
        z[idx] += dz[better]
        f[idx], o_best[idx] = f_new[better], o_new[better]
        mu[idx] /= 3.0
        mu[todo[~better]] *= 8.0
    bad = np.nonzero(np.abs(f).max(1) > cfg.match_tol_mm)[0]
    if len(bad):
        i = int(bad[0])
        raise CalibrationError(
            f"{where}: the first state {np.round(first[i], 4).tolist()} of episode {int(ex.episode[i])} is not "
            f"reached by a grasp of this hand (nearest {np.round(o_best[i], 4).tolist()}); {len(bad)} of {e} "
            f"execution(s) like it: episodes {ex.episode[bad][:10].tolist()}")
    return z[:, :2].copy(), (z[:, 2:] * 1e-3 if tension else offset)


def replay_errors(obs_sim: np.ndarray, ex: Executions, steps: Sequence[int] = EVAL_STEPS) -> dict:
    """Object-position error (mm) of simulated against recorded executions after each of ``steps``
    actions: median and 90th percentile, plain and with both start positions subtracted."""
    out = {}
    for k in steps:
        ok = ex.length >= k
        if not ok.any():
            continue
        d = obs_sim[ok, k, :2] - ex.obs[ok, k, :2]
        d0 = d - (obs_sim[ok, 0, :2] - ex.obs[ok, 0, :2])
        e, e0 = np.linalg.norm(d, axis=1), np.linalg.norm(d0, axis=1)
        e = np.where(np.isfinite(e), e, np.inf)  # a simulated drop counts as an unbounded error
        e0 = np.where(np.isfinite(e0), e0, np.inf)
        out[str(k)] = dict(n=int(ok.sum()), median=float(np.median(e)), p90=float(np.percentile(e, 90)),
                           median_starts_subtracted=float(np.median(e0)),
                           p90_starts_subtracted=float(np.percentile(e0, 90)))
    return out


def replay(rep: Replayer, m: mujoco.MjModel, ex: Executions, cfg: CalibrateConfig, grasp_command: float,
           where: str, progress: bool = False) -> np.ndarray:
    """(E, T + 1, 4) the executions replayed in ``m`` from grasps matched to their first states."""
    start, offset = match_grasps(rep, m, ex, cfg, grasp_command, where=where, progress=progress)
    cmd = recorded_commands(ex, cfg, grasp_command)
    cmd = cmd - cmd[:, :1] + offset[:, None]
    return rep.run([m] * len(ex), start, grasp_command + cmd)


# --------------------------------------------------------------------------------------------------
# mujoco.sysid: the parameters, the sequences, the rollout and the residual
# --------------------------------------------------------------------------------------------------
def parameter_dict(base: mujoco.MjModel, grasp_target: float, cfg: CalibrateConfig):
    """The ``ParameterDict`` of every parameter (unit-scaled; the ones not in ``cfg.free`` frozen) with
    its nominal the hand's value. Raises ``CalibrationError`` for a box or start value that is not valid."""
    from mujoco import sysid

    from beliefjax.envs.hand.env import calibration_value

    pd = sysid.ParameterDict()
    for name, (unit, _, box) in PARAMETERS.items():
        nominal = grasp_target if name == "grasp_command" else calibration_value(base, name)
        lo, hi = (float(v) for v in cfg.bounds.get(name, box))
        if not lo < hi:
            raise CalibrationError(f"calibrate: bounds of {name} = {[lo, hi]}: low must be below high")
        start = float(cfg.start.get(name, nominal))
        if name in cfg.free and not lo <= start <= hi:
            raise CalibrationError(f"calibrate: {name} starts at {start}, outside its box [{lo}, {hi}] (set "
                                   f"start.{name} or bounds.{name})")
        p = sysid.Parameter(name, nominal / unit, min(lo, nominal) / unit if name not in cfg.free else lo / unit,
                            max(hi, nominal) / unit if name not in cfg.free else hi / unit,
                            frozen=name not in cfg.free)
        p.value[:] = start / unit
        pd.add(p)
    return pd


class Problem:
    """The calibration as sysid sees it: ``ModelSequences`` of the executions and a residual function."""

    def __init__(self, env, ex: Executions, cfg: CalibrateConfig, rep: Replayer):
        self.env, self.ex, self.cfg, self.rep = env, ex, cfg, rep
        self.base = env.mj_model
        self.grasp_nominal = float(env.config.grasp_target if "grasp_command" not in env.calibration
                                   else env.calibration["grasp_command"])
        self.start = np.zeros((len(ex), 2))
        self.offset = np.zeros((len(ex), 2))

    def match(self, values: dict[str, float], progress: bool) -> None:
        m = model_with(self.base, values)
        self.start, self.offset = match_grasps(self.rep, m, self.ex, self.cfg, values.get("grasp_command",
                                               self.grasp_nominal), where="data", progress=progress)

    def sequences(self):
        """One ``ModelSequences`` of every execution: its placed state, its commands relative to the nominal
        grasp command (row 0 the grasp's; support off) and its recorded states (NaN past its end)."""
        from mujoco import sysid

        from beliefjax import mjcf

        ex, dt = self.ex, self.rep.substeps * self.rep.dt
        t1 = ex.obs.shape[1]
        times = dt * np.arange(t1)
        cmd = recorded_commands(ex, self.cfg, self.grasp_nominal)
        cmd = cmd - cmd[:, :1] + self.offset[:, None]
        init = self.rep.placed_states(self.base, self.start)
        controls = [sysid.TimeSeries(times, np.concatenate([c, np.zeros((t1, 1))], axis=1)) for c in cmd]
        sensors = [sysid.TimeSeries(times, o) for o in ex.obs]
        spec = mujoco.MjSpec.from_file(str(mjcf.path(self.env.config.model_file)))
        from absl import logging as absl_logging

        level = absl_logging.get_verbosity()
        absl_logging.set_verbosity(absl_logging.ERROR)  # the 4 recorded columns are not the model's 2 sensors
        try:
            return sysid.ModelSequences("hand", spec, [f"episode {int(e)}" for e in ex.episode], list(init), controls,
                                        sensors, allow_missing_sensors=True)
        finally:
            absl_logging.set_verbosity(level)

    def build_model(self, params, spec=None) -> mujoco.MjModel:
        return model_with(self.base, si_values(params))

    def rollout(self, *, models, datas, control_signal, initial_states, param_dicts, **_):
        """sysid's ``CustomRolloutFn``: grasp, then the held commands, for every (model, sequence) pair."""
        from mujoco import sysid

        lay = self.env.layout
        shift = np.array([si_values(p).get("grasp_command", self.grasp_nominal) for p in param_dicts])
        qpos0 = np.array(initial_states)[:, 1:1 + models[0].nq]
        start = 1000.0 * (qpos0[:, lay.obj_qadr[:2]] + lay.obj_offset[:2])
        cmd = np.stack([c.data[:, :2] for c in control_signal]) + shift[:, None, None]
        obs = self.rep.run(models, start, cmd)
        out = []
        for i, c in enumerate(control_signal):
            st = np.concatenate([c.times[:, None], np.zeros((len(c.times), 1))], axis=1)
            out.append(sysid.SystemTrajectory(model=models[i], control=c, sensordata=sysid.TimeSeries(c.times, obs[i]),
                                              initial_state=initial_states[i], state=sysid.TimeSeries(c.times, st)))
        return out

    def residual_of(self, pred: np.ndarray, meas: np.ndarray) -> np.ndarray:
        """Weighted, softly clipped simulated minus recorded change since the first state, at each of one
        execution's recorded samples after it. The change, not the state: the grasps are matched to the
        first states under the parameters of the round's start, and a parameter that moves the grasp must
        not be held there by them (replays are judged from grasps matched under their own parameters).

        The recorded first state's noise is in every sample's change: with independent noise of each
        sample the changes' covariance is I + 1 1^T, and r - (1 - 1 / sqrt(1 + n)) mean(r) whitens them
        (so that ``calculate_intervals``, which assumes independent residuals, holds)."""
        pred, meas = pred - pred[:1], meas - meas[:1]
        ok = np.isfinite(meas[:, 0])
        ok[0] = False
        c = self.cfg.clip_mm
        parts = [pred[ok, :2] - meas[ok, :2]]
        if self.cfg.recorded_load == "tension" and self.cfg.load_weight > 0:
            parts.append((pred[ok, 2:] * self.cfg.load_scale - meas[ok, 2:]) * self.cfg.load_weight)
        r = np.concatenate(parts, axis=1)
        r = np.where(np.isfinite(r), c * np.tanh(r / c), c)
        r = r - (1.0 - 1.0 / np.sqrt(1.0 + len(r))) * r.mean(0)
        return r.ravel()

    def modify_residual(self, params, pred_sensordata, measured_sensordata, model, return_pred_all, state=None,
                        **_):
        return self.residual_of(pred_sensordata.data, measured_sensordata.data), pred_sensordata, measured_sensordata

    def residual_fn(self, seqs):
        from mujoco import sysid

        return sysid.build_residual_fn(models_sequences=[seqs], build_model=self.build_model,
                                       custom_rollout=self.rollout, modify_residual=self.modify_residual,
                                       resample_true=False, n_threads=self.rep.nthread)


def rms(residuals) -> float:
    r = np.concatenate([np.ravel(x) for x in residuals])
    return float(np.sqrt(np.mean(r ** 2)))


# --------------------------------------------------------------------------------------------------
# The command
# --------------------------------------------------------------------------------------------------
def calibrate(env, data_path: str | Path, out: str | Path, cfg: CalibrateConfig | None = None, *,
              holdout: str | Path | None = None, env_config: dict | None = None, progress: bool = True) -> dict:
    """Fit the hand's free parameters to the executions of ``data_path``; write ``out`` (see the module's
    docstring) and return the calibration record. Every input problem raises ``CalibrationError``
    before the fit; an existing ``out`` of another config is refused, one of this config resumed or kept."""
    from mujoco import sysid
    from tqdm import tqdm

    cfg = cfg or CalibrateConfig()
    out = Path(out)
    record = jsonable(dict(config=dataclasses.asdict(cfg), env_config=env_config, data=str(data_path),
                           data_id=data.manifest_id(data_path), holdout=None if holdout is None else str(holdout),
                           holdout_id=None if holdout is None else data.manifest_id(holdout)))
    done = _existing(out, record)
    if done is not None:
        return done
    rep = Replayer(env, cfg.threads)
    ex = select(read_executions(data_path, env, cfg), cfg.executions, cfg.seed)
    held = read_executions(holdout, env, cfg) if holdout is not None else None
    problem = Problem(env, ex, cfg, rep)
    params = parameter_dict(env.mj_model, problem.grasp_nominal, cfg)
    initial = params.copy()
    t0 = time.perf_counter()
    problem.match(si_values(initial), progress)  # a first state no grasp reaches stops here, before any write
    if held is not None:
        match_grasps(rep, env.mj_model, held, cfg, problem.grasp_nominal, where=str(holdout), progress=progress)
    out.mkdir(parents=True, exist_ok=True)
    prog_path = out / "progress.json"
    prog = json.loads(prog_path.read_text()) if prog_path.exists() else None
    if prog is not None and prog.get("record") == record:
        params.update_from_vector(np.asarray(prog["x"], np.float64))
        rounds_done, iters_done = int(prog["round"]), int(prog["iterations"])
    else:
        rounds_done, iters_done = 0, 0
    seqs0 = problem.sequences()
    res0, _, _ = problem.residual_fn(seqs0)(initial.as_vector(), initial.copy())
    log = io.StringIO()
    result = None
    for rnd in range(rounds_done, cfg.rounds):
        if rnd > 0 or rounds_done > 0:
            problem.match(si_values(params), progress)
        seqs = problem.sequences()
        residual_fn = problem.residual_fn(seqs)
        iters = cfg.max_iters - (iters_done if rnd == rounds_done else 0)
        bar = tqdm(total=iters, desc=f"fit, round {rnd + 1} of {cfg.rounds}", disable=not progress)

        current = params.copy()

        def on_iter(trace, rnd=rnd, bar=bar, start=current):
            start.update_from_vector(trace[-1].candidate.ravel())
            bar.update(1)
            bar.set_postfix(objective=f"{float(trace[-1].objective):.4g}")
            write_json(prog_path, dict(record=record, round=rnd, iterations=len(trace), x=start.as_vector().tolist(),
                                       objective=float(trace[-1].objective)))

        params, result = _optimize(params, residual_fn, cfg, max(iters, 1), on_iter, log)
        bar.close()
        write_json(prog_path, dict(record=record, round=rnd + 1, iterations=0, x=params.as_vector().tolist()))
    fit_s = time.perf_counter() - t0
    if result is None:  # every round was done before the interruption: the Jacobian at the fit, for the intervals
        from mujoco import minimize

        seqs = problem.sequences()
        residual_fn = problem.residual_fn(seqs)
        x = params.as_vector()

        def flat(xx):
            return np.concatenate(residual_fn(xx, params.copy())[0])

        lo, hi = params.get_bounds()
        jac = minimize.jacobian_fd(flat, x[:, None], flat(x)[:, None], cfg.fd_step, 0,
                                   [lo[:, None], hi[:, None]])[0]
        result = scipy_result(x, jac)
    res1, _, _ = residual_fn(params.as_vector(), params.copy())
    _, intervals = sysid.calculate_intervals(res1, result.jac)

    fitted = si_values(params)
    free = [n for n in PARAMETERS if n in cfg.free]
    half = {n: float(intervals[i]) * PARAMETERS[n][0] for i, n in enumerate(free)}
    doc = dict(format=FORMAT, parameters={n: fitted[n] for n in free}, intervals_95=half,
               units={n: PARAMETERS[n][1] for n in free}, start={n: si_values(initial)[n] for n in free},
               bounds={n: [params[n].min_value[0] * PARAMETERS[n][0], params[n].max_value[0] * PARAMETERS[n][0]]
                       for n in free},
               residual_rms=dict(before=rms(res0), after=rms(res1)), executions=int(len(ex)),
               episodes=ex.episode.tolist(), samples=int(np.isfinite(ex.obs[:, :, 0]).sum()), fit_seconds=fit_s,
               record=record)
    if held is not None:
        g0 = problem.grasp_nominal
        m_cal = model_with(env.mj_model, fitted)
        doc["holdout"] = dict(
            executions=int(len(held)),
            default=replay_errors(replay(rep, env.mj_model, held, cfg, g0, "holdout", progress), held),
            calibrated=replay_errors(replay(rep, m_cal, held, cfg, fitted.get("grasp_command", g0), "holdout",
                                            progress), held))
    sysdir = out / "sysid"
    sysid.save_results(sysdir, [seqs], initial, params, result, residual_fn)
    (sysdir / "optimizer.log").write_text(log.getvalue())
    if cfg.report:
        try:
            sysid.default_report([seqs], initial, params, residual_fn, result, title="beliefjax: the hand calibrated",
                                 save_path=sysdir, build_model=problem.build_model, generate_videos=False)
        except Exception as e:  # noqa: BLE001 - the report is an extra; the calibration stands without it
            doc["report_error"] = f"{type(e).__name__}: {e}"
    write_json(out / "calibration.json", jsonable(doc))
    prog_path.unlink(missing_ok=True)
    return jsonable(doc)


def scipy_result(x: np.ndarray, jac: np.ndarray):
    from scipy.optimize import OptimizeResult

    return OptimizeResult(x=x, jac=jac, grad=None, extras={})


def _optimize(params, residual_fn, cfg: CalibrateConfig, iters: int, on_iter, log):
    """``sysid.optimize`` with mujoco's Gauss-Newton; its finite-difference step is ``fd_step`` x max(1, |x|)
    of the unit-scaled variables."""
    from mujoco import sysid

    return sysid.optimize(params, residual_fn, optimizer="mujoco", verbose=False, max_iters=iters, eps=cfg.fd_step,
                          iter_callback=on_iter, output=log)


def _existing(out: Path, record: dict) -> dict | None:
    """A finished calibration of this record at ``out``, None when there is none; refuses other outputs."""
    if out.exists() and not out.is_dir():
        raise ValueError(f"calibrate: out = {str(out)!r} is a file; nothing was written")
    done = out / "calibration.json"
    if done.exists():
        doc = json.loads(done.read_text())
        if doc.get("record") != record:
            diff = data.config_diff(doc.get("record"), record)
            raise ValueError(f"calibrate: {done} holds another calibration (differs in {diff}); use another out; "
                             "nothing was changed")
        return doc
    prog = out / "progress.json"
    if prog.exists():
        p = json.loads(prog.read_text())
        if p.get("record") != record:
            raise ValueError(f"calibrate: {prog} is the progress of another calibration; use another out")
        return None
    if out.exists() and any(q for q in out.iterdir() if not q.name.startswith(".")):
        raise ValueError(f"calibrate: out = {str(out)!r} is a non-empty directory that is not a calibration; "
                         "refusing to write into it")
    return None


def main(argv: Sequence[str] | None = None) -> int:
    from beliefjax.config import compose, env_from_config, to_container

    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        c = to_container(compose("calibrate", argv))
        for key in ("data", "out"):
            if c.get(key) in (None, "???", ""):
                raise ValueError(f"calibrate: {key}=<directory> is required")
        ccfg = build(CalibrateConfig, {k: v for k, v in c.items() if k not in ("env", "data", "holdout", "out",
                                                                                  "progress")}, what="calibrate")
        env = env_from_config(c["env"])
        doc = calibrate(env, c["data"], c["out"], ccfg, holdout=c.get("holdout"), env_config=c["env"],
                        progress=bool(c.get("progress", True)))
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"calibrated on {doc['executions']} executions in {doc['fit_seconds']:.0f} s: residual RMS "
          f"{doc['residual_rms']['before']:.3f} -> {doc['residual_rms']['after']:.3f} (mm); "
          f"{c['out']}/calibration.json")
    for n, v in doc["parameters"].items():
        print(f"  {n:18s} {v:.6g} +/- {doc['intervals_95'][n]:.3g} {doc['units'][n]}  (start {doc['start'][n]:.6g})")
    for which in ("default", "calibrated"):
        h = (doc.get("holdout") or {}).get(which)
        if h:
            print(f"  held out, {which}: " + "; ".join(
                f"{k} steps median {v['median']:.2f} p90 {v['p90']:.2f} mm (starts subtracted "
                f"{v['median_starts_subtracted']:.2f})"
                for k, v in h.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())

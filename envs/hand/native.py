"""The native MuJoCo backend: the hand's grasps and random-action episodes on CPU threads.

``mujoco.rollout`` steps a batch of independent trajectories on a thread pool, one MjData per
thread. With warmstart disabled in the MJCF a step depends only on (qpos, qvel, ctrl), so a
trajectory's result does not depend on which thread ran it or on the thread count; the random
draws come from one numpy generator seeded by (seed, shard), so a shard is deterministic.

This mirrors, step for step, the episode of ``beliefjax.collect.episode`` that the MJX backend
runs: the same grasp, the same action/hold/noise distributions, the same observation and failure
formulas (``beliefjax.envs.hand.layout``); only the random streams and float precision differ, so the two
backends give data of the same distribution, not the same bits.
"""

from __future__ import annotations

import os

import mujoco
import mujoco.rollout
import numpy as np
from beliefjax.envs.hand import layout as L

_FULL = mujoco.mjtState.mjSTATE_FULLPHYSICS.value


def default_threads() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


class NativeSim:
    """Batched open-loop stepping of a host ``MjModel`` through ``mujoco.rollout``."""

    def __init__(self, model: mujoco.MjModel, nthread: int = 0):
        self.model = model
        self.nthread = default_threads() if nthread <= 0 else int(nthread)
        self.datas = [mujoco.MjData(model) for _ in range(self.nthread)]
        self.pool = mujoco.rollout.Rollout(nthread=self.nthread if self.nthread > 1 else 0)
        self.nstate = mujoco.mj_stateSize(model, _FULL)
        self.template = np.empty(self.nstate)
        mujoco.mj_getState(model, mujoco.MjData(model), self.template, _FULL)
        # FULLPHYSICS is laid out in bit order: time, qpos, qvel, ...
        self.qpos_at = mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_TIME.value)
        self.qvel_at = mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_TIME | mujoco.mjtState.mjSTATE_QPOS)

    def close(self) -> None:
        if self.pool is not None:
            self.pool.close()
            self.pool = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def run(self, qpos: np.ndarray, qvel: np.ndarray, control: np.ndarray, nstep: int) -> tuple[np.ndarray, np.ndarray]:
        """Step every trajectory ``nstep`` times; control (B, nstep or 1, nu). Returns final (qpos, qvel)."""
        qpos, qvel, _ = self.run_checked(qpos, qvel, control, nstep)
        return qpos, qvel

    def run_checked(self, qpos, qvel, control, nstep):
        """``run``, plus (B,) whether each trajectory stayed stable: MuJoCo resets the data of an
        unstable one (time then restarts from 0), and its returned state is then kept from before."""
        b = qpos.shape[0]
        if b == 0:
            return qpos.copy(), qvel.copy(), np.ones(0, bool)
        state0 = np.tile(self.template, (b, 1))
        state0[:, self.qpos_at:self.qpos_at + self.model.nq] = qpos
        state0[:, self.qvel_at:self.qvel_at + self.model.nv] = qvel
        control = np.ascontiguousarray(np.broadcast_to(control, (b, nstep, self.model.nu)), np.float64)
        state, _ = self.pool.rollout(self.model, self.datas, state0, control, nstep=nstep)
        last = state[:, -1]
        dt = self.model.opt.timestep
        stable = (np.abs(last[:, 0] - (self.template[0] + nstep * dt)) < 0.5 * dt) & np.all(np.isfinite(last), axis=1)
        q = np.where(stable[:, None], last[:, self.qpos_at:self.qpos_at + self.model.nq], qpos)
        v = np.where(stable[:, None], last[:, self.qvel_at:self.qvel_at + self.model.nv], qvel)
        return q, v, stable


def grasp(sim: NativeSim, lay: L.Layout, steps: tuple[int, int, int], start_mm: np.ndarray, targets: np.ndarray):
    """Grasp objects placed at ``start_mm`` (B, 2) with servo targets ``targets`` (B, 2); returns
    (qpos, qvel, ctrl) after the grasp."""
    b = start_mm.shape[0]
    qpos = np.tile(sim.model.qpos0, (b, 1))
    qpos[:, lay.obj_qadr[:2]] = start_mm / 1000.0 - lay.obj_offset[:2]
    qvel = np.zeros((b, sim.model.nv))
    sched = L.grasp_schedule(np, lay, targets, *steps)
    qpos, qvel = sim.run(qpos, qvel, sched, nstep=sched.shape[1])
    return qpos, qvel, sched[:, -1].copy()


def sample_grasps(rng: np.random.Generator, p: dict, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(n, 2) object start positions (mm), uniform within ``start_jitter`` of ``start_mean``, and
    (n, 2) servo grasp targets, ``grasp_target`` plus Gaussian ``grasp_target_std`` per servo."""
    start = p["start_mean"] + p["start_jitter"] * rng.uniform(-1.0, 1.0, (n, 2))
    return start, p["grasp_target"] + p["grasp_target_std"] * rng.standard_normal((n, 2))


def collect_shard(sim: NativeSim, lay: L.Layout, p: dict, steps: tuple[int, int, int], substeps: int,
                  actions: np.ndarray, seed: int, shard: int, num_episodes: int, episode_length: int,
                  max_hold: int) -> dict[str, np.ndarray]:
    """One shard of random-action episodes from grasps, as ``beliefjax.collect.episode`` defines them.

    Returns (E, T, ...) arrays x, u, x_next, failed, alive; only alive episodes are simulated.
    """
    rng = np.random.default_rng(np.random.SeedSequence([seed, shard]))
    act = L.actuator_arrays(sim.model)
    e, t_len = num_episodes, episode_length
    n, m = 4, actions.shape[1]
    out = dict(x=np.zeros((e, t_len, n), np.float32), u=np.zeros((e, t_len, m), np.float32),
               x_next=np.zeros((e, t_len, n), np.float32), failed=np.zeros((e, t_len), bool),
               alive=np.zeros((e, t_len), bool))
    qpos, qvel, ctrl = grasp(sim, lay, steps, *sample_grasps(rng, p, e))
    u = np.zeros((e, m))
    hold = np.zeros(e, np.int64)
    alive = np.ones(e, bool)
    for t in range(t_len):
        # the same draws for every episode, alive or not, so that the streams never depend on failures
        a_idx = rng.integers(0, len(actions), e)
        h_new = rng.integers(1, max_hold + 1, e)
        noise = p["servo_noise"] * rng.standard_normal((e, 2))
        new = hold <= 0
        u = np.where(new[:, None], actions[a_idx], u)
        hold = np.where(new, h_new, hold) - 1
        x = L.observe(np, lay, act, qpos, qvel, ctrl)
        ctrl = L.servo_targets(np, lay, p, ctrl, u, noise)
        idx = np.nonzero(alive)[0]
        stable = np.ones(e, bool)
        qpos[idx], qvel[idx], stable[idx] = sim.run_checked(qpos[idx], qvel[idx], ctrl[idx, None], nstep=substeps)
        x_next = L.observe(np, lay, act, qpos, qvel, ctrl)
        fail = L.failed(np, lay, act, p, qpos, qvel, ctrl) | ~stable
        out["x"][:, t], out["u"][:, t], out["x_next"][:, t] = x, u, x_next
        out["failed"][:, t], out["alive"][:, t] = fail & alive, alive
        alive = alive & ~fail
        if not alive.any():
            break
    return out


def inside(x: np.ndarray, obstacles: np.ndarray) -> np.ndarray:
    """(N,) bool: the object centre of states ``x`` (N, >= 2), in mm, lies in one of the (K, 3) circles."""
    d2 = np.sum((x[:, None, :2] - obstacles[None, :, :2]) ** 2, -1)
    return np.any(d2 <= obstacles[None, :, 2] ** 2, -1)


def rollout_actions(sim: NativeSim, lay: L.Layout, p: dict, steps: tuple[int, int, int], substeps: int,
                    actions: np.ndarray, rng: np.random.Generator, num: int, obstacles: np.ndarray) -> dict:
    """Open-loop executions of a plan: ``num`` grasps drawn as the start distribution, then the action
    sequence ``actions`` (T, 2) with fresh servo noise each step, as ``collect_shard`` steps.

    ``obstacles`` (K, 3): circles (x, y, r) in mm; the object's centre inside one after a step fails it.
    Returns x (num, T + 1, 4) (after a failure the state stays at the state of failure), alive
    (num, T + 1), and per rollout (num,) bool: dropped (the env's failure rule or an unstable step) and
    hit (an obstacle). Only alive rollouts are simulated.
    """
    act = L.actuator_arrays(sim.model)
    obstacles = np.asarray(obstacles, np.float64).reshape(-1, 3)
    t_len = len(actions)
    qpos, qvel, ctrl = grasp(sim, lay, steps, *sample_grasps(rng, p, num))
    x = L.observe(np, lay, act, qpos, qvel, ctrl)
    xs = np.zeros((num, t_len + 1, 4))
    alive_t = np.ones((num, t_len + 1), bool)
    alive = ~L.failed(np, lay, act, p, qpos, qvel, ctrl)
    dropped, hit = ~alive, np.zeros(num, bool)
    xs[:, 0], alive_t[:, 0] = x, alive
    for t in range(t_len):
        noise = p["servo_noise"] * rng.standard_normal((num, 2))  # drawn for all, so streams ignore failures
        ctrl_next = L.servo_targets(np, lay, p, ctrl, np.broadcast_to(actions[t], (num, 2)), noise)
        idx = np.nonzero(alive)[0]
        stable = np.ones(num, bool)
        qpos[idx], qvel[idx], stable[idx] = sim.run_checked(qpos[idx], qvel[idx], ctrl_next[idx, None], nstep=substeps)
        ctrl = np.where(alive[:, None], ctrl_next, ctrl)
        x_new = L.observe(np, lay, act, qpos, qvel, ctrl)
        drop = (L.failed(np, lay, act, p, qpos, qvel, ctrl) | ~stable) & alive
        crash = inside(x_new, obstacles) & alive & ~drop
        x = np.where(alive[:, None], x_new, x)
        dropped |= drop
        hit |= crash
        alive = alive & ~drop & ~crash
        xs[:, t + 1], alive_t[:, t + 1] = x, alive
    return dict(x=xs, alive=alive_t, dropped=dropped, hit=hit)


class NativeSystem:
    """One execution of the hand in native MuJoCo, step by step, for closed-loop control
    (``beliefjax.closed_loop``): ``reset(seed)`` grasps from the start distribution, ``step(u)`` applies
    one action with fresh servo noise, as ``rollout_actions`` does; a step fails on a drop (the env's
    failure rule or an unstable step) or on the object's centre entering an obstacle (K, 3) circle.
    ``last_failure``: 'dropped', 'hit' or None."""

    def __init__(self, sim: NativeSim, lay: L.Layout, p: dict, steps: tuple[int, int, int], substeps: int,
                 obstacles: np.ndarray):
        self.sim, self.lay, self.p, self.steps, self.substeps = sim, lay, p, steps, substeps
        self.obstacles = np.asarray(obstacles, np.float64).reshape(-1, 3)
        self.act = L.actuator_arrays(sim.model)
        self.last_failure = None

    def close(self) -> None:
        self.sim.close()

    def _observe(self) -> np.ndarray:
        return L.observe(np, self.lay, self.act, self.qpos, self.qvel, self.ctrl)[0]

    def reset(self, seed: int) -> np.ndarray:
        self.rng = np.random.default_rng(np.random.SeedSequence([seed, 0x5e7]))
        self.qpos, self.qvel, self.ctrl = grasp(self.sim, self.lay, self.steps, *sample_grasps(self.rng, self.p, 1))
        self.last_failure = None
        return self._observe()

    def step(self, u: np.ndarray) -> tuple[np.ndarray, bool]:
        noise = self.p["servo_noise"] * self.rng.standard_normal((1, 2))
        ctrl = L.servo_targets(np, self.lay, self.p, self.ctrl, np.asarray(u, np.float64).reshape(1, 2), noise)
        self.qpos, self.qvel, stable = self.sim.run_checked(self.qpos, self.qvel, ctrl[:, None], nstep=self.substeps)
        self.ctrl = ctrl
        x = self._observe()
        drop = bool(L.failed(np, self.lay, self.act, self.p, self.qpos, self.qvel, self.ctrl)[0] or not stable[0])
        hit = bool(inside(x[None], self.obstacles)[0])
        self.last_failure = "dropped" if drop else "hit" if hit else None
        return x, drop or hit

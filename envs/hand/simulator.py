"""The hand's own physics as the planner's transition model: the control experiment of Table 3.

With the true dynamics in place of a learned model, a planner that still fails has a search problem; one
that succeeds shows what the learned model costs. The planning state of ``SimulatedHand`` carries the
whole simulator state behind the hand's observation::

    x = (object x, y (mm), load left, load right (N m), qpos (nq), qvel (nv), ctrl (nu))

so a particle is one physical hand, and ``SimulatorModel`` steps every particle in native MuJoCo
(``mujoco.rollout`` on the host's threads, ``NativeSim``) through a ``jax.pure_callback``: the planner's
jitted, vmapped propagation calls it like any other model. A step is ``Hand.step``'s: the servo targets
move by ``lam * u`` plus fresh Gaussian servo noise (drawn on the device from the step's key), then the
substeps of physics. A particle whose step drops the object (the env's failure rule, or an unstable step)
is moved to ``DROPPED`` (far outside the in-plane box), so that propagation's validity check fails it and
replaces it by a survivor; the validity model is therefore ``AlwaysValid``. ``SimulatedHand``'s b_0 is
``num_particles`` real grasps (native, held ones only), not the Gaussian fitted to them.

Everything but the state layout is the hand's: goals, obstacles, workspace and dominance read the first
four coordinates (the hidden ones weigh 0 in dominance). ``predict`` (the planner's guide and STANDARD's
mean) steps without servo noise. Host-side: the task parameters are the env's defaults at construction
(Table 3 changes only goals, obstacles and the workspace), and states travel in float32.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from beliefjax.envs.hand import layout as L
from beliefjax.envs.hand import native
from beliefjax.envs.hand.env import Hand

from beliefjax.models.base import BeliefModel, TransitionModel, ValidityModel
from beliefjax.types import Belief

OBS = 4
DROPPED = 1.0e6  # mm: where a particle whose step dropped the object is put (outside every workspace)
_HOST: dict[Hand, tuple[native.NativeSim, dict]] = {}  # env -> (its native simulator, task parameters)


@dataclasses.dataclass(frozen=True)
class SimulatedHand(Hand):
    """The hand with the full simulator state in its planning state (module docstring)."""

    @property
    def state_dim(self) -> int:
        m = self.mj_model
        return OBS + m.nq + m.nv + m.nu

    @property
    def dominance_scale(self) -> tuple[float, ...]:
        return super().dominance_scale + (0.0,) * (self.state_dim - OBS)

    def pack(self, x: np.ndarray, qpos: np.ndarray, qvel: np.ndarray, ctrl: np.ndarray) -> np.ndarray:
        return np.concatenate([x, qpos, qvel, ctrl], axis=-1)

    def unpack(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        m = self.mj_model
        a, b, c = OBS + m.nq, OBS + m.nq + m.nv, OBS + m.nq + m.nv + m.nu
        return s[..., :OBS], s[..., OBS:a], s[..., a:b], s[..., b:c]

    def initial_belief(self, params, num_particles: int, *, key: jax.Array) -> Belief:
        """b_0: ``num_particles`` native grasps that hold the object (host-side; the seed from ``key``)."""
        seed = int(jax.random.randint(key, (), 0, 2**31 - 1))
        act, p = L.actuator_arrays(self.mj_model), params.task(np)
        got, tries = [], 0
        while sum(len(g) for g in got) < num_particles:
            if tries == 8:
                raise RuntimeError(f"SimulatedHand: fewer than {num_particles} of {8 * num_particles} grasps "
                                   "hold the object")
            (qpos, qvel, ctrl), x = self.grasps_native(params, num_particles, seed + 7919 * tries)
            held = ~L.failed(np, self.layout, act, p, qpos, qvel, ctrl)
            got.append(self.pack(x, qpos, qvel, ctrl)[held])
            tries += 1
        return Belief(jnp.asarray(np.concatenate(got)[:num_particles], jnp.float32))


def simulated(hand: Hand) -> SimulatedHand:
    """The ``SimulatedHand`` of a hand's configuration."""
    return SimulatedHand(config=hand.config)


def _host(env: SimulatedHand) -> tuple[native.NativeSim, dict]:
    if env not in _HOST:
        _HOST[env] = (env.native_sim(), env.default_params().task(np))
    return _HOST[env]


def host_step(env: SimulatedHand, x: np.ndarray, u: np.ndarray, noise: np.ndarray) -> np.ndarray:
    """One step of every particle: x (..., M, n), u (..., 2) and noise (..., M, 2), broadcast against each
    other. Returns (lead, n) float32 next states; dropped or non-finite particles go to ``DROPPED``."""
    x, u, noise = np.asarray(x), np.asarray(u, np.float64), np.asarray(noise, np.float64)
    lead = np.broadcast_shapes(x.shape[:-1], u.shape[:-1] + (x.shape[-2],), noise.shape[:-1])
    n = env.state_dim
    s = np.broadcast_to(x, lead + (n,)).reshape(-1, n).astype(np.float64)
    uu = np.broadcast_to(u[..., None, :], lead + (2,)).reshape(-1, 2)
    nz = np.broadcast_to(noise, lead + (2,)).reshape(-1, 2)
    sim, p = _host(env)
    obs, qpos, qvel, ctrl = (np.array(a) for a in env.unpack(s))
    live = np.all(np.isfinite(s), axis=1) & (np.abs(obs[:, 0]) < 0.5 * DROPPED)
    ctrl_n = L.servo_targets(np, env.layout, p, ctrl, uu, nz)
    stable = np.zeros(len(s), bool)
    idx = np.nonzero(live)[0]
    qpos[idx], qvel[idx], stable[idx] = sim.run_checked(qpos[idx], qvel[idx], ctrl_n[idx, None],
                                                        nstep=env.config.substeps)
    act = L.actuator_arrays(env.mj_model)
    obs_n = L.observe(np, env.layout, act, qpos, qvel, ctrl_n)
    out = env.pack(obs_n, qpos, qvel, ctrl_n)
    dropped = ~live | ~stable | L.failed(np, env.layout, act, p, qpos, qvel, ctrl_n)
    out[dropped] = np.nan_to_num(s[dropped], nan=0.0, posinf=0.0, neginf=0.0)  # finite: a failure, not a NaN
    out[dropped, :2] = DROPPED
    return out.reshape(lead + (n,)).astype(np.float32)


@dataclasses.dataclass(frozen=True)
class SimulatorModel(TransitionModel):
    """The hand's native physics, vmapped over particles through one host callback per call."""

    env: SimulatedHand

    @property
    def state_dim(self) -> int:
        return self.env.state_dim

    @property
    def action_dim(self) -> int:
        return 2

    def _step(self, x: jax.Array, u: jax.Array, noise: jax.Array) -> jax.Array:
        lead = jnp.broadcast_shapes(x.shape[:-1], u.shape[:-1] + (x.shape[-2],), noise.shape[:-1])
        out = jax.ShapeDtypeStruct(lead + (self.state_dim,), jnp.float32)
        return jax.pure_callback(lambda a, b, c: host_step(self.env, a, b, c), out, x, u, noise,
                                 vmap_method="expand_dims")

    def sample_particles(self, params: Any, particles: jax.Array, u: jax.Array, *, key: jax.Array) -> jax.Array:
        noise = params.servo_noise * jax.random.normal(key, particles.shape[:-1] + (2,), jnp.float32)
        return self._step(particles, u, noise)

    def sample_next(self, params: Any, x: jax.Array, u: jax.Array, *, key: jax.Array, particle=0) -> jax.Array:
        return self.sample_particles(params, x[None], u, key=key)[0]

    def predict(self, params: Any, x: jax.Array, u: jax.Array) -> tuple[jax.Array, jax.Array]:
        nxt = self._step(x[None], u, jnp.zeros((1, 2), jnp.float32))[0]
        return nxt, jnp.zeros_like(nxt)

    def predict_particles(self, params: Any, particles: jax.Array, u: jax.Array) -> tuple[jax.Array, jax.Array]:
        nxt = self._step(particles, u, jnp.zeros(particles.shape[:-1] + (2,), jnp.float32))
        return nxt, jnp.zeros_like(nxt)


@dataclasses.dataclass(frozen=True)
class AlwaysValid(ValidityModel):
    """p_s = 1: the simulator applies the hand's failure rule in the step itself (``DROPPED``)."""

    def p_success(self, params: Any, x: jax.Array, u: jax.Array) -> jax.Array:
        return jnp.ones((), jnp.float32)


def simulator_model(hand: Hand, params: Any = None) -> tuple[SimulatedHand, BeliefModel]:
    """``(env, model)``: the ``SimulatedHand`` of ``hand`` and the belief model that steps its physics
    (``params``: the env params the model reads the servo noise from; default the env's)."""
    env = simulated(hand)
    params = env.default_params() if params is None else params
    return env, BeliefModel(SimulatorModel(env), AlwaysValid(), params, None)

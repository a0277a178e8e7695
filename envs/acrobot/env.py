"""The noisy two-link acrobot of Sec. 6.1.1 (Table 1).

A passive-active (Spong) acrobot: the first joint hangs from a fixed pivot and is unactuated, a
torque acts on the second joint only. State ``x = (theta1, theta2, dtheta1, dtheta2)``; ``theta1 = 0``
hangs straight down, the upright balance point is ``theta1 = pi, theta2 = 0``. ``theta1`` is kept
unwrapped (no jump by 2 pi along a swing); ``theta2`` never needs wrapping in a valid state, since
crossing ``+-pi`` means passing through the self-collision band.

Control noise as in the paper: a torque whose magnitude is within ``noise_threshold`` (50%) of the
limit ``tau_max`` is applied exactly; above it, ``N(0, noise_std^2)`` is added, one draw held for the
whole action. docs/acrobot.md gives the equations, the validity rules and the goal.
"""

from __future__ import annotations

import dataclasses
import math
import statistics
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from beliefjax.dataclass_config import build
from beliefjax.env import ActionSpace, Env, Goal, Obstacles, as_array, device_values, params_class

GOAL_METRICS = ("state", "tip")
HEURISTICS = ("tip", "goal_distance", "energy_tip")
# The reference code's link length in its distance (sparse_rrt, src/systems/two_link_acrobot.cpp: LENGTH,
# ``two_link_acrobot_t::distance``; sparse_rrt/systems/acrobot.py the same in Python): goal_metric "tip"
# measures the tips of unit links in these units. Its planners test the goal with that distance alone
# (src/motion_planners/sst.cpp, rrt.cpp: ``distance(x, goal) < goal_radius``), and its acrobot runs use
# radius 2 (sparse_rrt/experiments/acrobot_experiments.py): the tip within 0.1 link lengths, any velocity.
TIP_SCALE = 20.0


@dataclasses.dataclass(frozen=True)
class AcrobotConfig:
    # Physical constants of the "book" acrobot (Sutton & Barto 1998, Sec. 11.3; Spong 1995).
    m1: float = 1.0            # link masses, kg
    m2: float = 1.0
    l1: float = 1.0            # link lengths, m
    l2: float = 1.0
    lc1: float = 0.5           # joint-to-centre-of-mass distances, m
    lc2: float = 0.5
    i1: float = 1.0            # link moments of inertia about their centres of mass, kg m^2
    i2: float = 1.0
    g: float = 9.8             # m / s^2
    b1: float = 0.0            # viscous joint damping, N m s / rad
    b2: float = 0.0
    # Integration: RK4 with step dt, ``substeps`` steps per action (action duration dt * substeps).
    dt: float = 0.05
    substeps: int = 4
    # Sampled control durations: with ``max_action_steps = K > 1`` an action is (torque, duration),
    # the duration a whole number of env steps (each ``substeps`` RK4 steps) in 1..K, drawn from the box
    # like the torque; K = 1 is a torque held for one env step (action dim 1).
    max_action_steps: int = 1
    # Actions and their noise.
    tau_max: float = 1.0                # torque limit on joint 2, N m (the book's +-1)
    noise_threshold: float = 0.5        # |u| <= noise_threshold * tau_max is noiseless (the paper's 50%)
    noise_std: float = 0.2              # std of the torque noise above the threshold, N m
    quadrature_points: int = 8          # equal-probability noise points in success_probability
    # The planner's candidate torques (``sample_action``): this fraction is drawn uniformly from the
    # noiseless range |u| <= noise_threshold * tau_max, the rest from the whole box (0: uniform in the box).
    noiseless_candidate_fraction: float = 0.0
    # Validity.
    max_vel1: float = 4 * math.pi       # rad / s (the book's bounds); exceeding one fails the step
    max_vel2: float = 9 * math.pi
    self_collision_margin: float = 0.2  # |wrapped theta2| > pi - margin is a self collision, rad
    link_points: int = 5                # points per link tested against the obstacles (ends included)
    # Axis-aligned boxes (x_low, y_low, x_high, y_high) in the plane of the links, m; pivot at the
    # origin, y up. The paper gives no layout; these two flank the swing (docs/acrobot.md).
    obstacles: tuple[tuple[float, float, float, float], ...] = (
        (1.5, -0.25, 2.5, 0.25),
        (-2.5, 0.6, -1.4, 1.2),
    )
    # Start, data collection and goal.
    init_std: float = 0.05              # std of every state coordinate around hanging down at rest
    sample_theta1_range: tuple[float, float] = (-4.0, 4.0)  # sample_state's theta1 range, rad
    # sample_state's velocities: uniform within this fraction of the bounds (at the full bounds most
    # random-torque episodes fail within two steps; at 0.25 they last about seven).
    sample_velocity_scale: float = 0.25
    goal_radius: float = 0.5            # the goal test's radius, in goal_metric's units
    # The goal test (``goal_distance``): "state", the angle-wrapped Euclidean distance to (pi, 0, 0, 0) in
    # state coordinates (rad, rad/s); "tip", the sparse_rrt / PRACSYS reference code's acrobot distance,
    # TIP_SCALE = 20 times the distance between the tips of unit links (its radius 2 is a tip within 0.1
    # link lengths of the upright tip), velocities free as there, unless ``goal_max_velocity`` bounds them:
    # each rad/s of joint speed beyond it adds TIP_SCALE to the distance. Free by default, as in the
    # reference: the paper's "near-zero velocity" is not in its goal test, and the authors' own acrobot
    # plans (andrewkimmel/beliefspaceplanning, gpup_gp_node/data/acrobot_test/*/acrobot_ao_rrt_traj*.txt)
    # end with joint speeds of up to 1.44 rad/s.
    goal_metric: str = "state"
    goal_max_velocity: float = math.inf  # rad/s, for goal_metric "tip"
    # The planner's heuristic: "tip", the paper's task-space distance between the tip and the upright
    # tip (m); "goal_distance", the goal test's own distance (``goal_distance``) to the goal centre;
    # "energy_tip", the tip distance plus ``heuristic_energy_weight`` (m per J) times the gap between the
    # total energy and the goal centre's (the upright at rest), so that energy-pumping swings improve it.
    heuristic: str = "tip"
    heuristic_energy_weight: float = 0.1

    def __post_init__(self):
        def need(cond: bool, field: str, rule: str):
            if not cond:
                raise ValueError(f"acrobot: {field} = {getattr(self, field)!r} {rule}")

        for f in ("m1", "m2", "l1", "l2", "dt", "tau_max", "max_vel1", "max_vel2", "goal_radius"):
            v = getattr(self, f)
            need(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0, f,
                 "must be a positive finite number")
        for f in ("lc1", "lc2", "i1", "i2", "g", "b1", "b2", "noise_std", "init_std"):
            v = getattr(self, f)
            need(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v >= 0, f,
                 "must be a non-negative finite number")
        need(self.lc1 <= self.l1, "lc1", f"must not exceed l1 = {self.l1}")
        need(self.lc2 <= self.l2, "lc2", f"must not exceed l2 = {self.l2}")
        need(0.0 <= self.noise_threshold <= 1.0, "noise_threshold", "must lie in [0, 1]")
        need(0.0 <= self.noiseless_candidate_fraction <= 1.0, "noiseless_candidate_fraction", "must lie in [0, 1]")
        need(0.0 <= self.self_collision_margin < math.pi, "self_collision_margin", "must lie in [0, pi)")
        for f, lo in (("substeps", 1), ("max_action_steps", 1), ("quadrature_points", 1), ("link_points", 2)):
            v = getattr(self, f)
            need(isinstance(v, int) and not isinstance(v, bool) and v >= lo, f, f"must be an integer >= {lo}")
        for i, b in enumerate(self.obstacles):
            if len(b) != 4 or not (b[0] < b[2] and b[1] < b[3]):
                raise ValueError(f"acrobot: obstacles[{i}] = {b!r} must be (x_low, y_low, x_high, y_high) "
                                 "with x_low < x_high and y_low < y_high")
        need(self.heuristic in HEURISTICS, "heuristic", f"must be one of {list(HEURISTICS)}")
        need(self.goal_metric in GOAL_METRICS, "goal_metric", f"must be one of {list(GOAL_METRICS)}")
        need(isinstance(self.goal_max_velocity, (int, float)) and not isinstance(self.goal_max_velocity, bool)
             and self.goal_max_velocity > 0, "goal_max_velocity", "must be a positive number (inf: no bound)")
        lo, hi = self.sample_theta1_range
        need(lo < hi, "sample_theta1_range", "must be (low, high) with low < high")
        need(0.0 <= self.sample_velocity_scale <= 1.0, "sample_velocity_scale", "must lie in [0, 1]")


# The physical parameters pytree: every float (and float tuple) field of the config as a device
# array, but the velocity bounds (one (2,) array) and the goal radius (in ``goal``), plus what is
# derived from the config. Integer fields (substeps, quadrature_points, link_points) fix shapes and
# loop lengths, so they stay static on ``env.config``.
AcrobotParams = params_class(
    "AcrobotParams", AcrobotConfig, exclude=("max_vel1", "max_vel2", "goal_radius", "goal_max_velocity"),
    extra=dict(
        max_vel=jax.Array,         # (2,)
        quad_nodes=jax.Array,      # (Q,) standard-normal quantiles at (i + 1/2) / Q
        quad_weights=jax.Array,    # (Q,) 1 / Q each
        goal=Goal,
        task_obstacles=Obstacles,  # boxes in the (x, y) plane of the links
    ))


def _wrap(a: jax.Array) -> jax.Array:
    """Angle in [-pi, pi)."""
    return jnp.mod(a + jnp.pi, 2 * jnp.pi) - jnp.pi


def dsdt(p: AcrobotParams, s: jax.Array, tau: jax.Array) -> jax.Array:
    """Time derivative of s = (theta1, theta2, dtheta1, dtheta2) under torque tau on joint 2.

    The acrobot equations of Sutton & Barto (1998, Sec. 11.3, after Spong 1995), as in the "book"
    variant of the well-known acrobot benchmark, with joint damping added as generalised forces
    ``(-b1 dtheta1, tau - b2 dtheta2)``.
    """
    th1, th2, dth1, dth2 = s[0], s[1], s[2], s[3]
    m1, m2, l1, lc1, lc2, i1, i2, g = p.m1, p.m2, p.l1, p.lc1, p.lc2, p.i1, p.i2, p.g
    d1 = m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * jnp.cos(th2)) + i1 + i2
    d2 = m2 * (lc2**2 + l1 * lc2 * jnp.cos(th2)) + i2
    phi2 = m2 * lc2 * g * jnp.cos(th1 + th2 - jnp.pi / 2)
    phi1 = (-m2 * l1 * lc2 * dth2**2 * jnp.sin(th2) - 2 * m2 * l1 * lc2 * dth2 * dth1 * jnp.sin(th2)
            + (m1 * lc1 + m2 * l1) * g * jnp.cos(th1 - jnp.pi / 2) + phi2)
    tau1 = -p.b1 * dth1
    tau2 = tau - p.b2 * dth2
    ddth2 = ((tau2 - d2 / d1 * tau1 + d2 / d1 * phi1 - m2 * l1 * lc2 * dth1**2 * jnp.sin(th2) - phi2)
             / (m2 * lc2**2 + i2 - d2**2 / d1))
    ddth1 = (tau1 - d2 * ddth2 - phi1) / d1
    return jnp.stack([dth1, dth2, ddth1, ddth2])


def unit_tip(x: jax.Array) -> jax.Array:
    """The tip (2,) of two unit links at angles x[0], x[0] + x[1] (theta1 = 0 hangs down, y up)."""
    th1, th12 = x[0], x[0] + x[1]
    return jnp.stack([jnp.sin(th1) + jnp.sin(th12), -jnp.cos(th1) - jnp.cos(th12)])


def rk4_step(p: AcrobotParams, s: jax.Array, tau: jax.Array) -> jax.Array:
    """One classical Runge-Kutta step of length ``p.dt`` with tau held."""
    h = p.dt
    k1 = dsdt(p, s, tau)
    k2 = dsdt(p, s + 0.5 * h * k1, tau)
    k3 = dsdt(p, s + 0.5 * h * k2, tau)
    k4 = dsdt(p, s + h * k3, tau)
    return s + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


@dataclasses.dataclass(frozen=True)
class Acrobot(Env):
    config: AcrobotConfig = AcrobotConfig()
    name: str = "acrobot"

    @property
    def state_dim(self) -> int:
        return 4

    @property
    def goal_dim(self) -> int:
        return 4

    def default_params(self) -> AcrobotParams:
        c = self.config
        q = c.quadrature_points
        z = np.array([statistics.NormalDist().inv_cdf((i + 0.5) / q) for i in range(q)])
        w = np.full(q, 1.0 / q)
        boxes = np.asarray(c.obstacles, np.float32).reshape(-1, 4)
        no_balls = jnp.zeros((0, 2), jnp.float32)
        return AcrobotParams(
            **device_values(c, AcrobotParams),
            max_vel=as_array([c.max_vel1, c.max_vel2]),
            quad_nodes=as_array(z), quad_weights=as_array(w),
            goal=Goal(as_array([np.pi, 0.0, 0.0, 0.0]), as_array(c.goal_radius)),
            task_obstacles=Obstacles(jnp.asarray(boxes[:, :2]), jnp.asarray(boxes[:, 2:]), no_balls,
                                     jnp.zeros((0,), jnp.float32)),
        )

    def action_space(self, params: AcrobotParams) -> ActionSpace:
        """The torque box ``[-tau_max, tau_max]``; with ``max_action_steps = K > 1`` also the duration
        ``[0.5, K + 0.5]`` (env steps; rounded by ``action_steps``, so uniform samples give each of 1..K
        the same probability)."""
        t = jnp.reshape(params.tau_max, (1,))
        k = self.config.max_action_steps
        if k == 1:
            return ActionSpace(-t, t, None)
        return ActionSpace(jnp.concatenate([-t, jnp.full((1,), 0.5, t.dtype)]),
                           jnp.concatenate([t, jnp.full((1,), k + 0.5, t.dtype)]), None)

    def sample_action(self, params: AcrobotParams, *, key: jax.Array) -> jax.Array:
        """A planner candidate: uniform in the action box, but with probability
        ``noiseless_candidate_fraction`` its torque uniform in the noiseless range instead (the duration,
        if any, uniform as in the box)."""
        if self.config.noiseless_candidate_fraction == 0.0:
            return self.action_space(params).sample(key=key)
        k_box, k_pick, k_tau = jax.random.split(key, 3)
        u = self.action_space(params).sample(key=k_box)
        lim = params.noise_threshold * params.tau_max
        quiet = jax.random.uniform(k_tau, (), minval=-lim, maxval=lim)
        pick = jax.random.uniform(k_pick) < params.noiseless_candidate_fraction
        return u.at[0].set(jnp.where(pick, quiet, u[0]))

    def action_steps(self, u: jax.Array) -> jax.Array:
        """The number of env steps (1..K) that action u lasts: ``round(u[1])`` clipped, 1 when K = 1."""
        k = self.config.max_action_steps
        if k == 1:
            return jnp.ones((), jnp.int32)
        return jnp.clip(jnp.round(u[1]), 1, k).astype(jnp.int32)

    def goal(self, params: AcrobotParams) -> Goal:
        return params.goal

    def obstacles(self, params: AcrobotParams) -> Obstacles:
        # The base class expresses obstacles in goal (state) coordinates; the acrobot's live in the
        # plane of the links instead (``task_obstacles``) and enter through ``is_valid``.
        return Obstacles.none(self.goal_dim)

    def task_obstacles(self, params: AcrobotParams) -> Obstacles:
        return params.task_obstacles

    # -- geometry ------------------------------------------------------------------------------
    def joint_positions(self, params: AcrobotParams, x: jax.Array) -> tuple[jax.Array, jax.Array]:
        """Elbow and tip (2,) each, in the plane (pivot at the origin, y up, theta1 = 0 hangs down)."""
        th1, th12 = x[0], x[0] + x[1]
        elbow = params.l1 * jnp.stack([jnp.sin(th1), -jnp.cos(th1)])
        tip = elbow + params.l2 * jnp.stack([jnp.sin(th12), -jnp.cos(th12)])
        return elbow, tip

    def link_points(self, params: AcrobotParams, x: jax.Array) -> jax.Array:
        """(2 * link_points, 2) points spread evenly along both links, their ends included."""
        elbow, tip = self.joint_positions(params, x)
        f = jnp.linspace(0.0, 1.0, self.config.link_points)[:, None]
        return jnp.concatenate([f * elbow, elbow + f * (tip - elbow)], axis=0)

    def in_collision(self, params: AcrobotParams, x: jax.Array) -> jax.Array:
        """Any link point inside a task-space obstacle."""
        return jnp.any(jax.vmap(params.task_obstacles.contains)(self.link_points(params, x)))

    def self_collision(self, params: AcrobotParams, x: jax.Array) -> jax.Array:
        return jnp.abs(_wrap(x[1])) > jnp.pi - params.self_collision_margin

    def is_valid(self, params: AcrobotParams, x: jax.Array) -> jax.Array:
        """No obstacle contact, no self collision, both velocities within their bounds."""
        vel_ok = jnp.all(jnp.abs(x[2:4]) <= params.max_vel)
        return vel_ok & ~self.self_collision(params, x) & ~self.in_collision(params, x)

    # -- goal ----------------------------------------------------------------------------------
    def goal_distance(self, params: AcrobotParams, x: jax.Array, center: jax.Array | None = None) -> jax.Array:
        """Distance to a goal centre (default: upright at rest), by ``goal_metric``. "state": angle
        differences wrapped to [-pi, pi), so theta1 = pi + 2 pi k are all the upright; "tip": TIP_SCALE
        times the distance between the tips of unit links (the reference code's), plus TIP_SCALE per rad/s
        of joint speed difference beyond ``goal_max_velocity``.

        The planner also bounds a node's remaining path length by ``goal_distance - radius`` (its cost
        pruning once a solution exists, ``planner/search.py``). "state" never exceeds that length; "tip" can,
        by up to 20 sqrt(5) (TIP_SCALE times the tip's largest gain in the joint angles), so with "tip" that
        pruning may cut branches that lead to cheaper solutions; it does not act before the first solution
        (Table 1 stops there)."""
        c = params.goal.center if center is None else center
        if self.config.goal_metric == "tip":
            d = TIP_SCALE * jnp.linalg.norm(unit_tip(x) - unit_tip(c))
            if math.isinf(self.config.goal_max_velocity):
                return d
            excess = jnp.max(jnp.abs(x[2:4] - c[2:4])) - self.config.goal_max_velocity
            return d + TIP_SCALE * jnp.maximum(excess, 0.0)
        d = x - c
        d = jnp.concatenate([_wrap(d[:2]), d[2:]])
        return jnp.linalg.norm(d)

    def in_goal(self, params: AcrobotParams, x: jax.Array, goal: Goal | None = None) -> jax.Array:
        """Upright within ``goal_radius`` whichever way it swung up (theta1 = pi + 2 pi k)."""
        goal = params.goal if goal is None else goal
        return self.goal_distance(params, x, goal.center) <= goal.radius

    def heuristic(self, params: AcrobotParams, x: jax.Array, goal: Goal) -> jax.Array:
        """The paper's heuristic (Sec. 6.1.1): the distance between the tip and the tip of the goal
        configuration, in task space (m); with ``heuristic = "goal_distance"`` the goal test's distance to
        the goal centre instead; with "energy_tip" the tip distance plus ``heuristic_energy_weight`` times
        ``|energy(x) - energy(goal centre)|``.

        "tip" does not depend on ``goal_metric``: with unit links (the sparse_rrt constants) it is the
        "tip" goal distance over TIP_SCALE, so it orders states as that goal test does, and it is at most
        sqrt(5) times the state-space path length to the goal tip (the largest gain of the tip in the
        joint angles), as under "state". "goal_distance" with goal_metric "tip" is TIP_SCALE times larger,
        up to 20 sqrt(5) times that path length, and would outweigh the cost-to-come in selection."""
        if self.config.heuristic == "goal_distance":
            return self.goal_distance(params, x, goal.center)
        _, tip = self.joint_positions(params, x)
        _, goal_tip = self.joint_positions(params, goal.center)
        h = jnp.linalg.norm(tip - goal_tip)
        if self.config.heuristic == "energy_tip":
            h = h + params.heuristic_energy_weight * jnp.abs(self.energy(params, x) - self.energy(params, goal.center))
        return h

    def energy(self, params: AcrobotParams, x: jax.Array) -> jax.Array:
        """Total mechanical energy T + V (J), V = 0 at the pivot's height (the mass matrix of ``dsdt``)."""
        p = params
        th1, th2, w1, w2 = x[0], x[1], x[2], x[3]
        m11 = p.m1 * p.lc1**2 + p.m2 * (p.l1**2 + p.lc2**2 + 2 * p.l1 * p.lc2 * jnp.cos(th2)) + p.i1 + p.i2
        m12 = p.m2 * (p.lc2**2 + p.l1 * p.lc2 * jnp.cos(th2)) + p.i2
        m22 = p.m2 * p.lc2**2 + p.i2
        kinetic = 0.5 * (m11 * w1**2 + 2 * m12 * w1 * w2 + m22 * w2**2)
        potential = -p.g * (p.m1 * p.lc1 * jnp.cos(th1) + p.m2 * (p.l1 * jnp.cos(th1) + p.lc2 * jnp.cos(th1 + th2)))
        return kinetic + potential

    # -- dynamics ------------------------------------------------------------------------------
    def init_state(self, params: AcrobotParams, *, key: jax.Array) -> jax.Array:
        return params.init_std * jax.random.normal(key, (4,))

    def sample_state(self, params: AcrobotParams, *, key: jax.Array) -> jax.Array:
        """Uniform over theta1 in ``sample_theta1_range``, the collision-free theta2 band and
        ``sample_velocity_scale`` times the velocity bounds."""
        k1, k2, k3 = jax.random.split(key, 3)
        lo, hi = params.sample_theta1_range[0], params.sample_theta1_range[1]
        th1 = jax.random.uniform(k1, (), minval=lo, maxval=hi)
        lim2 = jnp.pi - params.self_collision_margin
        th2 = jax.random.uniform(k2, (), minval=-lim2, maxval=lim2)
        vmax = params.sample_velocity_scale * params.max_vel
        vel = jax.random.uniform(k3, (2,), minval=-vmax, maxval=vmax)
        return jnp.concatenate([jnp.stack([th1, th2]), vel])

    def applied_torque(self, params: AcrobotParams, u: jax.Array, *, key: jax.Array) -> jax.Array:
        """The torque executed for action u (1,): clipped to the limit, noisy above the threshold."""
        tau = jnp.clip(u[0], -params.tau_max, params.tau_max)
        noisy = jnp.abs(tau) > params.noise_threshold * params.tau_max
        # where(), not a product: a noiseless torque must come out bit-identical for every key.
        return jnp.where(noisy, tau + params.noise_std * jax.random.normal(key, ()), tau)

    def integrate(self, params: AcrobotParams, s: jax.Array, tau: jax.Array,
                  steps: jax.Array | int = 1) -> tuple[jax.Array, jax.Array]:
        """``steps * substeps`` RK4 steps under torque tau (``steps`` env steps, at most
        ``max_action_steps``); validity is tested after each one. Returns ``(s_next, failed)``; after a
        failure the state stays at the first invalid substep."""
        c = self.config
        n_max = c.max_action_steps * c.substeps
        if c.max_action_steps == 1:
            active = None
        else:
            # Fixed shapes: the scan always runs K * substeps RK4 steps, the ones past the action's
            # duration leave the state as it is.
            active = jnp.arange(n_max) < steps * c.substeps

        def body(carry, on):
            s, failed = carry
            s_new = rk4_step(params, s, tau)
            hold = failed if on is None else failed | ~on
            s = jnp.where(hold, s, s_new)
            return (s, failed | ~self.is_valid(params, s)), None

        (s, failed), _ = jax.lax.scan(body, (s, jnp.zeros((), bool)), active, length=n_max)
        return s, failed

    def step(self, params: AcrobotParams, s: jax.Array, u: jax.Array, *, key: jax.Array):
        return self.integrate(params, s, self.applied_torque(params, u, key=key), self.action_steps(u))

    def success_probability(self, params: AcrobotParams, x: jax.Array, u: jax.Array) -> jax.Array:
        """P(the step from x under u stays valid), the analytic p_s.

        The geometry is deterministic given the executed torque, so this is an expectation over the
        torque noise only: exactly 1 or 0 for a noiseless torque. For a noisy one it is the mean of
        the step's validity at Q = ``quadrature_points`` torques ``u + noise_std * z_i``, z_i the
        standard-normal quantiles at (i + 1/2) / Q: a midpoint rule in probability space. The
        integrand is an indicator, for which Gauss-Hermite nodes (built for smooth integrands) carry
        weights up to 0.46; this rule errs by at most 1 / (2Q) for each point where validity flips
        along the noise axis. Each point costs one simulated step.
        """
        tau = jnp.clip(u[0], -params.tau_max, params.tau_max)
        noisy = jnp.abs(tau) > params.noise_threshold * params.tau_max
        taus = jnp.where(noisy, tau + params.noise_std * params.quad_nodes, tau)
        steps = self.action_steps(u)
        ok = (~jax.vmap(lambda t: self.integrate(params, x, t, steps)[1])(taus)).astype(params.quad_weights.dtype)
        # A noiseless torque gives every node the same torque: return that indicator exactly (the
        # float32 weights need not sum to exactly 1).
        return jnp.where(noisy, jnp.clip(jnp.sum(params.quad_weights * ok), 0.0, 1.0), ok[0])


def make_acrobot(**overrides: Any) -> Acrobot:
    """The noisy acrobot of Sec. 6.1.1; any ``AcrobotConfig`` field can be overridden."""
    return Acrobot(build(AcrobotConfig, overrides, what="acrobot", ignore=("name",)), name="acrobot")


# The two-link acrobot of the sparse_rrt / PRACSYS code (Littlefield & Bekris; sparse_rrt's
# src/systems/two_link_acrobot.cpp), the system of the kinodynamic-planning literature around SST. Its
# closed form is the book's with these constants (its I1, I2 also enter as inertias about the centres
# of mass) and viscous friction 0.1 on both joints. Kept from the env, unlike sparse_rrt: RK4 with
# dt = 0.05 and 4 substeps (sparse_rrt: Euler steps of 0.02 s), exceeding a velocity bound is a
# failure (sparse_rrt clips the velocities), the obstacles and self collision. The noise is 20% of
# the limit, as for the book acrobot (docs/acrobot.md).
SPARSE_RRT = AcrobotConfig(i1=0.2, i2=1.0, b1=0.1, b2=0.1, max_vel1=6.0, max_vel2=6.0, tau_max=4.0, noise_std=0.8)


def make_acrobot_sparse_rrt(**overrides: Any) -> Acrobot:
    """The sparse_rrt / PRACSYS acrobot constants (``SPARSE_RRT``); any field can be overridden."""
    return Acrobot(build(AcrobotConfig, overrides, what="acrobot", base=SPARSE_RRT, ignore=("name",)),
                   name="acrobot_sparse_rrt")

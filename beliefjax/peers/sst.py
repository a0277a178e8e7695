"""OMPL's SST on the acrobot: the kinodynamic planner a roboticist would use today, as Table 1's peer.

SST (Stable Sparse RRT; Li, Littlefield & Bekris, "Asymptotically optimal sampling-based kinodynamic
planning", IJRR 2016) plans with the env's *noiseless* dynamics: it knows nothing of the torque
noise, so its plans are rolled out in the noisy env (``rollout_plan``) to see what ignoring the noise
costs, beside STANDARD and ROBUST. The problem handed to OMPL is the env's, piece by piece:

- **state space**: theta1 and theta2 as SO2 (wrapped, for OMPL's distance), the velocities as a
  real vector bounded by the env's velocity limits, and both angles *unwrapped* in a fourth component
  of weight 0 (invisible to the distance). Propagation starts from the unwrapped values, as the env
  keeps them, so the tree's trajectories are bit for bit those of the env's compiled action from the
  same start, and a plan replays exactly.
- **control space**: the torque box ``[-tau_max, tau_max]``.
- **propagation**: the env's own ``integrate`` (RK4, ``dt``, ``substeps``, float32), jitted once per
  ``AcrobotSST`` and evaluated once per env action. OMPL's propagation step is one env action
  (``dt * substeps`` = 0.2 s for the book acrobot); a control lasts an integer number of them, drawn
  by SST in ``[min_control_steps, max_control_steps]``.
- **validity**: the env's ``is_valid`` (obstacles, self collision, velocity bounds) after every RK4
  substep, as ``env.step`` tests it: a failing action leaves the state at the first invalid substep,
  OMPL's validity check of that state fails, and the control ends at the last valid action.
- **goal**: ``env.goal_distance(x) <= goal radius``, i.e. ``env.in_goal`` by the env's ``goal_metric``
  (the angle-wrapped state ball around the upright at rest, or the reference code's tip distance),
  sampled uniformly in that region for SST's goal bias.

What it does not model: the torque noise, and with it any notion of risk; SST's cost is OMPL's
default path length (the sum of the state-space distances between tree nodes), not the belief
planner's. ``docs/acrobot.md`` ("The SST peer") gives the install line and the measured figures.

Requires the ``peers`` extra: ``pip install -e ".[peers]"`` (``ompl==1.7.0``; the 2.0.x wheels'
Python bindings expose ``ompl.control.SST`` without a constructor).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import sys
import time
from collections.abc import Callable, Sequence
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from beliefjax.envs.acrobot import TIP_SCALE, Acrobot, AcrobotParams
from beliefjax.rollout import RolloutResult, rollout

INSTALL_HINT = 'pip install -e ".[peers]"  (ompl==1.7.0)'


def import_ompl() -> tuple[Any, Any, Any]:
    """``(ompl.base, ompl.control, ompl.util)``, or ImportError with the install line."""
    try:
        import ompl
    except ImportError as e:
        raise ImportError(f"beliefjax.peers.sst needs OMPL's Python bindings: {INSTALL_HINT}") from e
    # The ompl 1.7.0 wheel carries libompl twice: ompl.libs/libompl-<hash>.so.1.7.0, which its
    # extension modules link, and site-packages/libompl.so, which ompl.dll_loader loads with
    # RTLD_GLOBAL when ompl.util is imported. Two copies of the library's static objects crash the
    # interpreter at exit (a double free, even after a bare ``import ompl.util``). The extension
    # modules load their own copy without the loader, so it is skipped; once ompl.util is imported,
    # it is too late to change anything.
    if hasattr(ompl, "dll_loader") and "ompl.util" not in sys.modules:
        ompl.dll_loader = lambda lib, path: None
    from ompl import base as ob
    from ompl import control as oc
    from ompl import util as ou

    return ob, oc, ou


@dataclasses.dataclass(frozen=True)
class SSTConfig:
    """SST's settings. Radii are in OMPL's distance: ``|d theta1| + |d theta2| + velocity_weight *
    ||d velocity||`` (angles wrapped, rad; velocities rad/s), a compound space's weighted sum."""

    goal_bias: float = 0.05          # probability of sampling the goal region (OMPL's default)
    selection_radius: float = 0.2    # delta_BN: best-cost node within it is extended (OMPL's default)
    pruning_radius: float = 0.1      # delta_s: witness radius of the sparse tree (OMPL's default)
    # Control durations, in env actions (dt * substeps each); 1-5 actions = 0.2-1.0 s on the book
    # acrobot, the range of sparse_rrt's acrobot experiment (10-50 Euler steps of 0.02 s).
    min_control_steps: int = 1
    max_control_steps: int = 5
    velocity_weight: float = 0.25    # the velocity range (~60 rad/s) is ~10x the angles' (2 pi)
    stop_at_first_solution: bool = False  # end at the first solution instead of the time limit
    # The clock of the time limit and of every reported time: "wall" (time.perf_counter, as the belief
    # planner counts) or "process" (time.process_time: this process's CPU time, steadier on a shared
    # machine).
    clock: str = "wall"

    def __post_init__(self):
        def need(cond: bool, field: str, rule: str):
            if not cond:
                raise ValueError(f"sst: {field} = {getattr(self, field)!r} {rule}")

        need(0.0 <= self.goal_bias <= 1.0, "goal_bias", "must lie in [0, 1]")
        for f in ("selection_radius", "pruning_radius", "velocity_weight"):
            v = getattr(self, f)
            need(isinstance(v, (int, float)) and math.isfinite(v) and v > 0, f, "must be a positive number")
        for f in ("min_control_steps", "max_control_steps"):
            v = getattr(self, f)
            need(isinstance(v, int) and not isinstance(v, bool) and v >= 1, f, "must be an integer >= 1")
        need(self.min_control_steps <= self.max_control_steps, "max_control_steps",
             f"must be >= min_control_steps = {self.min_control_steps}")
        need(self.clock in _CLOCKS, "clock", f"must be one of {sorted(_CLOCKS)}")


_CLOCKS = {"wall": time.perf_counter, "process": time.process_time}


@dataclasses.dataclass
class SSTPlan:
    """One SST plan. ``actions`` (T, 1): one torque per env action, the controls expanded by their
    durations; ``states`` (T + 1, 4): the noiseless env trajectory from ``x0`` under them (angles
    unwrapped, as the env keeps them). Times are seconds on ``clock`` from the start of OMPL's solve;
    path lengths are the belief planner's measure, the summed Euclidean length of ``states`` step by
    step (rad and rad/s)."""

    solved: bool                          # an exact solution: the last state is in the goal
    actions: np.ndarray
    states: np.ndarray
    x0: np.ndarray
    seed: int
    time_limit: float
    planning_time: float                  # time spent in OMPL's solve (config.clock)
    cpu_time: float                       # this process's CPU time in OMPL's solve
    wall_time: float                      # wall time in OMPL's solve
    clock: str                            # the clock of the times: "wall" or "process"
    first_solution_time: float | None     # when the first tree state entered the goal
    final_solution_time: float | None     # when the returned (best) solution was found
    initial_path_length: float | None     # of the first solution
    initial_num_actions: int | None
    path_length: float | None             # of the returned solution
    goal_distance: float                  # env.goal_distance of the last state of ``states``
    propagations: int                     # env actions simulated by SST
    solutions: list[dict[str, float]]     # every improvement: time, OMPL cost
    replay_error: float                   # max |tree state - replayed state| at the control boundaries
    stop_reason: str                      # "first_solution" or "time_limit"
    action_duration: float                # seconds per env action (dt * substeps)

    @property
    def num_actions(self) -> int:
        return int(len(self.actions))

    @property
    def duration(self) -> float:
        """Seconds of motion the plan lasts."""
        return float(self.num_actions * self.action_duration)

    def stats(self) -> dict[str, Any]:
        """The plan as experiments/metrics.py's ``trial_record`` takes it (its TRIAL_FIELDS' names)."""
        return dict(solved=bool(self.solved), initial_solution_time=self.first_solution_time,
                    final_solution_time=self.final_solution_time, initial_path_length=self.initial_path_length,
                    final_path_length=self.path_length if self.solved else None,
                    path_length=self.path_length if self.solved else None, num_actions=self.num_actions,
                    initial_num_actions=self.initial_num_actions, duration=self.duration,
                    goal_distance=self.goal_distance, expansions=self.propagations, wall_time=self.wall_time,
                    cpu_time=self.cpu_time, clock=self.clock, time_limit=self.time_limit,
                    stop_reason=self.stop_reason, replay_error=self.replay_error)


def _path_length(states: np.ndarray) -> float:
    return float(np.sum(np.linalg.norm(np.diff(states.astype(np.float64), axis=0), axis=-1)))


def _so2(a: float) -> float:
    """An angle for OMPL's SO2 (within [-pi, pi]); one already inside is returned unchanged."""
    return a if -math.pi <= a <= math.pi else (a + math.pi) % (2 * math.pi) - math.pi


class AcrobotSST:
    """SST on one acrobot problem: the env, its params and a start state; ``plan(seed=...)`` plans.

    Build one per (env, params) and call ``plan`` per seed: the env's dynamics, validity and goal
    distance are compiled here once, outside any timed planning.
    """

    def __init__(self, env: Acrobot, params: AcrobotParams | None = None, config: SSTConfig | None = None,
                 x0: np.ndarray | None = None):
        if not isinstance(env, Acrobot):
            raise TypeError(f"AcrobotSST: env must be an acrobot, not {type(env).__name__}")
        self.ob, self.oc, self.ou = import_ompl()
        self.env = env
        self.params = env.default_params() if params is None else params
        self.config = SSTConfig() if config is None else config
        c = env.config
        self.action_duration = float(np.float32(c.dt) * c.substeps)
        self.x0 = np.zeros(4, np.float32) if x0 is None else np.asarray(x0, np.float32).reshape(4)
        self.tau_max = float(np.asarray(self.params.tau_max))
        self.goal_radius = float(np.asarray(self.params.goal.radius))
        self.max_vel = np.asarray(self.params.max_vel, np.float64)
        p = self.params

        # One env action from s under torque tau: (s_next (4), failed, goal_distance(s_next)). The
        # params are closed over (constants of the compiled function): a call costs about half of
        # one that passes the params pytree.
        def advance(z):
            s, failed = env.integrate(p, z[:4], z[4])
            return jnp.concatenate([s, jnp.stack([failed.astype(s.dtype), env.goal_distance(p, s)])])

        def check(s):
            return jnp.stack([env.is_valid(p, s).astype(s.dtype), env.goal_distance(p, s)])

        t = time.perf_counter()
        self._advance = jax.jit(advance)
        self._check = jax.jit(check)
        self._advance(np.zeros(5, np.float32)).block_until_ready()
        ok = np.asarray(self._check(self.x0))
        self.compile_time = time.perf_counter() - t
        if not ok[0]:
            raise ValueError(f"AcrobotSST: start state {self.x0.tolist()} is not valid in the env")

    # -- one plan ------------------------------------------------------------------------------
    def plan(self, *, seed: int, time_limit: float) -> SSTPlan:
        """Plan with SST for ``time_limit`` seconds on ``config.clock`` (or to the first solution if
        ``config.stop_at_first_solution``); the returned plan is the best solution found, or, if none,
        the path to the tree state closest to the goal (``solved`` False). ``seed >= 0`` seeds OMPL's
        random numbers (``ompl.util.RNG.setSeed(seed + 1)``: OMPL ignores 0); the search, though not
        its timing, is deterministic for a seed."""
        if not (isinstance(seed, int) and seed >= 0):
            raise ValueError(f"sst: seed = {seed!r} must be an integer >= 0")
        if not time_limit > 0:
            raise ValueError(f"sst: time_limit = {time_limit!r} must be positive")
        ou = self.ou
        previous_level = ou.getLogLevel()
        try:
            # OMPL reports an error when reseeding after any of its random generators exists; the
            # reseed still takes effect for every generator made after it, and everything of this
            # plan (samplers, SST, the goal's sampler) is made below.
            ou.setLogLevel(ou.LOG_NONE)
            ou.RNG.setSeed(seed + 1)
            ou.setLogLevel(ou.LOG_WARN)
            return self._plan(seed, float(time_limit))
        finally:
            ou.setLogLevel(previous_level)

    def _plan(self, seed: int, time_limit: float) -> SSTPlan:
        ob, oc = self.ob, self.oc
        cfg = self.config
        space = ob.CompoundStateSpace()
        space.addSubspace(ob.SO2StateSpace(), 1.0)          # theta1, wrapped
        space.addSubspace(ob.SO2StateSpace(), 1.0)          # theta2
        vel = ob.RealVectorStateSpace(2)
        vb = ob.RealVectorBounds(2)
        for i in range(2):
            vb.setLow(i, -float(self.max_vel[i]))
            vb.setHigh(i, float(self.max_vel[i]))
        vel.setBounds(vb)
        space.addSubspace(vel, cfg.velocity_weight)
        unwrapped = ob.RealVectorStateSpace(2)               # the angles unwrapped, outside the distance
        ub = ob.RealVectorBounds(2)
        ub.setLow(-1e6)
        ub.setHigh(1e6)
        unwrapped.setBounds(ub)
        space.addSubspace(unwrapped, 0.0)
        cspace = oc.RealVectorControlSpace(space, 1)
        cb = ob.RealVectorBounds(1)
        cb.setLow(-self.tau_max)
        cb.setHigh(self.tau_max)
        cspace.setBounds(cb)

        run = _Run(self)
        ss = oc.SimpleSetup(cspace)
        ss.setStateValidityChecker(ob.StateValidityCheckerFn(run.is_valid))
        ss.setStatePropagator(oc.StatePropagatorFn(run.propagate))
        si = ss.getSpaceInformation()
        si.setPropagationStepSize(self.action_duration)
        si.setMinMaxControlDuration(cfg.min_control_steps, cfg.max_control_steps)
        start = ob.State(space)
        x0 = self.x0.astype(np.float64)
        for i, v in enumerate((_so2(x0[0]), _so2(x0[1]), x0[2], x0[3], x0[0], x0[1])):
            start[i] = float(v)
        ss.setStartState(start)
        goal = _goal_class()(si, run)
        ss.setGoal(goal)
        try:
            planner = oc.SST(si)
        except TypeError as e:  # ompl 2.0.0 / 2.0.1: "no constructor defined"
            raise RuntimeError(f"this ompl's Python bindings cannot construct ompl.control.SST ({e}); "
                               f"{INSTALL_HINT}") from None
        planner.setGoalBias(cfg.goal_bias)
        planner.setSelectionRadius(cfg.selection_radius)
        planner.setPruningRadius(cfg.pruning_radius)
        ss.setPlanner(planner)
        pdef = ss.getProblemDefinition()
        pdef.setOptimizationObjective(ob.PathLengthOptimizationObjective(si))  # SST's default, said aloud
        pdef.setIntermediateSolutionCallback(ob.ReportIntermediateSolutionFn(run.on_solution))
        ss.setup()

        # Phase 1 ends at the first solution (or the limit), so that the first solution's path can be
        # read; phase 2, unless stop_at_first_solution, goes on growing the same tree to the limit.
        # planner.solve, not ss.solve: the problem definition keeps phase 1's solution through phase 2.
        clock = run.clock
        cpu, wall = time.process_time(), time.perf_counter()
        run.t0 = clock()
        planner.solve(ob.PlannerTerminationCondition(ob.PlannerTerminationConditionFn(
            lambda: run.first_time is not None or clock() - run.t0 >= time_limit)))
        planning_time = clock() - run.t0
        cpu_time, wall_time = time.process_time() - cpu, time.perf_counter() - wall
        initial_actions = initial_length = None
        if ss.haveExactSolutionPath():
            initial_actions, states, _ = self._read_path(ss.getSolutionPath())
            initial_length = _path_length(states)
        stop_reason = "first_solution" if run.first_time is not None else "time_limit"
        if run.first_time is not None and not cfg.stop_at_first_solution and planning_time < time_limit:
            cpu, wall = time.process_time(), time.perf_counter()
            run.t0 = clock() - planning_time  # solution times count time in solve only
            planner.solve(ob.PlannerTerminationCondition(ob.PlannerTerminationConditionFn(
                lambda: clock() - run.t0 >= time_limit)))
            planning_time = clock() - run.t0
            cpu_time += time.process_time() - cpu
            wall_time += time.perf_counter() - wall
            stop_reason = "time_limit"

        solved = bool(ss.haveExactSolutionPath())
        if solved or ss.haveSolutionPath():
            actions, states, replay_error = self._read_path(ss.getSolutionPath())
        else:
            actions, states, replay_error = np.zeros((0, 1), np.float32), self.x0[None].copy(), 0.0
        goal_distance = float(np.asarray(self._check(states[-1]))[1])
        final_time = run.solutions[-1]["time"] if (solved and run.solutions) else run.first_time
        return SSTPlan(
            solved=solved, actions=actions, states=states, x0=self.x0.copy(), seed=seed, time_limit=time_limit,
            planning_time=planning_time, cpu_time=cpu_time, wall_time=wall_time, clock=cfg.clock,
            first_solution_time=run.first_time,
            final_solution_time=final_time if solved else None,
            initial_path_length=initial_length,
            initial_num_actions=None if initial_actions is None else int(len(initial_actions)),
            path_length=_path_length(states) if solved else None, goal_distance=goal_distance,
            propagations=run.propagations, solutions=list(run.solutions), replay_error=replay_error,
            stop_reason=stop_reason, action_duration=self.action_duration)

    def _read_path(self, path) -> tuple[np.ndarray, np.ndarray, float]:
        """A PathControl as (actions (T, 1), states (T + 1, 4), replay error): its controls expanded
        to env actions, replayed from x0 through the same compiled env action."""
        torques, steps = [], []
        for i in range(path.getControlCount()):
            d = path.getControlDuration(i)
            k = int(round(d / self.action_duration))
            if k < 1 or abs(k * self.action_duration - d) > 1e-6 * max(1.0, d):
                raise RuntimeError(f"sst: control duration {d} is not a whole number of env actions "
                                   f"({self.action_duration} s)")
            torques.append(path.getControl(i)[0])
            steps.append(k)
        actions = np.repeat(np.asarray(torques, np.float32), steps).reshape(-1, 1)
        states = [self.x0.copy()]
        s = self.x0
        error = 0.0
        boundaries = np.cumsum(steps)
        for t, u in enumerate(actions[:, 0]):
            z = np.append(s, np.clip(u, -self.tau_max, self.tau_max)).astype(np.float32)
            s = np.asarray(self._advance(z))[:4]
            states.append(s.copy())
            j = int(np.searchsorted(boundaries, t + 1))
            if j < len(boundaries) and boundaries[j] == t + 1:  # a node of the tree: compare
                node = path.getState(j + 1)
                tree = np.array(_Run.key(node))
                error = max(error, float(np.max(np.abs(tree - s.astype(np.float64)))))
        return actions, np.asarray(states, np.float32), error


class _Run:
    """The callbacks of one plan: OMPL calls them for every action, state check and solution."""

    def __init__(self, sst: AcrobotSST):
        self.sst = sst
        self.propagations = 0
        self.first_time: float | None = None
        self.solutions: list[dict[str, float]] = []
        self.clock = _CLOCKS[sst.config.clock]
        self.t0 = self.clock()
        # (theta1, theta2 unwrapped, dtheta1, dtheta2) -> (valid, goal distance) of recently propagated
        # states, so that OMPL's validity and goal checks of them cost no second env call.
        self._known: dict[tuple[float, ...], tuple[bool, float]] = {}

    @staticmethod
    def key(state) -> tuple[float, float, float, float]:
        """The env's state (unwrapped angles) of an OMPL state."""
        v, a = state[2], state[3]
        return a[0], a[1], v[0], v[1]

    def propagate(self, start, control, duration, result):
        sst = self.sst
        tau = min(max(control[0], -sst.tau_max), sst.tau_max)
        z = np.array((*self.key(start), tau), np.float32)
        for _ in range(max(1, int(round(duration / sst.action_duration)))):  # OMPL passes one action
            out = np.asarray(sst._advance(z)).tolist()
            self.propagations += 1
            failed = out[4] > 0.5
            if failed:
                break
            z[:4] = out[:4]
        th1, th2, w1, w2 = out[0], out[1], out[2], out[3]
        result[0].value = _so2(th1)
        result[1].value = _so2(th2)
        v = result[2]
        v[0] = w1
        v[1] = w2
        a = result[3]
        a[0] = th1
        a[1] = th2
        if len(self._known) > 4096:
            self._known.clear()
        self._known[(th1, th2, w1, w2)] = (not failed, out[5])

    def lookup(self, state) -> tuple[bool, float]:
        k = self.key(state)
        hit = self._known.get(k)
        if hit is None:
            out = np.asarray(self.sst._check(np.array(k, np.float32))).tolist()
            hit = (out[0] > 0.5, out[1])
        return hit

    def is_valid(self, state) -> bool:
        return self.lookup(state)[0]

    def on_solution(self, planner, states, cost):
        self.solutions.append(dict(time=self.clock() - self.t0, cost=float(cost.value())))


@functools.cache
def _goal_class():
    ob, _, ou = import_ompl()

    class Goal(ob.GoalSampleableRegion):
        """``env.goal_distance(x) <= goal radius``, i.e. ``env.in_goal``; samples that region for SST's
        goal bias (``sample_offset``)."""

        def __init__(self, si, run: _Run):
            super().__init__(si)
            self.run = run
            self.radius = run.sst.goal_radius
            self.rng = ou.RNG()  # made after the plan's setSeed: deterministic
            # OMPL's test is distance < threshold, the env's distance <= radius.
            self.setThreshold(float(np.nextafter(self.radius, np.inf)))

        def distanceGoal(self, state):  # noqa: N802 (OMPL's names)
            # SST asks this of every state it adds to the tree, and only of those.
            d = self.run.lookup(state)[1]
            if d <= self.radius and self.run.first_time is None:
                self.run.first_time = self.run.clock() - self.run.t0
            return d

        def sampleGoal(self, state):  # noqa: N802
            d = self.sample_offset()
            state[0].value = _so2(math.pi + d[0])
            state[1].value = float(d[1])
            v = state[2]
            v[0] = float(d[2])
            v[1] = float(d[3])
            a = state[3]
            a[0] = math.pi + float(d[0])
            a[1] = float(d[1])

        def sample_offset(self) -> np.ndarray:
            return goal_offset(self.run.sst.env.config, self.radius, self.run.sst.max_vel, self.rng.uniform01,
                               self.rng.gaussian01)

        def maxSampleCount(self):  # noqa: N802
            return 1 << 30

    return Goal


def goal_offset(cfg, radius: float, max_vel: np.ndarray, uniform01: Callable[[], float],
                gaussian01: Callable[[], float]) -> np.ndarray:
    """A goal state's offset from (pi, 0, 0, 0), for SST's goal bias: uniform in the state ball
    (``goal_metric`` "state"), or ("tip") angles uniform among those whose unit-link tip lies within the
    radius (rejection from a box around the upright; the tip moves by about ``|2 a + b|`` link lengths
    there) and velocities uniform within the bounds and ``goal_max_velocity``."""
    if cfg.goal_metric != "tip":
        z = np.array([gaussian01() for _ in range(4)])
        return radius * uniform01() ** 0.25 * z / max(float(np.linalg.norm(z)), 1e-12)
    r = radius / TIP_SCALE  # in link lengths
    a = b = 0.0
    for _ in range(1000):
        a = (2 * uniform01() - 1) * r
        b = -2 * a + (2 * uniform01() - 1) * 2 * r
        tip = np.array([math.sin(math.pi + a) + math.sin(math.pi + a + b),
                        -math.cos(math.pi + a) - math.cos(math.pi + a + b)])
        if TIP_SCALE * float(np.linalg.norm(tip - np.array([0.0, 2.0]))) <= radius:
            break
    vmax = np.minimum(np.asarray(max_vel, np.float64), cfg.goal_max_velocity)
    return np.array([a, b, *[(2 * uniform01() - 1) * float(m) for m in vmax]])


def plan_sst(env: Acrobot, *, seed: int, time_limit: float, params: AcrobotParams | None = None,
             config: SSTConfig | None = None, x0: np.ndarray | None = None) -> SSTPlan:
    """One SST plan on the acrobot (builds an ``AcrobotSST``; for many seeds build it once)."""
    return AcrobotSST(env, params, config, x0).plan(seed=seed, time_limit=time_limit)


# --------------------------------------------------------------------------------------------------
# Rollouts in the noisy env
# --------------------------------------------------------------------------------------------------
def rollout_plan(env: Acrobot, actions: np.ndarray, *, key: jax.Array, num_rollouts: int = 25,
                 params: AcrobotParams | None = None) -> RolloutResult:
    """``num_rollouts`` executions of ``actions`` (T, 1) in the env's true, noisy ``step`` from its
    start distribution (``beliefjax.rollout.rollout``): *reached* is the env's angle-aware goal test
    (``env.in_goal``, upright either way round) on the final state of a valid rollout, with the goal's
    own radius, the region SST planned to."""
    params = env.default_params() if params is None else params
    return rollout(env, actions, key=key, num_rollouts=num_rollouts, params=params,
                   reach_radius=float(np.asarray(params.goal.radius)))


# --------------------------------------------------------------------------------------------------
# Trials: seeds, plans, rollouts, records
# --------------------------------------------------------------------------------------------------
def rollout_key(seed: int) -> jax.Array:
    """The rollout key of the trial with this seed: ``split(key(seed))[1]``, as
    ``beliefjax.pipeline.plan_and_rollout`` draws it for the belief planners, so that SST's plans meet
    the same noise as theirs."""
    return jax.random.split(jax.random.key(seed))[1]


@dataclasses.dataclass
class SSTTrial:
    """One trial: the plan of one seed and, if it is solved, its rollouts in the noisy env."""

    seed: int
    plan: SSTPlan
    rollout: RolloutResult | None


def run_trials(env: Acrobot, seeds: Sequence[int], *, time_limit: float, num_rollouts: int = 25,
               params: AcrobotParams | None = None, config: SSTConfig | None = None,
               progress: Callable[[SSTTrial], None] | None = None) -> list[SSTTrial]:
    """One SST plan per seed, each solved plan rolled out ``num_rollouts`` times in the noisy env with
    ``rollout_key(seed)``. ``progress`` is called with each trial as it finishes.

    A trial's record for experiments/metrics.py: ``trial_record(t.plan.stats(), t.rollout and
    t.rollout.stats(), algorithm="sst", ...)``; ``aggregate`` of those is Table 1's SST column.
    """
    params = env.default_params() if params is None else params
    sst = AcrobotSST(env, params, config)
    trials = []
    for seed in seeds:
        plan = sst.plan(seed=int(seed), time_limit=time_limit)
        ro = None
        if plan.solved:
            ro = rollout_plan(env, plan.actions, key=rollout_key(int(seed)), num_rollouts=num_rollouts, params=params)
        trial = SSTTrial(int(seed), plan, ro)
        trials.append(trial)
        if progress is not None:
            progress(trial)
    return trials

"""The adaptive hand: the MJCF in MJX, MJX against native MuJoCo, grasp, actions, failure, b_0, workspace.

MJX runs on this CPU far slower than native MuJoCo, so MJX work is compiled once (one module-scoped
fixture, a handful of vmapped grasps and steps) and the long behavioural checks run natively on the
same MJCF (after the agreement test has tied the two together).
"""

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
from beliefjax.envs.hand import HandConfig, convex_hull, fit_initial_belief, make_hand, native, workspace_from_positions
from beliefjax.envs.hand import layout as L
from beliefjax.envs.hand.env import _GRID, step_data
from mujoco import mjx

import beliefjax
from beliefjax.collect import CollectConfig, as_precision, collect

# MJX, in the precision collect runs the hand in (float64: Hand.collect_precision), against native MuJoCo
# (absolute, per quantity)
POS_TOL_MM = 0.05
LOAD_TOL = 1e-3
QPOS_TOL = 1e-3


@pytest.fixture(scope="module")
def hand():
    env = make_hand()
    return env, env.default_params()


def _vmapped(env):
    """A vmapped grasp, action step and observation, each jitted (compiled at first call)."""
    grasp = jax.jit(jax.vmap(env.grasp, in_axes=(None, 0, 0)))
    step = jax.jit(jax.vmap(lambda p, s, u, k: env.step(p, s, u, key=k), in_axes=(None, 0, 0, 0)))
    observe = jax.jit(jax.vmap(env.observe, in_axes=(None, 0)))
    return grasp, step, observe


@pytest.fixture(scope="module")
def mjx64(hand):
    """The hand's MJX in float64, as collect runs it: (grasp, step, observe) and the params. Compiled at
    first use, once for the module (the costly part of these tests); call them under ``jax.enable_x64``."""
    env, params = hand
    with jax.enable_x64(True):
        return _vmapped(env), as_precision(params, "float64")


def _starts(n, seed):
    rng = np.random.default_rng(seed)
    start = np.array([0.0, 118.0]) + rng.uniform(-2, 2, (n, 2))
    return start, 0.08 + 0.0007 * rng.standard_normal((n, 2))


def _native_reference(env, start, targets, controls_after):
    """The grasp and then a list of per-action controls, with plain ``mujoco.mj_step``."""
    m, lay = env.mj_model, env.layout
    d = mujoco.MjData(m)
    d.qpos[lay.obj_qadr[:2]] = start / 1000.0 - lay.obj_offset[:2]
    for c in L.grasp_schedule(np, lay, targets, *env.config.grasp_steps):
        d.ctrl[:] = c
        mujoco.mj_step(m, d)
    states = [(d.qpos.copy(), d.qvel.copy(), d.ctrl.copy())]
    for c in controls_after:
        d.ctrl[:] = c
        for _ in range(env.config.substeps):
            mujoco.mj_step(m, d)
        states.append((d.qpos.copy(), d.qvel.copy(), d.ctrl.copy()))
    return states


def test_mjcf_loads_in_mjx_with_capsule_contacts(hand):
    env, params = hand
    m = env.mj_model
    mx = mjx.put_model(m)  # raises NotImplementedError on unsupported geometry or features
    assert isinstance(params.model, mjx.Model) and mx.nq == m.nq == 8
    assert m.npair == 9 and m.nu == 3 and m.ntendon == 2
    colliding = set(m.pair_geom1) | set(m.pair_geom2)
    assert {int(m.geom_type[g]) for g in colliding} == {int(mujoco.mjtGeom.mjGEOM_CAPSULE)}
    for g in range(m.ngeom):  # nothing else collides
        assert g in colliding or (m.geom_contype[g] == 0 and m.geom_conaffinity[g] == 0)
    # the authors' T42 (hand frame, m): bases at x = -/+26 mm, 16.5 mm in front of the origin
    assert np.allclose(m.body("l_prox").pos, [-0.026, 0.0165, 0])
    assert np.allclose(m.body("r_prox").pos, [0.026, 0.0165, 0])
    assert np.linalg.norm(m.body("l_dist").pos) == pytest.approx(0.06255)
    assert m.jnt_stiffness[m.joint("l_prox").id] * 2 == pytest.approx(m.jnt_stiffness[m.joint("l_dist").id])
    assert np.allclose(m.wrap_prm[:2], [1.0, 0.7])  # the default distal share (theirs 0.5; docs/hand.md)
    assert np.allclose(m.jnt_range[m.joint("r_prox").id], [0, 3.0])
    assert np.allclose(m.jnt_range[m.joint("r_dist").id], [0, 1.57])
    assert m.body("l_prox").mass[0] == pytest.approx(0.1) and m.body("object").mass[0] == pytest.approx(0.1)
    assert np.allclose(m.pair_friction[:, 0], 1.16)
    assert m.geom_size[m.geom("object").id, 0] == pytest.approx(0.018)
    # the object's radius is a config value
    small = make_hand(object_radius=9.6).mj_model
    assert small.geom_size[small.geom("object").id, 0] == pytest.approx(0.0096)
    # so is the distal joint's moment arm on the tendon (theirs 0.5), in the model and in the layout
    share = make_hand(distal_tendon_ratio=0.8)
    assert np.allclose(share.mj_model.wrap_prm[:4], [1.0, 0.8, 1.0, 0.8])
    assert np.allclose(share.layout.ten_qpos[:, share.layout.finger_qadr], [[1.0, 0.8, 0, 0], [0, 0, 1.0, 0.8]])
    # a servo command of 0 is open: the fingers point sideways, away from each other
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    assert d.geom_xpos[m.geom("l_prox").id][0] < -0.026 < 0.026 < d.geom_xpos[m.geom("r_prox").id][0]
    assert env.collect_backends() == ("mjx", "native")


def test_mjx_matches_native_mj_step(hand, mjx64):
    """Grasp (350 physics steps) and two actions: float64 MJX against native ``mujoco.mj_step``. (In
    float32 MJX loses the object in the third of these grasps, at step 143 of the close, the left
    finger's impact; 7 of 128 grasps are lost: docs/hand.md, target 5.)"""
    env = hand[0]
    (grasp, step, observe), params = mjx64
    with jax.enable_x64(True):
        _grasp_and_steps_match_native(env, params, (grasp, step, observe))


def _grasp_and_steps_match_native(env, params, fns):
    grasp, step, observe = fns
    dt = jnp.float64
    start, targets = _starts(4, seed=1)
    # no servo noise: both sides see the same controls
    params0 = params.replace(servo_noise=jnp.zeros((), dt))
    s = grasp(params0, jnp.asarray(start, dt), jnp.asarray(targets, dt))
    u = jnp.asarray(np.tile([1.0, -1.0], (4, 1)), jnp.float32)
    keys = jax.random.split(jax.random.key(0), 4)
    s1, _ = step(params0, s, u, keys)
    s2, _ = step(params0, s1, u, keys)
    act = L.actuator_arrays(env.mj_model)
    for i in range(4):
        c0 = L.grasp_schedule(np, env.layout, targets[i], *env.config.grasp_steps)[-1]
        c1 = L.servo_targets(np, env.layout, params0.task(np), c0, np.array([1.0, -1.0]), 0.0)
        c2 = L.servo_targets(np, env.layout, params0.task(np), c1, np.array([1.0, -1.0]), 0.0)
        ref = _native_reference(env, start[i], targets[i], [c1, c2])
        for got, (qpos, qvel, ctrl) in zip((s, s1, s2), ref):
            np.testing.assert_allclose(np.asarray(got.qpos[i]), qpos, atol=QPOS_TOL)
            np.testing.assert_allclose(np.asarray(got.ctrl[i]), ctrl, atol=1e-6)
            x_ref = L.observe(np, env.layout, act, qpos, qvel, ctrl)
            x = np.asarray(observe(params0, got))[i]
            np.testing.assert_allclose(x[:2], x_ref[:2], atol=POS_TOL_MM)
            np.testing.assert_allclose(x[2:], x_ref[2:], atol=LOAD_TOL)
    # the actions did something: the object moved towards +x by millimetres
    assert np.all(np.asarray(observe(params0, s2))[:, 0] - np.asarray(observe(params0, s))[:, 0] > 1.0)


def test_load_formula_is_the_actuatorfrc_sensor(hand):
    env, params = hand
    (qpos, qvel, ctrl), x = env.grasps_native(params, 5, seed=2)
    m, d = env.mj_model, mujoco.MjData(env.mj_model)
    for i in range(5):
        d.qpos[:], d.qvel[:], d.ctrl[:] = qpos[i], qvel[i], ctrl[i] + np.r_[0.03, -0.02, 0.0]
        mujoco.mj_forward(m, d)
        x_i = L.observe(np, env.layout, L.actuator_arrays(m), qpos[i], qvel[i], d.ctrl)
        np.testing.assert_allclose(x_i[2:], d.sensordata[:2], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(x_i[:2], 1000 * d.xpos[m.body("object").id, :2], atol=1e-9)
    assert np.all(x[:, 2:] > 0.03)  # a grasp loads both servos


def test_grasp_holds_without_action(hand, mjx64):
    env, params = hand
    # MJX: a few steps of u = 0
    (grasp, step, observe), p64 = mjx64
    start, targets = _starts(4, seed=3)
    with jax.enable_x64(True):
        s = grasp(p64, jnp.asarray(start), jnp.asarray(targets))
        x0 = np.asarray(observe(p64, s))
        zero = jnp.zeros((4, 2), jnp.float32)
        for k in range(3):
            s, f = step(p64, s, zero, jax.random.split(jax.random.key(k), 4))
            assert not np.asarray(f).any()
        assert np.abs(np.asarray(observe(p64, s))[:, :2] - x0[:, :2]).max() < 0.5
    # native, same MJCF: 300 actions' worth (30 s) of holding still
    with env.native_sim() as sim:
        (qpos, qvel, ctrl), x0 = env.grasps_native(params, 8, seed=4, sim=sim)
        for _ in range(300 // 50):
            qpos, qvel = sim.run(qpos, qvel, ctrl[:, None], nstep=50 * env.config.substeps)
    act = L.actuator_arrays(env.mj_model)
    assert not L.failed(np, env.layout, act, params.task(np), qpos, qvel, ctrl).any()
    x1 = L.observe(np, env.layout, act, qpos, qvel, ctrl)
    # mm, over 30 s: the contacts creep (MuJoCo's soft contacts); 1.06 mm at most with the distal share 0.7
    assert np.abs(x1[:, :2] - x0[:, :2]).max() < 1.5
    assert np.abs(L.object_position_mm(np, env.layout, qpos)[:, 2]).max() < 1.0


def _apply(env, params, sim, state, g, n):
    qpos, qvel, ctrl = (a.copy() for a in state)
    p, act = params.task(np), L.actuator_arrays(env.mj_model)
    xs, fails = [L.observe(np, env.layout, act, qpos, qvel, ctrl)], []
    for _ in range(n):
        ctrl = L.servo_targets(np, env.layout, p, ctrl, np.broadcast_to(g, (len(qpos), 2)), 0.0)
        qpos, qvel = sim.run(qpos, qvel, ctrl[:, None], nstep=env.config.substeps)
        xs.append(L.observe(np, env.layout, act, qpos, qvel, ctrl))
        fails.append(L.failed(np, env.layout, act, p, qpos, qvel, ctrl))
    return np.array(xs), np.array(fails)


def test_start_grasp_is_the_authors(hand):
    """After the grasp the object sits at (0 +/- 1.5, 118-120) mm, spread about 1.4 mm per axis."""
    env, params = hand
    _, x = env.grasps_native(params, 64, seed=5)
    mean, sd = x[:, :2].mean(0), x[:, :2].std(0)
    assert abs(mean[0]) < 1.5 and 118.0 <= mean[1] <= 120.0, mean
    assert np.all((0.7 < sd) & (sd < 2.5)), sd
    assert np.all(x[:, 2:] > 1.0)  # both servos loaded


def test_action_signs_and_ratios(hand):
    """From 8 grasps, 4 steps of each action: (1,-1) and (-1,1) move sideways and mirror each other;
    a single servo moves about half as far; squeezing or opening both barely moves the object sideways;
    a tightened servo carries more load."""
    env, params = hand
    with env.native_sim() as sim:
        state, _ = env.grasps_native(params, 8, seed=6, sim=sim)
        d = {}
        for g in _GRID:
            xs, fails = _apply(env, params, sim, state, g, 4)
            assert not fails.any(), f"action {g} dropped the object within 4 steps"
            d[tuple(int(v) for v in g)] = (xs[-1] - xs[0]) / 4  # (8, 4) per step
    side = d[(1, -1)][:, 0]
    assert np.all(side > 0.5)  # mm per step at lam = 0.0005
    np.testing.assert_allclose(d[(-1, 1)][:, 0], -side, rtol=0.15)
    for g in ((1, 0), (0, -1), (-1, 0), (0, 1)):
        ratio = d[g][:, 0] / side
        assert np.all(np.sign(ratio) == g[0] - g[1]), (g, ratio)
        assert np.all((0.35 < np.abs(ratio)) & (np.abs(ratio) < 0.65)), (g, ratio)
    for g in ((1, 1), (-1, -1)):
        assert np.all(np.abs(d[g][:, :2]).max(1) < 0.2 * side), (g, d[g][:, :2])
    for g, v in d.items():
        for k in (0, 1):
            if g[k]:
                assert np.all(np.sign(v[:, 2 + k]) == g[k]), (g, v[:, 2:])


def test_open_loop_arc_follows_the_authors(hand):
    """Repeating (1, -1) from the nominal grasp passes within 10 mm of the authors' arc."""
    from experiments.hand.fidelity import THEIR_ARC, _polyline_distance

    env, params = hand
    nominal = params.replace(start_jitter=params.start_jitter * 0, grasp_target_std=params.grasp_target_std * 0)
    with env.native_sim() as sim:
        state, _ = env.grasps_native(nominal, 1, seed=0, sim=sim)
        xs, fails = _apply(env, params, sim, state, np.array([1.0, -1.0]), 70)
    arc = xs[:, 0, :2][np.r_[True, ~fails[:, 0]]]
    assert _polyline_distance(THEIR_ARC, arc).max() < 10.0


def test_failure_rule_is_the_authors(hand):
    """Their rule on constructed states: fallen 0.1 m, both proximal joints past 1.5 rad, one past 2.5 rad,
    a servo command outside (0.003, 0.7); ours: a non-finite state."""
    env, params = hand
    (qpos, qvel, ctrl), _ = env.grasps_native(params, 1, seed=7)
    lay, act, p = env.layout, L.actuator_arrays(env.mj_model), params.task(np)

    def fails(q=None, c=None, v=None):
        return bool(L.failed(np, lay, act, p, qpos[0] if q is None else q, qvel[0] if v is None else v,
                             ctrl[0] if c is None else c))

    assert not fails()
    q = qpos[0].copy()
    q[lay.obj_qadr[2]] = -0.101
    assert fails(q=q)
    q[lay.obj_qadr[2]] = -0.09
    assert not fails(q=q)
    prox = lay.finger_qadr[[0, 2]]
    for angles, expect in (((1.55, 1.45), False), ((1.55, 1.55), True), ((2.55, 0.5), True), ((2.45, 0.5), False)):
        q = qpos[0].copy()
        q[prox] = angles
        assert fails(q=q) == expect, angles
    for cmd, expect in (((0.002, 0.08), True), ((0.08, 0.71), True), ((0.004, 0.3), False), ((0.08, 0.65), True)):
        c = ctrl[0].copy()
        c[list(lay.servo_ids)] = cmd
        assert fails(c=c) == expect, cmd
    v = qvel[0].copy()
    v[0] = np.nan
    assert fails(v=v)


def test_opening_both_fingers_drops_the_object(hand, mjx64):
    env, params = hand
    fast = params.replace(lam=jnp.asarray(0.01))  # open in a few steps (the rule also fails a command < 0.003)
    with env.native_sim() as sim:
        state, _ = env.grasps_native(params, 4, seed=8, sim=sim)
        xs, fails = _apply(env, fast, sim, state, np.array([-1.0, -1.0]), 12)
    assert fails.any(0).all()
    # MJX flags the same failure
    (grasp, step, observe), p64 = mjx64
    start, targets = _starts(4, seed=9)
    with jax.enable_x64(True):
        s = grasp(p64, jnp.asarray(start), jnp.asarray(targets))
        opened = jnp.full((4, 2), -1.0, jnp.float32)
        failed = np.zeros(4, bool)
        fast64 = p64.replace(lam=jnp.asarray(0.01, jnp.float64))
        for k in range(12):
            s, f = step(fast64, s, opened, jax.random.split(jax.random.key(10 + k), 4))
            failed |= np.asarray(f)
    assert failed.all()


def _mjx_and_native_qpos(env, ctrl, precision="float32"):
    m = env.mj_model
    with jax.enable_x64(precision == "float64"):
        mx = mjx.put_model(m, impl="jax")

        def body(d, c):
            d = mjx.step(mx, d.replace(ctrl=c))
            return d, d.qpos

        a = np.asarray(jax.jit(lambda c: jax.lax.scan(body, step_data(mx), c)[1])(jnp.asarray(ctrl, precision)))
    d, b = mujoco.MjData(m), []
    for c in ctrl:
        d.ctrl[:] = c
        mujoco.mj_step(m, d)
        b.append(d.qpos.copy())
    return a, np.array(b)


def test_mjx_matches_native_on_fast_close_open_and_drop(hand):
    """Both servos close to 0.3 within 0.1 s on the supported object (the fingers strike it and grip it),
    the support lets go, and the servos open within 0.05 s: the object falls out of the plane. Float64
    MJX, in which collect runs the hand, keeps qpos within 1e-3 of native MuJoCo all the way (5.7e-5
    measured: target 5; in float32 rounding reaches 7.4e-3, the fingers' strike and then the dropped
    object's slide: the fidelity table)."""
    from experiments.hand.fidelity import fast_close_open

    env = hand[0]
    ctrl = fast_close_open(env.layout, env.mj_model.nu, 0.3)
    a, b = _mjx_and_native_qpos(env, ctrl, "float64")
    tol = QPOS_TOL
    z = 1000 * (b[:, env.layout.obj_qadr[2]] + env.layout.obj_offset[2])
    assert np.abs(z[:150]).max() < 1.0 and z[-1] < -100  # held while closed, then dropped
    np.testing.assert_allclose(a, b, atol=tol)


def test_fast_hard_squeeze_is_not_chaotic(hand):
    """Both servos close to 0.5 or 0.7 within 0.1 s: the distal joints strike their limit around the
    object. With the object's spin damped, a 1e-7 m offset of the object changes no qpos by more than
    1e-4 (with the spin nearly free it was amplified to 6e-3, more than float32 MJX can follow)."""
    from experiments.hand.fidelity import fast_close_open

    env, _ = hand
    m, lay = env.mj_model, env.layout
    for peak in (0.5, 0.7):
        ctrl = fast_close_open(lay, m.nu, peak)[:200]  # closing, holding and opening; then it falls
        runs = []
        for offset in (0.0, 1e-7):
            d = mujoco.MjData(m)
            d.qpos[lay.obj_qadr[0]] += offset
            q = []
            for c in ctrl:
                d.ctrl[:] = c
                mujoco.mj_step(m, d)
                q.append(d.qpos.copy())
            runs.append(np.array(q))
        assert np.abs(runs[0] - runs[1]).max() < 1e-4, peak


def test_their_rollouts_decode_actions_from_loads(tmp_path):
    """experiments/hand/their_rollouts.py reads the action of each row from the change of the loads
    (200 x command, their step 0.00015) and skips rows whose loads did not move by a whole step."""
    import pickle

    from experiments.hand.their_rollouts import load_rollouts, motion_per_action

    rows = [(0.0, 118.0, 16.0, 16.0), (0.3, 117.9, 16.03, 15.97), (0.6, 117.8, 16.06, 15.94),
            (0.61, 117.78, 16.09, 15.97), (0.61, 117.78, 16.09, 15.97)]
    run = np.concatenate([np.array(rows), np.zeros((len(rows), 4))], axis=1)
    with open(tmp_path / "x_goal0_run0_plan.pkl", "wb") as f:
        pickle.dump([run, np.zeros((3, 4))], f, protocol=2)
    runs = load_rollouts([str(tmp_path)])
    assert len(runs) == 1  # the (3, 4) array is not a rollout
    mo = motion_per_action(runs)
    assert sorted(mo) == [(1, -1), (1, 1)]
    np.testing.assert_allclose(mo[(1, -1)], [[0.3, -0.1], [0.3, -0.1]], atol=1e-9)
    np.testing.assert_allclose(mo[(1, 1)], [[0.01, -0.02]], atol=1e-9)


def test_native_flags_unstable_steps(hand, tmp_path, monkeypatch):
    """A timestep far too long for this model makes grasps blow up; MuJoCo resets those, and the
    native backend must report them instead of passing the reset state on."""
    from beliefjax.envs.hand import native

    monkeypatch.chdir(tmp_path)  # MuJoCo logs its warnings to MUJOCO_LOG.TXT in the working directory
    env, params = hand
    from beliefjax import mjcf

    m = mujoco.MjModel.from_xml_path(str(mjcf.path("adaptive_hand.xml")))
    m.opt.timestep = 0.08  # 0.05 blew up grasps with the distal share 0.5; with 0.7 it takes 0.08 (4 of these 8)
    m.opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
    start, targets = _starts(8, seed=12)
    targets[:4] = 0.6  # hard closes
    with native.NativeSim(m, 2) as sim:
        qpos = np.tile(m.qpos0, (8, 1))
        qpos[:, env.layout.obj_qadr[:2]] = start / 1000.0 - env.layout.obj_offset[:2]
        sched = L.grasp_schedule(np, env.layout, targets, *env.config.grasp_steps)
        q, v, stable = sim.run_checked(qpos, np.zeros((8, m.nv)), sched, nstep=sched.shape[1])
    assert (~stable).sum() > 0
    np.testing.assert_array_equal(q[~stable], qpos[~stable])  # kept from before, not the reset state
    assert np.all(np.isfinite(q))


def test_initial_belief_matches_a_refit(hand):
    """b_0 in the config is the Gaussian of grasps: refit from 400 fresh grasps (another seed)."""
    env, params = hand
    mean, cov, held = fit_initial_belief(env, params, num_grasps=400, seed=11)
    assert held == 1.0
    m0, c0 = np.asarray(params.b0_mean, np.float64), np.asarray(params.b0_cov, np.float64)
    se = np.sqrt(np.diag(c0) / 400)
    assert np.all(np.abs(mean - m0) < 5 * se), (mean, m0, se)
    # variances agree to the sampling error of a variance (sqrt(2/n) relative), loosely
    np.testing.assert_allclose(np.diag(cov), np.diag(c0), rtol=5 * np.sqrt(2 / 400))
    b = env.initial_belief(params, 20000, key=jax.random.key(0))
    p = np.asarray(b.particles, np.float64)
    assert np.all(np.abs(p.mean(0) - m0) < 5 * np.sqrt(np.diag(c0) / 20000))
    sd = np.sqrt(np.diag(c0))
    assert np.all(np.abs(np.cov(p, rowvar=False) - c0) < 5 * np.outer(sd, sd) / np.sqrt(20000))


def test_workspace_occupancy_and_hull():
    rng = np.random.default_rng(0)
    pts = rng.uniform([-10, 70], [10, 80], (5000, 2))
    ws = workspace_from_positions(pts, cell=1.0, min_count=1)
    inside = jax.vmap(ws.contains)(jnp.asarray([[0.0, 75.0], [9.5, 79.5], [-9.5, 70.5]], jnp.float32))
    outside = jax.vmap(ws.contains)(jnp.asarray([[0.0, 85.0], [12.0, 75.0], [-30.0, 0.0]], jnp.float32))
    assert np.asarray(inside).all() and not np.asarray(outside).any()
    assert 190 <= ws.area <= 210
    hull = convex_hull(pts)
    assert hull.min(0) == pytest.approx([-10, 70], abs=0.1) and hull.max(0) == pytest.approx([10, 80], abs=0.1)
    with pytest.raises(ValueError, match="positions"):
        workspace_from_positions(np.zeros((0, 2)))
    env = make_hand()
    params = env.default_params().replace(workspace=ws)
    assert bool(env.is_valid(params, jnp.array([0.0, 75.0, 1.5, 1.5])))
    assert not bool(env.is_valid(params, jnp.array([0.0, 85.0, 1.5, 1.5])))


def test_hydra_config_is_the_default_config():
    from beliefjax.config import compose, env_from_config

    env = env_from_config(compose("collect", ["env=hand", "out=x"]).env)
    assert env.config == HandConfig()


def test_dominance_weights_the_loads():
    assert make_hand().dominance_scale == (1.0, 1.0, 50.0, 50.0)
    assert make_hand(dominance_load_scale=0.0).dominance_scale == (1.0, 1.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="dominance_load_scale"):
        make_hand(dominance_load_scale=-1.0)


def test_config_errors_name_the_field():
    with pytest.raises(ValueError, match="unknown hand config field.*lamda"):
        beliefjax.make("hand", lamda=0.1)
    with pytest.raises(ValueError, match="substeps"):
        make_hand(substeps=0)
    for bad in (0.0, -0.5, 3.0, "half"):
        with pytest.raises(ValueError, match="distal_tendon_ratio"):
            make_hand(distal_tendon_ratio=bad)
    with pytest.raises(ValueError, match="b0_cov"):
        HandConfig(b0_cov=((1.0, 2.0, 0, 0), (2.0, 1.0, 0, 0), (0, 0, 1, 0), (0, 0, 0, 1)))
    with pytest.raises(FileNotFoundError, match="no_such.xml"):
        make_hand(model_file="no_such.xml")
    with pytest.raises(ValueError, match="backend 'jax' is not offered by env 'hand'"):
        collect(make_hand(), "/nonexistent/never", CollectConfig(backend="jax"), progress=False)


def test_centred_squeeze_rolls_off_the_tips_unless_the_spin_is_blocked(tmp_path):
    """docs/hand.md, "Why the centre is shallow": offset by 10 actions (1, -1), a squeeze makes the object
    roll off the default hand's capsule tips (a jump of more than 1 mm in x in one action) and land on the
    lower arch; with the object's spin joint removed the same squeeze goes straight down."""
    from experiments.hand.centre_squeeze import offset, variant

    for name, snaps in (("default", True), ("no_spin", False)):
        path, overrides = variant(name, tmp_path)
        env = make_hand(model_file=str(path), **overrides)
        task = env.default_params().task(np)
        with env.native_sim() as sim:
            s = native.grasp(sim, env.layout, env.config.grasp_steps, np.array([[0.0, 118.0]]),
                             np.array([[0.08, 0.08]]))
            s = offset(env, task, sim, s, 10)
            xs, fails = _apply(env, env.default_params(), sim, s, np.array([1.0, 1.0]), 200)
        x = xs[:, 0, :2][np.r_[True, ~fails[:, 0]]]
        jumped = np.abs(np.diff(x[:, 0])) > 1.0
        assert jumped.any() == snaps, (name, x[::20])
        if snaps:
            assert x[-1, 0] > 30 and x[-1, 1] < 100, x[-1]  # on the lower arch
        else:
            assert abs(x[-1, 0] - x[0, 0]) < 5 and x[-1, 1] < x[0, 1] - 5, (x[0], x[-1])


def test_pads_variant_grasps_as_the_authors_and_follows_their_arc():
    """models/adaptive_hand_pads.xml (two-capsule distal pads): the start grasp and the (1, -1) arc stay
    within the authors' targets, at their distal share 0.5 too."""
    from experiments.hand.fidelity import THEIR_ARC, _polyline_distance

    for share in (0.7, 0.5):
        env = make_hand(model_file="adaptive_hand_pads.xml", distal_tendon_ratio=share)
        params = env.default_params()
        assert env.mj_model.ngeom == make_hand().mj_model.ngeom + 2
        _, x = env.grasps_native(params, 32, seed=5)
        mean, sd = x[:, :2].mean(0), x[:, :2].std(0)
        assert abs(mean[0]) < 1.5 and 118.0 <= mean[1] <= 120.0, (share, mean)
        assert np.all((0.7 < sd) & (sd < 2.5)), (share, sd)
        nominal = params.replace(start_jitter=params.start_jitter * 0, grasp_target_std=params.grasp_target_std * 0)
        with env.native_sim() as sim:
            state, _ = env.grasps_native(nominal, 1, seed=0, sim=sim)
            xs, fails = _apply(env, params, sim, state, np.array([1.0, -1.0]), 70)
        arc = xs[:, 0, :2][np.r_[True, ~fails[:, 0]]]
        assert _polyline_distance(THEIR_ARC, arc).max() < 10.0, share

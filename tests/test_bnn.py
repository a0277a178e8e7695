"""MC-dropout and ensemble BNNs: sample spread vs predict's variance, member assignment, batching, checkpoints."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from beliefjax.models import ModelInputError, fit_bnn, fit_ensemble, load, save
from beliefjax.types import TransitionBatch


def make_batch(n=4000, seed=0):
    rng = np.random.default_rng(seed)
    x = rng.uniform(-1, 1, (n, 2)).astype(np.float32)
    u = rng.choice([-1.0, 0.0, 1.0], size=(n, 2)).astype(np.float32)
    noise = np.where(x[:, :1] > 0, 0.05, 0.01)
    x_next = (x + 0.1 * u + 0.05 * np.sin(3 * x[:, ::-1]) + noise * rng.normal(size=(n, 2))).astype(np.float32)
    return TransitionBatch(x=x, u=u, x_next=x_next, failed=np.zeros(n, bool), episode=np.arange(n) // 20,
                           step=(np.arange(n) % 20).astype(np.int32))


TRAIN = dict(max_epochs=3, steps_per_epoch=150, batch_size=128, learning_rate=3e-3, patience=3)


@pytest.fixture(scope="module")
def dropout_model():
    return fit_bnn(make_batch(), dict(hidden=[32, 32], dropout=0.2, num_moment_samples=4000, train=TRAIN),
                   key=jax.random.key(0), progress=False)


@pytest.fixture(scope="module")
def ensemble_model():
    return fit_ensemble(make_batch(seed=1), dict(hidden=[32, 32], members=4, train=TRAIN), key=jax.random.key(1),
                        progress=False)


def test_training_improves_heldout_loss(dropout_model, ensemble_model):
    for _, _, info in (dropout_model, ensemble_model):
        h = info["history"]
        assert h["best_val_loss"] < h["val_loss_init"] - 0.5, h


def test_dropout_sample_spread_matches_predict(dropout_model):
    model, params, _ = dropout_model
    x, u = jnp.asarray([0.3, -0.2]), jnp.asarray([1.0, 0.0])
    n = 8000
    s = np.asarray(jax.jit(model.sample_particles)(params, jnp.broadcast_to(x, (n, 2)), u, key=jax.random.key(2)))
    mean, var = (np.asarray(a) for a in jax.jit(model.predict)(params, x, u))
    # Fresh masks per particle: the spread includes the dropout (epistemic) part, not only the noise head.
    _, lv0 = model.head(params.net, params.norm.inputs(x, u), None)
    noise = np.exp(np.asarray(lv0 + params.log_var_scale)) * np.asarray(params.norm.out_std) ** 2
    assert np.all(var > 1.05 * noise)
    assert np.all(np.abs(s.mean(0) - mean) < 5 * np.sqrt(var / n))
    assert np.all(np.abs(s.var(0) / var - 1) < 6 * np.sqrt(2 / n) + 0.03)  # + predict's own MC error


def test_ensemble_sample_spread_and_members(ensemble_model):
    model, params, _ = ensemble_model
    e = model.members
    x, u = jnp.asarray([-0.4, 0.5]), jnp.asarray([0.0, -1.0])
    n = 4000 * e + 3  # not a multiple of E
    s = np.asarray(jax.jit(model.sample_particles)(params, jnp.broadcast_to(x, (n, 2)), u, key=jax.random.key(3)))
    mean, var = (np.asarray(a) for a in model.predict(params, x, u))
    assert np.all(np.abs(s.var(0) / var - 1) < 6 * np.sqrt(2 / n))
    assert np.all(np.abs(s.mean(0) - mean) < 5 * np.sqrt(var / n))
    # Particle i follows member i mod E.
    mu, lv = model.member_heads(params, params.norm.inputs(x, u))
    mu_next, var_next = params.norm.next_state(x, mu, jnp.exp(lv))
    mu_next, var_next = np.asarray(mu_next), np.asarray(var_next)
    assert np.ptp(mu_next, axis=0).max() > 10 * np.sqrt(var_next.max() / (n // e))  # members differ visibly
    for j in range(e):
        grp = s[np.arange(n) % e == j]
        assert np.all(np.abs(grp.mean(0) - mu_next[j]) < 5 * np.sqrt(var_next[j] / len(grp)))
        assert np.all(np.abs(grp.var(0) / var_next[j] - 1) < 6 * np.sqrt(2 / len(grp)))
    # sample_next with particle=i uses the same member as sample_particles.
    one = jax.jit(lambda k, i: model.sample_next(params, x, u, key=k, particle=i))
    draws = np.stack([np.asarray(jax.vmap(lambda k, i=i: one(k, i))(jax.random.split(jax.random.key(i), 2000)))
                      for i in range(e)])
    for j in range(e):
        assert np.all(np.abs(draws[j].mean(0) - mu_next[j]) < 5 * np.sqrt(var_next[j] / 2000))


@pytest.mark.parametrize("which", ["dropout", "ensemble"])
def test_batched_beliefs_and_checkpoint(which, dropout_model, ensemble_model, tmp_path):
    model, params, _ = dropout_model if which == "dropout" else ensemble_model
    rng = np.random.default_rng(4)
    parts = jnp.asarray(rng.uniform(-0.5, 0.5, (3, 10, 2)), jnp.float32)
    u = jnp.asarray([[1.0, 0.0], [0.0, 1.0], [-1.0, -1.0]])
    keys = jax.random.split(jax.random.key(5), 3)
    many = jax.jit(jax.vmap(lambda p, a, k: model.sample_particles(params, p, a, key=k)))(parts, u, keys)
    for b in range(3):
        np.testing.assert_allclose(np.asarray(many[b]), np.asarray(model.sample_particles(params, parts[b], u[b],
                                                                                          key=keys[b])), rtol=1e-5)
    path = save(tmp_path / "m.msgpack", model, params)
    m2, p2 = load(path, expected=model.model_type)
    assert m2 == model
    a = jax.jit(jax.vmap(model.predict, in_axes=(None, 0, 0)))(params, parts[0], jnp.broadcast_to(u[0], (10, 2)))
    b2 = jax.jit(jax.vmap(m2.predict, in_axes=(None, 0, 0)))(p2, parts[0], jnp.broadcast_to(u[0], (10, 2)))
    for v, w in zip(a, b2):
        np.testing.assert_array_equal(np.asarray(v), np.asarray(w))
    np.testing.assert_array_equal(np.asarray(m2.sample_particles(p2, parts[0], u[0], key=keys[0])),
                                  np.asarray(model.sample_particles(params, parts[0], u[0], key=keys[0])))
    other = "ensemble" if which == "dropout" else "gp"
    with pytest.raises(ValueError, match=f"expected {other}"):
        load(path, expected=other)


def test_fit_var_scale_recovers_known_factor():
    from beliefjax.models.bnn import fit_var_scale

    rng = np.random.default_rng(7)
    n = 20000
    spread = rng.uniform(0.5, 2.0, (n, 2))  # per-row head variance
    mu = 0.3 * rng.normal(size=(8, n, 2))  # masks/members disagree: Var[mu] = 0.09
    y = mu.mean(0) + np.sqrt(np.array([2.5, 0.4]) * spread + mu.var(0)) * rng.normal(size=(n, 2))
    c = np.exp(fit_var_scale(mu, np.log(spread)[None].repeat(8, 0), y))
    np.testing.assert_allclose(c, [2.5, 0.4], rtol=0.05)


def test_dropout_masks_rate_and_independence():
    from beliefjax.models.training import dropout_keep, dropout_seed

    seeds = dropout_seed(jax.random.key(0), (2000,))
    keep = np.asarray(dropout_keep(seeds, 1, 200, 0.2))
    n = keep.size
    assert abs(keep.mean() - 0.8) < 5 * np.sqrt(0.16 / n)
    # Masks of different particles and different layers are uncorrelated.
    other = np.asarray(dropout_keep(seeds, 0, 200, 0.2))
    for a, b in ((keep[:-1], keep[1:]), (keep, other), (keep[:, :-1], keep[:, 1:])):
        agree = np.mean(a == b)
        assert abs(agree - (0.8**2 + 0.2**2)) < 5 * np.sqrt(0.68 * 0.32 / a.size)


def test_bnn_bad_input():
    b = make_batch(n=200)
    with pytest.raises(ModelInputError, match="field 'x' has shape \\(200, 2, 1\\), expected \\(N, n\\)"):
        fit_bnn(b.replace(x=b.x[..., None]), key=jax.random.key(0))
    xn = b.x_next.copy()
    xn[[1, 2]] = np.nan
    with pytest.raises(ModelInputError, match="2 of 200 rows have NaN or inf in field 'x_next'"):
        fit_ensemble(b.replace(x_next=xn), key=jax.random.key(0))
    with pytest.raises(ModelInputError, match="dropout"):
        fit_bnn(b, dict(dropout=1.5), key=jax.random.key(0))


def random_walk_batch(episodes=400, length=40, sd=0.02, seed=0):
    """x' = x + 0.05 u + N(0, sd^2): the one-step noise accumulates over steps exactly as a model's does."""
    rng = np.random.default_rng(seed)
    u = rng.choice([-1.0, 0.0, 1.0], size=(episodes, length, 2))
    x = np.zeros((episodes, length + 1, 2))
    x[:, 0] = rng.uniform(-1, 1, (episodes, 2))
    for t in range(length):
        x[:, t + 1] = x[:, t] + 0.05 * u[:, t] + sd * rng.normal(size=(episodes, 2))
    n = episodes * length
    return TransitionBatch(x=x[:, :-1].reshape(n, 2).astype(np.float32), u=u.reshape(n, 2).astype(np.float32),
                           x_next=x[:, 1:].reshape(n, 2).astype(np.float32), failed=np.zeros(n, bool),
                           episode=np.repeat(np.arange(episodes), length),
                           step=np.tile(np.arange(length), episodes).astype(np.int32))


def test_horizon_scale_recovers_a_known_noise_factor():
    from beliefjax.models.bnn import fit_horizon_scale, horizon_segments

    batch = random_walk_batch(episodes=300, length=20)
    model, params, info = fit_bnn(batch, dict(hidden=[32, 32], dropout=0.0, train=TRAIN, horizon=10),
                                  key=jax.random.key(2), progress=False)
    # the one-step noise is calibrated and independent per step, so the horizon keeps it (factor 1)
    rep = info["horizon_calibration"]
    assert rep["horizon"] == 10 and rep["segments"] > 100 and rep["noise_sd_factor"] in (0.7, 1.0, 1.5), rep
    # a model whose one-step noise is twice too wide is narrowed by about half over the horizon
    wide = params.replace(log_var_scale=params.log_var_scale + np.log(4.0), sample_log_scale=None)
    fitted, rep2 = fit_horizon_scale(model, wide, batch, 10, key=jax.random.key(3))
    assert rep2["noise_sd_factor"] in (0.35, 0.5, 0.7) and rep2["noise_sd_factor"] < rep["noise_sd_factor"], rep2
    # only sampling sees the factor; the one-step moments stay those of the noise head
    x, u = jnp.zeros((1, 2)), jnp.ones((1, 2))
    np.testing.assert_array_equal(np.asarray(model.predict(fitted, x[0], u[0])[1]),
                                  np.asarray(model.predict(wide, x[0], u[0])[1]))
    def spread(p):
        return float(jnp.std(model.sample_particles(p, jnp.zeros((4000, 2)), u[0], key=jax.random.key(4))))

    np.testing.assert_allclose(spread(fitted) / spread(wide), rep2["noise_sd_factor"], rtol=0.1)
    # windows never cross an episode's end or a failure
    b = random_walk_batch(episodes=3, length=10)
    x0, uu, y = horizon_segments(b, 10, 100)
    assert len(x0) == 3 and uu.shape == (3, 10, 2) and y.shape == (3, 10, 2)
    np.testing.assert_array_equal(y[:, :-1], np.stack([b.x[1:10], b.x[11:20], b.x[21:30]]))
    b.failed[14] = True  # the second episode's step 4 failed: its window is no longer whole
    assert len(horizon_segments(b, 10, 100)[0]) == 2 and len(horizon_segments(b, 5, 100)[0]) == 2 * 6 + 1
    with pytest.raises(ModelInputError, match="no window of 11 steps"):
        fit_horizon_scale(model, params, b, 11, key=jax.random.key(5))
    with pytest.raises(ModelInputError, match="horizon = -1"):
        fit_bnn(batch, dict(horizon=-1), key=jax.random.key(0), progress=False)


def _noiseless(params):
    """The params with the sampled noise switched off (sd factor 0), so a sample is the network's mean."""
    return params.replace(sample_log_scale=jnp.full(params.log_var_scale.shape, -jnp.inf))


def test_trajectory_sampling_keeps_a_mask_per_particle(dropout_model):
    """sampling="trajectory": particle i's dropout mask does not change with the step's key (PETS), and
    differs between particles; "step" draws a new mask per key; "mean" uses no mask at all."""
    model, params, _ = dropout_model
    quiet = _noiseless(params)
    x, u = jnp.array([0.3, -0.2]), jnp.array([1.0, 0.0])
    k1, k2 = jax.random.key(5), jax.random.key(6)
    traj = model.with_sampling("trajectory")
    a, b = (traj.sample_next(quiet, x, u, key=k, particle=3) for k in (k1, k2))
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, traj.sample_next(quiet, x, u, key=k1, particle=4))
    step = model.with_sampling("step")
    assert not np.allclose(step.sample_next(quiet, x, u, key=k1, particle=3),
                           step.sample_next(quiet, x, u, key=k2, particle=3))
    mean = model.with_sampling("mean")
    z = params.norm.inputs(x, u)
    mu, _ = model.head(params.net, z, None)
    np.testing.assert_allclose(mean.sample_next(quiet, x, u, key=k1), params.norm.next_state(x, mu, mu * 0)[0],
                               rtol=1e-6)
    # the particle axis: trajectory masks are the per-particle ones of sample_next
    xs = jnp.tile(x, (6, 1))
    out = traj.sample_particles(quiet, xs, u, key=k2)
    np.testing.assert_allclose(out[3], a, rtol=1e-6)
    with pytest.raises(ModelInputError, match="sampling = 'sometimes'"):
        model.with_sampling("sometimes")


def test_ensemble_step_sampling_draws_members(ensemble_model):
    """The ensemble's default keeps member i mod E; "step" takes a random member per particle and step,
    and "mean" the members' mean."""
    model, params, _ = ensemble_model
    quiet = _noiseless(params)
    x, u = jnp.array([0.1, 0.4]), jnp.array([0.0, -1.0])
    z = params.norm.inputs(x, u)
    mus, _ = model.member_heads(params, z)
    members = np.stack([np.asarray(params.norm.next_state(x, m, m * 0)[0]) for m in mus])  # (E, n)
    xs = jnp.tile(x, (40, 1))
    traj = np.asarray(model.sample_particles(quiet, xs, u, key=jax.random.key(0)))
    np.testing.assert_allclose(traj, members[np.arange(40) % model.members], rtol=1e-5, atol=1e-6)
    step = model.with_sampling("step")
    picks = [np.argmin(np.abs(members - row).sum(1)) for row in np.asarray(step.sample_particles(quiet, xs, u,
                                                                                                 key=jax.random.key(1)))]
    assert set(picks) == set(range(model.members)) and picks != list(np.arange(40) % model.members)
    mean = model.with_sampling("mean")
    np.testing.assert_allclose(mean.sample_particles(quiet, xs, u, key=jax.random.key(2))[0],
                               params.norm.next_state(x, mus.mean(0), mus[0] * 0)[0], rtol=1e-5)


def test_model_spec_sets_sampling_and_noise_scale(dropout_model, tmp_path):
    from beliefjax.envs.point2d import Point2D

    from beliefjax.pipeline import ModelSpec, build_model

    model, params, _ = dropout_model
    save(tmp_path / "bnn.msgpack", model, params)
    env = Point2D()
    spec = ModelSpec(transition=str(tmp_path / "bnn.msgpack"), sampling="trajectory", noise_scale=0.5)
    bm, _ = build_model(spec, env)
    assert bm.transition.sampling == "trajectory"
    np.testing.assert_allclose(bm.transition_params.sample_log_scale, 2 * np.log(0.5), rtol=1e-6)
    with pytest.raises(ModelInputError, match="noise_scale = -1"):
        build_model(ModelSpec(transition=str(tmp_path / "bnn.msgpack"), noise_scale=-1), env)
    with pytest.raises(ModelInputError, match="apply to a BNN or an ensemble, not to a EnvTransitionModel"):
        build_model(ModelSpec(sampling="trajectory"), env)


def test_multistep_finetune_reduces_the_rollout_drift(dropout_model):
    """A BNN fitted briefly on one-step targets drifts over a 10-step deterministic rollout; fine-tuning on
    10-step windows lowers the validation windows' final-step error, for the dropout BNN and the ensemble."""
    from beliefjax.models.bnn import finetune_multistep

    def bias_batch(episodes=300, length=20, seed=4):  # a drift the first fit barely sees: x' = 0.98 x + 0.05 u
        rng = np.random.default_rng(seed)
        u = rng.choice([-1.0, 0.0, 1.0], size=(episodes, length, 2))
        x = np.zeros((episodes, length + 1, 2))
        x[:, 0] = rng.uniform(-1, 1, (episodes, 2))
        for t in range(length):
            x[:, t + 1] = 0.98 * x[:, t] + 0.05 * u[:, t] + 0.002 * rng.normal(size=(episodes, 2))
        n = episodes * length
        return TransitionBatch(x=x[:, :-1].reshape(n, 2).astype(np.float32), u=u.reshape(n, 2).astype(np.float32),
                               x_next=x[:, 1:].reshape(n, 2).astype(np.float32), failed=np.zeros(n, bool),
                               episode=np.repeat(np.arange(episodes), length),
                               step=np.tile(np.arange(length), episodes).astype(np.int32))

    batch = bias_batch()
    short = dict(max_epochs=1, steps_per_epoch=30, batch_size=128, learning_rate=3e-3, patience=2)
    for fit in (fit_bnn, fit_ensemble):
        extra = dict(dropout=0.05) if fit is fit_bnn else dict(members=2)
        model, params, _ = fit(batch, dict(hidden=[32, 32], train=short, **extra), key=jax.random.key(7),
                               progress=False)
        tuned, rep = finetune_multistep(model, params, batch, horizon=10, key=jax.random.key(8), progress=False,
                                        train=dict(max_epochs=4, steps_per_epoch=60, batch_size=64,
                                                   learning_rate=2e-3, patience=4))
        before, after = np.mean(rep["val_final_rms_before"]), np.mean(rep["val_final_rms_after"])
        assert after < 0.7 * before, (fit.__name__, rep["val_final_rms_before"], rep["val_final_rms_after"])
        assert rep["windows"] > 100 and rep["history"]["best_val_loss"] < rep["history"]["val_loss_init"]
    with pytest.raises(ModelInputError, match="horizon = 1"):
        finetune_multistep(model, params, batch, horizon=1, key=jax.random.key(0))

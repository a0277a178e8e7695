"""The local GP against an exact float64 GP (scikit-learn) on the same neighbour set (cKDTree)."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.spatial import cKDTree
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel

from beliefjax.models import GPHyper, ModelInputError, fit_gp, load, save
from beliefjax.types import TransitionBatch

K = 25


@pytest.fixture
def x64():
    prev = jax.config.jax_enable_x64
    jax.config.update("jax_enable_x64", True)
    yield
    jax.config.update("jax_enable_x64", prev)


def make_batch(n=1500, seed=0, dtype=np.float64):
    """A smooth 2-D system with state-dependent noise and 8 discrete actions."""
    rng = np.random.default_rng(seed)
    x = rng.uniform(-1, 1, (n, 2))
    acts = np.array([(i, j) for i in (-1, 0, 1) for j in (-1, 0, 1) if (i, j) != (0, 0)], float)
    u = acts[rng.integers(0, 8, n)]
    noise = np.where(x[:, :1] > 0, 0.05, 0.01)
    x_next = x + 0.1 * u + 0.05 * np.sin(3 * x[:, ::-1]) + noise * rng.normal(size=(n, 2))
    return TransitionBatch(x=x.astype(dtype), u=u.astype(dtype), x_next=x_next.astype(dtype),
                           failed=np.zeros(n, bool), episode=np.arange(n) // 10,
                           step=(np.arange(n) % 10).astype(np.int32))


def sklearn_reference(params, hyper, x, u, k=K, local_mean=False):
    """Exact GP per output dimension on the cKDTree neighbours of the normalised query (with
    ``local_mean``: on their targets less the neighbours' mean, which is added back)."""
    norm = params.norm
    pts = np.asarray(params.index.points, np.float64)
    targets = np.asarray(params.targets, np.float64)
    z = (np.concatenate([x, u]) - np.asarray(norm.in_mean)) / np.asarray(norm.in_std)
    _, nb = cKDTree(pts).query(z, k=k)
    mean, var = [], []
    for j in range(targets.shape[1]):
        kern = ConstantKernel(np.exp(float(hyper.log_sf2[j])), "fixed") * RBF(np.exp(np.asarray(hyper.log_ls[j])),
                                                                              "fixed") \
            + WhiteKernel(np.exp(float(hyper.log_sn2[j])), "fixed")
        gpr = GaussianProcessRegressor(kern, alpha=1e-6, optimizer=None, normalize_y=False)
        mu = targets[nb, j].mean() if local_mean else 0.0
        gpr.fit(pts[nb], targets[nb, j] - mu)
        m, s = gpr.predict(z[None], return_std=True)
        mean.append(m[0] + mu)
        var.append(s[0] ** 2)
    om, os_ = np.asarray(norm.out_mean, np.float64), np.asarray(norm.out_std, np.float64)
    return x + om + os_ * np.array(mean), os_**2 * np.array(var)


def _cfg(**kw):
    base = dict(k=K, hyper_mode="global", fit_neighborhoods=32, fit_steps=30, num_anchors=40, anchor_steps=20,
                anchor_chunk=40, chunk=64)
    base.update(kw)
    return base


def _queries(batch, n=12, seed=3):
    rng = np.random.default_rng(seed)
    i = rng.integers(0, len(batch.x), n)
    return batch.x[i] + rng.normal(0, 0.03, (n, 2)).astype(batch.x.dtype), batch.u[i]


@pytest.mark.parametrize("solver", ["cholesky", "blocked"])
@pytest.mark.parametrize("dtype,rtol", [(np.float64, 1e-6), (np.float32, 5e-4)])
def test_local_gp_equals_exact_gp(x64, dtype, rtol, solver):
    """Both per-query solvers (K = 25: the blocked one eliminates a block of 16 and one of 9)."""
    if dtype == np.float32:
        jax.config.update("jax_enable_x64", False)
    batch = make_batch(dtype=dtype)
    model, params, _ = fit_gp(batch, _cfg(), key=jax.random.key(0), progress=False)
    model = model.with_solver(solver)
    xs, us = _queries(batch)
    mean, var = jax.jit(jax.vmap(model.predict, in_axes=(None, 0, 0)))(params, jnp.asarray(xs), jnp.asarray(us))
    for i in range(len(xs)):
        rm, rv = sklearn_reference(params, params.hyper, xs[i].astype(np.float64), us[i].astype(np.float64))
        np.testing.assert_allclose(np.asarray(mean[i], np.float64) - xs[i], rm - xs[i], rtol=rtol, atol=rtol * 1e-2)
        np.testing.assert_allclose(np.asarray(var[i], np.float64), rv, rtol=rtol)


def test_local_prior_mean_equals_exact_gp_with_that_mean(x64):
    """``local_mean``: each local GP's prior mean is its neighbours' mean target; per query (the
    "particle" mode) and at the belief mean (the "mean" mode), against the exact GP on the same
    neighbours; with weak signal against noise it differs from the zero-mean GP, which shrinks to 0."""
    batch = make_batch()
    model, params, _ = fit_gp(batch, _cfg(local_mean=True), key=jax.random.key(0), progress=False)
    assert model.local_mean
    xs, us = _queries(batch)
    mean, var = jax.jit(jax.vmap(model.predict, in_axes=(None, 0, 0)))(params, jnp.asarray(xs), jnp.asarray(us))
    zero = dataclasses.replace(model, local_mean=False)
    mean0, var0 = jax.jit(jax.vmap(zero.predict, in_axes=(None, 0, 0)))(params, jnp.asarray(xs), jnp.asarray(us))
    assert np.max(np.abs(np.asarray(mean) - np.asarray(mean0))) > 1e-4  # the prior mean matters here
    np.testing.assert_allclose(np.asarray(var), np.asarray(var0), rtol=1e-9)  # the variance does not change
    for i in range(len(xs)):
        rm, rv = sklearn_reference(params, params.hyper, xs[i], us[i], local_mean=True)
        np.testing.assert_allclose(np.asarray(mean[i]) - xs[i], rm - xs[i], rtol=1e-6, atol=1e-8)
        np.testing.assert_allclose(np.asarray(var[i]), rv, rtol=1e-6)
    # the "mean" mode: neighbours at the particles' mean, so one particle there is the same query
    shared = model.with_neighbor_mode("mean")
    for i in range(3):
        m1, v1 = shared.predict_particles(params, jnp.asarray(xs[i])[None], jnp.asarray(us[i]))
        rm, rv = sklearn_reference(params, params.hyper, xs[i], us[i], local_mean=True)
        np.testing.assert_allclose(np.asarray(m1[0]) - xs[i], rm - xs[i], rtol=1e-6, atol=1e-8)
        np.testing.assert_allclose(np.asarray(v1[0]), rv, rtol=1e-6)


@pytest.fixture(scope="module")
def anchors_gp():
    batch = make_batch(seed=1, dtype=np.float32)
    return batch, fit_gp(batch, _cfg(hyper_mode="anchors"), key=jax.random.key(1), progress=False)


def test_anchor_mode_uses_nearest_anchor(anchors_gp):
    batch, (model, params, info) = anchors_gp
    assert info["anchors"]["lml_end"] > info["anchors"]["lml_start"]
    assert info["anchors"]["lml_end"] > info["anchors"]["lml_global"]
    xs, us = _queries(batch, n=6, seed=4)
    mean, var = jax.jit(jax.vmap(model.predict, in_axes=(None, 0, 0)))(params, jnp.asarray(xs), jnp.asarray(us))
    anchors = np.asarray(params.anchor_index.points, np.float64)
    # The anchors really differ (per-anchor fits), so picking the wrong one would show.
    assert np.ptp(np.asarray(params.hyper.log_sn2), axis=0).min() > 0.1
    for i in range(len(xs)):
        x, u = xs[i].astype(np.float64), us[i].astype(np.float64)
        z = (np.concatenate([x, u]) - np.asarray(params.norm.in_mean)) / np.asarray(params.norm.in_std)
        a = int(cKDTree(anchors).query(z, k=1)[1])
        h = jax.tree.map(lambda v, a=a: np.asarray(v, np.float64)[a], params.hyper)
        rm, rv = sklearn_reference(params, h, x, u)
        np.testing.assert_allclose(np.asarray(mean[i], np.float64) - x, rm - x, rtol=5e-4, atol=5e-6)
        np.testing.assert_allclose(np.asarray(var[i]), rv, rtol=5e-4)


def test_fitting_increases_marginal_likelihood():
    batch = make_batch(n=1200, seed=2, dtype=np.float32)
    _, _, info = fit_gp(batch, _cfg(init_noise_var=1.0, init_lengthscale=0.05), key=jax.random.key(2),
                        progress=False)
    g = info["global"]
    assert g["lml_end"] > g["lml_start"] + 5.0, g


def test_mean_mode_and_batched_beliefs(x64):
    batch = make_batch(seed=5)
    model, params, _ = fit_gp(batch, _cfg(neighbor_mode="mean"), key=jax.random.key(5), progress=False)
    rng = np.random.default_rng(6)
    centers = rng.uniform(-0.8, 0.8, (3, 2))
    parts = centers[:, None, :] + rng.normal(0, 0.02, (3, 7, 2))
    u = np.array([[1.0, 0.0], [0.0, -1.0], [1.0, 1.0]])
    # Mean mode: every particle regressed on the neighbour set of the belief mean (exact GP reference).
    mean, var = jax.jit(model.predict_particles)(params, jnp.asarray(parts[0]), jnp.asarray(u[0]))
    norm = params.norm
    pts, targets = np.asarray(params.index.points), np.asarray(params.targets)
    zbar = (np.concatenate([parts[0].mean(0), u[0]]) - np.asarray(norm.in_mean)) / np.asarray(norm.in_std)
    _, nb = cKDTree(pts).query(zbar, k=K)
    h = params.hyper
    for j in range(2):
        kern = ConstantKernel(np.exp(float(h.log_sf2[j])), "fixed") * RBF(np.exp(np.asarray(h.log_ls[j])), "fixed") \
            + WhiteKernel(np.exp(float(h.log_sn2[j])), "fixed")
        gpr = GaussianProcessRegressor(kern, alpha=1e-6, optimizer=None).fit(pts[nb], targets[nb, j])
        zs = np.concatenate([parts[0], np.repeat(u[:1], 7, 0)], 1)
        zs = (zs - np.asarray(norm.in_mean)) / np.asarray(norm.in_std)
        m, s = gpr.predict(zs, return_std=True)
        np.testing.assert_allclose(np.asarray(mean[:, j]), parts[0][:, j] + float(norm.out_mean[j])
                                   + float(norm.out_std[j]) * m, rtol=1e-6)
        np.testing.assert_allclose(np.asarray(var[:, j]), float(norm.out_std[j]) ** 2 * s**2, rtol=1e-6)
    # All particles of many beliefs in one call (vmap over beliefs) == one belief at a time; both modes.
    keys = jax.random.split(jax.random.key(7), 3)
    for mode in ("mean", "particle"):
        mdl = model.with_neighbor_mode(mode)
        many = jax.jit(jax.vmap(lambda p, a, k, mdl=mdl: mdl.sample_particles(params, p, a, key=k)))(
            jnp.asarray(parts), jnp.asarray(u), keys)
        one = jax.jit(lambda p, a, k, mdl=mdl: mdl.sample_particles(params, p, a, key=k))
        for b in range(3):
            np.testing.assert_allclose(np.asarray(many[b]), np.asarray(one(jnp.asarray(parts[b]), jnp.asarray(u[b]),
                                                                           keys[b])), rtol=1e-9, atol=1e-12)


def test_samples_follow_predictive(anchors_gp):
    batch, (model, params, _) = anchors_gp
    model = model.with_neighbor_mode("particle")
    x, u = jnp.asarray(batch.x[0]), jnp.asarray(batch.u[0])
    parts = jnp.broadcast_to(x, (3000, 2))
    s = np.asarray(jax.jit(model.sample_particles)(params, parts, u, key=jax.random.key(9)))
    mean, var = model.predict(params, x, u)
    n = len(s)
    mean, var = np.asarray(mean), np.asarray(var)
    assert np.all(np.abs(s.mean(0) - mean) < 5 * np.sqrt(var / n)), (s.mean(0), mean)
    assert np.all(np.abs(s.var(0) / var - 1) < 5 * np.sqrt(2 / n)), (s.var(0), var)


def test_checkpoint_round_trip(anchors_gp, tmp_path):
    batch, (model, params, _) = anchors_gp
    path = save(tmp_path / "gp.msgpack", model, params, config=dict(k=K), dataset="abc")
    m2, p2 = load(path, expected="gp")
    assert m2 == model
    xs, us = _queries(batch)
    a = jax.jit(jax.vmap(model.predict, in_axes=(None, 0, 0)))(params, jnp.asarray(xs), jnp.asarray(us))
    b = jax.jit(jax.vmap(m2.predict, in_axes=(None, 0, 0)))(p2, jnp.asarray(xs), jnp.asarray(us))
    for u, v in zip(a, b):
        np.testing.assert_array_equal(np.asarray(u), np.asarray(v))
    with pytest.raises(ValueError, match="holds a 'gp' model .* expected classifier"):
        load(path, expected="classifier")


def test_bad_input():
    good = make_batch(n=300, dtype=np.float32)
    x = good.x.copy()
    x[[5, 9, 11]] = np.inf
    with pytest.raises(ModelInputError, match="3 of 300 rows have NaN or inf in field 'x'"):
        fit_gp(good.replace(x=x), _cfg(), key=jax.random.key(0))
    xn = good.x_next.copy()
    xn[4, 1] = np.nan
    with pytest.raises(ModelInputError, match="1 of 300 rows have NaN or inf in field 'x_next'"):
        fit_gp(good.replace(x_next=xn), _cfg(), key=jax.random.key(0))
    with pytest.raises(ModelInputError, match="field 'x_next' has shape \\(300, 3\\), expected \\(300, 2\\)"):
        fit_gp(good.replace(x_next=np.zeros((300, 3), np.float32)), _cfg(), key=jax.random.key(0))
    with pytest.raises(ModelInputError, match="field 'u' has shape"):
        fit_gp(good.replace(u=np.zeros((299, 2), np.float32)), _cfg(), key=jax.random.key(0))
    empty = good.replace(**{f: getattr(good, f)[:0] for f in ("x", "u", "x_next", "failed", "episode", "step")})
    with pytest.raises(ModelInputError, match="empty"):
        fit_gp(empty, _cfg(), key=jax.random.key(0))
    with pytest.raises(ModelInputError, match="k = 400 neighbours requested but the training set has only N = 300"):
        fit_gp(good, _cfg(k=400), key=jax.random.key(0))
    with pytest.raises(ModelInputError, match="hyper_mode"):
        fit_gp(good, _cfg(hyper_mode="local"), key=jax.random.key(0))
    with pytest.raises(ModelInputError, match=r"unknown gp config field\(s\) \['kk'\]"):
        fit_gp(good, _cfg(kk=3), key=jax.random.key(0))


def test_hyper_template_roundtrip_fields():
    assert GPHyper.template().log_ls is None


def test_marginal_likelihood_and_gradient_equal_sklearn(x64):
    """The fit's objective and its hand-written gradient against scikit-learn's exact float64 LML."""
    from beliefjax.models.gp import log_marginal_likelihood

    rng = np.random.default_rng(7)
    X = rng.normal(size=(40, 3))
    y = np.sin(X @ np.array([1.0, -0.5, 0.3])) + 0.1 * rng.normal(size=40)
    log_ls, log_sf2, log_sn2 = np.log([0.7, 1.3, 2.0]), np.log(0.8), np.log(0.05)
    val, grads = jax.value_and_grad(log_marginal_likelihood, argnums=(0, 1, 2))(
        jnp.asarray(log_ls), jnp.asarray(log_sf2), jnp.asarray(log_sn2), jnp.asarray(X), jnp.asarray(y), 1e-6)
    kern = ConstantKernel(0.8) * RBF(np.exp(log_ls)) + WhiteKernel(0.05)
    gpr = GaussianProcessRegressor(kern, alpha=1e-6, optimizer=None).fit(X, y)
    ref, ref_grad = gpr.log_marginal_likelihood(gpr.kernel_.theta, eval_gradient=True)  # theta: sf2, ls..., sn2
    np.testing.assert_allclose(float(val), ref, rtol=1e-9)
    ours = np.concatenate([[float(grads[1])], np.asarray(grads[0]), [float(grads[2])]])
    np.testing.assert_allclose(ours, ref_grad, rtol=1e-6, atol=1e-9)


@pytest.mark.parametrize("n,block", [(5, 16), (16, 16), (37, 16), (37, 5)])
def test_inv_quad_form_equals_solve(x64, n, block):
    """b^T A^-1 b by block elimination against numpy's float64 solve, for blocks that do and do not
    divide the size; a batch of two matrices."""
    from beliefjax.models.gp import inv_quad_form

    rng = np.random.default_rng(n + block)
    G = rng.normal(size=(2, n, n))
    A = G @ np.swapaxes(G, 1, 2) + n * np.eye(n)
    b = rng.normal(size=(2, n, 3))
    want = np.swapaxes(b, 1, 2) @ np.linalg.solve(A, b)
    got = np.asarray(jax.jit(lambda a, c: inv_quad_form(a, c, block))(jnp.asarray(A), jnp.asarray(b)))
    np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-12)


def test_bad_solver():
    with pytest.raises(ModelInputError, match="solver = 'lu'"):
        fit_gp(make_batch(n=200), _cfg(solver="lu"), key=jax.random.key(0), progress=False)


def test_guide_mean_is_the_anchor_gp(anchors_gp):
    """``guide_mean`` is the nearest anchor's local GP: at an anchor it equals the query's own GP (same
    neighbours, same hyperparameters); nearby it stays close to it; a model without the cache (a
    checkpoint written before it existed) answers with ``predict``'s mean."""
    import dataclasses

    batch, (model, params, _) = anchors_gp
    assert model.guide and params.guide.alpha.shape == (40, 2, K)
    az = np.asarray(params.anchor_index.points)
    xu = az * np.asarray(params.norm.in_std) + np.asarray(params.norm.in_mean)
    xa, ua = jnp.asarray(xu[:, :2]), jnp.asarray(xu[:, 2:])
    exact = jax.vmap(lambda x, u: model.predict(params, x, u)[0])(xa, ua)
    guide = jax.vmap(lambda x, u: model.guide_mean(params, x, u))(xa, ua)
    np.testing.assert_allclose(np.asarray(guide - xa), np.asarray(exact - xa), rtol=1e-3, atol=1e-5)
    xs, us = _queries(batch, n=64, seed=7)
    exact = jax.vmap(lambda x, u: model.predict(params, x, u)[0])(jnp.asarray(xs), jnp.asarray(us))
    guide = jax.vmap(lambda x, u: model.guide_mean(params, x, u))(jnp.asarray(xs), jnp.asarray(us))
    step = np.linalg.norm(np.asarray(exact) - xs, axis=1)
    err = np.linalg.norm(np.asarray(guide - exact), axis=1)
    assert np.median(err / step) < 0.1 and np.any(err > 1e-4), (np.median(err / step), err.max())
    bare = dataclasses.replace(model, guide=False)
    np.testing.assert_array_equal(
        np.asarray(jax.vmap(lambda x, u: bare.guide_mean(params.replace(guide=None), x, u))(jnp.asarray(xs),
                                                                                        jnp.asarray(us))),
        np.asarray(exact))


def test_checkpoint_without_guide_loads(anchors_gp, tmp_path):
    """A checkpoint written before the guide cache (no ``guide`` field) loads, without the cache; the
    pipeline adds it."""
    import dataclasses

    from flax import serialization

    from beliefjax.models.gp import with_guide

    batch, (model, params, _) = anchors_gp
    old = dataclasses.replace(model, guide=False)
    d = old.static_config()
    del d["guide"]
    old = type(model).from_static_config(d)
    path = save(tmp_path / "old.msgpack", old, params.replace(guide=None))
    raw = serialization.msgpack_restore(path.read_bytes())
    del raw["params"]["guide"]  # as written before the field existed
    path.write_bytes(serialization.msgpack_serialize(raw))
    m2, p2 = load(path, expected="gp")
    assert not m2.guide and p2.guide is None
    m3, p3 = with_guide(m2, p2)
    assert m3 == model
    np.testing.assert_allclose(np.asarray(p3.guide.alpha), np.asarray(params.guide.alpha), rtol=1e-5, atol=1e-6)
    np.testing.assert_array_equal(np.asarray(p3.guide.pos), np.asarray(params.guide.pos))


def test_guide_in_chunks_equals_one_batch(anchors_gp):
    """``with_guide`` over chunks smaller than the anchor count (the last one padded) gives the same
    neighbours and, to float32 rounding, the same solves as one batch of every anchor."""
    from beliefjax.models.gp import with_guide

    _, (model, params, _) = anchors_gp
    _, whole = with_guide(model, params.replace(guide=None), chunk=40)
    for chunk in (7, 16):
        _, part = with_guide(model, params.replace(guide=None), chunk=chunk)
        np.testing.assert_array_equal(np.asarray(part.guide.pos), np.asarray(whole.guide.pos))
        scale = float(np.abs(np.asarray(whole.guide.alpha)).max())
        np.testing.assert_allclose(np.asarray(part.guide.alpha), np.asarray(whole.guide.alpha), rtol=0,
                                   atol=1e-4 * scale)

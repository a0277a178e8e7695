"""The failure classifier on point2d data, its metrics against scikit-learn, labels and checkpoints."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from sklearn.metrics import brier_score_loss, roc_auc_score

from beliefjax import data, make
from beliefjax.collect import CollectConfig, collect
from beliefjax.models import ModelInputError, fit_classifier, load, save
from beliefjax.models.classifier import failure_labels
from beliefjax.models.common import holdout_split
from beliefjax.models.metrics import auc, brier
from beliefjax.types import TransitionBatch


@pytest.fixture(scope="module")
def point2d(tmp_path_factory):
    out = tmp_path_factory.mktemp("point2d")
    collect(make("point2d"), out, CollectConfig(transitions=60_000, seed=3, episodes_per_shard=1024), progress=False)
    return data.load(out)


def test_auc_brier_match_sklearn():
    rng = np.random.default_rng(0)
    y = rng.random(500) < 0.2
    s = np.round(rng.random(500) + 0.5 * y, 1)  # rounded: many ties
    assert auc(y, s) == pytest.approx(roc_auc_score(y, s), abs=1e-12)
    assert brier(y, np.clip(s, 0, 1)) == pytest.approx(brier_score_loss(y, np.clip(s, 0, 1)), abs=1e-12)


def test_classifier_point2d(point2d, tmp_path):
    train, held = holdout_split(point2d, 0.2, seed=0)
    cfg = dict(hidden=[64, 64], train=dict(max_epochs=20, batch_size=256, learning_rate=3e-3, patience=3))
    model, params, info = fit_classifier(train, cfg, key=jax.random.key(0), progress=False)
    p_s = np.asarray(jax.jit(jax.vmap(model.p_success, in_axes=(None, 0, 0)))(params, held.x, held.u))
    a = roc_auc_score(held.failed, 1 - p_s)
    assert a > 0.9, a
    # Class balancing with the prior shift removed keeps probabilities on the data's scale.
    assert abs((1 - p_s).mean() - held.failed.mean()) < 0.03
    assert brier(held.failed, 1 - p_s) < 0.6 * held.failed.mean() * (1 - held.failed.mean())
    # Batched particles == per particle; checkpoint round trip is exact.
    u = jnp.asarray(held.u[0])
    parts = jnp.asarray(held.x[:50])
    batched = model.p_success_particles(params, parts, u)
    per_particle = jax.vmap(lambda x: model.p_success(params, x, u))(parts)
    np.testing.assert_allclose(np.asarray(batched), np.asarray(per_particle), rtol=1e-6)
    path = save(tmp_path / "clf.msgpack", model, params, dataset="x")
    m2, p2 = load(path, expected="classifier")
    np.testing.assert_array_equal(np.asarray(m2.p_success_particles(p2, parts, u)), np.asarray(batched))
    with pytest.raises(ValueError, match="holds a 'classifier' model .* expected TransitionModel"):
        from beliefjax.models import TransitionModel

        load(path, expected=TransitionModel)


def test_label_before_uses_episode_and_step():
    ep = np.array([0, 0, 0, 0, 1, 1, 1, 2, 2])
    st = np.array([0, 1, 2, 3, 0, 1, 2, 0, 1], np.int32)
    failed = np.array([0, 0, 0, 1, 0, 0, 1, 0, 0], bool)
    order = np.random.default_rng(0).permutation(9)  # rows need not be sorted
    b = TransitionBatch(x=np.zeros((9, 2)), u=np.zeros((9, 2)), x_next=np.zeros((9, 2)), failed=failed[order],
                        episode=ep[order], step=st[order])
    np.testing.assert_array_equal(failure_labels(b, 0), failed[order])
    expect = np.array([0, 1, 1, 1, 1, 1, 1, 0, 0], bool)
    np.testing.assert_array_equal(failure_labels(b, 2), expect[order])


def test_classifier_bad_input(point2d):
    b = TransitionBatch(**{k: getattr(point2d, k)[:400] for k in ("x", "u", "x_next", "failed", "episode", "step")})
    with pytest.raises(ModelInputError, match="all successes; both classes are needed"):
        fit_classifier(b.replace(failed=np.zeros(400, bool)), key=jax.random.key(0))
    u = b.u.copy()
    u[7] = np.nan
    with pytest.raises(ModelInputError, match="1 of 400 rows have NaN or inf in field 'u'"):
        fit_classifier(b.replace(u=u), key=jax.random.key(0))
    with pytest.raises(ModelInputError, match="label_before"):
        fit_classifier(b, dict(label_before=-1), key=jax.random.key(0))

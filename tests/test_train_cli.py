"""python -m beliefjax.train end to end on a small point2d dataset: checkpoint, report, plot, errors."""

import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from beliefjax import data, make
from beliefjax.collect import CollectConfig, collect
from beliefjax.models import EnsembleBNN, FailureClassifier, LocalGP, TransitionModel, load, read_header
from beliefjax.train import main


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    out = tmp_path_factory.mktemp("p2d")
    collect(make("point2d"), out, CollectConfig(transitions=12_000, seed=5, episodes_per_shard=512), progress=False)
    return out


COMMON = ["progress=false", "eval_max=300", "holdout=0.15"]
SMALL = {
    "gp": ["model.k=30", "model.hyper_mode=global", "model.fit_steps=20", "model.fit_neighborhoods=32"],
    "ensemble": ["model.members=3", "model.hidden=[32,32]", "model.train.max_epochs=2",
                 "model.train.steps_per_epoch=50"],
    "classifier": ["model.hidden=[32,32]", "model.train.max_epochs=2", "model.train.steps_per_epoch=50"],
}


@pytest.mark.parametrize("mtype,cls", [("gp", LocalGP), ("ensemble", EnsembleBNN), ("classifier", FailureClassifier)])
def test_train_cli(dataset, tmp_path, mtype, cls, capsys):
    out = tmp_path / mtype
    rc = main([f"model={mtype}", f"data={dataset}", f"out={out}", "seed=1", *COMMON, *SMALL[mtype]])
    assert rc == 0, capsys.readouterr().err
    for f in ("model.msgpack", "report.json", "report.png", "config.json"):
        assert (out / f).is_file(), f
    rep = json.loads((out / "report.json").read_text())
    assert rep["model_type"] == mtype and rep["dataset"]["manifest_id"] == data.manifest_id(dataset)
    head = read_header(out / "model.msgpack")
    assert head["dataset_manifest_id"] == data.manifest_id(dataset)
    assert head["config"]["model"]["type"] == mtype and head["config"]["seed"] == 1
    assert len(head["normalization"]["in_mean"]) == 4
    model, params = load(out / "model.msgpack")
    assert isinstance(model, cls)
    h = rep["heldout"]
    if mtype == "classifier":
        assert 0.5 < h["auc"] <= 1 and 0 <= h["brier"] < h["brier_constant"]
    else:
        assert len(h["per_dim"]["rmse"]) == 2 and 0 < h["within_1sigma"] < h["within_2sigma"] <= 1
        assert rep["reference_env_model_stochastic"]["n"] == rep["heldout_stochastic"]["n"] > 0
        # The report's RMSE is that of the restored model on the held-out rows.
        assert h["rmse"] < 0.2
        x = jnp.asarray([[0.2, 0.1]])
        mean, var = jax.vmap(model.predict, in_axes=(None, 0, 0))(params, x, jnp.asarray([[1.0, 0.0]]))
        assert np.all(np.isfinite(np.asarray(mean))) and np.all(np.asarray(var) > 0)
    if mtype != "classifier":
        with pytest.raises(ValueError, match="expected classifier"):
            load(out / "model.msgpack", expected="classifier")
    else:
        with pytest.raises(ValueError, match="expected TransitionModel"):
            load(out / "model.msgpack", expected=TransitionModel)


def test_train_cli_errors(dataset, tmp_path, capsys):
    assert main(["model=gp", f"out={tmp_path / 'x'}"]) == 2
    assert "data=<directory> is required" in capsys.readouterr().err
    assert main(["model=svm", f"data={dataset}", f"out={tmp_path / 'x'}"]) == 2
    assert "unknown model 'svm'" in capsys.readouterr().err
    assert main(["model=gp", f"data={tmp_path}", f"out={tmp_path / 'x'}"]) == 2
    assert "no manifest" in capsys.readouterr().err
    assert main(["model=gp", f"data={dataset}", f"out={tmp_path / 'x'}", "model.k=100000", *COMMON]) == 2
    assert "k = 100000 neighbours requested" in capsys.readouterr().err


def test_checkpoint_is_refused_on_another_env(dataset, tmp_path, capsys):
    from beliefjax.models.checkpoint import save
    from beliefjax.pipeline import ModelInputError, ModelSpec, build_model

    out = tmp_path / "classifier"
    assert main(["model=classifier", f"data={dataset}", f"out={out}", *COMMON, *SMALL["classifier"]]) == 0
    path = out / "model.msgpack"
    assert read_header(path)["dataset_env"] == "point2d"
    model, _ = build_model(ModelSpec(validity=str(path)), make("point2d"))
    assert isinstance(model.validity, FailureClassifier)
    # point2d_authors has point2d's widths, so only the recorded env name tells the two apart
    with pytest.raises(ModelInputError, match=r"model.msgpack was fitted on data of env 'point2d', not "
                                              r"'point2d_authors'.*check_env=false"):
        build_model(ModelSpec(validity=str(path)), make("point2d_authors"))
    build_model(ModelSpec(validity=str(path), check_env=False), make("point2d_authors"))
    # a checkpoint written before the record existed is not checked
    clf, clf_params = load(path)
    save(tmp_path / "old.msgpack", clf, clf_params)
    assert read_header(tmp_path / "old.msgpack")["dataset_env"] is None
    build_model(ModelSpec(validity=str(tmp_path / "old.msgpack")), make("point2d_authors"))

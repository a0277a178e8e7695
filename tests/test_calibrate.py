"""``python -m beliefjax.calibrate``: the fit recovers known parameters of our own MJCF, and bad input is refused.

The known answer: executions recorded in the hand with three parameters perturbed (the distal share and
both springs), with 0.02 mm of position noise (loads: 4e-5 N m), imported as a dataset; the fit from the
hand's values, on the object's positions, must come back to them within its 95 % intervals.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from beliefjax.envs.hand import make_hand

from beliefjax import calibrate as C
from beliefjax import data
from beliefjax.importer import ImportConfig, import_recordings

TRUE = dict(distal_ratio=0.64, prox_stiffness=0.8, dist_stiffness=1.25)
STEPS = 12
ACTIONS = np.array([(i, j) for i in (-1, 0, 1) for j in (-1, 0, 1) if (i, j) != (0, 0)], float)


@pytest.fixture(scope="module")
def hand():
    return make_hand()


def _record(env, root, true, num=2, steps=STEPS, seed=0, noise=0.02, start=None, env_config=None):
    """A dataset of ``num`` executions of the hand with the parameters ``true``: grasps of objects placed
    at x = 0 (the grasp centres the object to within microns, so a placement's x is not observable from
    the first state), y 116.5-119.5 mm, then random actions held 4 steps."""
    rng = np.random.default_rng(seed)
    rep = C.Replayer(env, 2)
    m = C.model_with(env.mj_model, true)
    place = np.stack([np.zeros(num), 118.0 + rng.uniform(-1.5, 1.5, num)], 1) if start is None else start
    u = np.repeat(ACTIONS[rng.integers(0, 8, (num, steps // 4 + 1))], 4, axis=1)[:, :steps]
    cmd = env.config.grasp_target + np.concatenate([np.zeros((num, 1, 2)), np.cumsum(env.config.lam * u, 1)], 1)
    obs = rep.run([m] * num, place, cmd)
    obs[..., :2] += noise * rng.standard_normal(obs[..., :2].shape)
    obs[..., 2:] += 0.002 * noise * rng.standard_normal(obs[..., 2:].shape)
    root.mkdir(parents=True, exist_ok=True)
    np.savez(root / "rec.npz", x=obs.reshape(-1, 4), u=np.concatenate([u, u[:, -1:]], 1).reshape(-1, 2),
             episode=np.repeat(np.arange(num), steps + 1))
    import_recordings(env, [root / "rec.npz"], root / "data", ImportConfig(layout="sequence"),
                      env_config=env_config or {"object_radius": env.config.object_radius})
    return root / "data"


def _write_dataset(root, x, u, x_next, episode, step):
    """A dataset written directly (the importer refuses what these tests feed the calibration)."""
    root.mkdir(parents=True)
    rows = dict(x=x, u=u, x_next=x_next, failed=np.zeros(len(x), bool), episode=episode, step=step)
    digest = data.write_shard(root / data.shard_name(0), rows)
    data.write_json(root / data.MANIFEST, dict(
        format=data.FORMAT, format_version=data.FORMAT_VERSION, env="hand", seed=None, state_dim=4, action_dim=2,
        shards=[dict(file=data.shard_name(0), transitions=len(x), episodes=len(set(episode.tolist())), failures=0,
                     sha256=digest)], counts=dict(transitions=len(x), episodes=0, failures=0), complete=True))
    return root


def test_fit_recovers_known_parameters(hand, tmp_path):
    path = _record(hand, tmp_path / "rec", TRUE)
    cfg = C.CalibrateConfig(free=tuple(TRUE), executions=0, max_steps=STEPS, rounds=1, max_iters=6,
                            load_weight=0.0, report=False, threads=2)
    doc = C.calibrate(hand, path, tmp_path / "out", cfg, progress=False)
    for name, true in TRUE.items():
        fit, half = doc["parameters"][name], doc["intervals_95"][name]
        assert abs(fit - true) <= half, (name, fit, half, true)
        assert half < 0.1 * abs(true), (name, half)  # the interval is informative
        assert abs(doc["start"][name] - true) > half  # and excludes the start
    assert doc["residual_rms"]["after"] < 1.5 * 0.02 < 0.25 * doc["residual_rms"]["before"]  # down to the noise
    # the hand loads the parameter file
    cal = make_hand(calibration=str(tmp_path / "out" / "calibration.json"))
    from beliefjax.envs.hand.env import calibration_value

    for name in TRUE:
        assert calibration_value(cal.mj_model, name) == pytest.approx(doc["parameters"][name])
    assert (tmp_path / "out" / "sysid" / "params_x_hat.yaml").exists()
    assert not (tmp_path / "out" / "progress.json").exists()
    # the same command again keeps the result; another config is refused, nothing changed
    before = (tmp_path / "out" / "calibration.json").read_bytes()
    assert C.calibrate(hand, path, tmp_path / "out", cfg, progress=False) == json.loads(before)
    with pytest.raises(ValueError, match="holds another calibration"):
        C.calibrate(hand, path, tmp_path / "out", C.CalibrateConfig(free=("friction",), max_steps=STEPS),
                    progress=False)
    assert (tmp_path / "out" / "calibration.json").read_bytes() == before


def test_bad_input_is_refused_before_fitting(hand, tmp_path):
    cfg = C.CalibrateConfig(free=("friction",), executions=0, max_steps=4, match_iters=3, report=False, threads=2)
    good = _record(hand, tmp_path / "good", {}, num=1, steps=4)

    def refused(path, match, c=cfg, out="out"):
        with pytest.raises(ValueError, match=match):
            C.calibrate(hand, path, tmp_path / out, c, progress=False)
        assert not (tmp_path / out).exists()

    # a first state no grasp reaches: the object recorded beyond the fingertips (placed there, it falls)
    far = _write_dataset(tmp_path / "far", np.array([[0.0, 190.0, 1.48, 1.48]]), np.array([[1.0, -1.0]]),
                         np.array([[0.1, 190.0, 1.48, 1.48]]), np.array([0]), np.array([0], np.int32))
    refused(far, "episode 0 is not reached by a grasp")
    # executions of another object
    other = _record(hand, tmp_path / "other", {}, num=1, steps=4, env_config={"object_radius": 9.6})
    refused(other, "radius 9.6 mm")
    # a NaN row, named
    x = np.array([[0.0, 118.0, 1.48, 1.48], [0.1, 118.0, 1.48, 1.48]])
    nan = _write_dataset(tmp_path / "nan", x, np.array([[1.0, -1.0], [np.nan, -1.0]]), x + 0.1, np.array([0, 0]),
                         np.array([0, 1], np.int32))
    refused(nan, "episode 0 step 1: a non-finite value")
    # an empty set
    empty = _write_dataset(tmp_path / "empty", np.zeros((0, 4)), np.zeros((0, 2)), np.zeros((0, 4)),
                           np.zeros(0, np.int64), np.zeros(0, np.int32))
    refused(empty, "holds no transitions")
    # a parameter outside its box, an empty box, an unknown one
    refused(good, "outside its box", C.CalibrateConfig(free=("friction",), start={"friction": 5.0}, max_steps=4))
    refused(good, "low must be below high", C.CalibrateConfig(free=("friction",), bounds={"friction": [2.0, 1.0]}))
    with pytest.raises(ValueError, match="unknown parameter"):
        C.CalibrateConfig(free=("spring",))
    # an out that is not a calibration is not written into
    (tmp_path / "busy").mkdir()
    (tmp_path / "busy" / "mine.txt").write_text("keep")
    with pytest.raises(ValueError, match="not a calibration"):
        C.calibrate(hand, good, tmp_path / "busy", cfg, progress=False)
    assert sorted(p.name for p in (tmp_path / "busy").iterdir()) == ["mine.txt"]


def test_cli_config_composes():
    from beliefjax.config import compose, to_container

    c = to_container(compose("calibrate", ["data=d", "out=o", "free=[friction,servo_gain]", "+bounds.friction=[1,2]"]))
    cfg = C.build(C.CalibrateConfig, {k: v for k, v in c.items() if k not in ("env", "data", "holdout", "out",
                                                                                "progress")}, what="calibrate")
    assert cfg.free == ("friction", "servo_gain") and cfg.bounds == {"friction": [1, 2]}
    assert C.main(["data=/nonexistent", "out=/tmp/x"]) == 2

"""Recorded transitions imported as datasets (beliefjax.importer): every format, both layouts, the
conversion, the checks and their messages, and the writes."""

from __future__ import annotations

import csv
import dataclasses
import json
import pickle

import numpy as np
import pytest

from beliefjax import data, make
from beliefjax.importer import ImportConfig, RecordingError, import_recordings, main

GRID = np.array([(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)], float)


@pytest.fixture(scope="module")
def point2d():
    return make("point2d")


def _episodes(rng, lengths, n=2, fail_last=()):
    """Sequences of samples: per episode x (T + 1, n) and u (T, 2) grid actions; done at the end of
    the episodes in ``fail_last``."""
    out = []
    for e, t in enumerate(lengths):
        x = np.cumsum(rng.normal(size=(t + 1, n)), 0)
        u = GRID[rng.integers(0, 8, t)]
        out.append((x, u, e in fail_last))
    return out


def _as_transitions(eps):
    x = np.concatenate([x[:-1] for x, _, _ in eps])
    x_next = np.concatenate([x[1:] for x, _, _ in eps])
    u = np.concatenate([u for _, u, _ in eps])
    failed = np.concatenate([np.r_[np.zeros(len(u) - 1, bool), f] for _, u, f in eps])
    episode = np.concatenate([np.full(len(u), i) for i, (_, u, _) in enumerate(eps)])
    return x, u, x_next, failed, episode


def test_npz_transitions_round_trip(point2d, tmp_path):
    eps = _episodes(np.random.default_rng(0), [5, 3, 7], fail_last=(1,))
    x, u, x_next, failed, episode = _as_transitions(eps)
    np.savez(tmp_path / "rec.npz", x=x, u=u, x_next=x_next, failed=failed, episode=episode)
    m = import_recordings(point2d, [tmp_path / "rec.npz"], tmp_path / "out", ImportConfig(shard_size=4))
    b = data.load(tmp_path / "out", env="point2d")
    np.testing.assert_array_equal(b.x, x.astype(np.float32))
    np.testing.assert_array_equal(b.x_next, x_next.astype(np.float32))
    np.testing.assert_array_equal(b.u, u.astype(np.float32))
    np.testing.assert_array_equal(b.failed, failed)
    np.testing.assert_array_equal(b.episode, episode)
    np.testing.assert_array_equal(b.step, np.concatenate([np.arange(5), np.arange(3), np.arange(7)]))
    assert m["counts"] == dict(transitions=15, episodes=3, failures=1)
    assert len(m["shards"]) == 4 and m["imported"]["sources"][0]["sha256"] == data.sha256(tmp_path / "rec.npz")


def test_transitions_without_episodes_split_where_the_state_jumps(point2d, tmp_path):
    eps = _episodes(np.random.default_rng(1), [4, 6])
    x, u, x_next, failed, _ = _as_transitions(eps)
    np.savez(tmp_path / "rec.npz", x=x, u=u, x_next=x_next)
    import_recordings(point2d, [tmp_path / "rec.npz"], tmp_path / "out")
    b = data.load(tmp_path / "out")
    np.testing.assert_array_equal(b.episode, np.r_[np.zeros(4), np.ones(6)])
    assert not b.failed.any()


def test_csv_sequence_with_drops(point2d, tmp_path):
    # two episodes of samples; the first ends in a drop at its last sample
    eps = _episodes(np.random.default_rng(2), [4, 3])
    rows = []
    for e, (x, u, _) in enumerate(eps):
        for t in range(len(x)):
            ut = u[t] if t < len(u) else (0.0, 0.0)  # the last sample's action is never used
            rows.append([*x[t], *ut, float(e == 0 and t == len(x) - 1), e])
    with open(tmp_path / "log.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["x0", "x1", "u0", "u1", "done", "episode"])
        w.writerows(rows)
    m = import_recordings(point2d, [tmp_path / "log.csv"], tmp_path / "out", ImportConfig(layout="sequence"))
    b = data.load(tmp_path / "out")
    x, u, x_next, _, episode = _as_transitions(eps)
    np.testing.assert_allclose(b.x, x, rtol=1e-6)
    np.testing.assert_allclose(b.x_next, x_next, rtol=1e-6)
    np.testing.assert_array_equal(b.u, u)
    np.testing.assert_array_equal(b.failed, np.r_[False, False, False, True, False, False, False])
    np.testing.assert_array_equal(b.episode, episode)
    assert m["start_belief"] is None  # two first states cannot give a 2 x 2 covariance


def test_sequence_stops_at_a_drop_within_an_episode(point2d, tmp_path):
    # a drop in the middle of a recorded episode: no transition leaves the dropped sample, the rest is a new episode
    x = np.arange(12, dtype=float).reshape(6, 2)
    u = GRID[[0, 1, 2, 3, 4, 5]]
    done = np.array([0, 0, 1, 0, 0, 0], bool)
    np.savez(tmp_path / "seq.npz", x=x, u=u, done=done)
    import_recordings(point2d, [tmp_path / "seq.npz"], tmp_path / "out", ImportConfig(layout="sequence"))
    b = data.load(tmp_path / "out")
    np.testing.assert_array_equal(b.x[:, 0], [0, 2, 6, 8])
    np.testing.assert_array_equal(b.x_next[:, 0], [2, 4, 8, 10])
    np.testing.assert_array_equal(b.failed, [False, True, False, False])
    np.testing.assert_array_equal(b.episode, [0, 0, 1, 1])
    np.testing.assert_array_equal(b.step, [0, 1, 0, 1])


def test_the_authors_transition_pickle_and_mat(point2d, tmp_path):
    eps = _episodes(np.random.default_rng(3), [5, 5, 5], fail_last=(0, 2))
    x, u, x_next, failed, _ = _as_transitions(eps)
    wide = lambda a: np.c_[a, np.full((len(a), 2), 7.0)]  # noqa: E731 - records wider than the env's state
    memory = [(wide(x)[i], u[i], wide(x_next)[i], bool(failed[i])) for i in range(len(x))]
    with open(tmp_path / "sim_raw_discrete_v0.obj", "wb") as f:
        pickle.dump(memory, f, protocol=2)
    import_recordings(point2d, [tmp_path / "sim_raw_discrete_v0.obj"], tmp_path / "a",
                      ImportConfig(state_columns=(0, 1), state_scale=(1000.0, 1000.0)))
    a = data.load(tmp_path / "a")
    np.testing.assert_allclose(a.x, 1000 * x, rtol=1e-6)
    np.testing.assert_array_equal(a.failed, failed)
    np.testing.assert_array_equal(a.episode, np.repeat([0, 1, 2], 5))

    from scipy.io import savemat

    savemat(tmp_path / "d.mat", {"D": np.c_[x, u, x_next]})
    import_recordings(point2d, [tmp_path / "d.mat"], tmp_path / "b")
    b = data.load(tmp_path / "b")
    np.testing.assert_allclose(b.x_next, x_next, rtol=1e-6)
    np.testing.assert_array_equal(b.u, u)


def test_actions_read_from_the_state(point2d, tmp_path):
    # executions without actions (the authors' rollout sets): the action is the change of two state columns
    rng = np.random.default_rng(4)
    g = GRID[rng.integers(0, 8, 30)]
    g[[5, 17]] = 0.0  # refused steps: the columns do not move
    loads = 16.0 + np.r_[np.zeros((1, 2)), np.cumsum(0.03 * g, 0)]
    runs = [np.c_[rng.normal(size=(16, 2)), loads[:16]], np.c_[rng.normal(size=(15, 2)), loads[16:]]]
    with open(tmp_path / "goal0_run0_plan.pkl", "wb") as f:
        pickle.dump(runs, f, protocol=2)
    cfg = ImportConfig(layout="sequence", state_columns=(2, 3), actions="from_state", action_columns=(0, 1),
                       action_step=0.03)
    with pytest.raises(RecordingError, match=r"goal0_run0_plan.pkl: record 5: action not the env's \(\[0.0, 0.0\]\)"):
        import_recordings(point2d, [tmp_path / "goal0_run0_plan.pkl"], tmp_path / "out", cfg)
    assert not (tmp_path / "out").exists()
    m = import_recordings(point2d, [tmp_path / "goal0_run0_plan.pkl"], tmp_path / "out",
                          dataclasses.replace(cfg, skip_invalid=True))
    b = data.load(tmp_path / "out")
    keep = np.r_[np.arange(15), np.arange(16, 30)]  # transitions within the two runs (not across)
    keep = keep[np.any(g[keep] != 0, 1)]
    np.testing.assert_array_equal(b.u, g[keep])
    assert m["skipped"] == {"action not the env's": 2}
    assert m["counts"]["episodes"] == 2


def test_errors_name_the_file_and_the_record(point2d, tmp_path):
    eps = _episodes(np.random.default_rng(5), [6])
    x, u, x_next, _, _ = _as_transitions(eps)
    x_next[3, 1] = np.nan
    np.savez(tmp_path / "bad.npz", x=x, u=u, x_next=x_next)
    with pytest.raises(RecordingError, match=r"bad.npz: record 3: non-finite state"):
        import_recordings(point2d, [tmp_path / "bad.npz"], tmp_path / "o1")
    m = import_recordings(point2d, [tmp_path / "bad.npz"], tmp_path / "o1", ImportConfig(skip_invalid=True))
    assert m["skipped"] == {"non-finite state": 1} and m["counts"]["transitions"] == 5
    np.savez(tmp_path / "short.npz", x=x, u=u)
    with pytest.raises(RecordingError, match=r"short.npz: lacks array\(s\) \['x_next'\]"):
        import_recordings(point2d, [tmp_path / "short.npz"], tmp_path / "o2")
    with pytest.raises(RecordingError, match=r"state_columns asks for column 5"):
        import_recordings(point2d, [tmp_path / "bad.npz"], tmp_path / "o2", ImportConfig(state_columns=(0, 5)))
    (tmp_path / "short.csv").write_text("x0,x1,u0,u1,x_next0,x_next1\n1,2,1,1,3,4\n\n5,6\n")
    with pytest.raises(RecordingError, match=r"short.csv: line 4 has 2 fields, the header 6"):
        import_recordings(point2d, [tmp_path / "short.csv"], tmp_path / "o2")
    (tmp_path / "rec.txt").write_text("1 2 3")
    with pytest.raises(RecordingError, match=r"rec.txt: cannot tell the format from the suffix '.txt'"):
        import_recordings(point2d, [tmp_path / "rec.txt"], tmp_path / "o2")
    with pytest.raises(RecordingError, match=r"nothere.npz: no such file"):
        import_recordings(point2d, [tmp_path / "nothere.npz"], tmp_path / "o2")
    np.savez(tmp_path / "one.npz", x=x[:1], u=u[:1])  # one sample: no transition
    with pytest.raises(RecordingError, match=r"no valid transitions"):
        import_recordings(point2d, [tmp_path / "one.npz"], tmp_path / "o2", ImportConfig(layout="sequence"))
    from scipy.io import savemat

    savemat(tmp_path / "odd.mat", {"D": np.zeros((3, 7))})
    with pytest.raises(RecordingError, match=r"odd.mat: matrix 'D' has shape \(3, 7\)"):
        import_recordings(point2d, [tmp_path / "odd.mat"], tmp_path / "o2")
    with pytest.raises(ValueError, match=r"layout = 'rows' must be one of"):
        ImportConfig(layout="rows")
    with pytest.raises(ValueError, match=r"needs action_columns"):
        ImportConfig(actions="from_state")


def test_reimport_keeps_refuses_and_is_deterministic(point2d, tmp_path):
    eps = _episodes(np.random.default_rng(6), [8, 9, 10])
    x, u, x_next, failed, episode = _as_transitions(eps)
    np.savez(tmp_path / "rec.npz", x=x, u=u, x_next=x_next, failed=failed, episode=episode)
    m1 = import_recordings(point2d, [tmp_path], tmp_path / "out")  # a directory: its recordings
    m2 = import_recordings(point2d, [tmp_path / "rec.npz"], tmp_path / "again")
    assert [s["sha256"] for s in m1["shards"]] == [s["sha256"] for s in m2["shards"]]
    assert import_recordings(point2d, [tmp_path], tmp_path / "out") == json.loads(
        (tmp_path / "out" / "manifest.json").read_text())
    with pytest.raises(ValueError, match=r"holds another dataset \(differs in \['shard_size'\]\)"):
        import_recordings(point2d, [tmp_path], tmp_path / "out", ImportConfig(shard_size=3))
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "notes.txt").write_text("mine")
    with pytest.raises(ValueError, match=r"non-empty directory without a dataset manifest"):
        import_recordings(point2d, [tmp_path / "rec.npz"], tmp_path / "full")
    # the start belief over the three first states (n = 2): their mean and covariance
    first = np.stack([e[0][0] for e in eps])
    np.testing.assert_allclose(m1["start_belief"]["mean"], first.mean(0), rtol=1e-6)
    np.testing.assert_allclose(m1["start_belief"]["cov"], np.cov(first, rowvar=False), rtol=1e-6)


def test_cli(tmp_path, capsys):
    eps = _episodes(np.random.default_rng(7), [5, 5, 5])
    x, u, x_next, failed, episode = _as_transitions(eps)
    np.savez(tmp_path / "rec.npz", x=x, u=u, x_next=x_next, failed=failed, episode=episode)
    assert main(["env=point2d", f"source={tmp_path / 'rec.npz'}", f"out={tmp_path / 'out'}"]) == 0
    assert "imported 15 transitions in 3 episodes" in capsys.readouterr().out
    assert main(["env=point2d", f"out={tmp_path / 'o2'}"]) == 2
    assert "source=<file or directory>" in capsys.readouterr().err
    assert main(["env=point2d", f"source={tmp_path / 'rec.npz'}", f"out={tmp_path / 'o3'}", "layout=rows"]) == 2
    assert "layout = 'rows' must be one of" in capsys.readouterr().err

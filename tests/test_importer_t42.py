"""A real T42's test paths (avishais/t42_autonomous_system's layout) imported as transitions and as
held-out executions (beliefjax.importer, beliefjax.executions): small recordings of the same layout,
written here, the good path and every bad input's message, and nothing written on a refusal."""

from __future__ import annotations

import dataclasses
import pickle

import numpy as np
import pytest

from beliefjax import data, executions, make
from beliefjax.config import compose, to_container
from beliefjax.importer import ImportConfig, RecordingError, import_recordings, main

# Their action set and the state columns of a test path: x, y (mm), angle, 4 finger markers, 2 loads
ACTION_SET = ((0, 0), (1, 1), (-1, -1), (1, -1), (-1, 1), (1.5, 0), (-1.5, 0), (0, 1.5), (0, -1.5))
T42 = ImportConfig(format="pickle", layout="sequence", state_columns=(0, 1, 11, 12), action_set=ACTION_SET)
COLS = [0, 1, 11, 12]


@pytest.fixture(scope="module")
def hand():
    return make("hand")


def _plan(rng, length):
    """An action sequence of their kind: segments of one action each."""
    cuts = np.sort(rng.choice(np.arange(1, length), 2, replace=False))
    seg = rng.integers(1, len(ACTION_SET), 3)
    return np.array(ACTION_SET, float)[np.repeat(seg, np.diff(np.r_[0, cuts, length]))]


def _states(rng, t):
    """(t, 13) states: object x, y in mm drifting, angle, markers in m, integer loads."""
    s = np.zeros((t, 13))
    s[:, :2] = np.array([20.0, 105.0]) + np.cumsum(rng.normal(0, 0.3, (t, 2)), 0)
    s[:, 2] = 0.9 + 0.01 * np.arange(t)
    s[:, 3:11] = rng.uniform(0.0, 0.1, (t, 8))
    s[:, 11:] = np.round(np.array([90.0, -110.0]) + np.cumsum(rng.normal(0, 2, (t, 2)), 0))
    return s


def _test_paths(rng, lengths=((12, 11, True), (10, 4, False), (8, 9, True)), obj="cyl35"):
    """[action_seq, test_paths, object, success] with (actions, states, success) per path: a full
    path one state short of its sequence, a drop after 4 states, a path of A + 1 states."""
    seqs = [_plan(rng, a) for a, _, _ in lengths]
    runs = [_states(rng, t) for _, t, _ in lengths]
    return [seqs, runs, obj, [ok for _, _, ok in lengths]]


def _write(path, obj):
    with open(path, "wb") as f:
        pickle.dump(obj, f, protocol=2)
    return path


def test_test_paths_as_transitions(hand, tmp_path):
    rec = _test_paths(np.random.default_rng(0))
    rec[0][0][0] = (0.0, 1.5)  # one finger alone: an action of theirs that the simulated hand lacks
    f = _write(tmp_path / "testpaths_cyl35_d_v0.pkl", rec)
    m = import_recordings(hand, [f], tmp_path / "out", T42)
    b = data.load(tmp_path / "out", env="hand")
    seqs, runs, _, success = rec
    x = np.concatenate([s[:-1, COLS] for s in runs])
    x_next = np.concatenate([s[1:, COLS] for s in runs])
    u = np.concatenate([a[:len(s) - 1] for a, s in zip(seqs, runs)])  # sample t's action is a[t]
    np.testing.assert_allclose(b.x, x, rtol=1e-6)
    np.testing.assert_allclose(b.x_next, x_next, rtol=1e-6)
    np.testing.assert_array_equal(b.u, u)
    np.testing.assert_array_equal(b.episode, np.repeat([0, 1, 2], [10, 3, 8]))
    np.testing.assert_array_equal(b.failed, np.arange(21) == 12)  # the dropped path's last transition
    assert m["counts"] == dict(transitions=21, episodes=3, failures=1)
    assert m["imported"]["sources"][0]["sha256"] == data.sha256(f)
    assert m["objects_per_source"] == ["cyl35"] and m["episodes_per_source"] == [3]
    assert "output" not in m["imported"]  # fields added later are recorded only when set
    # the hand's own actions lack (0, +-1.5) and (+-1.5, 0): without action_set they are refused
    with pytest.raises(RecordingError, match=r"record 0: action not the env's \(\[0.0, 1.5\]\), path 0 sample 0"):
        import_recordings(hand, [f], tmp_path / "o2", dataclasses.replace(T42, action_set=None))


def test_test_paths_as_executions(hand, tmp_path):
    rng = np.random.default_rng(1)
    a = _write(tmp_path / "testpaths_cyl35_d_v0.pkl", _test_paths(rng))
    b = _write(tmp_path / "testpaths_poly6_d_v0.pkl", _test_paths(rng, obj="poly6"))
    cfg = dataclasses.replace(T42, output="executions", paths=(0, 1))
    m = import_recordings(hand, [a, b], tmp_path / "held", cfg)
    e = executions.load(tmp_path / "held")
    assert len(e) == 4 and m["counts"] == dict(executions=4, states=30, failed=2)
    assert e.objects == ("cyl35", "cyl35", "poly6", "poly6") and m["executions_per_source"] == [2, 2]
    np.testing.assert_array_equal(e.num_states, [11, 4, 11, 4])
    np.testing.assert_array_equal(e.num_actions, [12, 10, 12, 10])  # the whole sequence, past a drop too
    np.testing.assert_array_equal(e.failed, [False, True, False, True])
    np.testing.assert_array_equal(e.index, [0, 1, 0, 1])
    seqs, runs, _, _ = pickle.loads(b.read_bytes())
    states, actions = e.recorded(3)
    np.testing.assert_allclose(states, runs[1][:, COLS], rtol=1e-6)
    np.testing.assert_array_equal(actions, seqs[1][:3])
    np.testing.assert_array_equal(e.actions[3, :10], seqs[1])
    assert np.isnan(e.actions[3, 10:]).all() and np.isnan(e.states[1, 4:]).all()
    np.testing.assert_allclose(e.start[2], runs[0][0, COLS], rtol=1e-6)
    # the same import again keeps (and verifies) what is there; another config is refused
    assert import_recordings(hand, [a, b], tmp_path / "held", cfg) == m
    with pytest.raises(ValueError, match=r"differs in \['paths'\]"):
        import_recordings(hand, [a, b], tmp_path / "held", dataclasses.replace(cfg, paths=(2,)))
    with pytest.raises(data.DatasetError, match=r"format is 'beliefjax-executions'"):
        data.load(tmp_path / "held")


def test_sequence_npz_as_executions(hand, tmp_path):
    # any layout=sequence recording gives executions: split at episodes and after a drop
    x = np.arange(28, dtype=float).reshape(7, 4)
    u = np.array(ACTION_SET[1:] + ACTION_SET[1:2], float)[:7]
    np.savez(tmp_path / "seq.npz", x=x, u=u, done=np.array([0, 0, 1, 0, 0, 0, 0], bool),
             episode=np.array([0, 0, 0, 0, 0, 1, 1]))
    import_recordings(hand, [tmp_path / "seq.npz"], tmp_path / "out",
                      dataclasses.replace(T42, format="auto", state_columns=None, output="executions"))
    e = executions.load(tmp_path / "out")
    np.testing.assert_array_equal(e.num_states, [3, 2, 2])
    np.testing.assert_array_equal(e.num_actions, [2, 1, 1])
    np.testing.assert_array_equal(e.failed, [True, False, False])
    np.testing.assert_array_equal(e.actions[0, :2], u[:2])
    assert e.objects == ("", "", "")


@pytest.mark.parametrize("case, match", [
    ("three entries", r"bad.pkl: a test-path pickle holds \[action sequences, paths, object, success flags\]; "
                      r"this one has 3 entries"),
    ("counts differ", r"bad.pkl: holds 3 action sequences, 2 paths and 3 success flags"),
    ("a dict", r"bad.pkl: expected a non-empty list .* found dict"),
    ("a rollout", r"bad.pkl: expected .* found one array of shape \(9, 4\) \(states alone"),
    ("error triples", r"bad.pkl: record 0 is ndarray of length 3, expected \(state, action, next_state, done\)"),
    ("NaN load", r"bad.pkl: record 13: non-finite state \(.*nan.*\), path 1 sample 2; 2 such transition"),
    ("a path without loads", r"bad.pkl: path 1: 11 state columns, path 0 has 13"),
    ("no loads at all", r"bad.pkl: records have 4 state columns, state_columns asks for column 12"),
    ("no object", r"bad.pkl: names no object \(entry 2 is None\); set object=<name>"),
    ("another object", r"bad.pkl: holds object 'cyl35', not object = 'cyl30'"),  # good.pkl's is cyl30
    ("short path", r"bad.pkl: path 0: marked successful but records 5 states of its 12-action sequence "
                   r"\(more than path_slack = 2 short\)"),
    ("long path", r"bad.pkl: path 2: 10 states for 8 actions; an action sequence covers at most its length \+ 1"),
    ("foreign action", r"bad.pkl: record 3: action not in action_set \(\[2.0, 0.0\]\), path 0 sample 3"),
    ("a flag not a bool", r"bad.pkl: path 1: success flag is 'no', expected true or false"),
    ("paths beyond", r"bad.pkl: paths = \[0, 7\] names \[7\]; the file holds 3 executions"),
])
def test_bad_input_is_refused_naming_file_and_record(hand, tmp_path, case, match):
    rng = np.random.default_rng(2)
    seqs, runs, obj, success = _test_paths(rng)
    cfg = T42
    if case == "three entries":
        rec = [seqs, runs, obj]
    elif case == "counts differ":
        rec = [seqs, runs[:2], obj, success]
    elif case == "a dict":
        rec = {"paths": runs}
    elif case == "a rollout":  # their processed rollouts: one (T, 4) array of states, no actions
        rec = runs[0][:9, COLS]
    elif case == "error triples":  # their prediction_analysis results: [horizon, length, RMSE] per trial
        rec = [np.array([10.0, 3.2, 0.4]), np.array([50.0, 12.0, 1.1])]
    elif case == "NaN load":
        runs[1][2, 12] = np.nan
        rec = [seqs, runs, obj, success]
    elif case == "a path without loads":
        runs[1] = runs[1][:, :11]
        rec = [seqs, runs, obj, success]
    elif case == "no loads at all":
        rec = [seqs, [s[:, :4] for s in runs], obj, success]
    elif case == "no object":
        rec = [seqs, runs, None, success]
    elif case == "another object":
        rec, cfg = [seqs, runs, obj, success], dataclasses.replace(T42, object="cyl30")
    elif case == "short path":
        runs[0] = runs[0][:5]
        rec = [seqs, runs, obj, success]
    elif case == "long path":
        runs[2] = np.r_[runs[2], runs[2][-1:]]
        rec = [seqs, runs, obj, success]
    elif case == "foreign action":
        seqs[0][3] = (2.0, 0.0)
        rec = [seqs, runs, obj, success]
    elif case == "a flag not a bool":
        rec = [seqs, runs, obj, [True, "no", True]]
    else:
        rec, cfg = [seqs, runs, obj, success], dataclasses.replace(T42, paths=(0, 7))
    # a good file first (where the config fits it), so that a refusal writes nothing of it either
    good = _write(tmp_path / "good.pkl", _test_paths(rng, obj="cyl30"))
    bad = _write(tmp_path / "bad.pkl", rec)
    sources = [bad] if case == "paths beyond" else [good, bad]
    for output in ("transitions", "executions"):
        if output == "executions" and case in ("NaN load", "foreign action"):
            continue  # an execution is refused whole: below
        with pytest.raises(RecordingError, match=match):
            import_recordings(hand, sources, tmp_path / "out", dataclasses.replace(cfg, output=output))
        assert not (tmp_path / "out").exists()


def test_bad_execution_is_refused_whole_or_dropped(hand, tmp_path):
    rng = np.random.default_rng(3)
    seqs, runs, obj, success = _test_paths(rng)
    runs[1][2, 12] = np.nan  # a NaN load
    seqs[2][6] = (2.0, 0.0)  # an action of no T42's
    f = _write(tmp_path / "bad.pkl", [seqs, runs, obj, success])
    cfg = dataclasses.replace(T42, output="executions")
    with pytest.raises(RecordingError, match=r"bad.pkl: record 13: non-finite state \(.*nan.*\), path 1 sample 2; "
                                             r"skip_invalid=true drops the execution"):
        import_recordings(hand, [f], tmp_path / "out", cfg)
    with pytest.raises(RecordingError, match=r"bad.pkl: path 2, action 6: action not in action_set \(\[2.0, 0.0\]\)"):
        import_recordings(hand, [f], tmp_path / "out", dataclasses.replace(cfg, paths=(0, 2)))
    assert not (tmp_path / "out").exists()
    m = import_recordings(hand, [f], tmp_path / "out", dataclasses.replace(cfg, skip_invalid=True))
    assert m["counts"]["executions"] == 1 and m["skipped"] == {"non-finite state": 1, "action not in action_set": 1}
    assert executions.load(tmp_path / "out").index.tolist() == [0]


def test_object_named_by_the_config_and_config_errors(hand, tmp_path):
    seqs, runs, _, success = _test_paths(np.random.default_rng(4))
    f = _write(tmp_path / "p.pkl", [seqs, runs, "", success])
    m = import_recordings(hand, [f], tmp_path / "out", dataclasses.replace(T42, object="egg50"))
    assert m["objects_per_source"] == ["egg50"]
    with pytest.raises(ValueError, match=r"output = 'executions' keeps episodes .* needs layout = 'sequence'"):
        ImportConfig(output="executions")
    with pytest.raises(ValueError, match=r"action_set = .* of one width"):
        ImportConfig(action_set=((1, 1), (1,)))
    with pytest.raises(ValueError, match=r"paths = \(-1,\) must be execution indices >= 0"):
        ImportConfig(paths=(-1,))
    with pytest.raises(RecordingError, match=r"action_set's actions have 3 entries; the env's have 2"):
        import_recordings(hand, [f], tmp_path / "o2", dataclasses.replace(T42, object="x", action_set=((1, 1, 1),)))
    np.savez(tmp_path / "t.npz", x=np.zeros((2, 4)), u=np.ones((2, 2)), x_next=np.ones((2, 4)))
    with pytest.raises(RecordingError, match=r"t.npz: paths = \[0\] picks executions of a pickle of several"):
        import_recordings(hand, [tmp_path / "t.npz"], tmp_path / "o2", ImportConfig(paths=(0,)))


def test_cli_preset(tmp_path, capsys):
    c = to_container(compose("importer", ["importing=t42", "source=a", "out=b"]))
    assert (c["format"], c["layout"], c["state_columns"]) == ("pickle", "sequence", [0, 1, 11, 12])
    assert sorted(map(tuple, c["action_set"])) == sorted(ACTION_SET)
    f = _write(tmp_path / "testpaths_cyl35_d_v0.pkl", _test_paths(np.random.default_rng(5)))
    assert main(["env=hand", "importing=t42", f"source={f}", f"out={tmp_path / 'out'}"]) == 0
    assert "imported 21 transitions in 3 episodes (1 failures) of hand" in capsys.readouterr().out
    assert main(["env=hand", "importing=t42", "output=executions", f"source={f}", f"out={tmp_path / 'e'}"]) == 0
    assert "imported 3 executions of 24 states (1 failed) of hand" in capsys.readouterr().out
    assert main(["env=hand", "importing=t42", "object=cyl30", f"source={f}", f"out={tmp_path / 'o'}"]) == 2
    assert "holds object 'cyl35', not object = 'cyl30'" in capsys.readouterr().err

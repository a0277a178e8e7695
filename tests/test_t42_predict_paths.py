"""The pieces of experiments/real_hand/predict_paths.py that are not models: the authors' smoothing
(against a plain loop), the section sampler's bounds and bins, the belief metrics and the binning."""

from __future__ import annotations

import numpy as np

from experiments.real_hand.predict_paths import BINS, belief_metrics, binned_medians, sample_sections, smooth


def test_smooth_is_their_interior_running_mean():
    rng = np.random.default_rng(0)
    s = rng.normal(size=(250, 4)).cumsum(0)
    out = smooth(s)
    ref = s.copy()
    for cols, w in (((0, 1), 40), ((2, 3), 100)):
        for i in range(w // 2, len(s) - w // 2):
            ref[i, list(cols)] = s[i - w // 2:i + w // 2, list(cols)].mean(0)
    np.testing.assert_allclose(out, ref, rtol=1e-10, atol=1e-10)
    np.testing.assert_array_equal(out[:20], np.c_[s[:20, :2], s[:20, 2:]])  # the first w/2 samples raw
    np.testing.assert_array_equal(smooth(s[:30]), s[:30])  # shorter than the window: left raw


def test_sections_fit_their_paths_and_bins():
    lengths = np.array([1200, 700, 45])
    trials = sample_sections(lengths, per_bin=30, uniform=10, rng=np.random.default_rng(1))
    for p, st, h, name in trials:
        assert 1 <= h <= lengths[p] - 1 and 0 <= st and st + h <= lengths[p]
        if name != "uniform":
            lo, hi = BINS[name]
            assert lo <= h <= (lengths[p] - 1 if hi is None else hi)
    names = [(p, n) for p, _, _, n in trials]
    assert names.count((2, "h>=500")) == 0 and names.count((2, "40<=h<=60")) == 30  # 44 steps: 40-44 only
    assert names.count((0, "h>=500")) == 30 and names.count((1, "uniform")) == 10


def test_belief_metrics():
    t = 60
    states = np.zeros((t, 4))
    states[:, 0] = np.arange(t)  # moves 1 mm a step in x
    mean = states.copy()
    mean[:, 0] += 0.5  # the belief 0.5 mm off
    cov = np.tile(np.eye(2), (t, 1, 1))
    cov[30:] *= 0.01  # sd 0.1 mm from step 30: the recording is 5 sd off, outside the 95 % region
    m = belief_metrics(states, mean, cov, np.full(t - 1, 0.99))
    assert m["err_10"] == m["err_50"] == m["err_full"] == 0.5 and m["horizon"] == t - 1
    np.testing.assert_allclose(m["in95"], 29 / 59)
    np.testing.assert_allclose(m["p_valid"], 0.99 ** 59)
    assert belief_metrics(states[:20], mean, cov, np.ones(t))["err_50"] is None


def test_binned_medians():
    h = np.array([5, 10, 50, 55, 600, 700, 30])
    e = np.array([1.0, 3.0, 2.0, 4.0, 10.0, 20.0, 99.0])
    g = np.array(["a", "b", "a", "a", "b", "b", "a"])
    b = binned_medians(h, e, g)
    assert b["h<=20"] == dict(median=2.0, median_of_objects=2.0, n=2, objects=2)
    assert b["40<=h<=60"]["median"] == 3.0 and b["h>=500"]["median"] == 15.0 and b["h>=500"]["objects"] == 1

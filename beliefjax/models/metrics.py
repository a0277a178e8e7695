"""Held-out quality of the models (numpy only): RMSE, Gaussian NLL, interval coverage, AUC, Brier."""

from __future__ import annotations

import math

import numpy as np

# Probability mass of a Gaussian within 1 and 2 standard deviations.
NOMINAL_1SIGMA = math.erf(1 / math.sqrt(2))
NOMINAL_2SIGMA = math.erf(2 / math.sqrt(2))


def gaussian_report(y: np.ndarray, mean: np.ndarray, var: np.ndarray) -> dict:
    """Per output dimension and overall: RMSE, NLL of y under N(mean, var), and the fraction of y within
    the predicted 1-sigma and 2-sigma intervals (nominal 68.3% / 95.4%). All arrays (N, n)."""
    y, mean, var = (np.asarray(a, np.float64) for a in (y, mean, var))
    var = np.maximum(var, 1e-300)
    err = y - mean
    z = np.abs(err) / np.sqrt(var)
    nll = 0.5 * (np.log(2 * math.pi * var) + err**2 / var)
    per_dim = dict(rmse=np.sqrt(np.mean(err**2, 0)).tolist(), nll=np.mean(nll, 0).tolist(),
                   within_1sigma=np.mean(z <= 1, 0).tolist(), within_2sigma=np.mean(z <= 2, 0).tolist())
    return dict(n=int(len(y)), rmse=float(np.sqrt(np.mean(err**2))), nll=float(np.mean(nll)),
                within_1sigma=float(np.mean(z <= 1)), within_2sigma=float(np.mean(z <= 2)),
                nominal_1sigma=NOMINAL_1SIGMA, nominal_2sigma=NOMINAL_2SIGMA, per_dim=per_dim)


def auc(labels: np.ndarray, scores: np.ndarray) -> float:
    """Area under the ROC curve (Mann-Whitney statistic with tied scores counted one half)."""
    from scipy.stats import rankdata

    labels = np.asarray(labels).astype(bool)
    n_pos, n_neg = int(labels.sum()), int((~labels).sum())
    if n_pos == 0 or n_neg == 0:
        return float("nan")
    ranks = rankdata(np.asarray(scores, np.float64))
    return float((ranks[labels].sum() - n_pos * (n_pos + 1) / 2) / (n_pos * n_neg))


def brier(labels: np.ndarray, prob: np.ndarray) -> float:
    """Mean squared difference between predicted probabilities and 0/1 outcomes."""
    return float(np.mean((np.asarray(prob, np.float64) - np.asarray(labels, np.float64)) ** 2))


def classifier_report(failed: np.ndarray, p_fail: np.ndarray) -> dict:
    failed = np.asarray(failed).astype(bool)
    base = failed.mean()
    return dict(n=int(len(failed)), failure_rate=float(base), auc=auc(failed, p_fail), brier=brier(failed, p_fail),
                brier_constant=float(base * (1 - base)), mean_p_fail=float(np.mean(p_fail)))

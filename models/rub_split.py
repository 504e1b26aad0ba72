"""Light or severe from the estimated contact fraction, the number the contract draws the line on.

The contract (docs/contract.md, Classes) parts a light rub from a severe one at a contact fraction
of 0.5: severe has more than half of the record's blade passes in contact. The fraction regressor
beside every model (``models.severity``) estimates that number from the per-pass envelope profile,
which the classifiers do not read; in the record's own terms it parts the two better than the
classifier does (benchmarks/results/rub_split.md).

So a model keeps its classifier's probability of a rub, light plus severe, and divides it by
``P(severe | rub) = expit(slope * (f - 0.5) + intercept)``, with ``f`` the regressor's raw estimate
(``split_rubs``). The logistic is fitted to out-of-fold estimates of the training split's rub
rows (``fit_rub_split``), in folds that keep a record and its noisy copies together, so that it
sees the regressor's errors on records it did not learn.
"""
from __future__ import annotations

import numpy as np
from scipy.special import expit

from rubdx.classes import CLASS_ID

LIGHT, SEVERE = CLASS_ID["light_rub"], CLASS_ID["severe_rub"]
BOUNDARY = 0.5  # the contract's light/severe contact fraction (docs/contract.md, Classes)
SPLIT_FOLDS = 5  # out-of-fold estimates: each fold's regressor learns 4/5 of the training records


def fit_rub_split(fraction_oof: np.ndarray, severe: np.ndarray) -> tuple[float, float]:
    """(slope, intercept) of the logistic ``P(severe) = expit(slope (f - 0.5) + intercept)`` of
    out-of-fold fraction estimates ``fraction_oof`` against ``severe`` (bool per rub row), fitted by
    maximum likelihood without a penalty (two parameters, thousands of rows)."""
    from sklearn.linear_model import LogisticRegression

    f = np.asarray(fraction_oof, float).reshape(-1, 1) - BOUNDARY
    severe = np.asarray(severe, bool)
    if f.shape[0] != severe.shape[0] or len(np.unique(severe)) < 2:
        raise ValueError("fit_rub_split: needs one estimate per row and both light and severe rows")
    lr = LogisticRegression(C=np.inf, max_iter=1000).fit(f, severe)  # C = inf: no penalty
    return float(lr.coef_[0, 0]), float(lr.intercept_[0])


def severe_given_rub(fraction: np.ndarray, split: tuple[float, float]) -> np.ndarray:
    """P(severe | rub) per row from the raw fraction estimates and ``fit_rub_split``'s (slope, intercept)."""
    slope, intercept = split
    return expit(slope * (np.asarray(fraction, float) - BOUNDARY) + intercept)


def split_rubs(proba: np.ndarray, fraction: np.ndarray, split: tuple[float, float]) -> np.ndarray:
    """(n, 4) probabilities in CLASSES order with the rub probability (light + severe) of ``proba``
    kept and divided by ``severe_given_rub``; normal and unbalance unchanged."""
    out = np.array(proba, dtype=float, copy=True)
    rub = out[:, LIGHT] + out[:, SEVERE]
    q = severe_given_rub(fraction, split)
    out[:, LIGHT], out[:, SEVERE] = rub * (1.0 - q), rub * q
    return out


def split_folds(strata: np.ndarray, groups: np.ndarray, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """(fitted rows, held-out rows) of ``SPLIT_FOLDS`` folds stratified by ``strata`` that keep each
    ``groups`` value (a record and its noisy copies) in one fold, seeded."""
    from sklearn.model_selection import StratifiedGroupKFold

    folds = StratifiedGroupKFold(SPLIT_FOLDS, shuffle=True, random_state=seed)
    return list(folds.split(np.zeros(len(strata)), strata, groups))


def out_of_fold(make_regressor, X: np.ndarray, y: np.ndarray, groups: np.ndarray, strata: np.ndarray,
                seed: int) -> np.ndarray:
    """Estimates of ``y`` for every row of ``X`` by a regressor (``make_regressor()``) fitted on the
    other folds (``split_folds``)."""
    oof = np.empty(len(y), float)
    for fit_rows, held in split_folds(strata, groups, seed):
        oof[held] = make_regressor().fit(X[fit_rows], y[fit_rows]).predict(X[held])
    return oof

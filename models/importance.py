"""Permutation importance of a fitted classifier (Breiman, Machine Learning 45, 2001, Sec. 10): the
drop in macro-F1 when one feature's column is shuffled, averaged over repeats, read in a few large
batches.

``sklearn.inspection.permutation_importance`` calls the model once per feature and repeat, 5 x 170
small predictions for rubdx's features; on a model whose every call costs threads and Python
overhead (a gradient-boosted classifier) that was about 5 s of a 240-record ``rubdx adapt``.
``permutation_importance`` here stacks the permuted copies of many columns into one matrix of at
most ``BATCH_VALUES`` values and calls the model once for them all. It draws the same permutations
as scikit-learn 1.9 (one seed from ``random_state``, a fresh ``RandomState(seed)`` per column whose
index array is shuffled again before each repeat, each shuffle composed onto the last), so its
importances are scikit-learn's wherever the model reads a row the same in any batch: exactly for
hgb and the SVC (tested), and for logistic regression up to its BLAS's last digits (1e-14 in a
decision function between batch sizes), which moves a label only on an exact tie.
"""
from __future__ import annotations

import numpy as np

from rubdx.models.loading import small_batch_threads

BATCH_VALUES = 10_000_000  # values (rows x features) predicted at once: 80 MB of float64, about 3x that
#                            at the peak with a scaled pipeline's two copies (logreg, svm)


def permuted_columns(values: np.ndarray, seed: int, n_repeats: int) -> np.ndarray:
    """(n_repeats, n) the column ``values`` as each repeat reads it: a ``RandomState(seed)`` shuffles
    an index array before each repeat, and each repeat's column is the last one taken through it."""
    rs = np.random.RandomState(seed)
    idx = np.arange(len(values))
    col = np.asarray(values).copy()
    out = np.empty((n_repeats, len(col)), dtype=col.dtype)
    for r in range(n_repeats):
        rs.shuffle(idx)
        col = col[idx]
        out[r] = col
    return out


def permutation_importance(model, X: np.ndarray, y: np.ndarray, n_repeats: int = 5,
                           random_state: int = 0) -> np.ndarray:
    """(n_features,) mean drop in macro-F1 of ``model.predict`` on (``X``, ``y``) when each column
    is shuffled, over ``n_repeats`` shuffles (module docstring: scikit-learn's permutations)."""
    X = np.asarray(X, float)
    n, n_features = X.shape
    if n == 0 or n_repeats < 1:
        raise ValueError(f"permutation_importance: needs rows and n_repeats >= 1, got {X.shape}, {n_repeats}")
    seed = np.random.RandomState(random_state).randint(np.iinfo(np.int32).max + 1)
    baseline = macro_f1(y, _predict(model, X)[None])[0]
    rows = max(1, BATCH_VALUES // n_features)  # rows a call reads
    drops = np.empty((n_features, n_repeats))
    per_batch = rows // (n * n_repeats)  # columns whose copies go in one stack
    if per_batch == 0:  # a set too large for one column's copies: one copy of X at a time, read in chunks
        copy = X.copy()
        for j in range(n_features):
            for r, col in enumerate(permuted_columns(X[:, j], seed, n_repeats)):
                copy[:, j] = col
                pred = np.concatenate([_predict(model, copy[a:a + rows]) for a in range(0, n, rows)])
                drops[j, r] = baseline - macro_f1(y, pred[None])[0]
            copy[:, j] = X[:, j]
        return drops.mean(axis=1)
    for lo in range(0, n_features, per_batch):
        cols = range(lo, min(lo + per_batch, n_features))
        stack = np.repeat(X[None], len(cols) * n_repeats, axis=0)  # (copies, n, n_features)
        for i, j in enumerate(cols):
            stack[i * n_repeats:(i + 1) * n_repeats, :, j] = permuted_columns(X[:, j], seed, n_repeats)
        pred = _predict(model, stack.reshape(-1, n_features)).reshape(len(cols) * n_repeats, n)
        drops[lo:lo + len(cols)] = (baseline - macro_f1(y, pred)).reshape(len(cols), n_repeats)
    return drops.mean(axis=1)


def macro_f1(y: np.ndarray, pred: np.ndarray) -> np.ndarray:
    """(copies,) macro-F1 of each row of ``pred`` (copies, n) against ``y`` (n,), as
    ``sklearn.metrics.f1_score(y, p, average="macro")`` reads it: per label of y or p,
    2 TP / (2 TP + FP + FN) = 2 TP / (predicted + true), averaged over those labels. One vectorised
    count for every copy: f1_score's per-call checks cost 1.8 s of the 2.2 s of 850 small copies."""
    y, pred = np.asarray(y), np.atleast_2d(np.asarray(pred))
    labels = np.unique(np.concatenate([y, pred.ravel()]))
    t, p = np.searchsorted(labels, y), np.searchsorted(labels, pred)
    k, c = len(labels), len(pred)
    offset = np.arange(c)[:, None] * k
    predicted = np.bincount((p + offset).ravel(), minlength=c * k).reshape(c, k)
    hits = np.bincount((p + offset)[p == t[None, :]], minlength=c * k).reshape(c, k)
    true = np.bincount(t, minlength=k)[None, :]
    present = (predicted + true) > 0
    f1 = np.where(present, 2.0 * hits / np.maximum(predicted + true, 1), 0.0)
    return f1.sum(axis=1) / present.sum(axis=1)


def _predict(model, X: np.ndarray) -> np.ndarray:
    """``model.predict(X)``, on one OpenMP thread below ``loading.SMALL_BATCH`` rows (waking the
    threads costs a small batch more than its trees: ``loading.small_batch_threads``)."""
    with small_batch_threads(len(X)):
        return np.asarray(model.predict(X))

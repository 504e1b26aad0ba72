"""How rubdx pools probabilities: the normalised mean of log-probabilities.

One rule for the records a recording is cut into (``predict``), for the windows of a CNN without a
record head (``cnn_inference``) and for an ensemble's members
(``ensemble``): the geometric mean of the distributions, renormalised, i.e. the product of the
likelihoods of independent looks at the same class (a window that is sure it is not a rub vetoes
more strongly than an arithmetic mean lets it). The windows are looks at one condition only while
the machine holds it: a rub that starts part-way through a recording is read from its own windows
(``read_windows``).
"""
from __future__ import annotations

import numpy as np

PROBA_FLOOR = 1e-12  # log of a probability of 0 (a tree's leaf) is taken at this floor


def log_proba(p: np.ndarray) -> np.ndarray:
    """log of probabilities, floored at ``PROBA_FLOOR``."""
    return np.log(np.clip(p, PROBA_FLOOR, 1.0))


def normalise_log_proba(logp: np.ndarray) -> np.ndarray:
    """Log-probabilities shifted so that, along the last axis (the classes), they sum to 1."""
    return logp - np.logaddexp.reduce(logp, axis=-1, keepdims=True)


def pool_proba(probas: np.ndarray, axis: int = 0) -> np.ndarray:
    """Probabilities pooled over ``axis`` (windows or models): the normalised mean of their logs."""
    return np.exp(normalise_log_proba(log_proba(np.asarray(probas, float)).mean(axis=axis)))


RUB_RUN_WINDOWS = 2  # consecutive rub windows that make a recording read as healthy a rub in part of it: one
#                      window's misread (the per-record error rate of a 1-s record) does not relabel a recording,
#                      and issue 15 asks a long recording's timeline to switch within two windows of a rub's onset


def read_windows(window_proba: np.ndarray, rub_ids: tuple[int, ...]) -> np.ndarray:
    """Indices of the windows (rows of ``window_proba``, (W, classes)) a recording is read from: all
    of them, unless their pooled label is not a rub (``rub_ids``) while at least RUB_RUN_WINDOWS
    consecutive windows read one; then the windows of every such run (a rub in part of the
    recording: its healthy windows, confident, would otherwise outvote it in the product), as long
    as those windows pool to a rub."""
    p = np.asarray(window_proba, float)
    every = np.arange(len(p))
    if int(np.argmax(pool_proba(p, axis=0))) in rub_ids:
        return every
    rub = np.isin(np.argmax(p, axis=1), rub_ids)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], rub.astype(int), [0]])))  # run starts, ends
    runs = [every[a:b] for a, b in zip(edges[::2], edges[1::2]) if b - a >= RUB_RUN_WINDOWS]
    if not runs:
        return every
    at = np.concatenate(runs)
    # runs of windows each a rub by a hair can pool to a healthy label: then the recording is all its windows'
    return at if int(np.argmax(pool_proba(p[at], axis=0))) in rub_ids else every

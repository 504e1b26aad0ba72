"""How rubdx pools probabilities: the normalised mean of log-probabilities.

One rule for the records a recording is cut into (``predict``), for the windows of a CNN without a
record head (``cnn_inference``) and for an ensemble's members
(``ensemble``): the geometric mean of the distributions, renormalised, i.e. the product of the
likelihoods of independent looks at the same class (a window that is sure it is not a rub vetoes
more strongly than an arithmetic mean lets it).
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

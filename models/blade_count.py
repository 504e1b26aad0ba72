"""The blade count read from the contact-fraction estimate: the count most likely within one blade
of the truth, given how the training rows' out-of-fold estimates missed (issue 15).

The fraction's worth of blades, max(1, rint(f N)), rounds the estimated mean; a count within one
blade (the issue's measure) is best read at the centre of the three adjacent counts that hold the
most of the truth's likely values. ``CountRule`` keeps the training rub rows' out-of-fold fraction
estimates and their errors (truth - estimate); for a record read at f it weighs every training
row by a Gaussian kernel in its estimate's distance from f (bandwidth: Silverman's rule of thumb,
``kernel_bandwidth``), reads each row's error onto f as a count on the record's own N blades,
max(1, rint(clip(f + error, 0, 1) N)), and returns the count c whose window c - 1 .. c + 1 holds
the most weight (of windows that tie, the one whose own count holds the most, then the one nearest
the fraction's worth). With the errors of a fraction the count transfers to another blade count. Chosen
with its bandwidth written down before the fresh sets were read (benchmarks/results/severity.md,
session 19): blades within one +1.1 points on average over the 10 conditions (clean and -5 dB) of
5 fresh sets, 3 of them 16-22 blades, none more than 1.3 points worse.

The training rows' estimates are out of fold: each row read by the regressor and the per-slot
network fitted without its fold, where predict reads the regressor and all the networks fitted on
every row, so the errors the rule weighs are a little wider than predict's (the usual cost of
out-of-fold estimates; the rule then spreads its window's weight a little more).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

CHUNK_RECORDS = 256  # records weighed at once: 256 x 4900 training rows of float64 = 10 MB
TIE = 1e-9  # windows (and counts) within this share of the best weigh the same: float sums of one set of weights


def kernel_bandwidth(values: np.ndarray) -> float:
    """Silverman's rule of thumb for a Gaussian kernel (Silverman 1986, "Density Estimation",
    eq. 3.31): 0.9 min(sd, IQR / 1.34) n^(-1/5), in the units of ``values``."""
    v = np.asarray(values, float)
    iqr = float(np.subtract(*np.percentile(v, [75, 25])))
    spread = min(float(v.std()), iqr / 1.34) if iqr > 0 else float(v.std())
    return 0.9 * max(spread, np.finfo(float).tiny) * len(v) ** -0.2


@dataclass
class CountRule:
    """The training rub rows' out-of-fold contact-fraction ``estimates``, their ``errors`` (truth
    - estimate) and the kernel ``bandwidth`` over the estimates (module docstring)."""

    estimates: np.ndarray
    errors: np.ndarray
    bandwidth: float

    def count(self, fraction: np.ndarray, n_blades: np.ndarray) -> np.ndarray:
        """(B,) blades in contact, 1 .. N, of records read at ``fraction`` on ``n_blades`` each (NaN
        where the fraction is NaN)."""
        f = np.atleast_1d(np.asarray(fraction, float))
        n = np.rint(np.broadcast_to(np.asarray(n_blades, float), f.shape)).astype(int)
        out = np.full(len(f), np.nan)
        read = np.flatnonzero(np.isfinite(f))
        for lo in range(0, len(read), CHUNK_RECORDS):
            rows = read[lo: lo + CHUNK_RECORDS]
            out[rows] = self._count(f[rows], n[rows])
        return out

    def _count(self, f: np.ndarray, n: np.ndarray) -> np.ndarray:
        width = int(n.max()) + 2  # counts 0 .. N + 1, so every window c - 1 .. c + 1 of c in 1 .. N is inside
        with np.errstate(over="ignore", under="ignore"):  # far rows weigh 0
            w = np.exp(-0.5 * ((self.estimates[None, :] - f[:, None]) / self.bandwidth) ** 2)
        k = np.maximum(np.rint(np.clip(f[:, None] + self.errors[None, :], 0.0, 1.0) * n[:, None]), 1).astype(int)
        held = np.bincount((np.arange(len(f))[:, None] * width + k).ravel(), weights=w.ravel(),
                           minlength=len(f) * width).reshape(len(f), width)
        window = held[:, :-2] + held[:, 1:-1] + held[:, 2:]  # column c - 1: the weight of counts c - 1 .. c + 1
        counts = np.arange(1, width - 1)[None, :]
        window[counts > n[:, None]] = -np.inf  # no more blades than the record has
        # ties (one count holding all the weight is in three windows): the count that holds the most
        # itself, then the one nearest the fraction's worth
        best = window >= window.max(axis=1, keepdims=True) * (1 - TIE)
        own = np.where(best, held[:, 1:-1], -np.inf)
        best &= own >= own.max(axis=1, keepdims=True) * (1 - TIE)
        pick = np.argmin(np.where(best, np.abs(counts - f[:, None] * n[:, None]), np.inf), axis=1) + 1.0
        worth = np.clip(np.rint(f * n), 1, n)  # where no training row lies near f: the fraction's worth
        return np.where(held.sum(axis=1) > 0, pick, worth)


def fit_count_rule(estimates: np.ndarray, truth: np.ndarray) -> CountRule:
    """The ``CountRule`` of out-of-fold fraction ``estimates`` of rub rows whose true contact
    fraction is ``truth``."""
    e = np.asarray(estimates, float)
    return CountRule(e.copy(), np.asarray(truth, float) - e, kernel_bandwidth(e))

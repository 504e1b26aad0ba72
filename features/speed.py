"""Shaft speed from the casing signal alone: a harmonic comb over the whitened spectrum.

For each candidate f in [low, high] (Hz) the score is the sum over its harmonics h f <= max_hz of
log(S(h f) / floor) - log(THRESHOLD), with S the Hann amplitude spectrum (the largest of the three
bins around h f, since a line leaks into its neighbours) and floor its running median: harmonics
above THRESHOLD times the floor add, those in the noise subtract, so f/2 loses on its odd
multiples and 2f on the odd harmonics of f it skips; every candidate is judged over the same
span of frequencies (a harmonic comb / sieve, Duifhuis, Willems & Sluyter, JASA 1982). The winner is refined
to the interpolated frequency of the 1X line when that line stands out, else to the
amplitude-weighted mean of (line frequency / h) over the first harmonics.
"""
from __future__ import annotations

import numpy as np
import scipy.fft as sfft
from scipy.ndimage import median_filter

from features.extract import _hann_spectrum, line_amplitude

THRESHOLD = 2.0  # a harmonic counts when it stands at twice the local floor (6 dB)
REFINE_BAND = 0.025  # the refined line must lie within +-2.5 % of the comb's harmonic


def estimate_speed_hz(signals: np.ndarray, fs_hz: float, low_hz: float = 15.0, high_hz: float = 60.0,
                      max_hz: float = 400.0, step_hz: float = 0.01, floor_bins: int = 41) -> np.ndarray:
    """Shaft frequency (Hz) of each row of ``signals`` (m/s^2 at ``fs_hz``) within [low, high]."""
    x = np.ascontiguousarray(signals, dtype=np.float32)
    if x.ndim == 1:
        x = x[None]
    if not 0 < low_hz < high_hz:
        raise ValueError(f"need 0 < low_hz < high_hz, got {low_hz}, {high_hz}")
    n = x.shape[1]
    df = fs_hz / n
    top_hz = max(max_hz, 6 * high_hz) + high_hz
    if top_hz > fs_hz / 2 or 4 * df > low_hz:
        raise ValueError(f"cannot resolve speeds {low_hz}-{high_hz} Hz with {n} samples at {fs_hz} Hz")
    X = sfft.rfft(x - x.mean(axis=1, keepdims=True), axis=1)
    spec = _hann_spectrum(X, n, int(top_hz / df) + 4).astype(np.float64)
    floor = median_filter(spec, size=(1, floor_bins), mode="nearest")
    tiny = np.finfo(float).tiny
    peak3 = np.maximum(np.maximum(spec[:, :-2], spec[:, 1:-1]), spec[:, 2:])
    gain = np.log(np.maximum(peak3, tiny) / np.maximum(floor[:, 1:-1], tiny)) - np.log(THRESHOLD)
    cands = np.arange(low_hz, high_hz + step_hz / 2, step_hz)
    freq = cands[:, None] * np.arange(1, int(max_hz // low_hz) + 1)[None, :]
    in_span = freq <= max_hz
    bins = np.clip(np.rint(freq / df).astype(int) - 1, 0, gain.shape[1] - 1)
    best = cands[np.argmax(np.where(in_span[None], gain[:, bins], 0.0).sum(axis=2), axis=1)]
    rows = np.arange(len(best))
    a1, f1 = line_amplitude(spec, df, best, REFINE_BAND * best)
    floor1 = floor[rows, np.clip(np.rint(np.nan_to_num(f1) / df).astype(int), 0, floor.shape[1] - 1)]
    strong_1x = np.isfinite(a1) & (a1 > THRESHOLD * floor1)
    est = np.zeros(len(best))
    weight = np.zeros(len(best))
    for k in range(1, 6):
        a, f = line_amplitude(spec, df, k * best, REFINE_BAND * k * best)
        ok = np.isfinite(a) & np.isfinite(f)
        est += np.where(ok, a * f / k, 0.0)
        weight += np.where(ok, a, 0.0)
    mean_h = np.where(weight > 0, est / np.maximum(weight, tiny), best)
    return np.where(strong_1x, f1, mean_h)

"""Shaft speed from the casing signal alone: a harmonic comb over the whitened spectrum.

For each candidate f in [low, high] (Hz) the score is the sum over its harmonics h f <= max_hz of
log(S(h f) / floor) - log(THRESHOLD), with S the Hann amplitude spectrum (the largest of the three
bins around h f, since a line leaks into its neighbours) and floor its running median: harmonics
above THRESHOLD times the floor add, those in the noise subtract, so f/2 loses on its odd
multiples and 2f on the odd harmonics of f it skips; every candidate is judged over the same
span of frequencies (a harmonic comb / sieve, Duifhuis, Willems & Sluyter, JASA 1982). Bins on
the harmonics of 50 and 60 Hz count for nothing: mains pick-up is a perfect comb of its own, so a
shaft turning at exactly the mains frequency cannot be told from it (give its speed). The winner is refined
to the interpolated frequency of the 1X line when that line stands out, else to the
amplitude-weighted mean of (line frequency / h) over the first harmonics.

A rubbing rotor's spectrum is dense (impacts at every blade pass, sidebands, fractional orders),
and there a comb also fits sub-harmonics of the shaft. Its real cepstrum, though, peaks at the
shaft period (paper Fig. 16): when a cepstral peak in [1/high, 1/low] stands CEPS_Z_MIN standard
deviations above the cepstral floor, and the comb scores a candidate within +-CEPS_BAND of 1/peak
at least CEPS_SCORE_SHARE of its own best, that candidate is taken.

How far a recording's estimated speed can be trusted (``record_speed_confidence``, the
``speed_confidence`` column of ``rubdx predict``): each window is cut into three half-length
segments (first, middle, last half) and the speed estimated again on each, independently; the
confidence is the share of these segments whose estimate rests on evidence and lands within
SPEED_AGREEMENT of the recording's speed (a clear line on the mains fundamental is no evidence
there: it is the mains pick-up whatever the shaft does). 1 when every segment finds the same
speed, 0 when none does. A speed read off a real line of the shaft holds in every half of the record; one the comb
fitted to noise, to a rub's fractional orders or to a notched 1X wanders from half to half
(measured on 100 records of the default dataset: 91 at 1, 4 at 2/3, 4 weak-1X healthy ones at
1/3 although right; with their 1X notched out, 48 of the 52 estimates more than 1 % off fall
below 2/3; white noise gives 0). Below SPEED_CONFIDENCE_MIN the prediction's row is flagged out
of domain.
"""
from __future__ import annotations

import numpy as np
import scipy.fft as sfft
from scipy.ndimage import median_filter

from rubdx.features.extract import line_amplitude
from rubdx.features.spectral import cepstrum_from_rfft, hann_spectrum

THRESHOLD = 2.0  # a harmonic counts when it stands at twice the local floor (6 dB)
REFINE_BAND = 0.025  # the refined line must lie within +-2.5 % of the comb's harmonic
CEPS_Z_MIN = 6.0  # a rahmonic this many floor standard deviations up is the shaft period
CEPS_BAND = 0.02  # +-2 %: one cepstral bin at 50 Hz is 0.25 %, plus the peak's own width
MAINS_HZ = (50.0, 60.0)  # grid frequencies (IEC 60038)
MAINS_TOLERANCE_HZ = 0.5  # grids hold their frequency within +-0.2 Hz (EN 50160: 50 Hz +-1 % for 99.5 % of a year)
CONFIDENT_1X = 8.0  # ... or when its 1X stands 8x (18 dB) over the floor (noise: below 5x, tests/test_features.py)
CEPS_SCORE_SHARE = 0.7  # ... and its comb score is at least this share of the comb's best
SPEED_AGREEMENT = 0.01  # a segment confirms a speed within +-1 % (a TSA 2 % off smears a rub: tests/test_features.py)
SPEED_CONFIDENCE_MIN = 0.6  # fewer than 2 of a window's 3 half-length segments confirming it: flagged
SPEED_DISAGREEMENT = 0.02  # a given speed this far (relative) from the signal's confident estimate is flagged: the
#                            features' order search half-band (conf/features/default.yaml order_tolerance), beyond
#                            which every order line is looked for outside its band
CHUNK_ROWS = 64  # segments cross-checked at once (the comb's scores: ~60 MB)


def mains_bins(n_bins: int, df: float) -> np.ndarray:
    """Boolean mask of the spectrum bins (spacing ``df`` Hz) within MAINS_TOLERANCE_HZ (at least
    1.5 bins) of a harmonic of 50 or 60 Hz: the grid's lines a sensor cable picks up (IEC 60038)."""
    f = np.arange(n_bins) * df
    tol = max(MAINS_TOLERANCE_HZ, 1.5 * df)
    mask = np.zeros(n_bins, dtype=bool)
    for mains in MAINS_HZ:
        k = np.rint(f / mains)
        mask |= (k >= 1) & (np.abs(f - k * mains) <= tol)
    return mask


def estimate_speed_hz(signals: np.ndarray, fs_hz: float, low_hz: float = 15.0, high_hz: float = 60.0,
                      max_hz: float = 400.0, step_hz: float = 0.01, floor_bins: int = 41,
                      return_confidence: bool = False) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """Shaft frequency (Hz) of each row of ``signals`` (m/s^2 at ``fs_hz``) within [low, high].

    With ``return_confidence`` also a boolean per row: the estimate rests on evidence, either a
    1X line standing THRESHOLD times over its floor at the estimate or the cepstral shaft period
    agreeing with the comb; without either, the comb's best guess in noise is no speed. The 1X
    threshold is CONFIDENT_1X, not THRESHOLD: in white noise the largest of three bins reaches 2-5x
    the running median at some candidate (measured on 400 noise records: tests/test_features.py)."""
    speed, clear_1x, take = _comb_estimate(signals, fs_hz, low_hz, high_hz, max_hz, step_hz, floor_bins)
    return (speed, clear_1x | take) if return_confidence else speed


def _comb_estimate(signals: np.ndarray, fs_hz: float, low_hz: float, high_hz: float, max_hz: float,
                   step_hz: float, floor_bins: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``estimate_speed_hz``'s speeds and its two kinds of evidence per row: a clear 1X line at the
    estimate (CONFIDENT_1X), and the cepstral shaft period agreeing with the comb."""
    x = np.ascontiguousarray(signals, dtype=np.float32)
    if x.ndim == 1:
        x = x[None]
    if not 0 < low_hz < high_hz:
        raise ValueError(f"need 0 < low_hz < high_hz, got {low_hz}, {high_hz}")
    n = x.shape[1]
    df = fs_hz / n
    top_hz = max(max_hz, 6 * high_hz) + high_hz
    low_hz = max(low_hz, 4 * df)  # a fundamental needs a few bins between its harmonics
    if top_hz > fs_hz / 2 or low_hz >= high_hz:
        raise ValueError(f"cannot resolve speeds up to {high_hz} Hz with {n} samples at {fs_hz} Hz")
    X = sfft.rfft(x - x.mean(axis=1, keepdims=True), axis=1)
    spec = hann_spectrum(X, n, int(top_hz / df) + 4).astype(np.float64)
    floor = median_filter(spec, size=(1, floor_bins), mode="nearest")
    tiny = np.finfo(float).tiny
    peak3 = np.maximum(np.maximum(spec[:, :-2], spec[:, 1:-1]), spec[:, 2:])
    gain = np.log(np.maximum(peak3, tiny) / np.maximum(floor[:, 1:-1], tiny)) - np.log(THRESHOLD)
    gain[:, mains_bins(spec.shape[1], df)[1:-1]] = 0.0  # mains pick-up is neither for nor against a speed
    cands = np.arange(low_hz, high_hz + step_hz / 2, step_hz)
    freq = cands[:, None] * np.arange(1, int(max_hz // low_hz) + 1)[None, :]
    in_span = freq <= max_hz
    bins = np.clip(np.rint(freq / df).astype(int) - 1, 0, gain.shape[1] - 1)
    score = np.where(in_span[None], gain[:, bins], 0.0).sum(axis=2)
    f_ceps = _cepstral_shaft_hz(X, fs_hz, low_hz, high_hz)
    near = np.isfinite(f_ceps)[:, None] & (np.abs(cands[None, :] - f_ceps[:, None]) <= CEPS_BAND * f_ceps[:, None])
    free = np.argmax(score, axis=1)
    held = np.argmax(np.where(near, score, -np.inf), axis=1)
    rows = np.arange(len(free))
    # the cepstrum's candidate wins when the comb finds it nearly as good as its own favourite
    take = np.isfinite(f_ceps) & (score[rows, held] >= CEPS_SCORE_SHARE * score[rows, free])
    best = cands[np.where(take, held, free)]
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
    speed = np.where(strong_1x, f1, mean_h)
    clear_1x = np.isfinite(a1) & (a1 > CONFIDENT_1X * floor1)
    return speed, clear_1x, take


def _cepstral_shaft_hz(X: np.ndarray, fs_hz: float, low_hz: float, high_hz: float) -> np.ndarray:
    """1 / (quefrency of the strongest cepstral peak in [1/high, 1/low]) where it stands out, else NaN."""
    n = 2 * (X.shape[1] - 1)
    ceps = cepstrum_from_rfft(X, n)
    floor = ceps[:, int(0.002 * fs_hz): n // 2]
    z = (ceps - floor.mean(axis=1, keepdims=True)) / np.maximum(floor.std(axis=1, keepdims=True), 1e-30)
    lo, hi = int(np.floor(fs_hz / high_hz)), min(int(np.ceil(fs_hz / low_hz)), n // 2 - 1)
    k = lo + np.argmax(z[:, lo: hi + 1], axis=1)
    rows = np.arange(len(k))
    return np.where(z[rows, k] >= CEPS_Z_MIN, fs_hz / k, np.nan)


def estimate_record_speed(windows: np.ndarray, fs_hz: float, search_hz: tuple[float, float]) -> float | None:
    """The one rule for a recording's missing speed (Hz): the median of ``estimate_speed_hz`` over
    its windows (rows, m/s^2 at ``fs_hz``) whose estimate is confident, searched in ``search_hz``;
    None when no window gives a confident one. With a model the search range is its training
    domain's (``TrainingDomain.speed_search_hz``)."""
    try:
        est, confident = estimate_speed_hz(windows, fs_hz, low_hz=search_hz[0], high_hz=search_hz[1],
                                           return_confidence=True)
    except ValueError:  # too short to resolve the range
        return None
    est = est[np.isfinite(est) & confident]
    return float(np.median(est)) if est.size else None


def record_speed_confidence(windows: np.ndarray, fs_hz: float, search_hz: tuple[float, float],
                            speed_hz: float | None) -> float:
    """How far ``speed_hz``, a recording's estimated speed (``estimate_record_speed`` over its
    ``windows``, rows in m/s^2 at ``fs_hz``), can be trusted, in [0, 1]: the share of the windows'
    half-length segments (first, middle and last half of each) whose own estimate in ``search_hz``
    is confident and within SPEED_AGREEMENT of it (module docstring). 0 when no speed was found;
    NaN when the halves are too short to resolve ``search_hz`` (nothing to cross-check with)."""
    if speed_hz is None or not np.isfinite(speed_hz):
        return 0.0
    x = np.atleast_2d(np.asarray(windows, dtype=np.float32))
    h = x.shape[1] // 2
    segments = np.concatenate([x[:, :h], x[:, h // 2: h // 2 + h], x[:, x.shape[1] - h:]])
    try:  # in chunks of CHUNK_ROWS: the comb's score is (rows x candidates x harmonics)
        parts = [_comb_estimate(segments[i: i + CHUNK_ROWS], fs_hz, search_hz[0], search_hz[1], 400.0, 0.01, 41)
                 for i in range(0, len(segments), CHUNK_ROWS)]
    except ValueError:  # too short to resolve the range
        return float("nan")
    est, clear_1x, take = (np.concatenate(a) for a in zip(*parts))
    # a clear "1X" on the mains fundamental is the mains pick-up itself: only the cepstrum counts there
    on_mains = np.zeros(est.shape, dtype=bool)
    for mains in MAINS_HZ:
        on_mains |= np.abs(est - mains) <= max(MAINS_TOLERANCE_HZ, SPEED_AGREEMENT * mains)
    confident = take | (clear_1x & ~on_mains)
    agree = confident & np.isfinite(est) & (np.abs(est - speed_hz) <= SPEED_AGREEMENT * speed_hz)
    return float(agree.mean())
